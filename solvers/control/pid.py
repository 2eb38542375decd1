"""Decentralised PID guidance, the baseline of Liu et al. 2024 (arXiv 2403.07125): each MU steers
itself, on its own measurements, onto its aim point.

Each MU's aim point is where the nominal path puts that MU relative to the target, at the MU's own
measured range (its Z above the target). A PID on the MU's lateral (X–Y) error — proportional on the
position error, derivative on the measured velocity error, integral with a clamp against wind-up —
and the same derivative term on its approach speed add a force to the MU's nominal thrust
(:mod:`.guidance`). No model, no estimator and no
exchange between the MUs: the gains are hand-tuned, which is the point of the comparison with
:class:`~ocnet.solvers.control.lqr.LQRGuidance`.

Examples
--------
>>> from ocnet import Scenario
>>> from ocnet.problems import case1_optimum_actions
>>> from ocnet.solvers.control import design_controller
>>> pid = design_controller("pid", Scenario(), case1_optimum_actions())  # doctest: +SKIP
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ocnet.controller import Command
from ocnet.errors import OcnetInputError, check_range
from ocnet.scenario import Scenario
from ocnet.sensing import Observation
from ocnet.solvers.control.guidance import GuidanceOptions, PathGuidance
from ocnet.solvers.control.nominal import DesignFlight


@dataclass(frozen=True)
class PIDOptions(GuidanceOptions):
    """Settings of :class:`PIDGuidance` (per MU; forces in N), beside the
    :class:`~ocnet.solvers.control.guidance.GuidanceOptions` every guidance controller has."""

    kp_n_m: float = 0.25
    """Proportional gain, N per m of lateral error, [0, 1000]."""
    ki_n_ms: float = 0.1
    """Integral gain, N per m·s, [0, 1000]."""
    kd_n_s_m: float = 0.5
    """Derivative gain, N per m/s of lateral velocity error, [0, 1000]."""
    integral_limit_m_s: float = 2.0
    """Clamp of each integrator, m·s, [0, 1000]."""

    def check(self) -> "PIDOptions":
        super().check()
        for name in ("kp_n_m", "ki_n_ms", "kd_n_s_m", "integral_limit_m_s"):
            check_range(name, getattr(self, name), 0.0, 1000.0)
        return self


class PIDGuidance(PathGuidance):
    """Four independent lateral PIDs, one per MU (see the module docstring)."""

    def __init__(self, design: DesignFlight, options: PIDOptions | None = None):
        o = options or PIDOptions()
        if o.trigger != "distance":
            raise OcnetInputError("trigger", f"{o.trigger!r} needs the filtered relative state of lqr, mpc or a "
                                             "feedback policy; the PID closes at the distance rule")
        super().__init__(design.path, design.plan, o)
        self._mu_range = self.path.mu_m[:, :, 2]  # (K, 4) each MU's own range along the path

    def reset(self, scenario: Scenario, plan) -> None:
        super().reset(scenario, plan)
        self._integral = np.zeros((4, 2))

    def _aim(self, q: int, range_m: float) -> tuple[np.ndarray, np.ndarray, float]:
        """MU ``q``'s aim point, its velocity (lateral) and the centre of mass's range there."""
        r = self._mu_range[:, q]
        if range_m >= r[0]:
            k0 = k1 = 0
            w = 0.0
        elif range_m <= r[-1]:
            k0 = k1 = len(r) - 1
            w = 0.0
        else:
            k1 = int(np.argmax(r < range_m))
            k0 = k1 - 1
            w = float((r[k0] - range_m) / (r[k0] - r[k1]))
        p = self.path
        aim = (1 - w) * p.mu_m[k0, q, :2] + w * p.mu_m[k1, q, :2]
        aim_v = (1 - w) * p.mu_velocity_m_s[k0, q] + w * p.mu_velocity_m_s[k1, q]
        if k0 == 0 and w == 0.0:
            aim_v[:2] = 0.0
        return aim, aim_v, float((1 - w) * p.range_m[k0] + w * p.range_m[k1])

    def __call__(self, obs: Observation) -> Command:
        o, h = self.options, self.control_period_s
        rel = obs.mu_position_m - obs.target_position_m
        rel_v = obs.mu_velocity_m_s - obs.target_velocity_m_s
        correction = np.zeros((4, 3))
        ranges = []
        for q in range(4):
            aim, aim_v, com_range = self._aim(q, float(rel[q, 2]))
            e, ev = rel[q, :2] - aim, rel_v[q] - aim_v
            if obs.fresh:
                self._integral[q] = np.clip(self._integral[q] + e * h, -o.integral_limit_m_s, o.integral_limit_m_s)
            correction[q, :2] = -(o.kp_n_m * e + o.ki_n_ms * self._integral[q] + o.kd_n_s_m * ev[:2])
            correction[q, 2] = -o.kd_n_s_m * ev[2]
            ranges.append(com_range)
        return self.command(float(np.mean(ranges)), correction)
