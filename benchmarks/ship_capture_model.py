"""Fly the capture dataset, fit the learned CQI / N_L / capture models and (with ``--write``) ship them.

    python benchmarks/ship_capture_model.py [--samples 3000] [--seed 0] [--data runs/capture-data] [--write]

The flights (``ocnet.solvers.capture_data``) go to ``--data`` (resumable: run the same command again
after a kill); the fit (``ocnet.solvers.capture_model``) uses the flights of seed streams apart from a
held-out fifth, on which the calibration is reported. ``--write`` writes the fitted models, their
calibration and this provenance to ``problems/models/capture_model.json``; the reliability figure goes
to ``docs/figures/capture_model_reliability.png``. Prints the calibration as JSON.
"""

from __future__ import annotations

import argparse
import json
import sys

from ocnet import Scenario


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=3000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--data", default="runs/capture-data")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--fly-only", action="store_true", help="fly the dataset and stop")
    ap.add_argument("--write", action="store_true")
    args = ap.parse_args()
    from pathlib import Path

    from tqdm import tqdm

    from ocnet.solvers.capture_data import capture_dataset

    base = Scenario()
    bar = tqdm(total=args.samples, unit="mission", file=sys.stderr)

    def progress(done: int, total: int) -> None:
        bar.n = done
        bar.refresh()

    resume = Path(args.data).exists() and any(Path(args.data).iterdir())
    records = capture_dataset(args.samples, args.seed, args.data, scenario=base, resume=resume,
                              workers=args.workers, progress=progress)
    bar.close()
    if args.fly_only:
        print(json.dumps({"flights": len(records)}))
        return 0
    from ocnet.solvers.capture_model import fit_and_report

    report = fit_and_report(records, base, seed=args.seed, command=" ".join(["python", *sys.argv]),
                            write=args.write)
    print(json.dumps(report))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
