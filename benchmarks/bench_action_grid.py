"""A coarse grid of symmetric thrust angles flown against a row of targets along Z, on any scenario:
how the known-good action was found, and how to find one again when the model changes. Prints one
JSON line per grid point and one JSON object at the end.

    python benchmarks/bench_action_grid.py [--scenario FILE] [--a 40 50 60 70] [--b 70 80 90]
                                           [--theta 35 40 45 50 55] [--z-offsets -5 ... 5] [--workers N]

Each point is ψ = (a, b, −b, −a)°, θ, flown at every Z offset (training targets: an evenly spaced
row, never the held-out draws ``ocnet evaluate`` uses). The best point captures the most targets,
then burns the least on average; check it on held-out targets with ``ocnet evaluate``.
"""

from __future__ import annotations

import argparse
import itertools
import json
import platform

import numpy as np

from ocnet import Actions, Scenario
from ocnet.runs import git_commit
from ocnet.sim.batch import simulate_many


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", help="a complete scenario TOML (default: the built-in default)")
    ap.add_argument("--a", type=float, nargs="+", default=[40.0, 50.0, 60.0, 70.0], help="ψ1 = −ψ4, degrees")
    ap.add_argument("--b", type=float, nargs="+", default=[70.0, 80.0, 90.0], help="ψ2 = −ψ3, degrees")
    ap.add_argument("--theta", type=float, nargs="+", default=[35.0, 40.0, 45.0, 50.0, 55.0], help="θ, degrees")
    ap.add_argument("--z-offsets", type=float, nargs="+", default=list(np.linspace(-5.0, 5.0, 11)),
                    help="target Z offsets flown at every point, m")
    ap.add_argument("--workers", type=int, default=None)
    args = ap.parse_args()
    base = Scenario.load(args.scenario) if args.scenario else Scenario()
    points = list(itertools.product(args.a, args.b, args.theta))
    jobs = [(base.with_changes(target={"z_offset_m": float(z)}), Actions((a, b, -b, -a), th))
            for a, b, th in points for z in args.z_offsets]
    results = simulate_many(jobs, workers=args.workers)
    n_z = len(args.z_offsets)
    rows = []
    for k, (a, b, th) in enumerate(points):
        outs = results[k * n_z:(k + 1) * n_z]
        ok = [getattr(o, "success", False) for o in outs]
        fuel = [o.fuel_per_mu_kg for o in outs if hasattr(o, "fuel_per_mu_kg")]
        rows.append({"psi_deg": [a, b, -b, -a], "theta_deg": th, "captures": int(sum(ok)), "targets": n_z,
                     "captured_z_offsets_m": [z for z, c in zip(args.z_offsets, ok) if c],
                     "mean_fuel_per_mu_kg": float(np.mean(fuel)) if fuel else None})
        print(json.dumps(rows[-1]), flush=True)
    best = max(rows, key=lambda r: (r["captures"], -(r["mean_fuel_per_mu_kg"] or np.inf)))
    print(json.dumps({"scenario": args.scenario or "default", "best": best, "rows": rows,
                      "machine": platform.platform(), "commit": git_commit()}))


if __name__ == "__main__":
    main()
