"""What a mission returns: :class:`Outcome` (the figures of model §2) and, optionally, a
:class:`Trajectory` sampled at a user-set interval."""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from .scenario import Scenario


@dataclass
class Event:
    """Something that happened at a time: ``ignition``, ``closing_distance``, ``closest_approach`` (a
    miss), ``closing_cap``, ``burn_ended`` (by the controller), ``thrust_off``, ``assist_end`` (the
    controller's closing assist ends), ``lock`` (with the pair index), ``end`` or ``diverged``."""

    time_s: float
    kind: str
    detail: int | None = None


@dataclass
class Trajectory:
    """Samples of the mission every ``interval_s`` (plus the last state).

    Positions are float32 to keep long recordings small.
    """

    interval_s: float
    time_s: np.ndarray  # (T,)
    net_pos: np.ndarray  # (T, n_nodes, 3) net nodes
    mu_pos: np.ndarray  # (T, 4, 3)
    chaser_pos: np.ndarray  # (T, 3)
    target_pos: np.ndarray  # (T, 3)
    target_quat: np.ndarray  # (T, 4) (w, x, y, z)
    cqi: np.ndarray  # (T,)
    com_distance_m: np.ndarray  # (T,)
    pair_distance_m: np.ndarray  # (T, 12) distance of each closing pair (ring order)
    pair_locked: np.ndarray  # (T, 12) bool
    mu_thrust_n: np.ndarray  # (T, 4, 3) thrust vector of each MU held at the sample, N
    mu_mass_kg: np.ndarray  # (T, 4) each MU's dynamic mass
    nodes_per_side: int
    events: list[Event] = field(default_factory=list)
    tether_pos: np.ndarray | None = None
    """(T, M, 3) the discretised tether's lumped masses in payout order (None for the other tethers)."""
    tether_paid_out: np.ndarray | None = None
    """(T,) how many of them had left the drum (the rest wait at the winch)."""

    def save_npz(self, path: str) -> None:
        np.savez_compressed(
            path, interval_s=self.interval_s, time_s=self.time_s, net_pos=self.net_pos, mu_pos=self.mu_pos,
            chaser_pos=self.chaser_pos, target_pos=self.target_pos, target_quat=self.target_quat,
            cqi=self.cqi, com_distance_m=self.com_distance_m, pair_distance_m=self.pair_distance_m,
            pair_locked=self.pair_locked, mu_thrust_n=self.mu_thrust_n, mu_mass_kg=self.mu_mass_kg,
            nodes_per_side=self.nodes_per_side,
            event_time_s=np.array([e.time_s for e in self.events]),
            event_kind=np.array([e.kind for e in self.events]),
            event_detail=np.array([-1 if e.detail is None else e.detail for e in self.events]),
            **({} if self.tether_pos is None else {"tether_pos": self.tether_pos,
                                                    "tether_paid_out": self.tether_paid_out}),
        )


    def sample_at(self, t_s: float) -> int:
        """Index of the sample nearest to ``t_s``."""
        return int(np.argmin(np.abs(self.time_s - t_s)))


VOLATILE_FIELDS = ("wall_time_s", "controller_time_s", "deployment_cached")
"""Fields of an :class:`Outcome` that describe how it was computed (timings, the cache), not the mission:
two flights of the same mission agree on everything else, bit for bit."""


@dataclass
class Outcome:
    """The result of one simulated mission.

    ``success`` is true only for a run that did not diverge and meets all three capture constraints.
    ``failure`` names why a run is not a success (``None`` for a success).
    """

    cqi_settled: float
    locked_pairs: int
    fuel_per_mu_kg: float
    """Propellant burnt per MU, the mean over the four MUs, kg (the case studies' objective)."""
    final_mu_mass_kg: float
    """The lightest MU's mass at the end, kg (the dry-mass rule applies to every MU)."""
    burn_time_s: float
    """How long the thrusters were on, s (the burn phase, whatever each MU's throttle)."""
    sim_time_s: float
    closing_triggered: bool
    """True when the burn ended on reaching the closing distance; False when closing started otherwise
    (a miss past its closest approach, the miss cap, or the controller ending the burn): see ``burn_end``."""
    closing_time_s: float | None
    success: bool
    diverged: bool
    failure: str | None
    wall_time_s: float
    hull_volume_m3: float
    hull_area_m2: float
    com_distance_m: float
    min_com_distance_m: float
    tether_payout_m: float
    max_penetration_m: float
    """Deepest penetration of any body into the target seen at a sample (contact accuracy)."""
    lock_times_s: list[float | None]
    deployment_cached: bool = False
    """True when the state at ignition came from a :class:`~ocnet.sim.cache.DeploymentCache`."""
    integrator: str = "fast"
    time_step_s: float = 0.0
    com_offset_at_closing_m: list[float] | None = None
    """The net's centre of mass minus the target's centre at the closing instant, m (reduced-order
    models are compared on it)."""
    mu_offset_at_closing_m: list[list[float]] | None = None
    """Each MU's position minus the target's centre at the closing instant, m (4 × 3)."""
    fuel_by_mu_kg: list[float] | None = None
    """Propellant burnt by each MU, kg (equal for a constant decision)."""
    fuel_per_mu_max_kg: float | None = None
    """The most any one MU burnt, kg."""
    burn_end: str | None = None
    """What ended the burn: ``closing_distance`` (the paper's rule), ``closest_approach`` (a miss, once past
    its closest approach), ``closing_cap`` (the miss cap), or ``controller`` (None: diverged before)."""

    enclosed_fraction: float = 0.0
    """The share of the target inside the convex hull of the net at the end (0 … 1,
    :func:`ocnet.metrics.enclosure`): a miss with 0 left the target outside the closed net, one near 1
    holds it inside, off-centre. Reported beside the verdict; the paper's rule stays the verdict."""
    brake_work_j: float = 0.0
    """Energy the winch's brake dissipated (its tension times the line it paid out, J; 0 with the
    paper's hard lock)."""
    brake_payout_m: float = 0.0
    """Line the braked winch paid out after the closing started, m."""
    controller: str = "OpenLoop"
    controller_calls: int = 0
    controller_time_s: float = 0.0
    """Wall time spent inside the controller (and sensor) calls, s."""
    trajectory: Trajectory | None = field(default=None, repr=False)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d.pop("trajectory")
        return {k: _json_safe(v) for k, v in d.items()}

    def mission_dict(self) -> dict[str, Any]:
        """:meth:`to_dict` without the :data:`VOLATILE_FIELDS`: what two flights of one mission share."""
        return {k: v for k, v in self.to_dict().items() if k not in VOLATILE_FIELDS}

    def to_json(self, **kwargs: Any) -> str:
        return json.dumps(self.to_dict(), **kwargs)

    def summary_rows(self, scenario: Scenario) -> list[tuple[str, str]]:
        """(label, value) rows for a human-readable table, with the scenario's success limits."""
        cq = scenario.capture_quality
        fuel = f"{self.fuel_per_mu_kg:.4f} kg"
        if self.fuel_per_mu_max_kg is not None and self.fuel_per_mu_max_kg > self.fuel_per_mu_kg:
            fuel += f" mean, {self.fuel_per_mu_max_kg:.4f} kg the most"
        rows = [
            ("success", "yes" if self.success else f"no ({self.failure})"),
            ("settled CQI", f"{self.cqi_settled:.3f}  (limit {cq.max_settled_cqi:g})"),
            ("locked pairs N_L", f"{self.locked_pairs} / 12  (need >= {cq.min_locked_pairs})"),
            ("fuel per MU", fuel),
            ("final MU mass", f"{self.final_mu_mass_kg:.4f} kg  (dry mass {scenario.mu.dry_mass_kg:g} kg)"),
            ("burn time", f"{self.burn_time_s:.3f} s"),
            ("closing", self._closing_text()),
            ("hull volume / area", f"{self.hull_volume_m3:.1f} m^3 / {self.hull_area_m2:.1f} m^2"),
            ("net-target COM distance", f"{self.com_distance_m:.3f} m (min {self.min_com_distance_m:.3f} m)"),
            ("simulated time", f"{self.sim_time_s:.2f} s"),
            ("wall time", f"{self.wall_time_s:.2f} s"),
        ]
        if self.controller != "OpenLoop":
            rows.append(("controller", f"{self.controller}: {self.controller_calls} calls, "
                                       f"{1e3 * self.controller_time_s / max(self.controller_calls, 1):.3f} ms each"))
        if self.diverged:
            rows.insert(1, ("DIVERGED", "the integration blew up; this is not a capture"))
        return rows

    def _closing_text(self) -> str:
        if self.closing_time_s is None:
            return "never started"
        how = {"closing_distance": "distance reached", "closing_cap": "miss cap",
               "closest_approach": "missed: closest approach passed",
               "controller": "burn ended by the controller"}.get(self.burn_end or "", "started")
        return f"{how} at t = {self.closing_time_s:.2f} s"


def _json_safe(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, (np.floating,)):
        return _json_safe(float(v))
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, list):
        return [_json_safe(x) for x in v]
    return v


def outcome_schema(fields: tuple[str, ...] | None = None) -> dict[str, Any]:
    """An :class:`Outcome` as :meth:`Outcome.to_dict` writes it (a non-finite float as ``null``), as a
    JSON Schema typed from the dataclass's own annotations; ``fields`` narrows it to those a log keeps."""
    from .records import dataclass_schema

    return dataclass_schema(Outcome, fields, skip=("trajectory",))
