"""Benchmark of the full-model simulator. Prints one JSON object.

* ``missions``: wall time of one whole mission (ejection to the end of capture, no cache) of the default
  scenario with the known-good actions, per integrator: median, min, max of ``--repeats`` runs after a
  warm-up, in the same process, plus the per-phase split and steps per second.
* ``cached_mission_s``: the same mission starting from a cached state at ignition.
* ``compile_s``: compiling (or loading from numba's cache) both kernels in this process.
* ``campaign``: the 50-target robustness campaign (held-out Z noise U(-5, 5) m, seed 0) on ``--workers``
  processes: ``ocnet evaluate --psi 60 80 -80 -60 --theta 45 --samples 50 --seed 0``.
* ``agreement``: five scenarios (nominal, Z -4 / +4 m, spinning target, a miss) on the fast integrator,
  the reference, and the reference at a second step (0.07 ms) to show the reference's own spread.
* ``convergence``: the fast integrator's outcome as its step halves.

    python benchmarks/bench_sim.py                  # everything (about 3 minutes on 2 cores)
    python benchmarks/bench_sim.py --quick          # missions and campaign only
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import tempfile
import time

from ocnet import Actions, Scenario
from ocnet.model import layout as L
from ocnet.problems import known_good_actions
from ocnet.problems.agreement import agreement_cases
from ocnet.sim.batch import simulate_many
from ocnet.sim.cache import DeploymentCache
from ocnet.sim.mission import Stepper, ensure_compiled, simulate


def on(integrator: str, **mission) -> Scenario:
    return Scenario().with_changes(mission={"integrator": integrator, **mission})


def phase_split(scenario: Scenario, actions: Actions) -> dict[str, float]:
    """Wall time of deploy / burn / capture for one mission, run phase by phase."""
    st = Stepper.holding(scenario, actions)
    dt = st.model.dt
    out = {}
    for name, seconds, flags in (
        ("deploy_s", scenario.thrusters.ignition_time_s, dict(burning=False, closing=False, tether_locked=False, stop=False)),
        ("burn_s", scenario.thrusters.closing_cap_s, dict(burning=True, closing=False, tether_locked=False, stop=True)),
        ("capture_s", scenario.mission.capture_duration_s, dict(burning=False, closing=True, tether_locked=True, stop=False)),
    ):
        t0 = time.perf_counter()
        st.advance(int(round(seconds / dt)), **flags)
        out[name] = time.perf_counter() - t0
    out["steps"] = int(st.s.scalars[L.S_STEP])
    out["steps_per_s"] = out["steps"] / (out["deploy_s"] + out["burn_s"] + out["capture_s"])
    return out


def missions(actions: Actions, repeats: int) -> dict:
    out = {}
    for integrator in ("fast", "reference"):
        sc = on(integrator)
        simulate(sc, actions)  # warm-up
        walls = [simulate(sc, actions).wall_time_s for _ in range(repeats)]
        out[integrator] = {
            "time_step_s": sc.time_step_s,
            "median_s": statistics.median(walls), "min_s": min(walls), "max_s": max(walls), "repeats": repeats,
            "phases": phase_split(sc, actions),
        }
    out["reference_over_fast"] = out["reference"]["median_s"] / out["fast"]["median_s"]
    out["paper_over_fast"] = 105.0 / out["fast"]["median_s"]
    cache = DeploymentCache()
    simulate(on("fast"), actions, deployment_cache=cache)
    cached = [simulate(on("fast"), actions, deployment_cache=cache).wall_time_s for _ in range(repeats)]
    out["fast_cached_deployment_median_s"] = statistics.median(cached)
    return out


def campaign(actions: Actions, workers: int) -> dict:
    from ocnet.solvers.robustness import robustness_campaign

    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        res = robustness_campaign(actions, samples=50, seed=0, out_dir=d, workers=workers)
        total = time.perf_counter() - t0
    return {"samples": 50, "workers": workers, "wall_s": total, "success_rate": res.summary["success_rate"],
            "mean_fuel_per_mu_kg": res.summary["mean_fuel_per_mu_kg"]}


def _row(o) -> dict:
    return {"success": o.success, "cqi_settled": o.cqi_settled, "locked_pairs": o.locked_pairs,
            "burn_time_s": o.burn_time_s, "wall_time_s": o.wall_time_s}


def agreement(workers: int) -> dict:
    variants = [("fast", {}), ("reference", {}), ("reference", {"reference_time_step_s": 7e-5})]
    jobs, keys = [], []
    for integ, extra in variants:
        for name, job in agreement_cases(integ, **extra).items():
            jobs.append(job)
            keys.append((name, integ + ("_7e-5" if extra else "")))
    res = simulate_many(jobs, workers=workers, reuse_deployment=False)
    table: dict[str, dict] = {}
    for (name, label), o in zip(keys, res):
        table.setdefault(name, {})[label] = _row(o)
    for name, row in table.items():
        f, r, r2 = row["fast"], row["reference"], row["reference_7e-5"]
        row["fast_vs_reference"] = {
            "same_success": f["success"] == r["success"],
            "locked_pairs_diff": f["locked_pairs"] - r["locked_pairs"],
            "cqi_rel_diff": (f["cqi_settled"] - r["cqi_settled"]) / r["cqi_settled"],
            "burn_rel_diff": (f["burn_time_s"] - r["burn_time_s"]) / r["burn_time_s"],
        }
        row["reference_vs_reference_7e-5"] = {
            "same_success": r2["success"] == r["success"],
            "locked_pairs_diff": r2["locked_pairs"] - r["locked_pairs"],
            "cqi_rel_diff": (r2["cqi_settled"] - r["cqi_settled"]) / r["cqi_settled"],
            "burn_rel_diff": (r2["burn_time_s"] - r["burn_time_s"]) / r["burn_time_s"],
        }
    return table


def convergence(actions: Actions, workers: int) -> dict:
    steps = (2e-3, 1e-3, 5e-4, 2.5e-4)
    res = simulate_many([(on("fast", fast_time_step_s=h), actions) for h in steps], workers=workers,
                        reuse_deployment=False)
    return {f"{h:g}": _row(o) for h, o in zip(steps, res)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=5, help="timed missions per integrator (default 5)")
    ap.add_argument("--workers", type=int, default=2, help="processes for the campaign and the tables (default 2)")
    ap.add_argument("--quick", action="store_true", help="skip the agreement and convergence tables")
    args = ap.parse_args()
    actions = known_good_actions()
    t0 = time.perf_counter()
    compile_s = ensure_compiled()
    out = {
        "machine": {"platform": platform.platform(), "processor": platform.processor() or platform.machine(),
                    "cpus": os.cpu_count(), "python": platform.python_version()},
        "compile_s": compile_s,
        "missions": missions(actions, args.repeats),
        "campaign": campaign(actions, args.workers),
        "paper_vortex_s_per_mission": 105.0,
    }
    if not args.quick:
        out["agreement"] = agreement(args.workers)
        out["convergence"] = convergence(actions, args.workers)
    out["benchmark_wall_s"] = time.perf_counter() - t0
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
