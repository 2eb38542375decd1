"""Case 4's settings chosen on the full model, in closed loop — the second stage of ``ocnet solve --case 4``.

The multiple-shooting NLP (:mod:`ocnet.solvers.shooting`) answers for given settings; the settings it
cannot judge — how fast the net may arrive, how far the MUs must spread beyond the target's silhouette
and how far they may still be short of its centre plane at closing, how much thrust the controller keeps
in hand, how many intervals — decide whether the closed loop
captures. They are chosen by Bayesian optimisation (scikit-optimize's ``Optimizer``, a Gaussian process
with expected improvement) over :data:`SETTINGS`. One evaluation is one IPOPT solve at those settings
plus the LQR (default sensing) flying its plan against ``targets`` training targets drawn over the
paper's whole table (the training stream: never the held-out targets the answer is verified on). Its
score is ``misses / K + FUEL_WEIGHT · fuel / 0.05 kg``: a miss of ten targets outweighs 0.05 kg of fuel,
so captures come first and fuel decides between equals. A failed solve scores worse than any flight.

Every finished evaluation is appended to ``search.jsonl`` in the run directory; a resumed run replays
the log through the optimiser (each logged point must be the one the optimiser asks again, else the log
is refused) and goes on, so a killed run resumes to the uninterrupted answer.

Examples
--------
>>> from ocnet.solvers.plan_search import SETTINGS
>>> sorted(SETTINGS)
['headroom', 'intervals', 'min_arrival_speed_m_s', 'mu_depth_m', 'spread_margin_m']
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ocnet.errors import OcnetInputError
from ocnet.problems.cases import plan_case
from ocnet.problems.targets import NAMES, TRAIN, TargetDistribution, scenario_for
from ocnet.runs import RunDir
from ocnet.scenario import Scenario

SETTINGS: dict[str, tuple] = {
    "intervals": ("int", 2, 6),
    "headroom": ("real", 0.1, 0.4),
    "min_arrival_speed_m_s": ("real", 3.0, 6.0),
    "spread_margin_m": ("real", 0.5, 4.0),
    "mu_depth_m": ("real", -6.0, 0.0),
}
"""The settings searched: kind, low, high."""
FUEL_WEIGHT = 0.1
FAILED_SCORE = 2.0
"""The score of a settings point whose NLP has no answer (every flight scores at most 1 + fuel)."""
LOG = "search.jsonl"


@dataclass(frozen=True)
class SearchOptions:
    """Settings of the closed-loop search."""

    budget: int = 12
    """Evaluations in all, 1 … 500."""
    initial_points: int = 5
    """Of them, the first drawn at random (the rest by expected improvement), 1 … budget."""
    targets: int = 10
    """Training targets each evaluation flies, 1 … 200."""
    seed: int = 0
    """Seed of the optimiser and of the training targets."""
    controller: str = "lqr"
    """The controller that flies each plan: ``lqr`` or ``pid``."""

    def check(self) -> "SearchOptions":
        flags = {"budget": "--budget", "initial_points": "--init-points", "targets": "--targets", "seed": "--seed"}
        for name, lo, hi in (("budget", 1, 500), ("initial_points", 1, 500), ("targets", 1, 200), ("seed", 0, 2**31)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
                raise OcnetInputError(flags[name], f"{v!r} is out of range; allowed integers [{lo}, {hi}]")
        if self.initial_points > self.budget:
            raise OcnetInputError("--init-points", f"{self.initial_points} is more than the budget {self.budget}")
        if self.controller not in ("lqr", "pid"):
            raise OcnetInputError("--controller", f"{self.controller!r} is not allowed; allowed lqr, pid")
        return self


def _space():
    from skopt.space import Integer, Real

    return [Integer(lo, hi, name=n) if kind == "int" else Real(lo, hi, name=n) for n, (kind, lo, hi) in SETTINGS.items()]


def _settings(x) -> dict[str, Any]:
    out = {}
    for (name, (kind, _, _)), v in zip(SETTINGS.items(), x):
        out[name] = int(v) if kind == "int" else float(v)
    return out


def fly_plan(plan, scenario: Scenario, targets: list[dict[str, float]], seed: int, controller: str = "lqr",
             workers: int | None = None) -> list[dict[str, Any]]:
    """``plan`` flown by ``controller`` (default sensing) against each target: its outcome in brief."""
    from ocnet.sensing import NoisySensor
    from ocnet.sim.batch import iter_simulate
    from ocnet.solvers.control import design_controller

    ctrl = design_controller(controller, scenario, plan)
    jobs = [(scenario_for(scenario, t), plan, ctrl, NoisySensor(seed=[seed, 0, i])) for i, t in enumerate(targets)]
    out: list[dict[str, Any] | None] = [None] * len(jobs)
    for i, o in iter_simulate(jobs, workers=workers):
        if isinstance(o, Exception):
            out[i] = {"success": False, "failure": str(o), "fuel_per_mu_kg": math.nan}
        else:
            out[i] = {"success": bool(o.success), "fuel_per_mu_kg": float(o.fuel_per_mu_kg),
                      "cqi_settled": float(o.cqi_settled), "locked_pairs": int(o.locked_pairs),
                      "final_mu_mass_kg": float(o.final_mu_mass_kg), "diverged": bool(o.diverged)}
    return out  # type: ignore[return-value]


class PlanSearch:
    """Stage 2 of Case 4: the settings of the NLP chosen by the closed loop on the full model."""

    def __init__(self, scenario: Scenario, options: SearchOptions | None = None, shooting=None,
                 workers: int | None = None):
        self.scenario = scenario
        self.options = (options or SearchOptions()).check()
        self.shooting = shooting
        self.workers = workers
        self.targets = TargetDistribution(vary=NAMES).sample(self.options.targets, self.options.seed, TRAIN, scenario)
        self._problems: dict[int, Any] = {}

    def settings(self) -> dict[str, Any]:
        from ocnet.solvers.shooting import ShootingOptions

        search = {k: v for k, v in asdict(self.options).items() if k != "budget"}  # the budget may grow on resume
        return {"search": search, "space": {k: list(v) for k, v in SETTINGS.items()},
                "shooting": asdict(self.shooting or ShootingOptions()), "scenario": self.scenario.to_dict()}

    def solve_at(self, settings: dict[str, Any]):
        """The NLP's answer at ``settings`` (one problem built per interval count and reused)."""
        from ocnet.solvers.shooting import PlanProblem

        case = plan_case(self.scenario, **settings)
        n = case.intervals
        if n not in self._problems:
            self._problems[n] = PlanProblem(case, self.shooting)
        return self._problems[n].with_case(case).solve()

    def evaluate(self, index: int, settings: dict[str, Any]) -> dict[str, Any]:
        """One evaluation: the solve at ``settings``, then the closed loop against the training targets."""
        t0 = time.perf_counter()
        result = self.solve_at(settings)
        rec: dict[str, Any] = {"index": index, "settings": settings, "ipopt": {
            k: v for k, v in result.to_dict().items() if k not in ("warm_start", "settings")}}
        if not result.success:
            rec.update(captures=0, flown=0, mean_fuel_per_mu_kg=None, score=FAILED_SCORE)
        else:
            flights = fly_plan(result.plan, self.scenario, self.targets, self.options.seed, self.options.controller,
                               self.workers)
            captures = sum(f["success"] for f in flights)
            fuel = float(np.nanmean([f["fuel_per_mu_kg"] for f in flights]))
            k = len(flights)
            rec.update(captures=captures, flown=k, mean_fuel_per_mu_kg=fuel, flights=flights,
                       score=(k - captures) / k + FUEL_WEIGHT * fuel / 0.05)
        rec["wall_s"] = time.perf_counter() - t0
        return rec

    def open(self, out_dir: str | Path, resume: bool = False, extra: dict[str, Any] | None = None) -> RunDir:
        return RunDir.open(out_dir, "solve", {"case": 4, **self.settings(), **(extra or {})}, resume=resume,
                           seed=self.options.seed, details={"workers": self.workers, "budget": self.options.budget},
                           scenario=self.scenario)

    def run(self, run: RunDir, progress: Callable[[int, int, dict[str, Any]], None] | None = None) -> dict[str, Any]:
        """Search, appending every evaluation to ``search.jsonl`` of ``run``; return the best evaluation."""
        from skopt import Optimizer

        o = self.options
        logged = run.records(LOG) if run.exists(LOG) else []
        opt = Optimizer(_space(), base_estimator="GP", acq_func="EI", n_initial_points=o.initial_points,
                        random_state=o.seed)
        records = []
        t0 = time.perf_counter()
        for i in range(o.budget):
            x = opt.ask()
            settings = _settings(x)
            if i < len(logged):
                rec = logged[i]
                if rec.get("index") != i or not _same(rec.get("settings"), settings):
                    raise OcnetInputError("--resume", f"{run.file(LOG)} entry {i} is not the point the search asks "
                                                      f"again ({settings}); it is another search's log")
            else:
                rec = self.evaluate(i, settings)
                run.append(LOG, rec)
            records.append(rec)
            opt.tell(x, float(rec["score"]))
            if progress is not None:
                progress(i + 1, o.budget, rec)
        best = min(records, key=lambda r: (r["score"], r["index"]))
        return {"best": best, "evaluations": len(records), "wall_time_s": time.perf_counter() - t0,
                "history": [{k: r[k] for k in ("index", "settings", "captures", "flown", "mean_fuel_per_mu_kg", "score")}
                            for r in records]}


def _same(a: Any, b: dict[str, Any]) -> bool:
    if not isinstance(a, dict) or set(a) != set(b):
        return False
    return all(abs(float(a[k]) - float(b[k])) <= 1e-12 * max(1.0, abs(float(b[k]))) for k in b)


VERIFY_THRESHOLD = 0.95
"""The share of held-out targets the chosen plan must capture in closed loop to be an answer."""


def solve_case4(scenario: Scenario, out_dir: str | Path, *, search: SearchOptions | None = None, shooting=None,
                samples: int = 50, resume: bool = False, workers: int | None = None,
                on_stage1: Callable[[dict[str, Any]], None] | None = None,
                progress: Callable[[str, int, int], None] | None = None) -> dict[str, Any]:
    """Case 4 end to end: the NLP at its default settings (stage 1), the closed-loop search of its settings
    on the full model (stage 2), then the chosen plan flown by the controller over ``samples`` held-out
    targets of the whole table (the search's seed, the held-out stream). Writes ``plan.toml`` (the plan
    and its record) and ``summary.json`` into the run directory; resumable at every stage."""
    from ocnet.problems.targets import TargetDistribution
    from ocnet.runs import git_commit
    from ocnet.solvers.closed_loop import closed_loop_campaign
    from ocnet.solvers.robustness import check_samples

    check_samples(samples)
    finder = PlanSearch(scenario, search, shooting, workers)
    o = finder.options
    run = finder.open(out_dir, resume, {"samples": samples})
    t0 = time.perf_counter()
    # ---- stage 1: the NLP at the case's defaults, flown by the controller against the nominal target
    if run.exists("stage1.json"):
        stage1 = run.read_json("stage1.json")
    else:
        defaults = plan_case(scenario).settings()
        result = finder.solve_at({k: defaults[k] for k in SETTINGS})
        stage1 = {"settings": {k: defaults[k] for k in SETTINGS},
                  "ipopt": {k: v for k, v in result.to_dict().items() if k != "settings"}}
        if result.success:
            stage1["nominal_target"] = fly_plan(result.plan, scenario, [_nominal(scenario)], o.seed, o.controller, 1)[0]
        run.write_json("stage1.json", stage1)
    if on_stage1 is not None:
        on_stage1(stage1)
    # ---- stage 2: the settings, chosen in closed loop on training targets
    found = finder.run(run, None if progress is None else (lambda d, n, r: progress("search", d, n)))
    best = found["best"]
    out: dict[str, Any] = {"case": 4, "stage1": stage1, "search": found, "run_dir": str(run.path)}
    if best["ipopt"]["plan"] is None:
        out.update(answer="none", plan=None, verified=None, wall_time_s=time.perf_counter() - t0)
        run.write_json("summary.json", out)
        return out
    from ocnet.actions import ThrustPlan

    plan = ThrustPlan.from_dict(best["ipopt"]["plan"])
    # ---- verification on held-out targets
    res = closed_loop_campaign(plan, [o.controller], samples=samples, seed=o.seed, scenario=scenario,
                               distribution=TargetDistribution(vary=NAMES), sensing=scenario.sensing,
                               out_dir=run.path / "verify", resume=(run.path / "verify" / "manifest.json").exists(),
                               workers=workers,
                               progress=None if progress is None else (lambda d, n: progress("verify", d, n)))
    c = res["controllers"][o.controller]
    ok = c["successes"] >= VERIFY_THRESHOLD * samples
    record = {"command": f"ocnet solve --case 4 --budget {o.budget} --init-points {o.initial_points} --targets "
                         f"{o.targets} --samples {samples} --seed {o.seed}", "commit": git_commit(),
              "settings": best["settings"], "search_score": best["score"],
              "training": {"captures": best["captures"], "targets": best["flown"],
                           "mean_fuel_per_mu_kg": best["mean_fuel_per_mu_kg"]},
              "held_out": {"captures": c["successes"], "samples": samples, "seed": o.seed,
                           "mean_fuel_per_mu_kg": c["mean_fuel_per_mu_kg"]}}
    import tomli_w

    head = ("# Case 4's plan: each MU's thrust over N equal intervals of the burn, then a coast, chosen for the closed\n"
            "# loop (ocnet solve --case 4); fly it with --plan FILE --controller lqr.\n")
    (run.file("plan.toml")).write_text(head + tomli_w.dumps({"plan": plan.to_dict(), "record": _toml_safe(record)}),
                                       encoding="utf-8")
    out.update(answer="verified" if ok else "unverified", plan=plan.to_dict(), verified={
        "controller": o.controller, "samples": samples, "successes": c["successes"],
        "success_rate": c["successes"] / samples, "mean_fuel_per_mu_kg": c["mean_fuel_per_mu_kg"],
        "threshold": VERIFY_THRESHOLD}, record=record, wall_time_s=time.perf_counter() - t0)
    run.write_json("summary.json", out)
    return out


def _nominal(scenario: Scenario) -> dict[str, float]:
    from ocnet.problems.targets import nominal_params

    return nominal_params(scenario)


def _toml_safe(v: Any) -> Any:
    """``v`` without ``None`` (TOML has no null)."""
    if isinstance(v, dict):
        return {k: _toml_safe(x) for k, x in v.items() if x is not None}
    if isinstance(v, list):
        return [_toml_safe(x) for x in v]
    return v
