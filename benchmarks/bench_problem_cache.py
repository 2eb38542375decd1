"""What building each NLP once buys: the reduced-order Case 3 NLP built with its compiled library
missing, loaded from the cache, and uncompiled, and an IPOPT expert label per target, each in a fresh
process pinned to one core. Prints one JSON object.

* ``problem``: build time (the CasADi graph, the IPOPT instance and, the first time, the C compiler)
  and one solve (its three starts), for ``compile`` ``O1`` into an empty cache, ``O1`` again (a cache
  hit: what every later process and every worker of a campaign pays) and ``off``; with the answers'
  fuel and iterations, which must agree to the bit.
* ``expert``: :func:`ocnet.solvers.rl.expert.solve_one` (Case 1, its default variants: IPOPT, then the
  answer flown on the full model) for ``--targets`` held-out targets along Z, compiled and uncompiled,
  in one fresh process each, after an untimed label that compiles the variants' NLPs into the cache
  and flies the deployments (what a worker of a training meets); the median seconds per label.

    python benchmarks/bench_problem_cache.py               # about 2 minutes on one core
    python benchmarks/bench_problem_cache.py --targets 9
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile

PROBLEM = r"""
import json, os, sys, time
os.sched_setaffinity(0, {0})
t0 = time.perf_counter()
from ocnet.problems.cases import case_study
from ocnet.sim.mission import ensure_compiled
from ocnet.solvers.ipopt import IpoptOptions, ReducedProblem
ensure_compiled()
t1 = time.perf_counter()
problem = ReducedProblem(case_study(3), IpoptOptions(compile=sys.argv[1]))
res = problem.solve()
print(json.dumps({"compile": sys.argv[1], "cache": problem.compile_info["cache"], "start_s": t1 - t0,
                  "build_s": problem.build_time_s, "solve_s": res.solve_time_s, "fuel_per_mu_kg": res.fuel_per_mu_kg,
                  "iterations": res.iterations, "x": res.x}))
"""

EXPERT = r"""
import json, os, sys, time
os.sched_setaffinity(0, {0})
import numpy as np
from ocnet.sim.mission import ensure_compiled
from ocnet.solvers.rl.expert import DEFAULT_VARIANTS, ExpertOptions, solve_one
ensure_compiled()
level, n = sys.argv[1], int(sys.argv[2])
options = ExpertOptions(case=1, variants=tuple(dict(v, compile=level) for v in DEFAULT_VARIANTS))
zs = np.linspace(-4.5, 4.5, n) + 0.37  # held out: off the training grid's points
walls, rows = [], []
for z in zs:
    t0 = time.perf_counter()
    params = {"z_position_m": -50.0 + float(z), "x_offset_m": 0.0, "y_offset_m": 0.0, "spin_x_rad_s": 0.0,
              "spin_z_rad_s": 0.0}
    rec = solve_one(params, options)
    walls.append(time.perf_counter() - t0)
    rows.append({"z_position_m": params["z_position_m"], "success": rec.success, "tries": rec.tries, "action": rec.action})
print(json.dumps({"compile": level, "walls_s": walls, "rows": rows}))
"""


def child(code: str, *args: str, env: dict) -> dict:
    r = subprocess.run([sys.executable, "-c", code, *args], env=env, capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"bench_problem_cache: a child failed:\n{r.stderr[-2000:]}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--targets", type=int, default=5, help="expert labels per variant (default 5)")
    args = ap.parse_args()
    if not 1 <= args.targets <= 100:
        print(f"bench_problem_cache: --targets {args.targets} is out of range; allowed [1, 100]", file=sys.stderr)
        raise SystemExit(2)
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "OCNET_CACHE_DIR": tmp, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
        problem = {"O1, empty cache": child(PROBLEM, "O1", env=env), "O1, cached": child(PROBLEM, "O1", env=env),
                   "off": child(PROBLEM, "off", env=env)}
        child(EXPERT, "auto", "1", env=env)  # untimed: compiles the variants' NLPs, flies the deployments
        expert = {level: child(EXPERT, level, str(args.targets), env=env) for level in ("auto", "off")}
    runs = list(problem.values())
    out = {
        "command": "python benchmarks/bench_problem_cache.py " + " ".join(sys.argv[1:]),
        "machine": {"platform": platform.platform(), "processor": platform.processor() or platform.machine(),
                    "cpus": os.cpu_count(), "python": platform.python_version()},
        "problem": problem,
        "same_answers": all(r["x"] == runs[0]["x"] and r["iterations"] == runs[0]["iterations"] for r in runs),
        "solve_speedup": problem["off"]["solve_s"] / problem["O1, cached"]["solve_s"],
        "expert": {level: {"median_s": statistics.median(e["walls_s"]), "walls_s": e["walls_s"],
                           "captures": sum(r["success"] for r in e["rows"]), "targets": len(e["rows"])}
                   for level, e in expert.items()},
        "expert_same_labels": expert["auto"]["rows"] == expert["off"]["rows"],
    }
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
