"""The global sensitivity study on the full model, around the known-good action and the Case 1 optimum.
Prints one JSON object: per study the missions, wall time, capture rate over the design, the widest
95 % interval and, per output, the factors ranked by total index with S1, ST and their half-widths.

    python benchmarks/bench_sensitivity.py --out runs/sensitivity            # N = 256 and 128
    python benchmarks/bench_sensitivity.py --out runs/sensitivity --resume   # after a kill

Each study is ``ocnet study sensitivity --around A --base-samples N --seed 0 --out OUT/A``; the figures
(sensitivity.png) are drawn into each run directory.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

from ocnet.errors import OcnetInputError, refusals
from ocnet.problems import case1_optimum_actions, known_good_actions
from ocnet.solvers.sensitivity import sensitivity_study
from ocnet.viz.sensitivity import sensitivity_figure


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--known-good-samples", type=int, default=256, help="base samples N around known-good")
    ap.add_argument("--optimum-samples", type=int, default=128, help="base samples N around the Case 1 optimum")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--resume", action="store_true")
    args = ap.parse_args()
    if (args.out / "manifest.json").exists():  # --out holds the studies' runs; it is no run itself
        raise OcnetInputError("--out", f"{args.out} is an ocnet run; give the folder its known-good/ and "
                                       "case1-optimum/ runs go in")
    t0 = time.perf_counter()
    out: dict = {"machine": platform.platform(), "workers": args.workers, "studies": {}}
    for name, around, n in (("known-good", known_good_actions(), args.known_good_samples),
                            ("case1-optimum", case1_optimum_actions(), args.optimum_samples)):
        run = args.out / name
        res = sensitivity_study(around, base_samples=n, seed=0, out_dir=run, workers=args.workers,
                                resume=args.resume and run.exists())
        sensitivity_figure(res, run)
        out["studies"][name] = {
            "command": f"ocnet study sensitivity --around {name} --base-samples {n} --seed 0 --out {run}",
            "missions": res["missions"], "study_wall_time_s": res["study_wall_time_s"],
            "mean_mission_wall_time_s": res["mean_mission_wall_time_s"], "capture_rate": res["capture_rate"],
            "diverged": res["diverged"], "errors": res["errors"], "widest_ci": res["widest_ci"],
            "indices": {o: {f: {"S1": ix["S1"][f], "S1_conf": ix["S1_conf"][f], "ST": ix["ST"][f],
                                "ST_conf": ix["ST_conf"][f]} for f in ix.get("ranking", [])}
                        for o, ix in res["indices"].items()},
        }
    out["total_missions"] = sum(s["missions"] for s in out["studies"].values())
    out["total_wall_time_s"] = time.perf_counter() - t0
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    with refusals("bench_sensitivity"):
        main()
