"""The main tether's model measured on the captures: massless, simplified inertial and discretised.

    python benchmarks/bench_tether.py [--samples 50] [--seeds 0 1 2] [--models massless inertial discretised]
                                      [--out runs/tether-models] [--workers N]

For each tether model (``tether.mass_model``) and seed, on the same held-out targets: the shipped fixed
actions (ocnet's Case 1 optimum, the known-good action, the robust Case 1 plan) and the paper's three
optima (mirrored reading), open loop against targets varied along Z; and the guidance nominal plan under
the LQR with the default sensing over the paper's whole table (Z, X, Y, spins about X and Z). Then the
fast mission's wall time of the default scenario on each model (median of 5, alternating, from t = 0
with no deployment cache). Each campaign is an ``ocnet evaluate``-style run folder under ``--out``: a
killed run continues where it stopped when started again with the same arguments. Prints one JSON
object.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time
from pathlib import Path

from ocnet import Scenario, simulate
from ocnet.problems import case1_optimum_actions, guidance_nominal_plan, known_good_actions, robust_case1_actions
from ocnet.problems.cases import PAPER_OPTIMA
from ocnet.problems.targets import TargetDistribution, parse_vary
from ocnet.runs import git_commit
from ocnet.sim.cache import DeploymentCache
from ocnet.solvers.closed_loop import closed_loop_campaign

MODELS = ("massless", "inertial", "discretised")
WHOLE_TABLE = "z,x,y,spin_x,spin_z"
KEYS = ("successes", "samples", "success_rate", "mean_fuel_per_mu_kg", "max_fuel_per_mu_kg", "below_dry_mass",
        "diverged")


def plans() -> dict:
    """The open-loop contenders, by name."""
    out = {"case1_optimum": case1_optimum_actions(), "known_good": known_good_actions(),
           "robust_case1": robust_case1_actions()}
    out.update({f"paper_case{n}": a for n, a in PAPER_OPTIMA.items()})
    return out


def campaign(plan, controller: str, scenario: Scenario, vary: str, samples: int, seed: int, out: Path,
             workers: int | None) -> dict:
    resume = (out / "manifest.json").exists()
    res = closed_loop_campaign(plan, [controller], samples=samples, seed=seed, scenario=scenario,
                               distribution=TargetDistribution(vary=parse_vary(vary)), sensing=scenario.sensing,
                               out_dir=out, resume=resume, workers=workers)
    return {k: res["controllers"][controller][k] for k in KEYS}


def mission_time(models, repeats: int = 5) -> dict:
    """Median wall time of the default scenario's known-good mission on the fast integrator, from t = 0."""
    times: dict[str, list[float]] = {m: [] for m in models}
    for _ in range(repeats):
        for m in models:
            sc = Scenario().with_changes(tether={"mass_model": m})
            t0 = time.perf_counter()
            simulate(sc, known_good_actions(), deployment_cache=DeploymentCache())
            times[m].append(time.perf_counter() - t0)
    med = {m: statistics.median(v) for m, v in times.items()}
    return {"median_s": med, "ratio_to_massless": {m: med[m] / med["massless"] for m in models}
            if "massless" in med else None}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=50)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--models", nargs="+", choices=MODELS, default=list(MODELS))
    ap.add_argument("--out", type=Path, default=Path("runs/tether-models"))
    ap.add_argument("--workers", type=int, default=None)
    args = ap.parse_args()
    result: dict = {"commit": git_commit(), "machine": platform.processor() or platform.machine(),
                    "samples": args.samples, "seeds": args.seeds, "models": {}}
    for model in args.models:
        sc = Scenario().with_changes(tether={"mass_model": model})
        rows: dict = {}
        for name, plan in plans().items():
            rows[name] = {s: campaign(plan, "open-loop", sc, "z", args.samples, s,
                                      args.out / model / f"{name}-s{s}", args.workers) for s in args.seeds}
        rows["guidance_nominal_lqr"] = {s: campaign(guidance_nominal_plan(), "lqr", sc, WHOLE_TABLE, args.samples, s,
                                                    args.out / model / f"lqr-s{s}", args.workers)
                                        for s in args.seeds}
        for r in rows.values():
            r["all"] = {"successes": sum(v["successes"] for v in r.values()),
                        "samples": sum(v["samples"] for v in r.values())}
        result["models"][model] = rows
    result["mission_wall_time"] = mission_time(args.models)
    print(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
