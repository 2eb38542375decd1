"""Capture-aware planning measured: IPOPT's answers with the learned capture constraints (and with the
geometric stand-ins) flown on the full model. Prints JSON lines, then one summary object.

    python benchmarks/bench_capture_aware.py nominal        # Cases 1-3 x both bounds presets, Z = -50 m
    python benchmarks/bench_capture_aware.py z21            # Case 1, 21 targets along Z (-55 ... -45 m)
    python benchmarks/bench_capture_aware.py select         # the chance-constraint level, on training targets

``nominal``: each case in the ``default`` and ``paper`` presets, IPOPT with the shipped learned
constraints and with the stand-ins; the answer's fuel, IPOPT's solve time (median of ``--repeats``
solves of the built problem) and its full-model flight. ``z21``: the per-target answers of Case 1
(default preset) for targets every 0.5 m over Z −55 … −45 m, both ways. ``select``: the learned
answers of every case and preset for ``--targets`` training-stream targets at each
``min_capture_probability`` of ``--levels`` ("none" for no chance constraint) — the evidence the
default was chosen on (never the held-out targets the robust plans are verified on).
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from ocnet import Scenario
from ocnet.problems.targets import TRAIN, TargetDistribution, scenario_for
from ocnet.runs import git_commit

_CACHE: dict = {}


def _problem(n: int, bounds: str, how: str, p_cap):
    from ocnet.problems.cases import case_study
    from ocnet.solvers.ipopt import IpoptOptions, ReducedProblem

    key = (n, bounds, how, p_cap)
    if key not in _CACHE:
        kw = {} if p_cap == "default" else {"min_capture_probability": p_cap}
        _CACHE[key] = ReducedProblem(case_study(n, bounds), IpoptOptions(capture_constraints=how,
                                                                          **(kw if how == "learned" else {})))
    return _CACHE[key]


def solve_and_fly(job) -> dict:
    """One (case, preset, constraints, level, target) job: IPOPT's answer and its full-model flight."""
    from ocnet.sim.mission import simulate

    n, bounds, how, p_cap, params, repeats = job
    problem = _problem(n, bounds, how, p_cap)
    base = problem.case.scenario
    sc = scenario_for(base, params) if params is not None else base
    times, res = [], None
    for _ in range(repeats):
        res = problem.solve(sc.target.centre_m)
        times.append(res.solve_time_s)
    row = {"case": n, "bounds": bounds, "constraints": how, "min_capture_probability": p_cap,
           "z_m": sc.target.centre_m[2], "ipopt_success": res.success, "ipopt_status": res.status,
           "ipopt_solve_time_s": statistics.median(times), "build_time_s": problem.build_time_s}
    if res.success:
        o = simulate(sc, res.actions)
        row.update(actions=res.actions.to_dict(), fuel_per_mu_kg=o.fuel_per_mu_kg, predicted=res.per_target[0],
                   success=o.success, cqi_settled=o.cqi_settled, locked_pairs=o.locked_pairs, failure=o.failure)
    else:
        row.update(success=False, fuel_per_mu_kg=None)
    return row


def summarise(rows: list[dict], keys: tuple[str, ...]) -> list[dict]:
    groups: dict = {}
    for r in rows:
        groups.setdefault(tuple(r[k] for k in keys), []).append(r)
    out = []
    for k, rs in groups.items():
        fuel = [r["fuel_per_mu_kg"] for r in rs if r["fuel_per_mu_kg"] is not None]
        out.append(dict(zip(keys, k)) | {"targets": len(rs), "captures": sum(r["success"] for r in rs),
                                         "ipopt_failures": sum(not r["ipopt_success"] for r in rs),
                                         "mean_fuel_per_mu_kg": float(np.mean(fuel)) if fuel else None,
                                         "median_ipopt_solve_time_s": statistics.median(r["ipopt_solve_time_s"] for r in rs)})
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("part", choices=("nominal", "z21", "select"))
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--targets", type=int, default=8)
    ap.add_argument("--levels", nargs="+", default=["none", "0.8", "0.9", "0.95"])
    ap.add_argument("--workers", type=int, default=None)
    args = ap.parse_args()
    base = Scenario()
    jobs = []
    if args.part == "nominal":
        for n in (1, 2, 3):
            for bounds in ("default", "paper"):
                for how in ("learned", "stand-ins"):
                    jobs.append((n, bounds, how, "default", None, args.repeats))
        keys = ("case", "bounds", "constraints")
    elif args.part == "z21":
        nominal = base.target.position_m[2]
        for z in np.linspace(-55.0, -45.0, 21):
            params = {"z_position_m": float(z), "x_offset_m": 0.0, "y_offset_m": 0.0, "spin_x_rad_s": 0.0,
                      "spin_z_rad_s": 0.0}
            assert nominal == -50.0
            for how in ("learned", "stand-ins"):
                jobs.append((1, "default", how, "default", params, 1))
        keys = ("constraints",)
    else:
        targets = TargetDistribution().sample(args.targets, 0, TRAIN, base)
        for level in args.levels:
            p_cap = None if level == "none" else float(level)
            for n in (1, 2, 3):
                for bounds in ("default", "paper"):
                    for t in targets:
                        jobs.append((n, bounds, "learned", p_cap, t, 1))
        keys = ("min_capture_probability",)
    rows = []
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        for row in pool.map(solve_and_fly, jobs):
            rows.append(row)
            print(json.dumps(row), flush=True)
    print(json.dumps({"part": args.part, "summary": summarise(rows, keys), "machine": platform.platform(),
                      "commit": git_commit(), "argv": sys.argv}))


if __name__ == "__main__":
    main()
