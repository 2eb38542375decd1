"""The decisions of one mission: constant thrust angles (:class:`Actions`) or a thrust schedule
(:class:`ThrustPlan`), with the MUs' initial mass and the thrust magnitude F.

Angles are in degrees here (this is the user-facing edge) and turn into unit vectors through
:func:`thrust_direction`. The checks are *physical* ones (finite, a real direction, a mass above the
dry mass, a positive force); the bounds an optimiser searches belong to the case studies in
``ocnet.problems``.

MU i pushes along ``(sin θ cos ψᵢ, sin θ sin ψᵢ, −cos θ)``: ψᵢ in the X–Y plane from +X, θ from the
deployment axis −Z. MU 1 sits at the (+X, +Y) corner, then counter-clockwise seen from +Z.

Both kinds of decision are flown through the mission's control hook by the open-loop controller
(:class:`ocnet.controller.OpenLoop`); :class:`Actions` is the one-interval special case of
:class:`ThrustPlan`, and flies bit for bit like it.

Examples
--------
>>> from ocnet import Actions, ThrustPlan
>>> a = Actions(psi_deg=(20.0, 40.0, -40.0, -20.0), theta_deg=40.0)
>>> a.m0_kg, a.thrust_n
(2.5, 8.9)
>>> a.thrust_directions().shape
(4, 3)
>>> plan = ThrustPlan(durations_s=(2.0, 3.0), psi_deg=((60, 80, -80, -60), (40, 60, -60, -40)),
...                   theta_deg=((45,) * 4, (30,) * 4))
>>> plan.interval_at(2.5), plan.magnitudes_n(1).tolist()
(1, [8.9, 8.9, 8.9, 8.9])
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Union

import numpy as np

from .errors import OcnetInputError, check_range

PSI_RANGE_DEG = (-360.0, 360.0)
THETA_RANGE_DEG = (0.0, 180.0)
M0_MAX_KG = 1000.0
THRUST_MAX_N = 1000.0
MAX_INTERVALS = 10_000
DURATION_RANGE_S = (0.0, 1000.0)


def thrust_direction(psi_deg: float, theta_deg: float) -> tuple[float, float, float]:
    """The unit thrust direction ``(sin θ cos ψ, sin θ sin ψ, −cos θ)`` of angles in degrees."""
    th = math.radians(theta_deg)
    ps = math.radians(psi_deg)
    return (math.sin(th) * math.cos(ps), math.sin(th) * math.sin(ps), -math.cos(th))


def _check_hardware(owner: str, m0_kg: float, thrust_n: float) -> tuple[float, float]:
    return (check_range(f"{owner}.m0_kg", m0_kg, 0.0, M0_MAX_KG, lo_open=True, unit="kg"),
            check_range(f"{owner}.thrust_n", thrust_n, 0.0, THRUST_MAX_N, lo_open=True, unit="N"))


def _check_for(owner: str, m0_kg: float, dry_mass_kg: float) -> None:
    """An MU may start at its dry mass (empty tanks: the edge of the cases' m₀ box, where any burn then
    fails the dry-mass rule and is scored so), never below it."""
    if not m0_kg >= dry_mass_kg:
        raise OcnetInputError(f"{owner}.m0_kg",
                              f"{m0_kg:g} kg is below the MU dry mass; allowed [{dry_mass_kg:g}, {M0_MAX_KG:g}] kg")


def _four(name: str, values: Any) -> tuple[float, float, float, float]:
    if isinstance(values, (str, bytes)) or not hasattr(values, "__len__") or len(values) != 4:
        raise OcnetInputError(name, f"must be 4 values (one per MU), got {values!r}")
    return tuple(values)  # type: ignore[return-value]


@dataclass(frozen=True)
class Actions:
    """Thrust angles ψ₁..ψ₄ and θ (degrees), initial MU mass m₀ (kg) and thrust per MU F (N),
    constant through the burn: the paper's open-loop decision."""

    psi_deg: tuple[float, float, float, float]
    theta_deg: float
    m0_kg: float = 2.5
    thrust_n: float = 8.9

    def __post_init__(self) -> None:
        psi = _four("actions.psi_deg", self.psi_deg)
        object.__setattr__(
            self,
            "psi_deg",
            tuple(check_range(f"actions.psi_deg[{i}]", v, *PSI_RANGE_DEG, unit="deg") for i, v in enumerate(psi)),
        )
        object.__setattr__(self, "theta_deg", check_range("actions.theta_deg", self.theta_deg, *THETA_RANGE_DEG, unit="deg"))
        m0, f = _check_hardware("actions", self.m0_kg, self.thrust_n)
        object.__setattr__(self, "m0_kg", m0)
        object.__setattr__(self, "thrust_n", f)

    def check_for(self, dry_mass_kg: float) -> None:
        """Refuse an initial mass that is not above the scenario's MU dry mass."""
        _check_for("actions", self.m0_kg, dry_mass_kg)

    def thrust_directions(self) -> np.ndarray:
        """Unit thrust direction of each MU, shape (4, 3)."""
        return np.array([thrust_direction(p, self.theta_deg) for p in self.psi_deg])

    def to_plan(self) -> "ThrustPlan":
        """The same decision as a one-interval :class:`ThrustPlan` (it flies bit for bit alike)."""
        return ThrustPlan(durations_s=(1.0,), psi_deg=(self.psi_deg,), theta_deg=((self.theta_deg,) * 4,),
                          m0_kg=self.m0_kg, thrust_n=self.thrust_n)

    def to_dict(self) -> dict[str, Any]:
        return {"psi_deg": list(self.psi_deg), "theta_deg": self.theta_deg, "m0_kg": self.m0_kg,
                "thrust_n": self.thrust_n}

    @classmethod
    def from_dict(cls, data: dict[str, Any], *, source: str = "actions") -> "Actions":
        """Build from a mapping with keys ``psi_deg``, ``theta_deg`` and optionally ``m0_kg``, ``thrust_n``."""
        if not isinstance(data, dict):
            raise OcnetInputError(source, "must be a table")
        known = {"psi_deg", "theta_deg", "m0_kg", "thrust_n"}
        for key in data:
            if key not in known:
                raise OcnetInputError(f"actions.{key}", f"unknown field in {source}")
        for key in ("psi_deg", "theta_deg"):
            if key not in data:
                raise OcnetInputError(f"actions.{key}", f"field missing from {source}")
        return cls(**data)


@dataclass(frozen=True)
class ThrustPlan:
    """Piecewise-constant thrust of each MU over ``N`` intervals of the burn.

    Interval ``j`` lasts ``durations_s[j]`` from the end of the one before (the first starts at
    ignition); the last holds until the burn ends. In interval ``j`` MU ``i`` pushes with
    ``throttle[j][i]·F`` newtons along ``thrust_direction(psi_deg[j][i], theta_deg[j][i])``. The burn
    still ends at the closing distance (or the miss cap), whatever the plan says. Switches happen on
    whole integrator steps (durations are rounded to the step when flown).

    Parameters
    ----------
    durations_s
        Length of each interval, s, each in (0, 1000].
    psi_deg, theta_deg
        Per interval, the four MUs' angles (degrees): ψ in [−360, 360], θ in [0, 180].
    throttle
        Per interval, the four MUs' thrust as a fraction of F, each in [0, 1] (default all 1).
    m0_kg, thrust_n
        Initial MU mass (kg) and the thrust magnitude F (N): the largest any MU can push with.
    """

    durations_s: tuple[float, ...]
    psi_deg: tuple[tuple[float, float, float, float], ...]
    theta_deg: tuple[tuple[float, float, float, float], ...]
    throttle: tuple[tuple[float, float, float, float], ...] | None = None
    m0_kg: float = 2.5
    thrust_n: float = 8.9

    def __post_init__(self) -> None:
        d = self.durations_s
        if isinstance(d, (str, bytes)) or not hasattr(d, "__len__") or not 1 <= len(d) <= MAX_INTERVALS:
            raise OcnetInputError("plan.durations_s", f"must be 1 … {MAX_INTERVALS} durations, got {d!r}")
        n = len(d)
        durations = tuple(check_range(f"plan.durations_s[{j}]", v, *DURATION_RANGE_S, lo_open=True, unit="s")
                          for j, v in enumerate(d))
        throttle = self.throttle if self.throttle is not None else ((1.0,) * 4,) * n

        def table(name: str, rows: Any, lo: float, hi: float, unit: str) -> tuple:
            if isinstance(rows, (str, bytes)) or not hasattr(rows, "__len__") or len(rows) != n:
                raise OcnetInputError(f"plan.{name}", f"needs one row of 4 values per interval ({n}), got {rows!r}")
            return tuple(tuple(check_range(f"plan.{name}[{j}][{i}]", v, lo, hi, unit=unit)
                               for i, v in enumerate(_four(f"plan.{name}[{j}]", row)))
                         for j, row in enumerate(rows))

        object.__setattr__(self, "durations_s", durations)
        object.__setattr__(self, "psi_deg", table("psi_deg", self.psi_deg, *PSI_RANGE_DEG, "deg"))
        object.__setattr__(self, "theta_deg", table("theta_deg", self.theta_deg, *THETA_RANGE_DEG, "deg"))
        object.__setattr__(self, "throttle", table("throttle", throttle, 0.0, 1.0, ""))
        m0, f = _check_hardware("plan", self.m0_kg, self.thrust_n)
        object.__setattr__(self, "m0_kg", m0)
        object.__setattr__(self, "thrust_n", f)

    @property
    def n_intervals(self) -> int:
        return len(self.durations_s)

    def start_times_s(self) -> np.ndarray:
        """When each interval starts, s after ignition."""
        return np.concatenate([[0.0], np.cumsum(self.durations_s[:-1])])

    def interval_at(self, t_s: float) -> int:
        """The interval flown ``t_s`` seconds after ignition (the last one holds for ever)."""
        return int(np.searchsorted(self.start_times_s(), t_s, side="right") - 1)

    def directions(self, j: int) -> np.ndarray:
        """Unit thrust direction of each MU in interval ``j``, shape (4, 3)."""
        return np.array([thrust_direction(p, t) for p, t in zip(self.psi_deg[j], self.theta_deg[j])])

    def magnitudes_n(self, j: int) -> np.ndarray:
        """Thrust of each MU in interval ``j``, N."""
        return np.array([u * self.thrust_n for u in self.throttle[j]])

    def check_for(self, dry_mass_kg: float) -> None:
        """Refuse an initial mass that is not above the scenario's MU dry mass."""
        _check_for("plan", self.m0_kg, dry_mass_kg)

    def to_plan(self) -> "ThrustPlan":
        return self

    def to_dict(self) -> dict[str, Any]:
        return {"durations_s": list(self.durations_s), "psi_deg": [list(r) for r in self.psi_deg],
                "theta_deg": [list(r) for r in self.theta_deg], "throttle": [list(r) for r in self.throttle],
                "m0_kg": self.m0_kg, "thrust_n": self.thrust_n}

    @classmethod
    def from_dict(cls, data: dict[str, Any], *, source: str = "plan") -> "ThrustPlan":
        if not isinstance(data, dict):
            raise OcnetInputError(source, "must be a table")
        known = {"durations_s", "psi_deg", "theta_deg", "throttle", "m0_kg", "thrust_n"}
        for key in data:
            if key not in known:
                raise OcnetInputError(f"plan.{key}", f"unknown field in {source}")
        for key in ("durations_s", "psi_deg", "theta_deg"):
            if key not in data:
                raise OcnetInputError(f"plan.{key}", f"field missing from {source}")
        return cls(**data)


Plan = Union[Actions, ThrustPlan]
"""What the MUs fly open loop: constant angles or a schedule."""

