"""How well the reduced model predicts the MUs at closing as its coarse net is refined, with and without
the coarse threads' stiffness scaled with the coarse-net size M. Prints one JSON object.

    python benchmarks/bench_coarse.py [--sizes 3 5 7 9]

Each decision below is flown once on the full model (fast integrator, nominal target) and on the
reduced model at every M, both ways; the error is the distance between each MU's position at the
closing instant in the two models (mean and worst over the four MUs, then the mean over decisions),
and the centre of mass's (set by the thrust sum alone, so it should not depend on M). The reduced
model's RK4 step shrinks with the coarse mesh, ``dt = min(10 ms, 20 ms / (M − 1))``: a stiffer thread
between lighter lumps needs it (at 10 ms the scaled 9 × 9 net is unstable).
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import numpy as np

from ocnet import Actions, Scenario
from ocnet.runs import git_commit
from ocnet.sim.mission import simulate
from ocnet.solvers.reduced import ReducedModel, ReducedOptions

DECISIONS = {
    "known-good": Actions((60.0, 80.0, -80.0, -60.0), 45.0),
    "paper case 1 (mirrored)": Actions((40.8, 84.7, -86.0, -43.2), 37.3),
    "ocnet case 1 optimum": Actions((24.3, 12.3, -12.3, -24.3), 21.8),
    "narrow": Actions((40.0, 80.0, -80.0, -40.0), 45.0),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[3, 5, 7, 9])
    args = ap.parse_args()
    base = Scenario()
    centre = np.asarray(base.target.centre_m)
    full = {name: simulate(base, a) for name, a in DECISIONS.items()}
    rows = []
    for scaled in (True, False):
        for M in args.sizes:
            t0 = time.perf_counter()
            rm = ReducedModel(base, (2.5, 2.5), ReducedOptions(coarse_nodes_per_side=M, scale_stiffness=scaled))
            mu_mean, mu_max, com = [], [], []
            for name, a in DECISIONS.items():
                red = rm.simulate(a, dt_s=min(0.01, 0.02 / (M - 1)))
                err = np.linalg.norm(red.mu_at_closing_m - centre - np.asarray(full[name].mu_offset_at_closing_m), axis=1)
                mu_mean.append(err.mean())
                mu_max.append(err.max())
                com.append(np.linalg.norm(red.com_at_closing_m - centre - np.asarray(full[name].com_offset_at_closing_m)))
            rows.append({"M": M, "stiffness_scaled": scaled, "k_n_m": rm.thread_stiffness_n_m,
                         "mu_error_mean_m": float(np.mean(mu_mean)), "mu_error_worst_m": float(np.mean(mu_max)),
                         "com_error_m": float(np.mean(com)), "wall_s": time.perf_counter() - t0})
            print(json.dumps(rows[-1]), flush=True)
    print(json.dumps({"rows": rows, "decisions": {k: a.to_dict() for k, a in DECISIONS.items()},
                      "machine": platform.platform(), "commit": git_commit()}))


if __name__ == "__main__":
    main()
