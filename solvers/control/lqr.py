"""LQR guidance with a Kalman filter, both designed with python-control on the linearised reduced model.

What it regulates: the net's centre of mass onto the nominal path *relative to the target*. The
capture depends on the net arriving centred on the target, at the planned speed, with its mouth open;
the nominal plan already gives a mouth that opens and a burn that ends at the closing distance for
the nominal target, so the controller flies the plan's thrust at the measured range, keeps each MU's
own spreading part, and corrects the common thrust (:mod:`.guidance`). The regulated state is the
deviation from the path at the measured range: lateral position and velocity (X, Y) and the approach
speed (Z; the Z position is the path's independent variable), so a nearer or farther target is met
on the same path, at the same speed.

Design (at construction, once per nominal plan and scenario — never from the target a mission meets):

* the centre of mass's ``(A, B)`` at ``schedule_points`` instants of the nominal burn from
  :func:`~.nominal.linearise` (CasADi's Jacobian; ``B`` falls as the MUs burn), held over the control
  period (``control.c2d``), and a gain at each instant from ``control.dlqr`` with Bryson weights: a
  deviation of ``position_scale_m`` costs as much as ``velocity_scale_m_s`` or as a correction of
  ``force_scale_n`` on each MU; the gain is scheduled on the time since ignition;
* a steady-state Kalman filter (``control.dlqe``, :mod:`.estimator`) of the relative state. When the
  sensor does not measure the centre of mass, it is measured as the MUs' centroid minus the nominal
  path's centroid-to-centre offset at that range (whose error, ``path_sigma_m``, joins the sensor
  noise); a measurement ``latency_s`` old is carried forward with the commanded thrust.

Examples
--------
>>> from ocnet import Scenario, simulate
>>> from ocnet.problems import case1_optimum_actions
>>> from ocnet.solvers.control import design_controller
>>> plan = case1_optimum_actions()
>>> lqr = design_controller("lqr", Scenario(), plan)  # doctest: +SKIP
>>> simulate(Scenario(), plan, controller=lqr).success  # doctest: +SKIP
True
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ocnet.controller import Command
from ocnet.errors import check_range
from ocnet.linalg import matvec, snap
from ocnet.scenario import Scenario
from ocnet.sensing import Observation
from ocnet.solvers.control.estimator import KalmanFilter, double_integrator, relative_navigation_filter
from ocnet.solvers.control.guidance import GuidanceOptions, PathGuidance, relative_measurement, time_to_go_s
from ocnet.solvers.control.nominal import DesignFlight, linearise

STATES = ("x_m", "y_m", "z_m", "vx_m_s", "vy_m_s", "vz_m_s")
"""The linearised model's state ``[c (3), ċ (3)]``, in order: the net's centre of mass relative to the
target (m) and its velocity (m/s), world axes."""
INPUTS = ("fx_n", "fy_n", "fz_n")
"""The linearised model's input, in order: the common thrust correction on each MU (N), world axes."""
REGULATED = [0, 1, 3, 4, 5]
"""Rows/columns of ``[c (3), ċ (3)]`` the LQR regulates: X, Y, their rates and the approach speed (the
Z position is the path's independent variable, the range)."""
GAIN_STATES = tuple(STATES[i] for i in REGULATED)
"""The columns of each gain in :attr:`LQRGuidance.gains`: ``('x_m', 'y_m', 'vx_m_s', 'vy_m_s', 'vz_m_s')``."""


@dataclass(frozen=True)
class LQROptions(GuidanceOptions):
    """Settings of :class:`LQRGuidance` (acados style: documented, with defaults and ranges), beside
    the :class:`~ocnet.solvers.control.guidance.GuidanceOptions` every guidance controller has."""

    position_scale_m: float = 2.0
    """Bryson scale of the lateral position deviation, m, (0, 100]."""
    velocity_scale_m_s: float = 1.0
    """Bryson scale of the lateral velocity deviation, m/s, (0, 100]."""
    force_scale_n: float = 2.0
    """Bryson scale of each MU's lateral correction, N, (0, 100]."""
    schedule_points: int = 6
    """Instants of the nominal burn with their own gain, 1 … 100."""
    accel_sigma_m_s2: float = 0.05
    """Kalman filter: unmodelled acceleration of the centre of mass, m/s², (0, 10]."""
    path_sigma_m: float = 0.2
    """Kalman filter: error of the nominal centroid-to-centre offset, m (and m/s for its rate), [0, 10]."""

    def check(self) -> "LQROptions":
        super().check()
        for name in ("position_scale_m", "velocity_scale_m_s", "force_scale_n"):
            check_range(name, getattr(self, name), 0.0, 100.0, lo_open=True)
        check_range("schedule_points", self.schedule_points, 1, 100)
        check_range("accel_sigma_m_s2", self.accel_sigma_m_s2, 0.0, 10.0, lo_open=True)
        check_range("path_sigma_m", self.path_sigma_m, 0.0, 10.0)
        return self


class LQRGuidance(PathGuidance):
    """Gain-scheduled LQR + Kalman filter through the control hook (see the module docstring).

    Build it with :func:`design` (or :func:`ocnet.solvers.control.design_controller`). What it was
    designed on is kept: ``continuous`` holds the linearised reduced model ``(A, B)`` at each of the
    ``schedule_s`` (S,) instants since ignition (states :data:`STATES`, inputs :data:`INPUTS`),
    ``gains`` (S, 3, 5) the LQR gains there (rows :data:`INPUTS`, columns :data:`GAIN_STATES`: N per MU
    per m or m/s) and ``filter`` the Kalman filter. Design it on the scenario as planned — the nominal
    target, or the target *believed* at launch (``design_controller(..., target=...)``) — never on a
    scenario that holds the true offset: the design would see what no sensor told it.
    """


    def __init__(self, design: DesignFlight, options: LQROptions | None = None):
        o = options or LQROptions()
        super().__init__(design.path, design.plan, o)
        h = self.control_period_s
        self.schedule_s = np.linspace(0.0, design.path.burn_time_s, int(o.schedule_points))
        models = linearise(design, self.schedule_s)
        self.continuous = models
        import control

        Q = np.diag([1 / o.position_scale_m ** 2] * 2 + [1 / o.velocity_scale_m_s ** 2] * 3)
        R = np.eye(3) / o.force_scale_n ** 2
        gains, discrete_B = [], []
        for A_c, B_c in models:
            Ad, Bd = double_integrator(h, A_c, B_c)
            K, _, _ = control.dlqr(Ad[np.ix_(REGULATED, REGULATED)], Bd[np.ix_(REGULATED, [0, 1, 2])], Q, R)
            gains.append(np.asarray(K))
            discrete_B.append(Bd)
        self.gains = snap(np.array(gains), axes=(1, 2))  # the same gains on every CPU (ocnet.linalg)
        self.discrete_B = snap(np.array(discrete_B), axes=(1, 2))
        s = design.scenario.sensing  # the filter is designed for the scenario's default noise
        k = s.noise_scale
        mu_pos, mu_vel = k * s.mu_position_sigma_m / 2.0, k * s.mu_velocity_sigma_m_s / 2.0  # centroid of 4
        pos_sigma = float(np.sqrt(mu_pos ** 2 + (k * s.target_position_sigma_m) ** 2 + o.path_sigma_m ** 2))
        vel_sigma = float(np.sqrt(mu_vel ** 2 + (k * s.target_velocity_sigma_m_s) ** 2 + o.path_sigma_m ** 2))
        A0, B0 = models[0]
        self.filter: KalmanFilter = relative_navigation_filter(
            h, A0, B0, accel_sigma_m_s2=o.accel_sigma_m_s2, position_sigma_m=max(pos_sigma, 1e-4),
            velocity_sigma_m_s=max(vel_sigma, 1e-4))
        path = self.path
        self._offset = path.mu_m.mean(axis=1) - path.com_m  # the MUs' centroid ahead of the centre of mass
        self._offset_v = path.mu_velocity_m_s.mean(axis=1) - path.com_velocity_m_s

    def reset(self, scenario: Scenario, plan) -> None:
        super().reset(scenario, plan)
        self._started = False
        self._range = float(self.path.range_m[0])
        self._last_u = np.zeros(3)

    def _schedule(self, t: float) -> int:
        return int(np.clip(np.searchsorted(self.schedule_s, t, side="right") - 1, 0, len(self.schedule_s) - 1))

    def measure(self, obs: Observation) -> tuple[np.ndarray, np.ndarray]:
        """The relative centre of mass (position, velocity) this observation gives, carried forward over
        its latency with the last commanded thrust."""
        direct = relative_measurement(obs)
        if direct is not None:
            r, v = direct
        else:
            k0, k1, w = self.path.index(self._range)
            off = (1 - w) * self._offset[k0] + w * self._offset[k1]
            off_v = (1 - w) * self._offset_v[k0] + w * self._offset_v[k1]
            r = obs.mu_position_m.mean(axis=0) - obs.target_position_m - off
            v = obs.mu_velocity_m_s.mean(axis=0) - obs.target_velocity_m_s - off_v
        tau = obs.latency_s
        if tau > 0.0:
            a = 4.0 * self._last_u / float(self.path.mass_kg[0])
            r = r + v * tau + 0.5 * a * tau * tau
            v = v + a * tau
        return r, v

    def estimate(self, obs: Observation) -> tuple[np.ndarray, int]:
        """Filter ``obs``: the estimated deviation from the nominal path at the estimated range
        (:data:`GAIN_STATES`) and the index of the gain scheduled now."""
        r, v = self.measure(obs)
        y = np.concatenate([r, v])
        if not self._started:
            self.filter.reset(y)
            self._started = True
        x = self.filter.update(y) if obs.fresh else self.filter.x
        self._range = float(x[2])
        path = self.path
        ref = path.at("com_m", self._range)
        ref_v = path.at("com_velocity_m_s", self._range)
        if not path.started(self._range):
            ref_v = np.array([0.0, 0.0, ref_v[2]])
        dev = np.concatenate([x[:3] - ref, x[3:] - ref_v])[REGULATED]
        return dev, self._schedule(obs.time_s)

    def apply(self, correction_n: np.ndarray, j: int) -> Command:
        """Fly the common ``correction_n`` (3,) on the nominal thrust at the estimated range, and predict
        the filter's next state with the thrust commanded (the input model of gain ``j``)."""
        cmd = self.command(self._range, np.tile(correction_n, (4, 1)))
        x = self.filter.x
        if self.options.trigger == "time_to_go" and \
                time_to_go_s(x[:3], x[3:], self.closing_distance_m) <= self.options.trigger_lead_s:
            return Command(cmd.direction, cmd.magnitude_n, end_burn=True)  # the closing starts now
        u = cmd.vectors().mean(axis=0)
        self.filter.predict(u, self.discrete_B[j])
        self._last_u = u
        return cmd

    def __call__(self, obs: Observation) -> Command:
        dev, j = self.estimate(obs)
        return self.apply(-matvec(self.gains[j], dev), j)
