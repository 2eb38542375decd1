"""The MUs through the closing: the capture-phase controllers of the control hook (model §2b).

Once the closing starts the drawstring pulls the mouth shut; with the paper's design the MUs do
nothing more. The paper names the next step — "the MU's themselves may be used to close the mouth of
the net". A guidance controller flies one of these for ``closing_s`` after the trigger through the
mission's closing hook (``Controller.assist``; its fuel counts as the burn's, the dry-mass rule
holds):

* ``"centroid"`` — each MU pushed towards the four's measured centroid (:func:`centroid_command`),
  the drawstring's pull, faster;
* ``"wrap"`` — :class:`WrapManoeuvre`: the four corners flown around the far side of the target,
  coordinated, then drawn together behind it. On the sensed target: its position and velocity
  through a steady-state Kalman filter (:func:`~ocnet.solvers.control.estimator.free_body_filter`, a free
  body), its attitude and spin as measured. Each MU keeps clear of the target's silhouette seen along
  the approach (the cylinder's support in the MU's own lateral direction plus ``margin_m``) until it
  is ``margin_m`` past the target's far side, then heads for the closing point on the approach axis
  there. It asks for a velocity relative to the target (towards its aim, at most ``speed_m_s``) and
  thrusts to reach it over ``time_constant_s``, at most ``throttle``·F.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ocnet.controller import Command
from ocnet.errors import check_range
from ocnet.linalg import dot, norm
from ocnet.model.frames import quat_matrix
from ocnet.scenario import Scenario
from ocnet.sensing import Observation

CLOSING_MODES = ("centroid", "wrap")
"""What the MUs fly after the trigger: the centroid push, the wrap manoeuvre."""

CENTROID_SOFT_M = 2.0
"""Within this distance of the MUs' centroid a centroid-pushing MU's thrust fades linearly to zero."""


def centroid_command(obs: Observation, thrust_n: float, throttle: float) -> Command:
    """Each MU pushed towards the measured centroid of the four, ``throttle``·F (fading within
    :data:`CENTROID_SOFT_M` of it): the corners drawn together like the drawstring, faster."""
    mu = obs.mu_position_m
    d = mu.mean(axis=0) - mu
    dist = np.linalg.norm(d, axis=1)
    mag = thrust_n * throttle * np.minimum(1.0, dist / CENTROID_SOFT_M)
    return Command.saturated(d / np.maximum(dist, 1e-9)[:, None] * mag[:, None], thrust_n)


@dataclass(frozen=True)
class WrapOptions:
    """Settings of :class:`WrapManoeuvre` (documented, with ranges)."""

    margin_m: float = 1.0
    """Clearance kept around the target's silhouette and past its far side, m, [0, 20]."""
    speed_m_s: float = 1.0
    """Largest speed relative to the target an MU is asked for, m/s, (0, 20]."""
    time_constant_s: float = 0.5
    """Time over which an MU's thrust brings it to the asked velocity, s, (0, 100]."""
    position_gain_1_s: float = 1.0
    """Asked speed per metre from the aim, 1/s, (0, 100]."""

    def check(self) -> "WrapOptions":
        check_range("margin_m", self.margin_m, 0.0, 20.0)
        check_range("speed_m_s", self.speed_m_s, 0.0, 20.0, lo_open=True)
        check_range("time_constant_s", self.time_constant_s, 0.0, 100.0, lo_open=True)
        check_range("position_gain_1_s", self.position_gain_1_s, 0.0, 100.0, lo_open=True)
        return self


def support(axis: np.ndarray, u: np.ndarray, radius_m: float, length_m: float) -> float:
    """How far a cylinder (unit ``axis``, centred at 0) reaches along the unit direction ``u``:
    ``(L/2)|a·u| + r·√(1 − (a·u)²)``."""
    c = min(abs(dot(axis, u)), 1.0)
    return 0.5 * length_m * c + radius_m * math.sqrt(max(0.0, 1.0 - c * c))


class WrapManoeuvre:
    """The four corners around the far side of the target, then together behind it (module
    docstring). ``reset`` at the trigger with the scenario, F and the control period; then one call
    per control period with the sensor's observation."""

    def __init__(self, options: WrapOptions | None = None):
        self.options = (options or WrapOptions()).check()

    def reset(self, scenario: Scenario, thrust_n: float, period_s: float) -> None:
        from ocnet.solvers.control.estimator import free_body_filter

        s = scenario.sensing
        k = s.noise_scale
        self.radius_m = 0.5 * scenario.target.diameter_m
        self.length_m = scenario.target.length_m
        self.thrust_n = thrust_n
        self.filter = free_body_filter(period_s, position_sigma_m=max(k * s.target_position_sigma_m, 1e-4),
                                       velocity_sigma_m_s=max(k * s.target_velocity_sigma_m_s, 1e-4))
        self._started = False
        self.axis_n: np.ndarray | None = None

    def target(self, obs: Observation) -> tuple[np.ndarray, np.ndarray]:
        """The filtered target position and velocity (carried forward over the measurement's age)."""
        y = np.concatenate([obs.target_position_m, obs.target_velocity_m_s])
        if not self._started:
            self.filter.reset(y)
            self._started = True
        x = self.filter.update(y) if obs.fresh else self.filter.x
        self.filter.predict(np.zeros(3))
        return x[:3] + x[3:] * obs.latency_s, x[3:]

    def __call__(self, obs: Observation, throttle: float) -> Command:
        o = self.options
        p_t, v_t = self.target(obs)
        if self.axis_n is None:  # the approach: the net's velocity relative to the target at the trigger
            rel = obs.net_com_velocity_m_s - v_t
            if not np.all(np.isfinite(rel)):
                rel = obs.mu_velocity_m_s.mean(axis=0) - v_t
            n = norm(rel)
            self.axis_n = rel / n if n > 1e-9 else np.array([0.0, 0.0, -1.0])
        axis_n = self.axis_n
        a = quat_matrix(obs.target_attitude)[:, 1]
        far = support(a, axis_n, self.radius_m, self.length_m) + o.margin_m
        closing_point = p_t + far * axis_n
        f = np.zeros((4, 3))
        for i in range(4):
            x = obs.mu_position_m[i]
            r = x - p_t
            depth = dot(r, axis_n)
            lat = r - depth * axis_n
            rho = norm(lat)
            e = lat / rho if rho > 1e-9 else np.zeros(3)
            if depth < far:  # still short of the far side: forward, outside the silhouette
                clear = support(a, e, self.radius_m, self.length_m) + o.margin_m if rho > 1e-9 else 0.0
                aim = closing_point + e * max(rho, clear)
            else:
                aim = closing_point
            want = aim - x
            dist = norm(want)
            speed = min(o.speed_m_s, o.position_gain_1_s * dist)
            v_des = v_t + (want / dist * speed if dist > 1e-9 else 0.0)
            f[i] = obs.mu_mass_kg[i] * (v_des - obs.mu_velocity_m_s[i]) / o.time_constant_s
        return Command.saturated(f, throttle * self.thrust_n)
