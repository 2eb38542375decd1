"""IPOPT on the reduced-order model: build and solve times per case. Prints one JSON object.

    python benchmarks/bench_ipopt.py --repeats 5

Build time (CasADi graph + IPOPT instance, plus the two cached deployments it starts from) and solve
time (all starts tried, the reduced model's forward flight for the initial guess included) are timed
apart; medians over ``--repeats`` solves of one built problem.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time

from ocnet.problems.cases import case_study
from ocnet.solvers.ipopt import ReducedProblem


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    out = {"machine": {"platform": platform.platform(), "python": platform.python_version()}, "cases": {}}
    for n in (1, 2, 3):
        t0 = time.perf_counter()
        problem = ReducedProblem(case_study(n))
        build = time.perf_counter() - t0
        times, res = [], None
        for _ in range(args.repeats):
            res = problem.solve()
            times.append(res.solve_time_s)
        out["cases"][str(n)] = {"build_time_s": build, "solve_time_s_median": statistics.median(times),
                                "solve_time_s_max": max(times), "iterations": res.iterations, "status": res.status,
                                "fuel_per_mu_kg": res.fuel_per_mu_kg, "x": res.x}
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
