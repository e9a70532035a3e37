"""One planner's view of a fleet state (core.fleet_view): own row, refused, peers, previous."""
from __future__ import annotations

import numpy as np

from pdf_planner.core.planning.fleet_view import (NOT_FINITE, REPEATED_ID, UNKNOWN_ID, USED,
                                                  split_fleet, split_fleet_for)

NAN = float('nan')


def view(ids, xs, ys, active=None, stale=None, *, own_id=1, fleet_count=4, previous=None):
    count = len(ids)
    return split_fleet(np.array(ids, dtype=np.uint32), np.array(xs, dtype=float),
                       np.array(ys, dtype=float),
                       np.ones(count, bool) if active is None else np.array(active),
                       np.zeros(count, bool) if stale is None else np.array(stale),
                       own_id=own_id, fleet_count=fleet_count, previous_by_id=previous)


def test_a_clean_state_gives_own_position_and_peers_in_message_order():
    result = view([3, 1, 0], [30.0, 10.0, 0.0], [3.0, 1.0, 0.0])
    assert result.refused == 0 and result.refusals.tolist() == [USED] * 3
    assert result.own_row == 1
    np.testing.assert_array_equal(result.peers_m, [[30.0, 3.0], [0.0, 0.0]])
    np.testing.assert_array_equal(result.previous_peers_m, result.peers_m)    # first step
    np.testing.assert_array_equal(result.positions_by_id[[0, 1, 3]],
                                  [[0.0, 0.0], [10.0, 1.0], [30.0, 3.0]])
    assert np.isnan(result.positions_by_id[2]).all()


def test_bad_rows_are_refused_with_their_reason_and_the_first_row_of_an_id_counts():
    result = view([1, 9, 1, 2, 3], [10.0, 0.0, 11.0, NAN, 30.0], [1.0, 0.0, 1.0, 2.0, 3.0])
    assert result.refusals.tolist() == [USED, UNKNOWN_ID, REPEATED_ID, NOT_FINITE, USED]
    assert result.refused == 3
    assert result.own_row == 0
    np.testing.assert_array_equal(result.peers_m, [[30.0, 3.0]])
    np.testing.assert_array_equal(result.positions_by_id[1], [10.0, 1.0])


def test_inactive_peers_are_left_out_but_an_inactive_own_vehicle_is_kept():
    result = view([0, 1, 2], [0.0, 10.0, 20.0], [0.0, 1.0, 2.0], active=[False, False, True])
    assert result.refused == 0 and result.own_row == 1
    np.testing.assert_array_equal(result.peers_m, [[20.0, 2.0]])


def test_without_its_own_vehicle_the_view_says_so():
    assert view([0, 2], [0.0, 20.0], [0.0, 2.0]).own_row == -1
    assert view([1], [NAN], [0.0]).own_row == -1


def test_previous_peers_are_the_steered_peers_last_positions():
    first = view([0, 1, 2, 3], [0.0, 10.0, 20.0, 30.0], [0.0, 1.0, 2.0, 3.0])
    second = view([0, 1, 2, 3], [1.0, 11.0, 21.0, 31.0], [0.0, 1.0, 2.0, 3.0],
                  stale=[False, False, True, False], previous=first.positions_by_id)
    np.testing.assert_array_equal(second.peers_m, [[1.0, 0.0], [21.0, 2.0], [31.0, 3.0]])
    np.testing.assert_array_equal(second.previous_peers_m, [[0.0, 0.0], [30.0, 3.0]])
    newcomer = view([0, 1, 2], [2.0, 12.0, 22.0], [0.0, 1.0, 2.0],
                    previous=view([1, 2], [10.0, 20.0], [1.0, 2.0]).positions_by_id)
    np.testing.assert_array_equal(newcomer.previous_peers_m, [[20.0, 2.0]])


def test_an_empty_state_has_no_rows():
    result = view([], [], [])
    assert result.own_row == -1 and result.peers_m.shape == (0, 2)


def test_the_views_of_several_planners_at_once_equal_their_views_one_by_one():
    rng = np.random.default_rng(5)
    for _ in range(50):
        count = int(rng.integers(1, 9))
        ids = rng.permutation(count + 2)[:count].astype(np.uint32)     # some ids unknown
        ids[rng.random(count) < 0.1] = ids[0]                          # some repeated
        xs, ys = rng.normal(size=(2, count)) * 1000.0
        xs[rng.random(count) < 0.1] = NAN
        active, stale = rng.random((2, count)) < [[0.8], [0.2]]
        own_ids = rng.permutation(count + 1)[:int(rng.integers(1, count + 2))]
        previous = [None if rng.random() < 0.3 else rng.normal(size=(count + 1, 2))
                    for _ in own_ids]
        together = split_fleet_for(ids, xs, ys, active, stale, own_ids=own_ids,
                                   fleet_count=count + 1, previous_by_id=previous)
        assert len(together) == len(own_ids)
        for own_id, before, shared in zip(own_ids, previous, together):
            alone = split_fleet(ids, xs, ys, active, stale, own_id=int(own_id),
                                fleet_count=count + 1, previous_by_id=before)
            assert shared.own_row == alone.own_row and shared.refused == alone.refused
            for peers in (shared.peers_m, shared.previous_peers_m):     # PeerIndex.of_rows'
                assert peers.dtype == np.float64 and peers.flags.c_contiguous
                assert peers.ndim == 2 and peers.shape[1] == 2
            for field in ('refusals', 'peers_m', 'previous_peers_m', 'positions_by_id',
                          'steered_by_id'):
                np.testing.assert_array_equal(getattr(shared, field), getattr(alone, field))


def test_planners_whose_auvs_are_active_and_steered_share_their_positions_by_id():
    ids = np.array([0, 1, 2, 3], dtype=np.uint32)
    xs, ys = np.array([10.0, 20.0, 30.0, 40.0]), np.array([1.0, 2.0, 3.0, 4.0])
    active = np.array([True, True, False, True])
    stale = np.array([False, True, False, False])
    first = split_fleet_for(ids, xs, ys, active, stale, own_ids=[0, 1, 2, 3], fleet_count=4,
                            previous_by_id=[None] * 4)
    shared = {id(view.positions_by_id) for view in (first[0], first[3])}
    assert len(shared) == 1 and id(first[1].positions_by_id) not in shared   # 1 is stale
    assert id(first[2].positions_by_id) not in shared                       # 2 is inactive
    assert not first[0].positions_by_id.flags.writeable
    handed_back = [view.positions_by_id for view in first]      # two share one object
    copies = [positions.copy() for positions in handed_back]
    for together, apart in zip(
            split_fleet_for(ids, xs + 1.0, ys, active, stale, own_ids=[0, 1, 2, 3],
                            fleet_count=4, previous_by_id=handed_back),
            split_fleet_for(ids, xs + 1.0, ys, active, stale, own_ids=[0, 1, 2, 3],
                            fleet_count=4, previous_by_id=copies)):
        for field in ('peers_m', 'previous_peers_m', 'positions_by_id',
                      'steered_by_id'):
            np.testing.assert_array_equal(getattr(together, field), getattr(apart, field))
