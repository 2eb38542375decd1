"""Robustness campaigns: one fixed decision flown against many noisy targets (the paper's 50-scenario
test, SPEC §4), written to disk as each mission finishes and resumable after a kill.

The target's Z position gets U(z_min, z_max) noise (−5 … +5 m by default), drawn from
``numpy.random.default_rng(seed)``; everything else is the scenario's. A run directory holds
``manifest.json`` (config, seed, versions, commit), ``scenario.toml``, ``evaluations.jsonl`` (one line
per finished mission, appended and fsynced) and, at the end, ``summary.json`` and the figures.

Examples
--------
>>> from ocnet import Actions
>>> from ocnet.campaign import robustness_campaign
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

from .actions import Actions
from .errors import OcnetInputError
from .runs import RunDir, append_jsonl, read_jsonl, write_json
from .scenario import Scenario

LOG_NAME = "evaluations.jsonl"


def z_offsets(samples: int, seed: int, z_range_m: tuple[float, float] = (-5.0, 5.0)) -> np.ndarray:
    """The campaign's target Z offsets (m): ``samples`` draws of U(z_min, z_max) from ``seed``."""
    return np.random.default_rng(seed).uniform(z_range_m[0], z_range_m[1], size=samples)


@dataclass
class CampaignResult:
    """Per-scenario records (in scenario order) and the summary figures."""

    records: list[dict[str, Any]]
    summary: dict[str, Any]
    out_dir: Path


def summarise(records: list[dict[str, Any]]) -> dict[str, Any]:
    """Success rate, fuel and CQI statistics over a campaign's records."""
    ok = [r for r in records if "outcome" in r]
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
        "mean_fuel_per_mu_kg_successful": float(np.mean(fuel_succ)) if fuel_succ else None,
        "median_cqi_settled": float(np.median(cqi)) if cqi else None,
        "mean_wall_time_s": float(np.mean([r["outcome"]["wall_time_s"] for r in ok])) if ok else None,
    }


def robustness_campaign(
    actions: Actions,
    *,
    samples: int = 50,
    seed: int = 0,
    scenario: Scenario | None = None,
    z_range_m: tuple[float, float] = (-5.0, 5.0),
    out_dir: str | Path,
    resume: bool = False,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Callable[[int, int], None] | None = None,
    plot: bool = True,
) -> CampaignResult:
    """Fly ``actions`` against ``samples`` targets with Z noise; see the module docstring.

    With ``resume=True`` an existing run directory is continued: missions already in its log are not
    flown again (its config must match, or the run is refused naming what differs).
    """
    from .sim.batch import iter_simulate
    from .sim.mission import ensure_compiled

    scenario = scenario or Scenario()
    if not isinstance(samples, int) or samples < 1 or samples > 100_000:
        raise OcnetInputError("samples", f"must be an integer in [1, 100000], got {samples!r}")
    actions.check_for(scenario.mu.dry_mass_kg)
    zs = z_offsets(samples, seed, z_range_m)
    config = {"actions": actions.to_dict(), "samples": samples, "seed": seed, "z_range_m": list(z_range_m),
              "scenario": scenario.to_dict()}
    run = Path(out_dir)
    log = run / LOG_NAME
    done: dict[int, dict[str, Any]] = {}
    if resume and (run / "manifest.json").exists():
        import json

        old = json.loads((run / "manifest.json").read_text())["config"]
        for key in config:
            if old.get(key) != config[key]:
                raise OcnetInputError(f"--resume ({key})", f"differs from the run in {run}; resume with the same settings")
        for rec in read_jsonl(log):
            done[int(rec["index"])] = rec
    elif log.exists() and log.stat().st_size > 0:
        raise OcnetInputError("--out", f"{run} already holds a campaign; pass --resume to continue it or choose another folder")
    rd = RunDir(run)
    if not done:
        rd.write_manifest("evaluate", config, seed)
        scenario.save(rd.file("scenario.toml"))

    todo = [i for i in range(samples) if i not in done]
    jobs = [(scenario.with_changes(target={"z_offset_m": float(zs[i])}), actions) for i in todo]
    ensure_compiled()
    t0 = time.perf_counter()
    if progress is not None:
        progress(len(done), samples)
    for k, res in iter_simulate(jobs, workers=workers, scheduler=scheduler):
        i = todo[k]
        rec: dict[str, Any] = {"index": i, "z_offset_m": float(zs[i])}
        if hasattr(res, "cqi_settled"):
            rec["outcome"] = res.to_dict()
        else:
            rec["error"] = res.to_dict()
        append_jsonl(log, rec)
        done[i] = rec
        if progress is not None:
            progress(len(done), samples)
    records = [done[i] for i in range(samples)]
    summary = summarise(records)
    summary["campaign_wall_time_s"] = time.perf_counter() - t0
    summary["resumed_from"] = samples - len(todo)
    summary["actions"] = actions.to_dict()
    summary["seed"] = seed
    write_json(rd.file("summary.json"), summary)
    if plot:
        from .viz.campaign import campaign_figures

        campaign_figures(records, run)
    return CampaignResult(records, summary, run)
