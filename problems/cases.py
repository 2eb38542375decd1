"""The three optimisation case studies (SPEC §3), defined once for every solver.

Minimise the fuel burnt per MU subject to the three capture constraints

* g₁: settled CQI ≤ 2.5,
* g₂: N_L ≥ 8 locked pairs,
* g₃: final MU mass m_f = m₀ − m_p ≥ 2.0 kg (the dry mass),

over the variables of each case:

====  ===================================================
case  variables
====  ===================================================
1     ψ₁, ψ₂, ψ₃, ψ₄, θ (m₀ = 2.5 kg, F = 8.9 N)
2     case 1 + m₀
3     case 2 + F
====  ===================================================

Bounds come in two presets. ``paper`` is the paper's, read literally in ocnet's frame: ψ₁, ψ₃ ∈
[70°, 90°], ψ₂, ψ₄ ∈ [35°, 55°] push every MU towards +Y, and 60 random points in it gave no capture
(closest approach 12 m). ``default`` is symmetric about the X–Z plane in ocnet's MU numbering:
ψ₁, ψ₂ ∈ [0°, 100°], ψ₃, ψ₄ ∈ [−100°, 0°], θ ∈ [15°, 60°]; 10 of 60 random points in it captured.
(A first default, ψ₁, ψ₂ ∈ [30°, 100°], ψ₃, ψ₄ ∈ [−100°, −30°], θ ∈ [30°, 60°], held the optimum
of all three cases against its θ = 30° face, so it was widened.) m₀ ∈ [2.0, 2.5] kg and
F ∈ [5, 12] N are the paper's in both.

Examples
--------
>>> from ocnet.problems.cases import case_study
>>> case = case_study(3)
>>> [v.name for v in case.variables]
['psi1_deg', 'psi2_deg', 'psi3_deg', 'psi4_deg', 'theta_deg', 'm0_kg', 'thrust_n']
>>> case.to_actions(case.denormalise([0.5] * 7)).thrust_n
8.5
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from ..actions import Actions
from ..errors import OcnetInputError
from ..outcome import Outcome
from ..scenario import Scenario


@dataclass(frozen=True)
class Variable:
    """One decision variable: name (with its unit), bounds and the paper's resolution."""

    name: str
    lo: float
    hi: float
    unit: str
    step: float | None = None


BOUNDS: dict[str, dict[str, tuple[float, float]]] = {
    "paper": {
        "psi1_deg": (70.0, 90.0), "psi2_deg": (35.0, 55.0), "psi3_deg": (70.0, 90.0), "psi4_deg": (35.0, 55.0),
        "theta_deg": (35.0, 55.0), "m0_kg": (2.0, 2.5), "thrust_n": (5.0, 12.0),
    },
    "default": {
        "psi1_deg": (0.0, 100.0), "psi2_deg": (0.0, 100.0), "psi3_deg": (-100.0, 0.0), "psi4_deg": (-100.0, 0.0),
        "theta_deg": (15.0, 60.0), "m0_kg": (2.0, 2.5), "thrust_n": (5.0, 12.0),
    },
}
STEPS = {"psi1_deg": 0.1, "psi2_deg": 0.1, "psi3_deg": 0.1, "psi4_deg": 0.1, "theta_deg": 0.1, "m0_kg": 0.001,
         "thrust_n": None}
UNITS = {"m0_kg": "kg", "thrust_n": "N"}
CASE_VARIABLES = {
    1: ("psi1_deg", "psi2_deg", "psi3_deg", "psi4_deg", "theta_deg"),
    2: ("psi1_deg", "psi2_deg", "psi3_deg", "psi4_deg", "theta_deg", "m0_kg"),
    3: ("psi1_deg", "psi2_deg", "psi3_deg", "psi4_deg", "theta_deg", "m0_kg", "thrust_n"),
}
TITLES = {1: "thrust angles", 2: "thrust angles + initial MU mass", 3: "thrust angles + initial MU mass + thrust"}
PAPER_OPTIMUM_KG = {1: 0.079, 2: 0.077, 3: 0.058}
PAPER_WALL_TIME_H = {1: 17.0, 2: 24.1, 3: 38.9}


@dataclass(frozen=True)
class CaseStudy:
    """A fuel-minimal capture problem: variables and bounds, objective and constraints.

    Solvers see it through :meth:`normalise` / :meth:`denormalise` (the unit box), :meth:`to_actions`
    (what to fly), :meth:`objective` and :meth:`constraints` / :meth:`margin` (what came of it).
    """

    number: int
    bounds_preset: str
    variables: tuple[Variable, ...]
    scenario: Scenario = field(default_factory=Scenario)
    fixed_m0_kg: float = 2.5
    fixed_thrust_n: float = 8.9
    max_settled_cqi: float = 2.5
    min_locked_pairs: int = 8

    @property
    def title(self) -> str:
        return f"Case {self.number}: {TITLES[self.number]}"

    @property
    def dim(self) -> int:
        return len(self.variables)

    @property
    def names(self) -> list[str]:
        return [v.name for v in self.variables]

    @property
    def lower(self) -> np.ndarray:
        return np.array([v.lo for v in self.variables])

    @property
    def upper(self) -> np.ndarray:
        return np.array([v.hi for v in self.variables])

    @property
    def dry_mass_kg(self) -> float:
        return self.scenario.mu.dry_mass_kg

    # ---------------------------------------------------------------- maps
    def normalise(self, x: Sequence[float]) -> np.ndarray:
        """Physical values (degrees, kg, N) -> the unit box."""
        return (np.asarray(x, float) - self.lower) / (self.upper - self.lower)

    def denormalise(self, u: Sequence[float]) -> np.ndarray:
        """The unit box -> physical values, clipped to the bounds."""
        u = np.clip(np.asarray(u, float), 0.0, 1.0)
        return self.lower + u * (self.upper - self.lower)

    def to_actions(self, x: Sequence[float]) -> Actions:
        """The decision ``x`` (physical values, in :attr:`names` order) as :class:`~ocnet.Actions`."""
        d = dict(zip(self.names, map(float, x)))
        if len(d) != self.dim:
            raise OcnetInputError("x", f"needs {self.dim} values ({', '.join(self.names)})")
        return Actions(
            psi_deg=(d["psi1_deg"], d["psi2_deg"], d["psi3_deg"], d["psi4_deg"]),
            theta_deg=d["theta_deg"],
            m0_kg=d.get("m0_kg", self.fixed_m0_kg),
            thrust_n=d.get("thrust_n", self.fixed_thrust_n),
        )

    def from_actions(self, a: Actions) -> np.ndarray:
        """The physical decision vector of ``a`` (its fixed parts must match the case)."""
        full = {"psi1_deg": a.psi_deg[0], "psi2_deg": a.psi_deg[1], "psi3_deg": a.psi_deg[2],
                "psi4_deg": a.psi_deg[3], "theta_deg": a.theta_deg, "m0_kg": a.m0_kg, "thrust_n": a.thrust_n}
        return np.array([full[n] for n in self.names])

    def contains(self, x: Sequence[float]) -> bool:
        x = np.asarray(x, float)
        return bool(np.all(x >= self.lower - 1e-12) and np.all(x <= self.upper + 1e-12))

    # ---------------------------------------------------------------- objective and constraints
    @staticmethod
    def objective(outcome: Outcome) -> float:
        """Fuel burnt per MU (kg): defined, and smooth in the decision, for every run, feasible or not."""
        return float(outcome.fuel_per_mu_kg)

    def constraints(self, outcome: Outcome) -> dict[str, float]:
        """The three constraints in g ≤ 0 form (CQI − 2.5, 8 − N_L, 2.0 − m_f); a diverged run gets +inf."""
        cqi = outcome.cqi_settled if not outcome.diverged else math.inf
        return {
            "cqi": cqi - self.max_settled_cqi,
            "locked_pairs": float(self.min_locked_pairs - outcome.locked_pairs),
            "dry_mass": self.dry_mass_kg - outcome.final_mu_mass_kg,
        }

    def is_feasible(self, outcome: Outcome) -> bool:
        return (not outcome.diverged) and all(g <= 0.0 for g in self.constraints(outcome).values())

    def margin(self, outcome: Outcome) -> float:
        """One continuous constraint margin, ≤ 0 exactly when the run is feasible, for a surrogate to
        learn: the largest of log(CQI/2.5), (8 − N_L)/4 and (2.0 − m_f)/0.05, capped at 5."""
        if outcome.diverged or not math.isfinite(outcome.cqi_settled):
            return 5.0
        parts = (
            math.log(max(outcome.cqi_settled, 1e-9) / self.max_settled_cqi),
            (self.min_locked_pairs - outcome.locked_pairs) / 4.0,
            (self.dry_mass_kg - outcome.final_mu_mass_kg) / 0.05,
        )
        return float(min(5.0, max(parts)))

    def describe(self) -> dict[str, Any]:
        return {"case": self.number, "title": self.title, "bounds": self.bounds_preset,
                "variables": [{"name": v.name, "lo": v.lo, "hi": v.hi, "unit": v.unit} for v in self.variables],
                "fixed": {k: v for k, v in (("m0_kg", self.fixed_m0_kg), ("thrust_n", self.fixed_thrust_n))
                          if k not in self.names}}


def case_study(number: int, bounds: str = "default", scenario: Scenario | None = None) -> CaseStudy:
    """Case 1, 2 or 3 with the ``paper`` or ``default`` bounds preset."""
    if number not in CASE_VARIABLES:
        raise OcnetInputError("--case", f"{number!r} is not a case study; allowed 1, 2, 3")
    if bounds not in BOUNDS:
        raise OcnetInputError("--bounds", f"{bounds!r} is not a bounds preset; allowed {', '.join(BOUNDS)}")
    variables = tuple(
        Variable(n, *BOUNDS[bounds][n], unit=UNITS.get(n, "deg"), step=STEPS[n]) for n in CASE_VARIABLES[number]
    )
    return CaseStudy(number=number, bounds_preset=bounds, variables=variables, scenario=scenario or Scenario())
