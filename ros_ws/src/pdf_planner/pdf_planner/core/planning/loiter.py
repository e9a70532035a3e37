"""Station keeping at constant speed: an AUV that holds its station loiters around it.

The paper's AUVs move at a constant speed over ground (Sec. IV), so an AUV that has reached an
equilibrium of eq. 21 cannot stop there: heading along -grad U (eq. 22) it passes the point,
the gradient turns round, and it circles the point as tightly as it can turn, the commanded
heading swinging by up to 180 deg from one step to the next. A loitering AUV instead:

* keeps a station point s, started where it holds station: halfway between its last two
  positions when, on station, eq. 22 turns by more than 90 deg (it has just passed the
  equilibrium), or the centroid of the local-minimum detector's window when it makes no
  progress there (core.local_minima); s moves down eq. 21 at `centre_speed_mps`,
  s' = -c grad U(s) / |grad U(s)|: s follows the equilibrium as f*, the peers and the current
  move it, and dithers about it by c t_s at most;
* heads along the vector field of a circle of `radius_m` around s (Nelson, Barber, McLain and
  Beard 2007, "Vector field path following for miniature air vehicles", IEEE Trans. Robotics
  23(3)): chi = gamma + lambda (pi / 2 + atan((d - R) / R)), gamma the bearing of the AUV from
  s and d its distance, lambda = +1 counter-clockwise, -1 clockwise, the sense it was already
  turning in. Far away it heads for s, on the circle along it, turning at V / R;
* stops loitering (eq. 22 again) when s is no longer on station (the goal was moved, the mode
  left: core.potential.PotentialField.on_station), when the AUV is farther than
  `exit_distance_m` from s, or when the local-minimum escape takes over.
"""
from __future__ import annotations

import math

import numpy as np

from pdf_planner.core.scenario.settings import LoiterParams


def orbit_heading(position_m: np.ndarray, centre_m: np.ndarray, *, radius_m: float,
                  direction: int) -> float:
    """The course [rad] of the circle's vector field at position: toward the centre from far,
    along the circle on it (counter-clockwise for direction +1), outward inside."""
    offset = np.asarray(position_m, dtype=float) - np.asarray(centre_m, dtype=float)
    bearing = math.atan2(offset[1], offset[0])
    distance = math.hypot(offset[0], offset[1])
    return bearing + direction * (0.5 * math.pi + math.atan((distance - radius_m) / radius_m))


class Loiter:
    """One AUV's loiter: its station point and sense of turning while it loiters."""

    def __init__(self, params: LoiterParams) -> None:
        """Not loitering."""
        self.params = params
        self.centre_m: np.ndarray | None = None
        self.direction = 1
        self._time_s = 0.0

    @property
    def active(self) -> bool:
        """Whether the AUV loiters."""
        return self.centre_m is not None

    def start(self, centre_m: np.ndarray, position_m: np.ndarray, heading_rad: float,
              time_s: float) -> None:
        """Loiter around centre, turning the way the AUV at position with heading goes round
        it (counter-clockwise if it heads straight at or away from it)."""
        self.centre_m = np.array(centre_m, dtype=float)
        offset = np.asarray(position_m, dtype=float) - self.centre_m
        cross = offset[0] * math.sin(heading_rad) - offset[1] * math.cos(heading_rad)
        self.direction = -1 if cross < 0.0 else 1
        self._time_s = time_s

    def stop(self) -> None:
        """Stop loitering."""
        self.centre_m = None

    def heading(self, position_m: np.ndarray, time_s: float,
                centre_gradient: np.ndarray) -> float | None:
        """Move the station point down eq. 21 (its gradient grad U(s) [1/m] given) for the time
        since the last call, then the loiter course at position; None, and loitering stops,
        when the AUV is farther than exit_distance_m from the station point."""
        if self.centre_m is None:
            raise ValueError('Loiter.heading: not loitering (start first)')
        norm = float(np.hypot(centre_gradient[0], centre_gradient[1]))
        elapsed = max(0.0, time_s - self._time_s)
        self._time_s = time_s
        if norm > 0.0:
            self.centre_m = self.centre_m - (self.params.centre_speed_mps * elapsed / norm
                                             * np.asarray(centre_gradient, dtype=float))
        if math.dist(position_m, self.centre_m) > self.params.exit_distance_m:
            self.stop()
            return None
        return orbit_heading(position_m, self.centre_m, radius_m=self.params.radius_m,
                             direction=self.direction)
