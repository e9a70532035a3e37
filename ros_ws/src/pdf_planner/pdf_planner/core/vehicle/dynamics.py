"""3-DOF AUV dynamics (paper eq. 1) in an ocean current, speed/course PIDs and eq. 3 energy."""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
import numpy as np
from numba import njit

from pdf_planner.core.scenario import Scenario, ScenarioError
from pdf_planner.core.scenario.settings import VehicleSettings

TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class VehicleParameters:
    """A REMUS-100-like survey AUV and its autopilot (scenario section `vehicle`).

    Body frame: x forward (surge), y to port (sway), yaw CCW, matching the ENU mission frame.
    Damping acts on the velocity relative to the water; rudder forces grow with surge^2.
    """

    mass_kg: float
    added_mass_surge_kg: float
    added_mass_sway_kg: float
    yaw_inertia_kgm2: float
    added_yaw_inertia_kgm2: float
    damping_surge_linear_nspm: float         # N per m/s
    damping_sway_linear_nspm: float          # N per m/s
    damping_yaw_linear_nmsprad: float        # N m per rad/s
    damping_surge_quadratic_kgpm: float      # N per (m/s)^2
    damping_sway_quadratic_kgpm: float       # N per (m/s)^2
    damping_yaw_quadratic_kgm2: float        # N m per (rad/s)^2
    thrust_max_n: float
    thrust_reverse_max_n: float              # largest astern thrust (applied as a negative force)
    rudder_max_rad: float
    rudder_lift_coefficient_kgprad: float    # sway force per surge^2 per rad of rudder
    rudder_lever_arm_m: float                # rudder force point aft of the centre of gravity
    speed_kp_nspm: float                     # speed-over-ground PID: N per m/s of error
    speed_ki_npm: float                      # N per m of integrated error
    speed_kd_ns2pm: float                    # N per m/s^2 of SOG rate
    course_kp: float                         # course-over-ground PID: rad rudder per rad error
    course_ki_ps: float                      # rad rudder per rad s of integrated error
    course_kd_s: float                       # rad rudder per rad/s of yaw rate
    course_blend_speed_mps: float            # below this surge the course fades to the heading
    max_substep_s: float                     # longest internal integration sub-step
    max_turn_rate_radps: float | None = None  # the autopilot's yaw-rate limit; None: the rudder's

    @property
    def max_speed_through_water_mps(self) -> float:
        """Surge speed where the maximum thrust balances linear plus quadratic drag."""
        a = self.damping_surge_quadratic_kgpm
        b = self.damping_surge_linear_nspm
        if a == 0.0:
            return self.thrust_max_n / b
        return (-b + math.sqrt(b * b + 4.0 * a * self.thrust_max_n)) / (2.0 * a)

    @classmethod
    def from_settings(cls, vehicle: VehicleSettings, *,
                      speed_reference_mps: float | None = None) -> VehicleParameters:
        """The vehicle of the `vehicle` settings (rudder limit in degrees there); refuse a
        vehicle without damping on an axis, or a speed reference it cannot reach.

        Args:
            vehicle: the `vehicle` section (rudder limit in degrees, the yaw-rate limit in
                degrees per second, null: none but the rudder's).
            speed_reference_mps: the PID speed-over-ground reference (fleet.speed_mps) to check.
        """
        values = {item.name: getattr(vehicle, 'rudder_max_deg' if item.name == 'rudder_max_rad'
                                     else item.name)
                  for item in fields(cls) if item.name != 'max_turn_rate_radps'}
        values['rudder_max_rad'] = math.radians(values['rudder_max_rad'])
        values['max_turn_rate_radps'] = (None if vehicle.max_turn_rate_deg_s is None
                                         else math.radians(vehicle.max_turn_rate_deg_s))
        for axis in ('surge', 'sway'):
            if (values[f'damping_{axis}_linear_nspm'] == 0.0
                    and values[f'damping_{axis}_quadratic_kgpm'] == 0.0):
                raise ScenarioError(f'vehicle.damping_{axis}_linear_nspm: {axis} needs some '
                                    'linear or quadratic damping')
        if values['damping_yaw_linear_nmsprad'] == 0.0 and \
                values['damping_yaw_quadratic_kgm2'] == 0.0:
            raise ScenarioError('vehicle.damping_yaw_linear_nmsprad: yaw needs some linear or '
                                'quadratic damping')
        params = cls(**values)
        if speed_reference_mps is not None and \
                speed_reference_mps >= params.max_speed_through_water_mps:
            raise ScenarioError(
                f'fleet.speed_mps: {speed_reference_mps:g} m/s is not below the vehicle\'s '
                f'maximum speed through water {params.max_speed_through_water_mps:.3f} m/s '
                '(vehicle.thrust_max_n and the surge damping)')
        return params

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> VehicleParameters:
        """The `vehicle` section, checked against the speed reference fleet.speed_mps."""
        settings = scenario.settings
        return cls.from_settings(settings.vehicle, speed_reference_mps=settings.fleet.speed_mps)


def wrap_angle(angle_rad: np.ndarray) -> np.ndarray:
    """Wrap angles to [-pi, pi)."""
    return (angle_rad + math.pi) % TWO_PI - math.pi


@njit(cache=True)
def _integrate_fleet(position: np.ndarray, heading: np.ndarray, nu: np.ndarray,
                     integral: np.ndarray, command: np.ndarray, previous_sog: np.ndarray,
                     energy: np.ndarray, current: np.ndarray, speed_cmd: np.ndarray,
                     course_cmd: np.ndarray, active: np.ndarray, substeps: int, h: float,
                     gain: np.ndarray, linear: np.ndarray, quadratic: np.ndarray,
                     rudder_gain: np.ndarray, kp: np.ndarray, ki: np.ndarray, kd: np.ndarray,
                     low: np.ndarray, high: np.ndarray, integral_low: np.ndarray,
                     integral_high: np.ndarray, blend: float, mass: float,
                     energy_gain: float, max_turn_rate: float) -> None:
    """FleetDynamics.step's sub-steps for every active AUV, in place (compiled: the simulator
    runs them every step, between the planners' answers and the next FleetState).

    Per sub-step of h: the PIDs (index 0 speed over ground, 1 course; anti-windup clamps; the
    rudder also within the deflection that holds max_turn_rate [rad/s] at the surge of the
    sub-step, none if inf), then the implicit-damping update of nu = (u, v, r) (gain = h /
    inertia per axis), then heading, position (complex x + i y) and the eq. 3 energy from the
    updated velocity.
    """
    error = np.empty(2)
    rate = np.empty(2)
    raw = np.empty(2)
    force = np.empty(3)
    bound_low = low.copy()
    bound_high = high.copy()
    holding = ((linear[2] + quadratic[2] * max_turn_rate) * max_turn_rate
               if max_turn_rate < math.inf else math.inf)
    for auv in range(len(heading)):
        if not active[auv]:
            continue
        psi = heading[auv]
        sog_before = previous_sog[auv]
        sog = sog_before
        for _ in range(substeps):
            cos_psi, sin_psi = math.cos(psi), math.sin(psi)
            flow = current[auv]
            # ground velocity in body axes: nu + R(psi)^T v
            ground_u = nu[0, auv] + flow.real * cos_psi + flow.imag * sin_psi
            ground_v = nu[1, auv] + flow.imag * cos_psi - flow.real * sin_psi
            sog = math.hypot(ground_u, ground_v)
            weight = min(max(nu[0, auv] * blend, 0.0), 1.0)
            error[0] = speed_cmd[auv] - sog
            crab = math.atan2(ground_v, ground_u)           # course minus heading
            error[1] = (course_cmd[auv] - psi - weight * crab + math.pi) % TWO_PI - math.pi
            rate[0] = (sog - sog_before) / h
            rate[1] = nu[2, auv]
            authority = rudder_gain[2] * nu[0, auv] * abs(nu[0, auv])
            if max_turn_rate < math.inf and authority > 0.0:
                bound_high[1] = min(high[1], holding / authority)
                bound_low[1] = -bound_high[1]
            for k in range(2):
                raw[k] = kp[k] * error[k] + ki[k] * integral[k, auv] - kd[k] * rate[k]
                command[k, auv] = min(max(raw[k], bound_low[k]), bound_high[k])
                step_error = h * error[k]
                if raw[k] == command[k, auv] or step_error * (raw[k] - command[k, auv]) < 0.0:
                    integral[k, auv] += step_error
                integral[k, auv] = min(max(integral[k, auv], integral_low[k]), integral_high[k])
            surge = nu[0, auv]
            for k in range(3):
                force[k] = rudder_gain[k] * (surge * abs(surge) * command[1, auv])
            coriolis = mass * nu[2, auv]
            force[0] += command[0, auv] + coriolis * nu[1, auv]
            force[1] -= coriolis * surge
            for k in range(3):
                nu[k, auv] = (nu[k, auv] + gain[k] * force[k]) / (
                    1.0 + gain[k] * (linear[k] + quadratic[k] * abs(nu[k, auv])))
            psi = psi + h * nu[2, auv]
            cos_psi, sin_psi = math.cos(psi), math.sin(psi)
            u, v = nu[0, auv], nu[1, auv]
            position[auv] += h * complex(u * cos_psi - v * sin_psi + flow.real,
                                         u * sin_psi + v * cos_psi + flow.imag)
            energy[auv] += energy_gain * (u * u + v * v)
            sog_before = sog
        heading[auv] = (psi + math.pi) % TWO_PI - math.pi
        previous_sog[auv] = sog_before


class FleetDynamics:
    """n AUVs of eq. 1 in a current, each flown by a speed-over-ground and a course PID.

    Model (Fossen's 3-DOF manoeuvring model in the velocity relative to the water nu = (u, v, r),
    valid for a current that is constant over a step and irrotational):
        (m - X_udot) u' =  m v r - (X_u + X_uu |u|) u + T
        (m - Y_vdot) v' = -m u r - (Y_v + Y_vv |v|) v - c_L u|u| delta
        (I_z - N_rdot) r' =      - (N_r + N_rr |r|) r + c_L l u|u| delta
        x' = R(psi) (u, v) + current,    psi' = r.
    The added-mass Coriolis terms (Munk moment) are neglected, as for a fin-stabilised AUV; the
    rigid-body Coriolis terms are kept (they are power-neutral).

    Autopilot (paper Sec. IV-V): thrust T from a PID on the speed over ground |x'| (so the speed
    through the water makes up the current), rudder delta from a PID on the course over ground
    (wrapped error, derivative on the yaw rate); both clamp their integrators (anti-windup).
    With max_turn_rate_radps the autopilot limits the yaw rate, as a survey AUV's does: the
    rudder stays within (N_r + N_rr r_max) r_max / (c_L l u|u|), the deflection whose yaw moment
    the damping balances at r_max, so that r, whose equation has no sway term here, approaches
    r_max at most (from rest, a reversal is a turn at r_max, not at the rudder limit).
    Below course_blend_speed_mps of surge the measured course fades to the heading, where the
    course is the current's and the rudder has no authority.

    Integration: semi-implicit Euler, damping implicit (unconditionally stable for it), PIDs
    evaluated every sub-step (a 2 Hz autopilot with max_substep_s = 0.5 s: 2 sub-steps per
    t_s = 1 s; stability does not need them, they keep a hard turn within metres of a 20 Hz
    reference). Position and eq. 3 energy use the updated velocity.
    """

    def __init__(self, *, params: VehicleParameters, positions_m: np.ndarray,
                 headings_rad: np.ndarray, energy_weight: float) -> None:
        """Place n AUVs at rest relative to the water.

        Args:
            params: vehicle and autopilot parameters.
            positions_m: (n, 2) initial positions [m] (ENU, ROI frame).
            headings_rad: (n,) initial headings [rad] (0 = +x, CCW).
            energy_weight: w_E of eq. 3 (>= 0).
        """
        positions = np.asarray(positions_m, dtype=float)
        if positions.ndim != 2 or positions.shape[1] != 2 or not np.all(np.isfinite(positions)):
            raise ValueError(f'positions_m: expected finite (n, 2) positions, got shape '
                             f'{positions.shape}')
        headings = np.asarray(headings_rad, dtype=float)
        if headings.shape != (len(positions),) or not np.all(np.isfinite(headings)):
            raise ValueError(f'headings_rad: expected {len(positions)} finite headings, got '
                             f'shape {headings.shape}')
        if not math.isfinite(energy_weight) or energy_weight < 0.0:
            raise ValueError(f'energy_weight: must be finite and >= 0, got {energy_weight!r}')
        self.params = params
        self.energy_weight = float(energy_weight)
        n = len(positions)
        self._position = positions[:, 0] + 1j * positions[:, 1]   # complex x + i y [m]
        self._heading = wrap_angle(headings)
        self._nu = np.zeros((3, n))                                # u, v [m/s], r [rad/s]
        self._integral = np.zeros((2, n))                          # speed [m], course [rad s]
        self._command = np.zeros((2, n))                           # thrust [N], rudder [rad]
        self._previous_sog: np.ndarray | None = None               # SOG of the last sub-step
        self._current = np.zeros(n, dtype=complex)                 # last current used [m/s]
        self._energy = np.zeros(n)
        p = params
        # per axis (surge, sway, yaw) and per PID (speed, course), as _integrate_fleet takes them
        self._inertia = np.array([p.mass_kg + p.added_mass_surge_kg,
                                  p.mass_kg + p.added_mass_sway_kg,
                                  p.yaw_inertia_kgm2 + p.added_yaw_inertia_kgm2])
        self._linear = np.array([p.damping_surge_linear_nspm, p.damping_sway_linear_nspm,
                                 p.damping_yaw_linear_nmsprad])
        self._quadratic = np.array([p.damping_surge_quadratic_kgpm,
                                    p.damping_sway_quadratic_kgpm, p.damping_yaw_quadratic_kgm2])
        self._rudder_gain = np.array([0.0, -p.rudder_lift_coefficient_kgprad,
                                      p.rudder_lift_coefficient_kgprad * p.rudder_lever_arm_m])
        self._kp = np.array([p.speed_kp_nspm, p.course_kp])
        self._ki = np.array([p.speed_ki_npm, p.course_ki_ps])
        self._kd = np.array([p.speed_kd_ns2pm, p.course_kd_s])
        self._low = np.array([-p.thrust_reverse_max_n, -p.rudder_max_rad])
        self._high = np.array([p.thrust_max_n, p.rudder_max_rad])
        with np.errstate(divide='ignore'):
            self._integral_low = np.where(self._ki > 0.0, self._low / self._ki, -np.inf)
            self._integral_high = np.where(self._ki > 0.0, self._high / self._ki, np.inf)

    @property
    def count(self) -> int:
        """Number of AUVs n."""
        return len(self._heading)

    @property
    def positions_m(self) -> np.ndarray:
        """(n, 2) positions [m] (a copy of the complex positions' (x, y) pairs)."""
        return self._position.view(np.float64).reshape(-1, 2).copy()

    @property
    def headings_rad(self) -> np.ndarray:
        """(n,) body headings [rad] in [-pi, pi)."""
        return wrap_angle(self._heading)

    @property
    def body_velocity_mps(self) -> np.ndarray:
        """(n, 2) surge and sway relative to the water [m/s] (nu of eq. 2)."""
        return self._nu[:2].T.copy()

    @property
    def yaw_rate_radps(self) -> np.ndarray:
        """(n,) yaw rates [rad/s]."""
        return self._nu[2].copy()

    @property
    def ground_velocity_mps(self) -> np.ndarray:
        """(n, 2) velocity over ground x_dot = R(psi) nu + v [m/s], with the last current used."""
        return self._ground_velocity().view(np.float64).reshape(-1, 2)

    def _ground_velocity(self) -> np.ndarray:
        """(n,) complex velocity over ground x_dot = R(psi) nu + v [m/s], a new array."""
        return (self._nu[0] + 1j * self._nu[1]) * np.exp(1j * self._heading) + self._current

    def state_fields(self) -> tuple[np.ndarray, ...]:
        """(x, y, ground velocity x and y, surge, sway, heading, yaw rate, energy), each a new
        (n,) array: the columns of positions_m, ground_velocity_mps and body_velocity_mps, then
        headings_rad, yaw_rate_radps and energy, as FleetState lists them, in one call (the
        simulator's every step) rather than six that copy and are copied again."""
        nu = self._nu.copy()
        ground = self._ground_velocity()
        return (self._position.real.copy(), self._position.imag.copy(), ground.real.copy(),
                ground.imag.copy(), nu[0], nu[1], wrap_angle(self._heading), nu[2],
                self._energy.copy())

    @property
    def thrust_n(self) -> np.ndarray:
        """(n,) propeller thrust of the last sub-step [N]."""
        return self._command[0].copy()

    @property
    def rudder_rad(self) -> np.ndarray:
        """(n,) rudder angle of the last sub-step [rad]."""
        return self._command[1].copy()

    @property
    def energy(self) -> np.ndarray:
        """(n,) accumulated eq. 3 energy w_E * integral of |x_dot - v|^2 dt [m^2/s times w_E]."""
        return self._energy.copy()

    def step(self, *, course_cmd_rad: np.ndarray, speed_cmd_mps: np.ndarray,
             current_mps: np.ndarray, dt_s: float, active: np.ndarray) -> None:
        """Advance all AUVs by dt_s; the current is held over the step; inactive AUVs freeze.

        Args:
            course_cmd_rad: (n,) commanded course over ground [rad] (the planner's eq. 22 heading).
            speed_cmd_mps: (n,) commanded speed over ground [m/s].
            current_mps: (n, 2) current at the AUVs' positions [m/s].
            dt_s: step length [s] (> 0); split into ceil(dt_s / max_substep_s) sub-steps.
            active: (n,) bool, False for AUVs that must not move.
        """
        if not dt_s > 0.0 or not math.isfinite(dt_s):
            raise ValueError(f'dt_s: must be finite and > 0, got {dt_s!r}')
        active = np.asarray(active, dtype=bool)
        current = np.asarray(current_mps, dtype=float)
        self._current = current[:, 0] + 1j * current[:, 1]
        if self._previous_sog is None:
            self._previous_sog = np.abs(
                (self._nu[0] + 1j * self._nu[1]) * np.exp(1j * self._heading) + self._current)
        substeps = max(1, math.ceil(dt_s / self.params.max_substep_s - 1e-9))
        h = dt_s / substeps
        _integrate_fleet(
            self._position, self._heading, self._nu, self._integral, self._command,
            self._previous_sog, self._energy, self._current,
            np.asarray(speed_cmd_mps, dtype=float), np.asarray(course_cmd_rad, dtype=float),
            active, substeps, h, h / self._inertia, self._linear, self._quadratic,
            self._rudder_gain, self._kp, self._ki, self._kd, self._low, self._high,
            self._integral_low, self._integral_high, 1.0 / self.params.course_blend_speed_mps,
            self.params.mass_kg, h * self.energy_weight,
            math.inf if self.params.max_turn_rate_radps is None
            else self.params.max_turn_rate_radps)
