"""The optimisation case studies, declared once for every solver: the paper's three (model §3) and
Case 4, the thrust plan a closed-loop controller flies (:class:`PlanCase`, at the end of this module).

Minimise the fuel burnt per MU subject to the three capture constraints

* settled CQI ≤ 2.5,
* N_L ≥ 8 locked pairs,
* final MU mass m_f = m₀ − m_p ≥ 2.0 kg (the dry mass),

over the variables of each case:

====  ===================================================
case  variables
====  ===================================================
1     ψ₁, ψ₂, ψ₃, ψ₄, θ (m₀ = 2.5 kg, F = 8.9 N)
2     case 1 + m₀
3     case 2 + F
====  ===================================================

The objective and the constraints are declared over **named quantities** of a mission
(:data:`QUANTITIES`: fuel per MU, final MU mass, settled CQI, N_L) in plain arithmetic, so the same
declaration evaluates on a full-model :class:`~ocnet.Outcome` (numbers) and on the reduced model's
CasADi expressions. A solver that cannot compute a quantity (the reduced model has no settled CQI)
says how it stands in for it; it never rewrites the case. The limits are the scenario's
(``capture_quality`` and ``mu.dry_mass_kg``): their one home.

Bounds come in three presets. The paper gives ψ₁, ψ₃ ∈ [70°, 90°], ψ₂, ψ₄ ∈ [35°, 55°], θ ∈ [35°, 55°]
and writes each MU's components without signs (its ejection velocity is +v·sin θ/√2 in X and Y for
all four MUs). ``paper`` reads ψᵢ the same way — from +X towards each MU's own ±Y side, the paper's MUs
numbered row by row — which in ocnet's MU numbering is ψ_ocnet = (ψ₂, ψ₁, −ψ₃, −ψ₄) of the paper's
(:func:`paper_to_ocnet_psi`): ψ₁ ∈ [35°, 55°], ψ₂ ∈ [70°, 90°], ψ₃ ∈ [−90°, −70°], ψ₄ ∈ [−55°, −35°].
All four MUs then push towards +X, the side of the target's 9 m offset, each pulling its own side
outward, and the paper's own three optima (:data:`PAPER_OPTIMA`) capture in ocnet (measured in
RESULTS.md). ``paper-literal`` keeps the same numbers read literally in ocnet's frame: every MU pushes
towards +Y, and 60 random points in it gave no capture (closest approach 12 m). ``default`` is ocnet's
wider box, symmetric about the X–Z plane in ocnet's MU numbering: ψ₁, ψ₂ ∈ [0°, 100°], ψ₃, ψ₄ ∈
[−100°, 0°], θ ∈ [15°, 60°]; it contains the ``paper`` box, and 10 of 60 random points in it captured.
(A first default, ψ₁, ψ₂ ∈ [30°, 100°], ψ₃, ψ₄ ∈ [−100°, −30°], θ ∈ [30°, 60°], held the optimum of all
three cases against its θ = 30° face, so it was widened.) m₀ ∈ [2.0, 2.5] kg and F ∈ [5, 12] N are the
paper's in all three.

Examples
--------
>>> from ocnet.problems.cases import case_study
>>> case = case_study(3)
>>> [v.name for v in case.variables]
['psi1_deg', 'psi2_deg', 'psi3_deg', 'psi4_deg', 'theta_deg', 'm0_kg', 'thrust_n']
>>> case.to_actions(case.denormalise([0.5] * 7)).thrust_n
8.5
>>> [c.name for c in case.constraints]
['cqi', 'locked_pairs', 'dry_mass']
>>> round(case.constraints[2].slack({"final_mu_mass_kg": 2.03}), 6)  # >= 0: met
0.03
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from ocnet.actions import Actions
from ocnet.errors import OcnetInputError, check_range
from ocnet.outcome import Outcome
from ocnet.scenario import Scenario

QUANTITIES = ("fuel_per_mu_kg", "final_mu_mass_kg", "cqi_settled", "locked_pairs")
"""The quantities of a mission a case study is declared over."""


@dataclass(frozen=True)
class Variable:
    """One decision variable: name (with its unit), bounds and the paper's resolution."""

    name: str
    lo: float
    hi: float
    unit: str
    step: float | None = None


@dataclass(frozen=True)
class Constraint:
    """``quantity >= limit`` or ``quantity <= limit``, met when :meth:`slack` is ≥ 0.

    ``margin_scale`` sets the unit of :meth:`margin`, the form a surrogate model learns; with
    ``log_margin`` (an upper limit on a positive quantity) the margin is the log ratio instead."""

    name: str
    quantity: str
    sense: str
    limit: float
    margin_scale: float = 1.0
    log_margin: bool = False

    def slack(self, q: Mapping[str, Any]) -> Any:
        """How far inside the constraint ``q`` is (≥ 0 met); plain arithmetic on ``q[quantity]``."""
        v = q[self.quantity]
        return v - self.limit if self.sense == ">=" else self.limit - v

    def margin(self, value: float) -> float:
        """A continuous violation, ≤ 0 exactly when met: ``−slack/scale``, or ``log(value/limit)``."""
        if self.log_margin:
            return math.log(max(value, 1e-9) / self.limit)
        return -self.slack({self.quantity: value}) / self.margin_scale


BOUNDS: dict[str, dict[str, tuple[float, float]]] = {
    "paper": {
        "psi1_deg": (35.0, 55.0), "psi2_deg": (70.0, 90.0), "psi3_deg": (-90.0, -70.0), "psi4_deg": (-55.0, -35.0),
        "theta_deg": (35.0, 55.0), "m0_kg": (2.0, 2.5), "thrust_n": (5.0, 12.0),
    },
    "paper-literal": {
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


def paper_to_ocnet_psi(psi_paper: Sequence[float]) -> tuple[float, float, float, float]:
    """The paper's ψ₁..ψ₄ (its numbering, unsigned components) in ocnet's MU numbering and signs:
    (ψ₂, ψ₁, −ψ₃, −ψ₄) — the mirrored reading of model §3."""
    p1, p2, p3, p4 = (float(v) for v in psi_paper)
    return (p2, p1, -p3, -p4)


PAPER_OPTIMA_PAPER_NUMBERING = {
    1: {"psi_deg": (84.7, 40.8, 86.0, 43.2), "theta_deg": 37.3, "m0_kg": 2.5, "thrust_n": 8.9},
    2: {"psi_deg": (78.4, 37.1, 84.3, 40.3), "theta_deg": 41.7, "m0_kg": 2.12, "thrust_n": 8.9},
    3: {"psi_deg": (78.8, 40.9, 87.9, 38.2), "theta_deg": 40.8, "m0_kg": 2.07, "thrust_n": 5.12},
}
"""The paper's tabulated optima of Cases 1–3 as printed (its MU numbering)."""
PAPER_OPTIMA = {n: Actions(psi_deg=paper_to_ocnet_psi(d["psi_deg"]), theta_deg=d["theta_deg"], m0_kg=d["m0_kg"],
                           thrust_n=d["thrust_n"]) for n, d in PAPER_OPTIMA_PAPER_NUMBERING.items()}
"""The paper's optima as ocnet :class:`~ocnet.Actions` (mirrored reading)."""
PAPER_WALL_TIME_H = {1: 17.0, 2: 24.1, 3: 38.9}
MARGIN_CAP = 5.0


@dataclass(frozen=True)
class CaseStudy:
    """A fuel-minimal capture problem: variables and bounds, objective and constraints.

    Solvers see it through :meth:`normalise` / :meth:`physical` (the unit box), :meth:`decision`
    (what the variables set), :meth:`to_actions` (what to fly), :attr:`objective` and
    :attr:`constraints` (declared over :data:`QUANTITIES`) and, for a full-model run,
    :meth:`quantities`, :meth:`is_feasible` and :meth:`margin`.
    """

    number: int
    bounds_preset: str
    variables: tuple[Variable, ...]
    scenario: Scenario = field(default_factory=Scenario)
    fixed_m0_kg: float = 2.5
    fixed_thrust_n: float = 8.9
    objective: str = "fuel_per_mu_kg"
    """The quantity minimised."""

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

    @property
    def constraints(self) -> tuple[Constraint, ...]:
        """The three success constraints, with the scenario's limits."""
        cq = self.scenario.capture_quality
        return (
            Constraint("cqi", "cqi_settled", "<=", cq.max_settled_cqi, log_margin=True),
            Constraint("locked_pairs", "locked_pairs", ">=", float(cq.min_locked_pairs), margin_scale=4.0),
            Constraint("dry_mass", "final_mu_mass_kg", ">=", self.dry_mass_kg, margin_scale=0.05),
        )

    def range_of(self, name: str) -> tuple[float, float]:
        """(lo, hi) of a variable, or (fixed, fixed) for m₀ or F when the case fixes it."""
        if name in self.names:
            v = self.variables[self.names.index(name)]
            return v.lo, v.hi
        fixed = {"m0_kg": self.fixed_m0_kg, "thrust_n": self.fixed_thrust_n}
        if name not in fixed:
            raise OcnetInputError("variable", f"{name!r} is not a variable of {self.title}")
        return fixed[name], fixed[name]

    # ---------------------------------------------------------------- maps
    def normalise(self, x: Sequence[float]) -> np.ndarray:
        """Physical values (degrees, kg, N) -> the unit box."""
        return (np.asarray(x, float) - self.lower) / (self.upper - self.lower)

    def physical(self, u: Sequence[Any]) -> list[Any]:
        """The unit box -> physical values, element by element (numbers or CasADi symbols alike)."""
        return [v.lo + u[i] * (v.hi - v.lo) for i, v in enumerate(self.variables)]

    def denormalise(self, u: Sequence[float]) -> np.ndarray:
        """The unit box -> physical values, clipped to the bounds."""
        return np.array(self.physical(np.clip(np.asarray(u, float), 0.0, 1.0)), float)

    def decision(self, x: Sequence[Any]) -> dict[str, Any]:
        """What the variables ``x`` (physical, in :attr:`names` order) set: ``psi_deg`` (4), ``theta_deg``,
        ``m0_kg``, ``thrust_n``, the fixed parts filled in (numbers or CasADi symbols alike)."""
        if len(x) != self.dim:
            raise OcnetInputError("x", f"needs {self.dim} values ({', '.join(self.names)})")
        d = dict(zip(self.names, x))
        return {"psi_deg": [d["psi1_deg"], d["psi2_deg"], d["psi3_deg"], d["psi4_deg"]],
                "theta_deg": d["theta_deg"], "m0_kg": d.get("m0_kg", self.fixed_m0_kg),
                "thrust_n": d.get("thrust_n", self.fixed_thrust_n)}

    def to_actions(self, x: Sequence[float]) -> Actions:
        """The decision ``x`` (physical values, in :attr:`names` order) as :class:`~ocnet.Actions`."""
        d = self.decision([float(v) for v in x])
        return Actions(psi_deg=tuple(d["psi_deg"]), theta_deg=d["theta_deg"], m0_kg=d["m0_kg"],
                       thrust_n=d["thrust_n"])

    def from_actions(self, a: Actions) -> np.ndarray:
        """The physical decision vector of ``a`` (its fixed parts must match the case)."""
        full = {"psi1_deg": a.psi_deg[0], "psi2_deg": a.psi_deg[1], "psi3_deg": a.psi_deg[2],
                "psi4_deg": a.psi_deg[3], "theta_deg": a.theta_deg, "m0_kg": a.m0_kg, "thrust_n": a.thrust_n}
        return np.array([full[n] for n in self.names])

    def named(self, x: Sequence[float]) -> dict[str, float]:
        """The decision ``x`` (physical, in :attr:`names` order) keyed by variable name."""
        return dict(zip(self.names, map(float, x)))

    def unit_point(self, values: Mapping[str, float]) -> np.ndarray:
        """The unit-box point of named physical values; a variable not given sits mid-range."""
        x = [values.get(v.name, 0.5 * (v.lo + v.hi)) for v in self.variables]
        return np.clip(self.normalise(x), 0.0, 1.0)

    def contains(self, x: Sequence[float]) -> bool:
        x = np.asarray(x, float)
        return bool(np.all(x >= self.lower - 1e-12) and np.all(x <= self.upper + 1e-12))

    # ---------------------------------------------------------------- objective and constraints on a run
    @staticmethod
    def quantities(outcome: Outcome) -> dict[str, float]:
        """The named quantities of a full-model run; a diverged run has an infinite CQI."""
        return {"fuel_per_mu_kg": float(outcome.fuel_per_mu_kg), "final_mu_mass_kg": float(outcome.final_mu_mass_kg),
                "cqi_settled": math.inf if outcome.diverged else float(outcome.cqi_settled),
                "locked_pairs": float(outcome.locked_pairs)}

    def objective_value(self, q: Mapping[str, Any]) -> Any:
        """The objective of quantities ``q`` (numbers or CasADi symbols)."""
        return q[self.objective]

    def violations(self, outcome: Outcome) -> dict[str, float]:
        """Each constraint in g ≤ 0 form (CQI − 2.5, 8 − N_L, 2.0 − m_f); a diverged run gets +inf."""
        q = self.quantities(outcome)
        return {c.name: -c.slack(q) for c in self.constraints}

    def is_feasible(self, outcome: Outcome) -> bool:
        return (not outcome.diverged) and all(g <= 0.0 for g in self.violations(outcome).values())

    def margin(self, outcome: Outcome) -> float:
        """One continuous constraint margin, ≤ 0 exactly when the run is feasible, for a surrogate to
        learn: the largest of the constraints' margins (log(CQI/2.5), (8 − N_L)/4, (2.0 − m_f)/0.05),
        capped at 5."""
        q = self.quantities(outcome)
        if outcome.diverged or not math.isfinite(q["cqi_settled"]):
            return MARGIN_CAP
        return float(min(MARGIN_CAP, max(c.margin(q[c.quantity]) for c in self.constraints)))

    def describe(self) -> dict[str, Any]:
        return {"case": self.number, "title": self.title, "bounds": self.bounds_preset,
                "variables": [{"name": v.name, "lo": v.lo, "hi": v.hi, "unit": v.unit} for v in self.variables],
                "fixed": {k: v for k, v in (("m0_kg", self.fixed_m0_kg), ("thrust_n", self.fixed_thrust_n))
                          if k not in self.names},
                "objective": self.objective,
                "constraints": [{"name": c.name, "quantity": c.quantity, "sense": c.sense, "limit": c.limit}
                                for c in self.constraints]}


def case_study(number: int, bounds: str = "default", scenario: Scenario | None = None) -> CaseStudy:
    """Case 1, 2 or 3 with the ``paper``, ``paper-literal`` or ``default`` bounds preset."""
    if number not in CASE_VARIABLES:
        raise OcnetInputError("--case", f"{number!r} is not a case study; allowed 1, 2, 3, or 4 (the thrust plan of plan_case)")
    if bounds not in BOUNDS:
        raise OcnetInputError("--bounds", f"{bounds!r} is not a bounds preset; allowed {', '.join(BOUNDS)}")
    variables = tuple(
        Variable(n, *BOUNDS[bounds][n], unit=UNITS.get(n, "deg"), step=STEPS[n]) for n in CASE_VARIABLES[number]
    )
    return CaseStudy(number=number, bounds_preset=bounds, variables=variables, scenario=scenario or Scenario())


# ==================================================================== Case 4: the plan the closed loop flies
PLAN_CASE_NUMBER = 4
PLAN_PSI_BOUNDS_DEG = ((0.0, 100.0), (0.0, 100.0), (-100.0, 0.0), (-100.0, 0.0))
"""ψ of each MU in every interval: the ``default`` box of Cases 1–3 (each MU pulls its own side out)."""
PLAN_THETA_BOUNDS_DEG = (0.0, 75.0)
"""θ of each MU in every interval (0: straight at the target along −Z)."""


@dataclass(frozen=True)
class PlanCase:
    """Case 4: Case 3 with the thrust a function of time — the plan a closed-loop controller flies.

    Each MU's thrust vector is piecewise constant over ``intervals`` equal intervals of the burn,
    whose length ``T`` is free (the burn ends at the first arrival at the closing distance): per
    interval and MU a throttle ``u ∈ [min_throttle, 1 − headroom]`` of F and the angles ψ, θ. m₀ and F
    stay decisions, as in Case 3. Equal intervals with one free ``T`` keep the transcription's
    continuity constraints on a fixed grid (free interval lengths would let the NLP trade one
    interval's length against another's thrust, a nonconvex coupling); coasts come out of the
    optimisation, because the fuel is linear in the throttles (L1) and a throttle at its lower
    bound is a coast.

    Objective: the fuel per MU, ``mean_q Σ_j u_jq·F·λ(F)/F·T/N``. Constraints, as the reduced model
    computes them:

    * the dry-mass rule per MU with the controller's reserve: ``m₀ − (1 + reserve)·fuel_q ≥ m_dry``;
    * the closing distance reached at ``T``, and not before (checked at every integration step);
    * an arrival-speed window ``[min, max]`` on the net's centre of mass relative to the target;
    * the MUs spread around the target's silhouette at closing (the stand-ins of Cases 1–3 with
      ``spread_margin_m`` beyond the target's side and end) and the net centred on it
      (``lateral_offset_m``);
    * control headroom: the nominal thrust at most ``(1 − headroom)·F``.

    What the reduced model cannot see — the settled CQI and N_L (no contact, no closing phase), what
    the controller will spend, the target's offset and spin — is judged on the full model, in closed
    loop, by the settings search of :mod:`ocnet.solvers.plan_search`; the success constraints of the
    full model are Case 3's (:attr:`constraints`).

    Examples
    --------
    >>> from ocnet.problems.cases import plan_case
    >>> case = plan_case(intervals=4, headroom=0.2)
    >>> case.title, case.max_throttle
    ('Case 4: a thrust plan for the closed loop', 0.8)
    >>> [c.name for c in case.constraints]
    ['cqi', 'locked_pairs', 'dry_mass']
    """

    scenario: Scenario = field(default_factory=Scenario)
    intervals: int = 4
    """N: equal intervals of the burn, 1 … 40."""
    headroom: float = 0.2
    """h: the nominal thrust at most (1 − h)·F, [0, 0.9]."""
    min_throttle: float = 0.0
    """Lowest throttle of an interval, [0, 1 − h] (0: coasts allowed; 1 with h = 0: full thrust only)."""
    min_arrival_speed_m_s: float = 4.0
    """Lowest speed of the net's centre of mass at closing, m/s, [0, 20] (the guidance nominal arrives at
    4.6 m/s in the reduced model; slower arrivals closed on the target and slid off it, measured)."""
    max_arrival_speed_m_s: float = 10.0
    """Highest speed of the net's centre of mass at closing, m/s, (min, 20]."""
    spread_margin_m: float = 2.0
    """Clearance of each MU beyond the target's silhouette at closing (side and end), m, [−5, 15]."""
    lateral_offset_m: float = 1.5
    """Largest X–Y offset of the net's centre of mass from the target's at closing, m, (0, 10]."""
    mu_depth_m: float = -5.0
    """Each MU at least this far beyond the target's centre plane at closing, m, [−10, 10] (negative: at
    most that far short of it; the guidance nominal's MUs are 3.9–4.0 m short of it when it closes)."""
    fuel_reserve: float = 1.0
    """The controller's reserve, a fraction of the plan's own fuel kept above the dry mass, [0, 10]."""
    tie_theta: bool = False
    """One θ for all four MUs in an interval (as Cases 1–3 have)."""

    number: int = PLAN_CASE_NUMBER

    def __post_init__(self) -> None:
        n = self.intervals
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= 40:
            raise OcnetInputError("--intervals", f"{n!r} is out of range; allowed integers 1 … 40")
        check_range("headroom", self.headroom, 0.0, 0.9)
        check_range("min_throttle", self.min_throttle, 0.0, 1.0 - self.headroom)
        check_range("min_arrival_speed_m_s", self.min_arrival_speed_m_s, 0.0, 20.0, unit="m/s")
        check_range("max_arrival_speed_m_s", self.max_arrival_speed_m_s, 0.0, 20.0, lo_open=True, unit="m/s")
        if not self.max_arrival_speed_m_s > self.min_arrival_speed_m_s:
            raise OcnetInputError("max_arrival_speed_m_s", f"the arrival-speed window [{self.min_arrival_speed_m_s:g}, "
                                                           f"{self.max_arrival_speed_m_s:g}] m/s is empty")
        check_range("spread_margin_m", self.spread_margin_m, -5.0, 15.0, unit="m")
        check_range("lateral_offset_m", self.lateral_offset_m, 0.0, 10.0, lo_open=True, unit="m")
        check_range("mu_depth_m", self.mu_depth_m, -10.0, 10.0, unit="m")
        check_range("fuel_reserve", self.fuel_reserve, 0.0, 10.0)

    @property
    def base(self) -> CaseStudy:
        """Case 3 on the same scenario: its m₀ and F bounds and its success constraints."""
        return case_study(3, "default", self.scenario)

    @property
    def title(self) -> str:
        return "Case 4: a thrust plan for the closed loop"

    @property
    def max_throttle(self) -> float:
        return round(1.0 - self.headroom, 12)

    @property
    def constraints(self) -> tuple[Constraint, ...]:
        return self.base.constraints

    @property
    def dry_mass_kg(self) -> float:
        return self.scenario.mu.dry_mass_kg

    def range_of(self, name: str) -> tuple[float, float]:
        return self.base.range_of(name)

    quantities = staticmethod(CaseStudy.quantities)

    def is_feasible(self, outcome: Outcome) -> bool:
        return self.base.is_feasible(outcome)

    def to_plan(self, throttle: Any, psi_deg: Any, theta_deg: Any, burn_time_s: float, m0_kg: float,
                thrust_n: float) -> "ThrustPlan":
        """The decision as a :class:`~ocnet.ThrustPlan`: the N intervals of ``burn_time_s / N``, then a
        coast (the full model's burn may end a little later than the reduced model's)."""
        from ocnet.actions import ThrustPlan

        n = self.intervals
        thr = np.clip(np.asarray(throttle, float).reshape(n, 4), 0.0, 1.0)
        psi = np.asarray(psi_deg, float).reshape(n, 4)
        theta = np.asarray(theta_deg, float).reshape(n, 4)
        rows = lambda a: tuple(tuple(float(v) for v in r) for r in a)  # noqa: E731
        return ThrustPlan(durations_s=(burn_time_s / n,) * n + (100.0,), psi_deg=rows(np.vstack([psi, psi[-1:]])),
                          theta_deg=rows(np.vstack([theta, theta[-1:]])),
                          throttle=rows(np.vstack([thr, np.zeros((1, 4))])), m0_kg=float(m0_kg),
                          thrust_n=float(thrust_n))

    def settings(self) -> dict[str, Any]:
        """The case's own settings (what a run records)."""
        return {k: getattr(self, k) for k in ("intervals", "headroom", "min_throttle", "min_arrival_speed_m_s",
                                              "max_arrival_speed_m_s", "spread_margin_m", "lateral_offset_m",
                                              "mu_depth_m", "fuel_reserve", "tie_theta")}

    def describe(self) -> dict[str, Any]:
        m0, f = self.range_of("m0_kg"), self.range_of("thrust_n")
        return {"case": self.number, "title": self.title, "settings": self.settings(),
                "variables": {"throttle": [self.min_throttle, self.max_throttle], "psi_deg": PLAN_PSI_BOUNDS_DEG,
                              "theta_deg": PLAN_THETA_BOUNDS_DEG, "burn_time_s": "free", "m0_kg": m0, "thrust_n": f},
                "objective": "fuel_per_mu_kg",
                "constraints": [{"name": c.name, "quantity": c.quantity, "sense": c.sense, "limit": c.limit}
                                for c in self.constraints],
                "reduced_model_cannot_see": ["cqi_settled", "locked_pairs", "the controller's spend",
                                             "the target's offset and spin"]}


def plan_case(scenario: Scenario | None = None, **settings: Any) -> PlanCase:
    """Case 4 on ``scenario`` (default: the default scenario) with ``settings`` (:class:`PlanCase`'s fields)."""
    unknown = set(settings) - set(PlanCase.__dataclass_fields__) - {"scenario", "number"}
    if unknown:
        raise OcnetInputError(sorted(unknown)[0], "is not a setting of Case 4")
    return PlanCase(scenario=scenario or Scenario(), **settings)
