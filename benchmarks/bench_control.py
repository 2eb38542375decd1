"""Closed-loop guidance on held-out targets: success, fuel and cost of open loop, PID and LQR.

    python benchmarks/bench_control.py [--samples 50] [--seeds 0 1 2] [--vary z,x,y,spin_x,spin_z]

For each seed, ``ocnet evaluate --controller open-loop pid lqr`` on the guidance nominal plan with the
default sensing (the same targets and noise for the three) and the known-good constant action open
loop on the same targets (the best fixed action ocnet has), then the wall time of one mission open
loop and under LQR (median of 5, the deployment cached, same process) and the LQR's time per call,
and the nominal plan flown open loop against a resting target whose axis is turned in the X–Y plane
(or tilted towards Z) by 0 … 90°: what the closing ring's locks depend on. Prints one JSON object.
"""

from __future__ import annotations

import argparse
import json
import platform
import tempfile
import time
from pathlib import Path

import numpy as np

from ocnet import Scenario, simulate
from ocnet.problems import guidance_nominal_plan, known_good_actions
from ocnet.problems.targets import TargetDistribution, parse_vary
from ocnet.runs import git_commit
from ocnet.sensing import NoisySensor
from ocnet.sim.cache import DeploymentCache
from ocnet.solvers.closed_loop import closed_loop_campaign
from ocnet.solvers.control import design_controller

CONTROLLERS = ("open-loop", "pid", "lqr")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=50)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--vary", default="z,x,y,spin_x,spin_z")
    args = ap.parse_args()
    base, plan = Scenario(), guidance_nominal_plan()
    dist = TargetDistribution(vary=parse_vary(args.vary))
    per_seed = {}
    with tempfile.TemporaryDirectory() as tmp:
        for s in args.seeds:
            res = closed_loop_campaign(plan, CONTROLLERS, samples=args.samples, seed=s, scenario=base,
                                       distribution=dist, sensing=base.sensing, out_dir=Path(tmp) / f"seed{s}")
            per_seed[s] = {c: {k: r[k] for k in ("successes", "samples", "success_rate", "mean_fuel_per_mu_kg",
                                                 "max_fuel_per_mu_kg", "min_final_mu_mass_kg", "below_dry_mass",
                                                 "diverged", "controller_ms_per_call")}
                           for c, r in res["controllers"].items()}
            per_seed[s]["campaign_wall_time_s"] = res["campaign_wall_time_s"]
            kg = closed_loop_campaign(known_good_actions(), ["open-loop"], samples=args.samples, seed=s, scenario=base,
                                      distribution=dist, sensing=base.sensing, out_dir=Path(tmp) / f"kg{s}")
            r = kg["controllers"]["open-loop"]
            per_seed[s]["known-good open loop"] = {k: r[k] for k in ("successes", "samples", "success_rate",
                                                                     "mean_fuel_per_mu_kg", "max_fuel_per_mu_kg")}
    cache = DeploymentCache()
    lqr = design_controller("lqr", base, plan)
    simulate(base, plan, deployment_cache=cache)
    walls = {"open-loop": [], "lqr": []}
    lqr_time, lqr_calls = 0.0, 0
    for _ in range(5):
        for name in walls:
            t0 = time.perf_counter()
            kw = {"controller": lqr, "sensor": NoisySensor(seed=0)} if name == "lqr" else {}
            out = simulate(base, plan, deployment_cache=cache, **kw)
            walls[name].append(time.perf_counter() - t0)
            if name == "lqr":
                lqr_time += out.controller_time_s
                lqr_calls += out.controller_calls
    med = {k: float(np.median(v)) for k, v in walls.items()}
    axis_angle = {}
    for kind in ("in_plane", "tilt"):
        rows = []
        for deg in range(0, 91, 15):
            r = np.radians(deg)
            axis = (np.sin(r), np.cos(r), 0.0) if kind == "in_plane" else (0.0, np.cos(r), np.sin(r))
            o = simulate(base.with_changes(target={"axis": tuple(float(a) for a in axis)}), plan, deployment_cache=cache)
            rows.append({"angle_deg": deg, "success": o.success, "cqi_settled": o.cqi_settled,
                         "locked_pairs": o.locked_pairs})
        axis_angle[kind] = rows
    print(json.dumps({
        "benchmark": "control", "vary": list(dist.vary), "samples": args.samples, "seeds": args.seeds,
        "per_seed": per_seed,
        "mission_wall_s_median": med, "closed_over_open_wall": med["lqr"] / med["open-loop"],
        "lqr_ms_per_call": 1e3 * lqr_time / max(lqr_calls, 1), "axis_angle_open_loop": axis_angle,
        "machine": platform.platform(), "processor": platform.processor(), "commit": git_commit(),
    }))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
