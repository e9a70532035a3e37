"""One planner's view of the fleet at a step: its own position and the peers of eqs. 14 and 18.

A fleet state lists every vehicle (id, position, active, stale). The planner of AUV j uses the
rows of valid ids with finite positions that are active, or its own; a peer repels at t_k
(eq. 18) and, if its planner is steering it (not stale), cuts its FOV at t_(k-1) out of the PDF
(eq. 14); the steered AUVs, its own included, are also whom the goals attraction assigns goals
to. Compiled: it runs once per planner per step, on arrays read straight from the message.
"""
from __future__ import annotations

from typing import NamedTuple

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
    rows: np.ndarray            # (k,) rows used: valid, and active or the planner's own
    own: int                    # index in rows of the planner's AUV, -1 if it has no valid row
    peers_m: np.ndarray         # (k - 1, 2) the other used rows' positions at t_k [m]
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
    refusals, refused, rows, own, peers, before, by_id, steered = _split_fleet(
        np.asarray(ids, dtype=np.int64), np.asarray(xs, dtype=np.float64),
        np.asarray(ys, dtype=np.float64), np.asarray(active, dtype=np.bool_),
        np.asarray(stale, dtype=np.bool_), own_id, fleet_count,
        np.empty((0, 2)) if previous_by_id is None else previous_by_id)
    return FleetView(refusals, refused, rows, own, peers, before, by_id, steered)


@njit(cache=True)
def _split_fleet(ids, xs, ys, active, stale, own_id, fleet_count, previous_by_id):
    count = len(ids)
    refusals = np.zeros(count, dtype=np.int8)
    seen = np.zeros(fleet_count, dtype=np.bool_)
    rows = np.empty(count, dtype=np.int64)
    used = 0
    refused = 0
    own = -1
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
            elif active[row] or auv == own_id:
                if auv == own_id:
                    own = used
                rows[used] = row
                used += 1
        if refusals[row] != USED:
            refused += 1
    rows = rows[:used]
    by_id = np.full((fleet_count, 2), np.nan)
    steered = np.full((fleet_count, 2), np.nan)
    peers = np.empty((used, 2))
    before = np.empty((used, 2))
    first_step = len(previous_by_id) == 0
    peer_count = 0
    before_count = 0
    for index in range(used):
        row = rows[index]
        auv = ids[row]
        by_id[auv, 0] = xs[row]
        by_id[auv, 1] = ys[row]
        if index == own or not stale[row]:
            steered[auv, 0] = xs[row]
            steered[auv, 1] = ys[row]
        if index == own:
            continue
        peers[peer_count, 0] = xs[row]
        peers[peer_count, 1] = ys[row]
        peer_count += 1
        if stale[row]:
            continue
        if first_step:
            before[before_count, 0] = xs[row]
            before[before_count, 1] = ys[row]
            before_count += 1
        elif not np.isnan(previous_by_id[auv, 0]):
            before[before_count, 0] = previous_by_id[auv, 0]
            before[before_count, 1] = previous_by_id[auv, 1]
            before_count += 1
    return (refusals, refused, rows, own, peers[:peer_count], before[:before_count], by_id,
            steered)
