"""The default way to solve a case study (``ocnet solve --case N``): IPOPT on the reduced-order model,
then Bayesian optimisation on the full model warm-started from IPOPT's answer, then verification.

1. **IPOPT** (:class:`~ocnet.solvers.ipopt.ReducedProblem`) solves the case on the reduced model in
   about a second. A failure is reported and the Bayesian optimisation starts cold.
2. **Warm start by seed points**: IPOPT's answer is flown on the full model first. The initial
   design is IPOPT's answer, ``seed_points − 1`` points drawn around it (Gaussian, ``seed_spread`` in
   the unit box, seeded) and a maximin Latin hypercube over the whole box for the rest. Seeds rather
   than a trust region: the reduced model is only a model, so the search keeps the whole box; the GP
   then starts with a dense picture of the region IPOPT found, and the acquisition's local candidates
   refine around its best feasible points. When a point of the seed cloud — IPOPT's answer or one of
   its neighbours — captures, the BO stage only refines around it: the seed cloud, flown first, is
   the whole initial design and ``budget_after_capture`` (20) evaluations follow.
3. **Gap**: the reduced model's prediction against that full-model flight — burn time, fuel, the
   centre of mass at the closing instant and the MUs' positions there.
4. **Verification**: the best feasible point is re-flown on the full model (as in plain BO).

Files: ``DIR/manifest.json``, ``DIR/ipopt.json`` (IPOPT's answer, written as soon as it exists),
``DIR/ipopt_full.json`` (its full-model flight),
``DIR/bo/`` (the Bayesian optimisation's own run: every evaluation appended as it finishes) and
``DIR/result.json``. ``resume=True`` reuses ``ipopt.json`` and resumes the BO run.

:func:`solve` is the one entry point of ``ocnet solve``: ``pipeline`` (the above), ``ipopt`` (steps 1
and 3 only: IPOPT's answer and its full-model flight) or ``bo`` (plain Bayesian optimisation, the
paper's method), each with its documented defaults (:func:`default_options`).
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ocnet.errors import OcnetInputError
from ocnet.problems.cases import CaseStudy
from ocnet.runs import RunDir
from ocnet.solvers.bo import BayesianOptimisation, BOOptions, BOResult
from ocnet.solvers.ipopt import IpoptOptions, IpoptResult, ReducedProblem

METHODS = ("pipeline", "ipopt", "bo")
COMMANDS = {m: f"solve --method {m}" for m in METHODS}
COMMANDS["robust"] = "solve --robust"  # the multi-target NLP (method ipopt)
COMMANDS["robust-bo"] = "solve --robust --method bo"
COMMANDS["robust-pipeline"] = "solve --robust --method pipeline"


@dataclass
class RobustOptions:
    """Settings of a robust plan (``ocnet solve --robust``): one fixed decision for every target Z offset
    in ``z_range_m``, found by the multi-target NLP (the reduced model flies it against ``targets``
    targets spread evenly over the range, each with the learned capture constraints), by robust BO on
    the full model (every evaluation flies it against ``flights`` targets over the range and must
    capture them all) or by both in turn (the NLP's answer seeds the BO); then verified on the full
    model over ``samples`` held-out targets drawn uniformly over the same range."""

    z_range_m: tuple[float, float] = (-5.0, 5.0)
    """Target Z offsets the plan must capture over, m (the paper's noise: ± 5 m)."""
    targets: int = 5
    """Targets of the multi-scenario NLP (K), evenly spaced over ``z_range_m``, ends included."""
    flights: int = 21
    """Targets every robust-BO evaluation flies on the full model, evenly spaced over ``z_range_m``,
    ends included. The capture is chaotic in the target's position (a plan that captures at −1 m can
    miss at −0.98 m), so these are a sample of the plan's capture probability rather than a cover of
    the range: requiring all K to capture passes a plan of probability P with chance P^K. Measured on
    Case 1: 11 gave a plan capturing 90 % of held-out targets, 21 one capturing 96–98 % (RESULTS.md)."""
    samples: int = 50
    """Held-out full-model targets of the verification."""
    seed: int = 0
    """Seed of the held-out targets (the stream every evaluation uses)."""
    min_success_rate: float = 0.95
    """The verification's success rate at or above which the plan is an answer (exit code 0)."""

    def check(self) -> None:
        from ocnet.errors import check_range
        from ocnet.solvers.ipopt import MAX_TARGETS
        from ocnet.solvers.robustness import check_samples

        lo = check_range("--z-range min", self.z_range_m[0], -100.0, 100.0, unit="m")
        check_range("--z-range max", self.z_range_m[1], lo, 100.0, unit="m")
        if not isinstance(self.targets, int) or not 1 <= self.targets <= MAX_TARGETS:
            raise OcnetInputError("--robust-targets", f"{self.targets!r} is out of range; allowed [1, {MAX_TARGETS}]")
        if not isinstance(self.flights, int) or isinstance(self.flights, bool) or not 1 <= self.flights <= 1000:
            raise OcnetInputError("--robust-flights", f"{self.flights!r} is out of range; allowed [1, 1000]")
        check_samples(self.samples)
        check_range("min_success_rate", self.min_success_rate, 0.0, 1.0)

    def offsets_m(self, n: int | None = None) -> np.ndarray:
        """``n`` (default ``targets``) Z offsets evenly spaced over the range, ends included."""
        n = self.targets if n is None else n
        lo, hi = self.z_range_m
        return np.linspace(lo, hi, n) if n > 1 else np.array([0.5 * (lo + hi)])


@dataclass
class PipelineOptions:
    """Settings of :class:`Pipeline`. The BO budget defaults are smaller than plain BO's (the paper's
    80 + 500): the warm start puts the first evaluations where the captures are."""

    bo: BOOptions = field(default_factory=lambda: BOOptions(budget=100, init_points=20))
    seed_points: int = 10
    """Initial-design points around IPOPT's answer, the answer itself included."""
    seed_spread: float = 0.05
    """Standard deviation of the seed cloud in the unit box (0.05: ±5 % of each range)."""
    budget_after_capture: int | None = 20
    """When a point of the seed cloud captures on the full model (IPOPT's answer or one of its
    neighbours: the reduced model places the answer near the captures even where the answer itself
    just misses, as in Case 3), the BO stage refines locally: its initial design is the seed cloud
    alone and it runs this many evaluations after it, at most ``bo.budget`` (``None``: the full design
    and budget regardless)."""
    ipopt: IpoptOptions = field(default_factory=IpoptOptions)

    def check(self) -> None:
        self.bo_stage().check()
        self.ipopt.check()
        if not isinstance(self.seed_points, int) or not 1 <= self.seed_points <= self.bo.init_points:
            raise OcnetInputError("--seed-points", f"{self.seed_points!r} is out of range; allowed "
                                                   f"[1, init points = {self.bo.init_points}]")
        if not 0.0 < self.seed_spread <= 0.5:
            raise OcnetInputError("seed_spread", f"{self.seed_spread!r} is out of range; allowed (0, 0.5]")

    def bo_stage(self) -> BOOptions:
        """The BO stage's options: ``bo`` refining locally after ``budget_after_capture`` evaluations."""
        return replace(self.bo, budget_after_feasible_warm_start=self.budget_after_capture)


def seed_cloud(case: CaseStudy, x: np.ndarray, n: int, spread: float, seed: int,
               fuel_per_mu_kg: float | None = None) -> list[np.ndarray]:
    """``x`` and ``n − 1`` points drawn around it in the unit box (physical values, clipped to the bounds).

    Where the case varies m₀ and ``fuel_per_mu_kg`` (the fuel at ``x``) is given, a seed's m₀ is kept
    above the dry-mass constraint for its own thrust (fuel scaled with F, 2 % to spare): an optimum sits
    on that constraint, and half of a symmetric cloud around it would be infeasible for that reason alone.
    """
    u = case.normalise(x)
    rng = np.random.default_rng([seed, 7919])
    pts = [np.asarray(x, float)]
    names = case.names
    for _ in range(n - 1):
        p = case.denormalise(np.clip(u + rng.normal(0.0, spread, case.dim), 0.0, 1.0))
        if fuel_per_mu_kg is not None and "m0_kg" in names:
            i = names.index("m0_kg")
            f_ratio = p[names.index("thrust_n")] / x[names.index("thrust_n")] if "thrust_n" in names else 1.0
            p[i] = min(case.upper[i], max(p[i], case.dry_mass_kg + 1.02 * fuel_per_mu_kg * f_ratio))
        pts.append(p)
    return pts


def reduced_full_gap(ipopt: IpoptResult, full: dict[str, Any], target_m) -> dict[str, Any]:
    """The reduced model's prediction against the full model's flight of the same decision."""
    target = np.asarray(target_m, float)
    gap: dict[str, Any] = {
        "burn_time_s": {"reduced": ipopt.burn_time_s, "full": full["burn_time_s"],
                        "difference": full["burn_time_s"] - ipopt.burn_time_s},
        "fuel_per_mu_kg": {"reduced": ipopt.fuel_per_mu_kg, "full": full["fuel_per_mu_kg"],
                           "relative": (full["fuel_per_mu_kg"] - ipopt.fuel_per_mu_kg) / ipopt.fuel_per_mu_kg},
    }
    if full.get("com_offset_at_closing_m") is not None:
        com_r = np.asarray(ipopt.com_at_closing_m) - target
        com_f = np.asarray(full["com_offset_at_closing_m"])
        mu_r = np.asarray(ipopt.mu_at_closing_m) - target
        mu_f = np.asarray(full["mu_offset_at_closing_m"])
        gap["com_miss_at_closing_m"] = float(np.linalg.norm(com_f - com_r))
        gap["com_offset_at_closing_m"] = {"reduced": com_r.tolist(), "full": com_f.tolist()}
        gap["mu_position_error_at_closing_m"] = {"mean": float(np.linalg.norm(mu_f - mu_r, axis=1).mean()),
                                                 "max": float(np.linalg.norm(mu_f - mu_r, axis=1).max())}
    gap["closing_triggered_in_full_model"] = bool(full["closing_triggered"])
    return gap


@dataclass
class PipelineResult:
    case: int
    ipopt: IpoptResult
    ipopt_full: dict[str, Any] | None
    """IPOPT's answer flown on the full model (the outcome's dict), if IPOPT succeeded."""
    gap: dict[str, Any] | None
    bo: BOResult
    warm_started: bool
    wall_time_s: float
    out_dir: Path

    def to_dict(self) -> dict[str, Any]:
        out = self.bo.to_dict()
        out["method"] = "pipeline"
        ip = self.ipopt.to_dict()
        ip["full_model"] = self.ipopt_full
        ip["gap"] = self.gap
        out["ipopt"] = ip
        out["warm_started"] = self.warm_started
        out["bo_wall_time_s"] = out.pop("wall_time_s")
        out["wall_time_s"] = self.wall_time_s
        out["run_dir"] = str(self.out_dir)
        out["bo_run_dir"] = str(self.bo.out_dir)
        return out


class Pipeline:
    """IPOPT → warm-started BO → verification for one case study (see the module docstring).

    Examples
    --------
    >>> from ocnet.problems.cases import case_study
    >>> from ocnet.solvers.pipeline import Pipeline
    >>> result = Pipeline(case_study(3)).run("runs/case3")  # doctest: +SKIP
    >>> result.bo.verified.success  # doctest: +SKIP
    True
    """

    def __init__(self, case: CaseStudy, options: PipelineOptions | None = None):
        self.case = case
        self.options = options or PipelineOptions()
        self.options.check()

    def settings(self, method: str = "pipeline") -> dict[str, Any]:
        """What defines a run of ``method`` (a resumed run must match it)."""
        o = self.options
        out: dict[str, Any] = {"case": self.case.describe(), "ipopt": o.ipopt.settings(),
                               "scenario": self.case.scenario.to_dict()}
        if method == "pipeline":
            out.update(seed_points=o.seed_points, seed_spread=o.seed_spread, bo=o.bo.settings(),
                       budget_after_capture=o.budget_after_capture)
        return out

    def solve_reduced(self) -> IpoptResult:
        return ReducedProblem(self.case, self.options.ipopt).solve()

    def _open(self, out_dir: str | Path, method: str, resume: bool) -> RunDir:
        o = self.options
        return RunDir.open(out_dir, COMMANDS[method], self.settings(method), resume=resume, seed=o.bo.seed,
                           details={"budget": o.bo.budget, "workers": o.bo.workers}, scenario=self.case.scenario)

    def _ipopt(self, run: RunDir) -> IpoptResult:
        """IPOPT's answer: reread from ``ipopt.json`` on resume, else solved and written at once."""
        if run.exists("ipopt.json"):
            return _ipopt_from_dict(self.case, run.read_json("ipopt.json"))
        ipopt = self.solve_reduced()
        run.write_json("ipopt.json", ipopt.to_dict())
        return ipopt

    def run(self, out_dir: str | Path, *, resume: bool = False,
            progress: Callable[[int, int, float | None], None] | None = None,
            on_ipopt: Callable[[IpoptResult], None] | None = None) -> PipelineResult:
        case, o = self.case, self.options
        t0 = time.perf_counter()
        run = self._open(out_dir, "pipeline", resume)
        ipopt = self._ipopt(run)
        if on_ipopt is not None:
            on_ipopt(ipopt)
        warm, full, gap = [], None, None
        bo_options = o.bo_stage()
        if ipopt.success:
            full = self._ipopt_flight(run, ipopt)
            gap = reduced_full_gap(ipopt, full, case.scenario.target.centre_m)
            x = np.array([ipopt.x[n] for n in case.names])
            warm = seed_cloud(case, x, o.seed_points, o.seed_spread, o.bo.seed, ipopt.fuel_per_mu_kg)
        bo = BayesianOptimisation(case, bo_options, warm_start=warm)
        bo_run = run.child("bo", "solve --method pipeline (bo stage)", bo.settings(), seed=o.bo.seed,
                           details={"budget": bo_options.budget, "workers": bo_options.workers})
        result = bo.run(bo_run, progress=progress)
        out = PipelineResult(case.number, ipopt, full, gap, result, bool(warm), time.perf_counter() - t0, run.path)
        run.write_json("result.json", out.to_dict())
        return out

    def _ipopt_flight(self, run: RunDir, ipopt: IpoptResult) -> dict[str, Any]:
        """IPOPT's answer flown on the full model: reread from ``ipopt_full.json`` on resume, else flown
        and written at once (the BO stage flies it again as its first evaluation: the same mission)."""
        if run.exists("ipopt_full.json"):
            return run.read_json("ipopt_full.json")
        from ocnet.sim.mission import simulate

        full = simulate(self.case.scenario, ipopt.actions).to_dict()
        run.write_json("ipopt_full.json", full)
        return full

    def run_ipopt(self, out_dir: str | Path, *, resume: bool = False,
                  on_ipopt: Callable[[IpoptResult], None] | None = None) -> dict[str, Any]:
        """``ocnet solve --method ipopt``: IPOPT's answer and its full-model flight (``result.json``)."""
        case = self.case
        run = self._open(out_dir, "ipopt", resume)
        ip = self._ipopt(run)
        if on_ipopt is not None:
            on_ipopt(ip)
        d = ip.to_dict()
        out = {"case": case.number, "method": "ipopt", "actions": d["actions"], "fuel_per_mu_kg": None,
               "verified": None, "answer": "none", "ipopt": d, "run_dir": str(run.path)}
        if ip.success:
            full = d["full_model"] = self._ipopt_flight(run, ip)
            d["gap"] = reduced_full_gap(ip, full, case.scenario.target.centre_m)
            out.update(fuel_per_mu_kg=full["fuel_per_mu_kg"], verified=full,
                       answer="verified" if full["success"] and not full["diverged"] else "unverified")
        run.write_json("result.json", out)
        return out


def run_robust(case: CaseStudy, options: PipelineOptions, robust: RobustOptions, out_dir: str | Path, *,
               method: str = "ipopt", resume: bool = False, progress: Callable[[int, int], None] | None = None,
               bo_progress: Callable[[int, int, float | None], None] | None = None,
               on_ipopt: Callable[[IpoptResult], None] | None = None) -> dict[str, Any]:
    """``ocnet solve --robust``: one plan for the Z range, by ``method`` — ``ipopt``: the multi-target
    NLP's answer with the learned capture constraints (``ipopt.json``); ``bo``: robust BO on the full
    model (``bo/``, resumable; cold start); ``pipeline``: the NLP's answer and a seed cloud around it
    as the robust BO's first points — then the plan's full-model verification over held-out targets
    (``campaign/``, resumable) and ``result.json``."""
    from ocnet.problems.targets import TargetDistribution
    from ocnet.solvers.robustness import robustness_campaign

    if method not in METHODS:
        raise OcnetInputError("--method", f"{method!r} is not allowed; allowed {', '.join(METHODS)}")
    robust.check()
    nlp = method in ("ipopt", "pipeline")
    settings: dict[str, Any] = {"case": case.describe(), "robust": asdict(robust), "scenario": case.scenario.to_dict()}
    if nlp:
        options = replace(options, ipopt=replace(options.ipopt, capture_constraints="learned"))
        options.ipopt.check()
        settings["ipopt"] = options.ipopt.settings()
    if method != "ipopt":
        options.bo.check()
        settings.update(bo=options.bo.settings(), seed_points=options.seed_points, seed_spread=options.seed_spread)
    command = COMMANDS["robust" if method == "ipopt" else f"robust-{method}"]
    run = RunDir.open(out_dir, command, settings, resume=resume, seed=robust.seed, scenario=case.scenario,
                      details={"budget": options.bo.budget, "workers": options.bo.workers})
    out: dict[str, Any] = {"case": case.number, "method": method, "robust": asdict(robust), "actions": None,
                           "fuel_per_mu_kg": None, "verified": None, "answer": "none", "ipopt": None,
                           "run_dir": str(run.path)}
    ip = None
    if nlp:
        centre = np.asarray(case.scenario.target.centre_m, float)
        if run.exists("ipopt.json"):
            ip = _ipopt_from_dict(case, run.read_json("ipopt.json"))
        else:
            targets = [centre + [0.0, 0.0, dz] for dz in robust.offsets_m()]
            ip = ReducedProblem(case, options.ipopt, n_targets=len(targets)).solve(targets)
            run.write_json("ipopt.json", ip.to_dict())
        if on_ipopt is not None:
            on_ipopt(ip)
        out["ipopt"] = ip.to_dict()
    actions, shown = (ip.actions, out["ipopt"]["actions"]) if method == "ipopt" and ip.success else (None, None)
    if method != "ipopt":
        z0 = case.scenario.target.z_offset_m
        flights = [case.scenario.with_changes(target={"z_offset_m": float(z0 + dz)})
                   for dz in robust.offsets_m(robust.flights)]
        warm = []
        if ip is not None and ip.success:
            warm = seed_cloud(case, np.array([ip.x[n] for n in case.names]), options.seed_points,
                              options.seed_spread, options.bo.seed, ip.fuel_per_mu_kg)
        bo = BayesianOptimisation(case, options.bo, warm_start=warm, targets=flights)
        bo_run = run.child("bo", f"{command} (bo stage)", bo.settings(), seed=options.bo.seed,
                           details={"budget": options.bo.budget, "workers": options.bo.workers})
        res = bo.run(bo_run, progress=bo_progress)
        out["bo"] = res.to_dict()
        if res.answer == "verified":
            actions, shown = res.best_actions, out["bo"]["actions"]
    if actions is not None:
        out["actions"] = shown
        dist = TargetDistribution(ranges={"z_position_m": tuple(robust.z_range_m)})
        camp = robustness_campaign(actions, samples=robust.samples, seed=robust.seed, scenario=case.scenario,
                                   distribution=dist, out_dir=run.path / "campaign",
                                   resume=run.resumed and (run.path / "campaign" / "manifest.json").exists(),
                                   workers=options.bo.workers, progress=progress)
        summ = camp.summary
        out.update(fuel_per_mu_kg=summ["mean_fuel_per_mu_kg"], verified=summ,
                   answer="verified" if summ["success_rate"] >= robust.min_success_rate else "unverified")
    elif nlp and not ip.success:
        out["actions"] = out["ipopt"]["actions"]
    run.write_json("result.json", out)
    return out


def default_robust_options() -> PipelineOptions:
    """A robust BO's documented budget: 20 + 60 evaluations of ``flights`` missions each."""
    return PipelineOptions(bo=BOOptions(budget=60, init_points=20))


def default_options(method: str) -> PipelineOptions:
    """The documented defaults of each method: the pipeline's BO is 20 + 100 missions (the warm start
    puts the first evaluations where the captures are), plain BO the paper's 80 + 500."""
    if method not in METHODS:
        raise OcnetInputError("--method", f"{method!r} is not allowed; allowed {', '.join(METHODS)}")
    return PipelineOptions(bo=BOOptions.paper()) if method == "bo" else PipelineOptions()


def solve(case: CaseStudy, method: str, options: PipelineOptions, out_dir: str | Path, *, resume: bool = False,
          progress: Callable[[int, int, float | None], None] | None = None,
          on_ipopt: Callable[[IpoptResult], None] | None = None) -> dict[str, Any]:
    """Solve ``case`` by ``method`` into ``out_dir``; returns what ``result.json`` holds."""
    if method == "ipopt":
        options.ipopt.check()
        return Pipeline(case, options).run_ipopt(out_dir, resume=resume, on_ipopt=on_ipopt)
    if method == "bo":
        options.bo.check()
        return BayesianOptimisation(case, options.bo).run(out_dir, resume=resume, progress=progress).to_dict()
    if method == "pipeline":
        return Pipeline(case, options).run(out_dir, resume=resume, progress=progress, on_ipopt=on_ipopt).to_dict()
    raise OcnetInputError("--method", f"{method!r} is not allowed; allowed {', '.join(METHODS)}")


def _ipopt_from_dict(case: CaseStudy, d: dict[str, Any]) -> IpoptResult:
    x = d.get("x")
    actions = case.to_actions([x[n] for n in case.names]) if x else None
    return IpoptResult(case.number, d["status"], bool(d["success"]), int(d["iterations"]), float(d["build_time_s"]),
                       float(d["solve_time_s"]), x, actions, d.get("fuel_per_mu_kg"), d.get("burn_time_s"),
                       d.get("com_at_closing_m"), d.get("mu_at_closing_m"), d.get("constraint_violation"),
                       d.get("starts", []), d.get("closing_speed_m_s"), bool(d.get("acceptable", False)),
                       d.get("per_target"))
