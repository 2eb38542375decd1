"""What every path-following guidance controller shares: the nominal thrust as feed-forward, the
lateral correction on top of it, and the limits of the MUs.

A guidance controller flies the nominal plan's thrust *at the measured range* (the thrust the nominal
burn had at that distance from the target, so a burn-then-coast plan coasts at the same distance) and
adds a correction so that the net follows the nominal path relative to the target, wherever the
target really is: laterally (X–Y) onto the path's offset, along the approach onto the path's speed at
that range. Each MU's own lateral part of the nominal thrust — what spreads the mouth — stays as
planned. When the target is farther than the nominal burn's start, the nominal common lateral push is
withheld until the net reaches the path (it would steer the net early).

:func:`shape` turns (nominal thrust, correction) into a command the MUs can fly: the lateral part is
limited to ``max_lateral_fraction`` of F and the Z part to what is left of F, so a large lateral
correction slows the approach rather than being cut.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ocnet.actions import ThrustPlan
from ocnet.controller import Command
from ocnet.errors import OcnetInputError, check_range
from ocnet.linalg import dot, norm
from ocnet.scenario import Scenario
from ocnet.sensing import Observation
from ocnet.solvers.control.closing import CLOSING_MODES, WrapManoeuvre, WrapOptions, centroid_command
from ocnet.solvers.control.nominal import NominalPath


def shape(nominal_n: np.ndarray, correction_n: np.ndarray, thrust_n: float, max_lateral_fraction: float,
          withhold_common: bool) -> Command:
    """Each MU's nominal thrust (4, 3) plus a correction (4, 3), within F (see the module docstring)."""
    f = np.array(nominal_n, float)
    if withhold_common:
        f[:, :2] -= f[:, :2].mean(axis=0)
    v = f + correction_n
    lat = v[:, :2]
    cap = max_lateral_fraction * thrust_n
    norm = np.linalg.norm(lat, axis=1)
    over = norm > cap
    lat[over] *= (cap / norm[over])[:, None]
    room = np.sqrt(np.maximum(thrust_n ** 2 - (lat ** 2).sum(axis=1), 0.0))
    return Command.saturated(np.column_stack([lat, np.clip(v[:, 2], -room, room)]), thrust_n)


TRIGGERS = ("distance", "time_to_go")
"""The closing trigger rules of :class:`GuidanceOptions` (``trigger``)."""


def time_to_go_s(relative_m: np.ndarray, relative_velocity_m_s: np.ndarray, closing_distance_m: float) -> float:
    """Seconds until the relative position reaches ``closing_distance_m`` at its current range rate
    (``inf`` when it is not closing in; 0 inside it)."""
    d = norm(relative_m)
    if d <= closing_distance_m:
        return 0.0
    rate = dot(relative_m, relative_velocity_m_s) / d
    return (d - closing_distance_m) / -rate if rate < 0.0 else float("inf")


@dataclass(frozen=True)
class GuidanceOptions:
    """The settings every path-following controller has (its own options add to these)."""

    control_rate_hz: float = 10.0
    """Calls per second during the burn, (0, the integrator's rate]."""
    max_lateral_fraction: float = 0.9
    """The largest lateral thrust of an MU, as a fraction of F, [0, 1]."""
    trigger: str = "distance"
    """When the closing starts: ``distance`` (the paper's rule, the scenario's closing distance between
    the centres of mass) or ``time_to_go`` (LQR, MPC and the feedback policy: as soon as the filtered
    relative state says the closing distance is at most ``trigger_lead_s`` away at the current range
    rate; the distance rule still holds)."""
    trigger_lead_s: float = 0.2
    """``time_to_go``: how long before reaching the closing distance the closing starts, s, [0, 10]."""
    closing: str = "wrap"
    """What the MUs fly for ``closing_assist_s`` after the trigger (:mod:`ocnet.solvers.control.closing`): ``wrap`` (the
    default: flown around the far side of the target, then together behind it) or ``centroid`` (each
    pushed towards the four's centroid)."""
    closing_assist_s: float = 3.0
    """Seconds after the closing starts during which the MUs fly ``closing``, [0, the capture phase];
    0 is the paper's closing (thrusters off at the trigger). The default 3 s at 0.1 F won on the held-out
    draws 0–2 (RESULTS.md, "The closing phase")."""
    assist_throttle: float = 0.1
    """Largest thrust of an MU through the closing, as a fraction of F, [0, 1]."""
    wrap: WrapOptions = field(default_factory=WrapOptions)
    """Settings of the ``wrap`` manoeuvre."""

    def check(self):
        check_range("control_rate_hz", self.control_rate_hz, 0.0, 1e4, lo_open=True)
        check_range("max_lateral_fraction", self.max_lateral_fraction, 0.0, 1.0)
        check_range("closing_assist_s", self.closing_assist_s, 0.0, 1e3)
        check_range("assist_throttle", self.assist_throttle, 0.0, 1.0)
        if self.trigger not in TRIGGERS:
            raise OcnetInputError("trigger", f"{self.trigger!r} is not allowed; allowed: {', '.join(TRIGGERS)}")
        check_range("trigger_lead_s", self.trigger_lead_s, 0.0, 10.0)
        if self.closing not in CLOSING_MODES:
            raise OcnetInputError("closing", f"{self.closing!r} is not allowed; allowed: {', '.join(CLOSING_MODES)}")
        self.wrap.check()
        return self


class PathGuidance:
    """Shared part of :class:`~ocnet.solvers.control.lqr.LQRGuidance` and
    :class:`~ocnet.solvers.control.pid.PIDGuidance`: the nominal path, the rate and the plan check."""

    def __init__(self, path: NominalPath, plan: ThrustPlan, options: GuidanceOptions):
        self.path = path
        self.plan = plan
        self.options = options.check()
        # the two attributes the mission reads (the control hook's protocol)
        self.control_period_s: float | None = 1.0 / options.control_rate_hz
        self.closing_assist_s = options.closing_assist_s
        self._wrap = WrapManoeuvre(options.wrap) if options.closing == "wrap" else None

    def reset(self, scenario: Scenario, plan: ThrustPlan) -> None:
        mine = self.plan
        if abs(plan.m0_kg - mine.m0_kg) > 1e-12 or abs(plan.thrust_n - mine.thrust_n) > 1e-12:
            raise OcnetInputError("controller", f"designed for m0 = {mine.m0_kg:g} kg, F = {mine.thrust_n:g} N; the "
                                                f"mission flies m0 = {plan.m0_kg:g} kg, F = {plan.thrust_n:g} N")
        self.thrust_n = plan.thrust_n  # a rate above the integrator's is refused by the mission
        self.closing_distance_m = scenario.thrusters.closing_distance_m
        if self._wrap is not None:
            self._wrap.reset(scenario, plan.thrust_n, self.control_period_s)

    def assist(self, obs: Observation) -> Command:
        """During the first ``closing_assist_s`` of the capture: the MUs fly ``options.closing``."""
        if self._wrap is not None:
            return self._wrap(obs, self.options.assist_throttle)
        return centroid_command(obs, self.thrust_n, self.options.assist_throttle)

    def command(self, range_m: float, correction_n: np.ndarray) -> Command:
        """The nominal thrust at ``range_m`` plus ``correction_n`` (4, 3)."""
        path = self.path
        return shape(path.at("thrust_n", range_m), correction_n, self.thrust_n, self.options.max_lateral_fraction,
                     withhold_common=not path.started(range_m))


def relative_measurement(obs: Observation) -> tuple[np.ndarray, np.ndarray] | None:
    """The net's measured centre of mass relative to the target (position, velocity), or ``None`` when
    the sensor does not measure it."""
    if np.all(np.isfinite(obs.net_com_m)) and np.all(np.isfinite(obs.net_com_velocity_m_s)):
        return obs.net_com_m - obs.target_position_m, obs.net_com_velocity_m_s - obs.target_velocity_m_s
    return None
