"""One planner's view of the fleet at a step: its own position and the peers of eqs. 14 and 18.

A fleet state lists every vehicle (id, position, active, stale). The planner of AUV j uses the
rows of valid ids with finite positions that are active, or its own; a peer repels at t_k
(eq. 18) and, if its planner is steering it (not stale), cuts its FOV at t_(k-1) out of the PDF
(eq. 14); the steered AUVs, its own included, are also whom the goals attraction assigns goals
to. Compiled: it runs once per step for the planners of a process, on arrays read straight
from the message.
"""
from __future__ import annotations

from itertools import repeat
from typing import NamedTuple, Sequence

import numpy as np
from numba import njit

USED = 0
UNKNOWN_ID = 1
REPEATED_ID = 2
NOT_FINITE = 3
REFUSALS = {UNKNOWN_ID: 'unknown AUV id {id}', REPEATED_ID: 'AUV {id} listed twice',
            NOT_FINITE: 'AUV {id} position is not finite'}
"""Why a row is refused (its code in FleetView.refusals), as the planner logs it."""


class FleetView(NamedTuple):
    """split_fleet's answer."""

    refusals: np.ndarray        # (n,) int8 per row: USED or why it is refused
    refused: int                # rows refused
    own_row: int                # the row of the planner's AUV, -1 if it has no valid row
    peers_m: np.ndarray         # (k, 2) the other valid, active rows' positions at t_k [m]
    previous_peers_m: np.ndarray    # (b, 2) steered peers' positions at t_(k-1) [m]
    positions_by_id: np.ndarray     # (fleet_count, 2) used positions by id, NaN elsewhere
    steered_by_id: np.ndarray       # (fleet_count, 2) the same for the steered ones (and own)


def split_fleet(ids: np.ndarray, xs: np.ndarray, ys: np.ndarray, active: np.ndarray,
                stale: np.ndarray, *, own_id: int, fleet_count: int,
                previous_by_id: np.ndarray | None) -> FleetView:
    """The rows of one fleet state as AUV own_id's planner uses them (message order kept).

    A row is refused for an id outside [0, fleet_count), an id already listed (the first row
    counts) or a position that is not finite. previous_peers_m are the steered peers'
    positions in previous_by_id (the last step's positions_by_id; None at the first step,
    where the peers' positions now stand in).
    """
    return split_fleet_for(ids, xs, ys, active, stale, own_ids=[own_id],
                           fleet_count=fleet_count, previous_by_id=[previous_by_id])[0]


def split_fleet_for(ids: np.ndarray, xs: np.ndarray, ys: np.ndarray, active: np.ndarray,
                    stale: np.ndarray, *, own_ids: Sequence[int], fleet_count: int,
                    previous_by_id: Sequence[np.ndarray | None]) -> list[FleetView]:
    """split_fleet for the planners of several AUVs at once (those of one process), in one
    compiled call: the views, in the order of own_ids, equal split_fleet's for each own_id
    with its previous_by_id.

    The positions by id are the same for every planner whose AUV is active and steered (all of
    them, mostly): those planners share one read-only array of each (a fleet of n makes n
    arrays of n rows otherwise), and an earlier step's shared array, handed back as
    previous_by_id, is read once for all of them.
    """
    planners = len(own_ids)
    previous, previous_slot = _previous_sources(previous_by_id, planners, fleet_count)
    refusals, refused, own_rows, peers, peer_counts, before, before_counts, by_id, steered, \
        private = _split_fleet_for(
            _as(ids, np.int64), _as(xs, np.float64), _as(ys, np.float64),
            _as(active, np.bool_), _as(stale, np.bool_), np.asarray(own_ids, dtype=np.int64),
            fleet_count, previous, previous_slot)
    by_id.flags.writeable = steered.flags.writeable = False
    by_id, steered = list(by_id), list(steered)         # one object per slot, shared
    slots = private.tolist()
    return list(map(tuple.__new__, repeat(FleetView), zip(   # a view without a Python call
        repeat(refusals, planners), repeat(refused, planners), own_rows.tolist(),
        _leading(peers, peer_counts), _leading(before, before_counts),
        [by_id[slot] for slot in slots], [steered[slot] for slot in slots])))


def _previous_sources(previous_by_id: Sequence[np.ndarray | None], planners: int,
                      fleet_count: int) -> tuple[np.ndarray, np.ndarray]:
    """The distinct arrays of previous_by_id stacked, and the slot of each planner's (-1:
    None); the common case, one array shared by all, without a copy."""
    first = previous_by_id[0] if planners else None
    if all(last is first for last in previous_by_id):
        if first is None:
            return np.empty((0, fleet_count, 2)), np.full(planners, -1, dtype=np.int64)
        return _as(first, np.float64)[np.newaxis], np.zeros(planners, dtype=np.int64)
    slots: dict[int, int] = {}
    sources: list[np.ndarray] = []
    previous_slot = np.full(planners, -1, dtype=np.int64)
    for index, last in enumerate(previous_by_id):
        if last is not None:
            slot = slots.setdefault(id(last), len(sources))
            if slot == len(sources):
                sources.append(last)
            previous_slot[index] = slot
    previous = (np.stack(sources).astype(np.float64, copy=False) if sources
                else np.empty((0, fleet_count, 2)))
    return previous, previous_slot


def _as(values: np.ndarray, dtype: type) -> np.ndarray:
    """values as an array of dtype, not copied if it is one."""
    if isinstance(values, np.ndarray) and values.dtype == dtype:
        return values
    return np.asarray(values, dtype=dtype)


def _leading(rows: np.ndarray, counts: np.ndarray) -> list[np.ndarray]:
    """rows[i][:counts[i]] for each i (one slice of the whole when the counts are equal, as
    they are for every planner whose AUV is active)."""
    counts = counts.tolist()
    if counts and min(counts) == max(counts):
        return list(rows[:, :counts[0]])
    return [row[:count] for row, count in zip(rows, counts)]


@njit(cache=True)
def _split_fleet_for(ids, xs, ys, active, stale, own_ids, fleet_count, previous, previous_slot):
    """The views' arrays; by_id and steered hold the shared positions (slot 0) and those of
    each planner whose own AUV is valid but inactive or not steered (it counts itself in
    them), the slot of each planner's in `private`."""
    planners = len(own_ids)
    count = len(ids)
    refusals = np.zeros(count, dtype=np.int8)
    seen = np.zeros(fleet_count, dtype=np.bool_)
    valid = np.zeros(count, dtype=np.bool_)
    row_of_id = np.full(fleet_count, -1, dtype=np.int64)
    refused = 0
    for row in range(count):
        auv = ids[row]
        if auv < 0 or auv >= fleet_count:
            refusals[row] = UNKNOWN_ID
        elif seen[auv]:
            refusals[row] = REPEATED_ID
        else:
            seen[auv] = True
            if not (np.isfinite(xs[row]) and np.isfinite(ys[row])):
                refusals[row] = NOT_FINITE
            else:
                valid[row] = True
                row_of_id[auv] = row
        if refusals[row] != USED:
            refused += 1
    private = np.zeros(planners, dtype=np.int64)
    slots = 1
    for planner in range(planners):
        own_id = own_ids[planner]
        if 0 <= own_id < fleet_count:
            row = row_of_id[own_id]
            if row >= 0 and (not active[row] or stale[row]):
                private[planner] = slots
                slots += 1
    by_id = np.full((slots, fleet_count, 2), np.nan)
    steered = np.full((slots, fleet_count, 2), np.nan)
    for row in range(count):
        if valid[row] and active[row]:
            auv = ids[row]
            for slot in range(slots):
                by_id[slot, auv, 0] = xs[row]
                by_id[slot, auv, 1] = ys[row]
                if not stale[row]:
                    steered[slot, auv, 0] = xs[row]
                    steered[slot, auv, 1] = ys[row]
    for planner in range(planners):
        slot = private[planner]
        if slot:
            own_id = own_ids[planner]
            row = row_of_id[own_id]
            by_id[slot, own_id, 0] = steered[slot, own_id, 0] = xs[row]
            by_id[slot, own_id, 1] = steered[slot, own_id, 1] = ys[row]
    own_rows = np.full(planners, -1, dtype=np.int64)
    peers = np.empty((planners, count, 2))
    peer_counts = np.zeros(planners, dtype=np.int64)
    before = np.empty((planners, count, 2))
    before_counts = np.zeros(planners, dtype=np.int64)
    for planner in range(planners):
        own_id = own_ids[planner]
        last = previous_slot[planner]
        for row in range(count):
            if not valid[row]:
                continue
            if ids[row] == own_id:
                own_rows[planner] = row
                continue
            if not active[row]:
                continue
            peers[planner, peer_counts[planner], 0] = xs[row]
            peers[planner, peer_counts[planner], 1] = ys[row]
            peer_counts[planner] += 1
            if stale[row]:
                continue
            auv = ids[row]
            if last < 0:
                before[planner, before_counts[planner], 0] = xs[row]
                before[planner, before_counts[planner], 1] = ys[row]
                before_counts[planner] += 1
            elif not np.isnan(previous[last, auv, 0]):
                before[planner, before_counts[planner], 0] = previous[last, auv, 0]
                before[planner, before_counts[planner], 1] = previous[last, auv, 1]
                before_counts[planner] += 1
    return (refusals, refused, own_rows, peers, peer_counts, before, before_counts, by_id, steered,
            private)
