"""The closing-state statistics behind the IPOPT stand-ins for the settled CQI and N_L
(``ocnet.solvers.ipopt``): what the full model's captures share at the closing instant. Prints one
JSON object.

It reads the evaluations of one or more optimisation runs (``evaluations.jsonl``; every outcome
records the net's centre of mass and the MUs relative to the target at closing) and reports, for the
runs' missions that reached the closing distance:

* the lateral (X–Y) offset of the net's centre of mass from the target's centre, captures against the rest;
* how far below the target's centre plane the highest MU is (captures);
* the capture rate against the mouth's axial opening: how far along the target's axis (Y) the MU
  nearest to it is from the target's centre.

    ocnet solve --case 1 --method bo --init-points 80 --budget 220 --seed 0 --out runs/bo300
    python benchmarks/bench_stand_ins.py runs/bo300
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from ocnet.files import read_jsonl

OPENING_BINS_M = (0.0, 7.0, 9.0, 10.0, 11.0, 100.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+", type=Path, help="run directories holding evaluations.jsonl")
    args = ap.parse_args()
    states = []
    for run in args.runs:
        for r in read_jsonl(run / "evaluations.jsonl"):
            o = r.get("outcome")
            if o and o["closing_triggered"] and o["com_offset_at_closing_m"] is not None:
                states.append((np.asarray(o["com_offset_at_closing_m"]), np.asarray(o["mu_offset_at_closing_m"]),
                               bool(o["success"])))
    ok = np.array([s[2] for s in states])
    lateral = np.array([np.hypot(c[0], c[1]) for c, _, _ in states])
    highest_mu = np.array([m[:, 2].max() for _, m, _ in states])  # z offset of the highest MU (target at 0)
    opening = np.array([np.abs(m[:, 1]).min() for _, m, _ in states])
    bins = []
    for lo, hi in zip(OPENING_BINS_M, OPENING_BINS_M[1:]):
        sel = (opening >= lo) & (opening < hi)
        bins.append({"opening_m": [lo, hi], "states": int(sel.sum()),
                     "capture_rate": float(ok[sel].mean()) if sel.any() else None})
    out = {
        "runs": [str(r) for r in args.runs],
        "closing_states": len(states), "captures": int(ok.sum()),
        "lateral_offset_m": {"median_captures": float(np.median(lateral[ok])),
                             "median_others": float(np.median(lateral[~ok])),
                             "p90_captures": float(np.percentile(lateral[ok], 90))},
        "highest_mu_below_centre_plane_m": {"median_captures": float(-np.median(highest_mu[ok]))},
        "capture_rate_by_axial_opening": bins,
    }
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
