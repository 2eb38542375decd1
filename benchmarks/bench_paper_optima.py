"""The paper's three tabulated optima (mirrored reading, model §3) flown in ocnet on both integrators,
beside the paper's own fuel. Prints one JSON object.

    python benchmarks/bench_paper_optima.py [--integrators fast reference]

Each optimum is flown once per integrator against the nominal target (Z = −50 m); the row gives the
settled CQI, N_L, success, fuel per MU and burn time, and the ratio of ocnet's fuel to the paper's.
"""

from __future__ import annotations

import argparse
import json
import platform

from ocnet import Scenario
from ocnet.problems.cases import PAPER_OPTIMA, PAPER_OPTIMA_PAPER_NUMBERING, PAPER_OPTIMUM_KG
from ocnet.runs import git_commit
from ocnet.sim.mission import simulate


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--integrators", nargs="+", default=["fast", "reference"])
    args = ap.parse_args()
    rows = []
    for integrator in args.integrators:
        sc = Scenario().with_changes(mission={"integrator": integrator})
        for n, a in PAPER_OPTIMA.items():
            o = simulate(sc, a)
            rows.append({"case": n, "integrator": integrator, "paper_numbering": PAPER_OPTIMA_PAPER_NUMBERING[n],
                         "ocnet_actions": a.to_dict(), "success": o.success, "cqi_settled": o.cqi_settled,
                         "locked_pairs": o.locked_pairs, "fuel_per_mu_kg": o.fuel_per_mu_kg,
                         "paper_fuel_per_mu_kg": PAPER_OPTIMUM_KG[n],
                         "fuel_ratio_to_paper": o.fuel_per_mu_kg / PAPER_OPTIMUM_KG[n], "burn_time_s": o.burn_time_s,
                         "wall_time_s": o.wall_time_s})
            print(json.dumps(rows[-1]), flush=True)
    print(json.dumps({"rows": rows, "machine": platform.platform(), "commit": git_commit()}))


if __name__ == "__main__":
    main()
