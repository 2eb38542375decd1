"""The expert for distillation: for each sampled target, a decision from the reduced model flown on
the full model so its real reward is known (model §4).

Two sources, tried in this order:

* **aimed anchors** (:attr:`ExpertOptions.anchors`, e.g. ``("robust", "known_good")``; none by default,
  as the shipped policy was made): a shipped fixed plan that captures at the nominal target, aimed at
  this target by the reduced model (:mod:`ocnet.solvers.aim`: the least change that puts the net's
  centre of mass where the plan puts it at the nominal target). Over the whole observation table,
  where the target sits metres sideways, IPOPT's stand-ins are infeasible for most targets, while the
  two anchors, the second flown where the first misses, capture 83 % of Case 1's training targets
  (RESULTS.md; a choice made on the full model: aimed, one plan alone captures fewer held-out
  targets than un-aimed);
* **IPOPT's answer** under each of :attr:`ExpertOptions.variants` (below).

Per scenario the IPOPT source solves the case on the reduced model with the target where the scenario puts
it (the target is a parameter of the NLP: no rebuild), flies the answer on the full model and scores
it with the paper's reward. **Refined where that pays**: the reduced model's stand-ins for CQI and N_L
are a guess, and the capture phase is chaotic, so when the first answer does not capture the expert
tries the next stand-in variant (wider mouth, MUs carried deeper, ...) and keeps the first that
captures, or the best reward if none does. Runs that capture the first time cost one IPOPT solve and
one mission.

The dataset is computed on a process pool (one IPOPT problem per variant and process, built once)
and appended to a JSONL file record by record, so a killed run resumes and a finished one is a cache:
the same scenarios are never solved twice.
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass, field
from typing import Any, Callable, Iterable

import numpy as np

from ocnet.errors import OcnetInputError
from ocnet.metrics import mission_reward
from ocnet.problems.cases import case_study
from ocnet.problems.targets import observe, params_key, scenario_for
from ocnet.records import dataclass_schema
from ocnet.runs import RunDir
from ocnet.solvers.rl.env import action_of, as_flown

EXPERT_LOG = "expert.jsonl"

DEFAULT_VARIANTS: tuple[dict[str, float], ...] = (
    {"speed_margin_m_s": 0.25},
    {"speed_margin_m_s": 0.5},
    {"max_closing_speed_m_s": 10.5},
    {},
)
"""IPOPT settings tried in turn: ``IpoptOptions`` fields, or ``speed_margin_m_s``, which first solves
for the slowest arrival the stand-ins allow at this target (``objective="closing_speed"``) and then
minimises fuel with the closing speed capped at that minimum plus the margin. The capture phase
punishes fast arrivals: along Z (targets −55 … −45 m) the fuel-minimal answer with ocnet's default
stand-ins captured 11 of 21 targets, with the speed capped at 11.0 m/s 14, at 10.5 m/s 19, and at the
slowest arrival + 0.25 m/s 11 of 11 (+ 0.1 m/s: 9 of 11, too tight for the reduced model's error), for
~9 % more fuel (0.0588 against 0.054 kg). The paper's reward pays 10 for a capture and ~0.01 for that
fuel, so the expert takes robustness first; the later variants are the fallbacks."""


ANCHORS = ("robust", "known_good")
"""The shipped fixed plans an expert may aim (:func:`anchor_actions`)."""


def anchor_actions(name: str):
    """A shipped fixed plan by name: ``robust`` (the robust Case 1 plan) or ``known_good``."""
    import ocnet.problems as shipped

    loaders = {"robust": shipped.robust_case1_actions, "known_good": shipped.known_good_actions}
    if name not in loaders:
        raise OcnetInputError("--expert-anchors", f"{name!r} is not a shipped plan; allowed {', '.join(ANCHORS)}")
    return loaders[name]()


@dataclass
class ExpertOptions:
    case: int = 1
    variants: tuple[dict[str, float], ...] = DEFAULT_VARIANTS
    """IPOPT settings tried in turn after the anchors (empty: no IPOPT)."""
    refine: bool = True
    """Try the next source when a decision does not capture on the full model."""
    anchors: tuple[str, ...] = ()
    """Shipped plans aimed at each target by the reduced model and flown first (:data:`ANCHORS`)."""
    workers: int | None = None

    def check(self) -> None:
        case_study(self.case)
        for name in self.anchors:
            anchor_actions(name)
        if not self.anchors and not self.variants:
            raise OcnetInputError("--expert-anchors", "the expert needs an anchor or an IPOPT variant")


@dataclass
class ExpertRecord:
    key: str
    params: dict[str, float]
    observation: list[float]
    action: list[float] | None
    """The normalised action (None if IPOPT failed for every variant)."""
    actions: dict[str, Any] | None
    variant: int | None
    ipopt_status: list[str]
    predicted_fuel_per_mu_kg: float | None
    success: bool
    reward: float | None
    fuel_per_mu_kg: float | None
    cqi_settled: float | None
    locked_pairs: int | None
    tries: int = 1
    extra: dict[str, Any] = field(default_factory=dict)


EXPERT_RECORD = dataclass_schema(ExpertRecord)
"""A record of an expert log: an :class:`ExpertRecord` as :func:`dataclasses.asdict` writes it."""

_PROBLEMS: dict[tuple, Any] = {}
_AIMERS: dict[int, Any] = {}


def _aimer(case_no: int):
    from ocnet.solvers.aim import Aimer

    if case_no not in _AIMERS:
        _AIMERS[case_no] = Aimer(case_study(case_no))
    return _AIMERS[case_no]


def _problem(case_no: int, variant: dict[str, float]):
    from ocnet.solvers.ipopt import IpoptOptions, ReducedProblem

    key = (case_no, json.dumps(variant, sort_keys=True))
    if key not in _PROBLEMS:
        # the variants are settings of the geometric stand-ins, which this expert was built and shipped on
        _PROBLEMS[key] = ReducedProblem(case_study(case_no), IpoptOptions(capture_constraints="stand-ins", **variant))
    return _PROBLEMS[key]


def solve_variant(case_no: int, variant: dict[str, float], target_m):
    """IPOPT's answer for one target under one variant (see :data:`DEFAULT_VARIANTS`)."""
    variant = dict(variant)
    margin = variant.pop("speed_margin_m_s", None)
    if margin is None:
        return _problem(case_no, variant).solve(target_m=target_m)
    slowest = _problem(case_no, dict(variant, objective="closing_speed")).solve(target_m=target_m)
    if not slowest.success:
        return slowest
    return _problem(case_no, variant).solve(target_m=target_m,
                                            max_closing_speed_m_s=slowest.closing_speed_m_s + margin)


def solve_one(params: dict[str, float], options: ExpertOptions) -> ExpertRecord:
    """The expert's answer for one target (see the module docstring)."""
    from ocnet.sim.cache import default_cache_dir, process_cache
    from ocnet.sim.mission import simulate

    case = case_study(options.case)
    scenario = scenario_for(case.scenario, params)
    cache = process_cache(default_cache_dir())
    statuses: list[str] = []
    best: tuple | None = None  # (reward, variant index or None, actions, predicted fuel, outcome, extra)
    tries = 0

    def fly(actions, variant: int | None, predicted: float | None, extra: dict[str, Any]) -> bool:
        """Fly one candidate and keep it if it scores best so far; True when the search may stop."""
        nonlocal best, tries
        tries += 1
        actions = as_flown(case, actions)  # the recorded action's own mission, not a float32 rounding away
        outcome = simulate(scenario, actions, deployment_cache=cache)
        reward = mission_reward(outcome, actions, scenario)
        if best is None or reward > best[0]:
            best = (reward, variant, actions, predicted, outcome, extra)
        return bool(outcome.success) or not options.refine

    stop = False
    for name in options.anchors:
        shot = _aimer(options.case).aim(anchor_actions(name), scenario.target.centre_m)
        statuses.append(f"aimed {name}")
        stop = fly(shot.actions, None, None, {"anchor": name, "aim_residual_m": shot.residual_m})
        if stop:
            break
    for k, variant in enumerate(() if stop else options.variants):
        res = solve_variant(options.case, variant, scenario.target.centre_m)
        statuses.append(res.status)
        if res.success and fly(res.actions, k, res.fuel_per_mu_kg, {}):
            break
    obs = observe(params).tolist()
    if best is None:
        return ExpertRecord(params_key(params), dict(params), obs, None, None, None, statuses, None, False, None,
                            None, None, None, tries)
    reward, k, actions, predicted, outcome, extra = best
    return ExpertRecord(params_key(params), dict(params), obs, action_of(case, actions).tolist(),
                        actions.to_dict(), k, statuses, predicted, bool(outcome.success), reward,
                        outcome.fuel_per_mu_kg, outcome.cqi_settled if np.isfinite(outcome.cqi_settled) else None,
                        outcome.locked_pairs, tries, extra)


def _work(args):
    params, options = args
    return solve_one(params, options)


def expert_dataset(params: Iterable[dict[str, float]], run: RunDir, options: ExpertOptions | None = None,
                   progress: Callable[[int, int], None] | None = None, log: str = EXPERT_LOG) -> list[ExpertRecord]:
    """Expert records for ``params``, read from the run's log ``log`` where already there, the rest
    computed in parallel and appended as each finishes."""
    import multiprocessing as mp

    options = options or ExpertOptions()
    options.check()
    params = list(params)
    done = {r["key"]: r for r in run.records(log, EXPERT_RECORD)}

    todo = [p for p in params if params_key(p) not in done]
    workers = options.workers or os.cpu_count() or 1
    if progress is not None:
        progress(len(params) - len(todo), len(params))
    if todo:
        from ocnet.sim.batch import die_with_parent
        from ocnet.sim.mission import ensure_compiled

        ensure_compiled()  # compile before forking so the workers share it
        ctx = mp.get_context("fork")
        with ctx.Pool(workers, initializer=die_with_parent, initargs=(os.getpid(),)) as pool:
            for rec in pool.imap_unordered(_work, [(p, options) for p in todo]):
                d = asdict(rec)
                run.append(log, d)
                done[rec.key] = d
                if progress is not None:
                    progress(sum(1 for p in params if params_key(p) in done), len(params))
    return [ExpertRecord(**done[params_key(p)]) for p in params]
