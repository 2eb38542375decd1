"""Robustness campaigns: one fixed decision flown against many targets (the paper's 50-scenario test,
model §4), written to disk as each mission finishes and resumable after a kill.

The targets come from :class:`~ocnet.problems.targets.TargetDistribution` on the held-out seed stream
(by default the Z position varies over the nominal ± 5 m, the paper's noise), so a campaign with seed
S flies exactly the targets that ``ocnet evaluate --seed S`` gives a policy. A run directory
(:class:`~ocnet.runs.RunDir`) holds ``manifest.json`` (settings, seed, versions, commit),
``scenario.toml``, ``evaluations.jsonl`` (one line per finished mission, appended and fsynced) and,
at the end, ``summary.json``. The caller draws the figures
(:func:`ocnet.viz.campaign.campaign_figures`).

Examples
--------
>>> from ocnet import Actions
>>> from ocnet.solvers.robustness import robustness_campaign
>>> res = robustness_campaign(Actions((60, 80, -80, -60), 45), samples=50, seed=1,
...                           out_dir="runs/eval")  # doctest: +SKIP
>>> res.summary["success_rate"]  # doctest: +SKIP
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ocnet.actions import Actions
from ocnet.errors import OcnetInputError
from ocnet.metrics import mission_reward
from ocnet.problems.targets import HELD_OUT, TargetDistribution, scenario_for
from ocnet.records import COUNT, NUMBER, NUMBER_MAP, nullable
from ocnet.runs import RunDir
from ocnet.scenario import Scenario
from ocnet.sim.batch import mission_record

LOG_NAME = "evaluations.jsonl"
RECORD = mission_record({"index": COUNT, "params": NUMBER_MAP, "z_offset_m": NUMBER}, optional={"reward": nullable(NUMBER)})
"""A record of :data:`LOG_NAME`: the target, then its outcome and reward or the error that kept it from flying."""
COMMAND = "evaluate"
MAX_SAMPLES = 100_000


def check_samples(samples: Any) -> int:
    """The number of targets of a study: an integer in [1, 100000]."""
    if not isinstance(samples, int) or isinstance(samples, bool) or not 1 <= samples <= MAX_SAMPLES:
        raise OcnetInputError("--samples", f"{samples!r} is out of range; allowed [1, {MAX_SAMPLES}]")
    return samples


@dataclass
class CampaignResult:
    """Per-target records (in target order) and the summary figures."""

    records: list[dict[str, Any]]
    summary: dict[str, Any]
    out_dir: Path


def summarise(records: list[dict[str, Any]]) -> dict[str, Any]:
    """Success rate, fuel, reward and CQI statistics over a campaign's records."""
    ok = [r for r in records if "outcome" in r]
    rewards = [r["reward"] for r in ok if r.get("reward") is not None]
    succ = [r for r in ok if r["outcome"]["success"]]
    fuel_all = [r["outcome"]["fuel_per_mu_kg"] for r in ok]
    fuel_succ = [r["outcome"]["fuel_per_mu_kg"] for r in succ]
    cqi = [r["outcome"]["cqi_settled"] for r in ok if r["outcome"]["cqi_settled"] is not None]
    return {
        "samples": len(records),
        "successes": len(succ),
        "success_rate": len(succ) / len(records) if records else float("nan"),
        "diverged": sum(1 for r in ok if r["outcome"]["diverged"]),
        "errors": len(records) - len(ok),
        "mean_fuel_per_mu_kg": float(np.mean(fuel_all)) if fuel_all else None,
        "max_fuel_per_mu_kg": float(max(r["outcome"]["fuel_per_mu_max_kg"] for r in ok)) if ok else None,
        "mean_fuel_per_mu_kg_successful": float(np.mean(fuel_succ)) if fuel_succ else None,
        "median_cqi_settled": float(np.median(cqi)) if cqi else None,
        "mean_reward": float(np.mean(rewards)) if rewards else None,
        "mean_wall_time_s": float(np.mean([r["outcome"]["wall_time_s"] for r in ok])) if ok else None,
    }


def robustness_campaign(
    actions: Actions,
    *,
    samples: int = 50,
    seed: int = 0,
    scenario: Scenario | None = None,
    distribution: TargetDistribution | None = None,
    out_dir: str | Path,
    resume: bool = False,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> CampaignResult:
    """Fly ``actions`` against ``samples`` held-out targets of ``distribution``; see the module docstring.

    With ``resume=True`` an existing run directory is continued: missions already in its log are not
    flown again (its settings must match, or the run is refused naming what differs).
    """
    from ocnet.sim.batch import fly_logged

    scenario = scenario or Scenario()
    distribution = distribution or TargetDistribution()
    check_samples(samples)
    actions.check_for(scenario.mu.dry_mass_kg)
    targets = distribution.sample(samples, seed, HELD_OUT, scenario)
    settings = {"actions": actions.to_dict(), "samples": samples, "seed": seed, "targets": distribution.describe(),
                "scenario": scenario.to_dict()}
    run = RunDir.open(out_dir, COMMAND, settings, resume=resume, seed=seed, details={"workers": workers},
                      scenario=scenario)
    resumed_from = len(run.records(LOG_NAME, RECORD))

    def record(i: int, res) -> dict[str, Any]:
        sc = scenario_for(scenario, targets[i])
        rec: dict[str, Any] = {"index": i, "params": targets[i], "z_offset_m": sc.target.z_offset_m}
        if hasattr(res, "cqi_settled"):
            rec["outcome"] = res.to_dict()
            rec["reward"] = mission_reward(res, actions, sc)
        else:
            rec["error"] = res.to_dict()
        return rec

    t0 = time.perf_counter()
    done = fly_logged(run, LOG_NAME, range(samples), lambda i: (scenario_for(scenario, targets[i]), actions), record,
                      lambda r: int(r["index"]), schema=RECORD, workers=workers, scheduler=scheduler,
                      progress=progress)

    records = [done[i] for i in range(samples)]
    summary = summarise(records)
    summary["campaign_wall_time_s"] = time.perf_counter() - t0
    summary["resumed_from"] = resumed_from
    summary["actions"] = actions.to_dict()
    summary["seed"] = seed
    summary["targets"] = distribution.describe()
    run.write_json("summary.json", summary)
    return CampaignResult(records, summary, run.path)
