"""The fast integrator against the reference over an ensemble: the same fixed action on the same 50
held-out targets, target by target. Prints one JSON object.

It reads two finished robustness campaigns (``ocnet evaluate`` run directories) or flies them:

    python benchmarks/bench_pairing.py                  # flies both (~2 min on 2 cores)
    python benchmarks/bench_pairing.py --fast-run runs/ev-fast --reference-run runs/ev-ref

where the two runs are ``ocnet evaluate --psi 60 80 -80 -60 --theta 45 --samples 50 --seed 0 --out DIR``
without and with ``--integrator reference``.
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from ocnet.files import read_jsonl

CAMPAIGN = ["evaluate", "--psi", "60", "80", "-80", "-60", "--theta", "45", "--samples", "50", "--seed", "0",
            "--no-plot", "--json"]


def fly(out: Path, *extra: str) -> Path:
    subprocess.run([sys.executable, "-m", "ocnet.cli", *CAMPAIGN, "--out", str(out), *extra], check=True,
                   capture_output=True, text=True)
    return out


def outcomes(run: Path) -> list[dict]:
    recs = sorted(read_jsonl(run / "evaluations.jsonl"), key=lambda r: r["index"])
    return [r["outcome"] for r in recs]


def stats(outs: list[dict]) -> dict:
    cqi = np.array([o["cqi_settled"] for o in outs if o["cqi_settled"] is not None])
    return {"captures": sum(o["success"] for o in outs), "samples": len(outs),
            "median_cqi": float(np.median(cqi)), "cqi_iqr": [float(np.percentile(cqi, 25)), float(np.percentile(cqi, 75))],
            "mean_locked_pairs": float(np.mean([o["locked_pairs"] for o in outs])),
            "mean_fuel_per_mu_kg": float(np.mean([o["fuel_per_mu_kg"] for o in outs]))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--fast-run", type=Path, help="a finished fast-integrator campaign (default: fly it)")
    ap.add_argument("--reference-run", type=Path, help="a finished reference-integrator campaign (default: fly it)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        fast_run = args.fast_run or fly(Path(tmp) / "fast")
        ref_run = args.reference_run or fly(Path(tmp) / "reference", "--integrator", "reference")
        fast, ref = outcomes(fast_run), outcomes(ref_run)
    pairs = list(zip(fast, ref))
    both = [(f, r) for f, r in pairs if f["cqi_settled"] is not None and r["cqi_settled"] is not None]
    ratio = np.array([f["cqi_settled"] / r["cqi_settled"] for f, r in both])
    out = {
        "machine": {"platform": platform.platform(), "python": platform.python_version()},
        "command": " ".join(["ocnet", *CAMPAIGN[:-2]]) + " [--integrator reference]",
        "fast": stats(fast), "reference": stats(ref),
        "same_success": sum(f["success"] == r["success"] for f, r in pairs),
        "locked_pairs_within_1": float(np.mean([abs(f["locked_pairs"] - r["locked_pairs"]) <= 1 for f, r in pairs])),
        "cqi_within_2x": float(np.mean((ratio <= 2.0) & (ratio >= 0.5))),
        "cqi_within_5_percent": float(np.mean(np.abs(ratio - 1.0) <= 0.05)),
        "burn_time_largest_relative_difference": float(max(abs(f["burn_time_s"] - r["burn_time_s"]) / r["burn_time_s"]
                                                           for f, r in pairs)),
    }
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
