"""The decisions of one mission: thrust angles, initial MU mass and thrust magnitude.

Angles are in degrees here (this is the user-facing edge) and converted to radians by
:meth:`Actions.thrust_directions`. The checks are *physical* ones (finite, a real direction, a mass
above the dry mass, a positive force); the bounds an optimiser searches belong to the case studies in
``ocnet.problems``.

MU i pushes along ``(sin θ cos ψᵢ, sin θ sin ψᵢ, −cos θ)``: ψᵢ in the X–Y plane from +X, θ from the
deployment axis −Z. MU 1 sits at the (+X, +Y) corner, then counter-clockwise seen from +Z.

Examples
--------
>>> from ocnet import Actions
>>> a = Actions(psi_deg=(20.0, 40.0, -40.0, -20.0), theta_deg=40.0)
>>> a.m0_kg, a.thrust_n
(2.5, 8.9)
>>> a.thrust_directions().shape
(4, 3)
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from .errors import OcnetInputError, check_range

PSI_RANGE_DEG = (-360.0, 360.0)
THETA_RANGE_DEG = (0.0, 180.0)
M0_MAX_KG = 1000.0
THRUST_MAX_N = 1000.0


@dataclass(frozen=True)
class Actions:
    """Thrust angles ψ₁..ψ₄ and θ (degrees), initial MU mass m₀ (kg) and thrust per MU F (N)."""

    psi_deg: tuple[float, float, float, float]
    theta_deg: float
    m0_kg: float = 2.5
    thrust_n: float = 8.9

    def __post_init__(self) -> None:
        psi = self.psi_deg
        if isinstance(psi, (str, bytes)) or not hasattr(psi, "__len__") or len(psi) != 4:
            raise OcnetInputError("actions.psi_deg", f"must be 4 angles (one per MU), got {psi!r}")
        object.__setattr__(
            self,
            "psi_deg",
            tuple(check_range(f"actions.psi_deg[{i}]", v, *PSI_RANGE_DEG, unit="deg") for i, v in enumerate(psi)),
        )
        object.__setattr__(self, "theta_deg", check_range("actions.theta_deg", self.theta_deg, *THETA_RANGE_DEG, unit="deg"))
        object.__setattr__(self, "m0_kg", check_range("actions.m0_kg", self.m0_kg, 0.0, M0_MAX_KG, lo_open=True, unit="kg"))
        object.__setattr__(
            self, "thrust_n", check_range("actions.thrust_n", self.thrust_n, 0.0, THRUST_MAX_N, lo_open=True, unit="N")
        )

    def check_for(self, dry_mass_kg: float) -> None:
        """Refuse an initial mass that is not above the scenario's MU dry mass."""
        if not self.m0_kg > dry_mass_kg:
            raise OcnetInputError(
                "actions.m0_kg",
                f"{self.m0_kg:g} kg must exceed the MU dry mass; allowed ({dry_mass_kg:g}, {M0_MAX_KG:g}] kg",
            )

    def thrust_directions(self) -> np.ndarray:
        """Unit thrust direction of each MU, shape (4, 3)."""
        th = math.radians(self.theta_deg)
        out = np.empty((4, 3))
        for i, p in enumerate(self.psi_deg):
            ps = math.radians(p)
            out[i] = (math.sin(th) * math.cos(ps), math.sin(th) * math.sin(ps), -math.cos(th))
        return out

    def propellant_rate_kg_s(self, reference_thrust_n: float, reference_rate_kg_s: float) -> float:
        """Propellant mass flow per MU, proportional to the thrust magnitude."""
        return reference_rate_kg_s * self.thrust_n / reference_thrust_n

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["psi_deg"] = list(self.psi_deg)
        return d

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
