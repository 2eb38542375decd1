"""Fly the capture dataset, refine it where the planner goes, fit the learned CQI / N_L / capture models
and (with ``--write``) ship them.

    python benchmarks/ship_capture_model.py [--samples 3000] [--rounds 3] [--seed 0] [--data runs/capture-data] [--write]

1. ``--samples`` random decisions over the case boxes and the Z range flown on the full model
   (:func:`ocnet.solvers.capture_data.capture_dataset`) into ``--data``;
2. ``--rounds`` refinement rounds: the model fitted so far is handed to IPOPT, and its answers (and
   perturbations of them) are flown on training targets (``--data/round<r>/``,
   :func:`~ocnet.solvers.capture_data.refinement_proposals`);
3. the final fit on everything (every fifth record of each group held out), calibration printed as
   JSON, the reliability figure written to ``--data/capture_model_reliability.png`` and, with
   ``--write``, the model to ``problems/models/capture_model.json`` and its figure to
   ``docs/figures/capture_model_reliability.png`` (the shipped model's).

Every flight is appended as it finishes: run the same command again after a kill and nothing is flown
twice. The reduced model's closing features of each group are cached in ``--data`` (keyed by the
reduced model's source, so a changed reduced model recomputes them).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

import numpy as np

from ocnet import Scenario
from ocnet.errors import refusals


def features(records, base, cache: Path) -> dict:
    """The closing features and labels of ``records``, cached in ``cache`` (an .npz)."""
    import ocnet.solvers.capture_model as cm
    import ocnet.solvers.reduced as red
    from ocnet.solvers.capture_fit import dataset_arrays

    key = hashlib.sha256((Path(red.__file__).read_text() + repr(cm.FEATURES) + str(len(records))).encode()).hexdigest()
    if cache.exists():
        z = np.load(cache, allow_pickle=False)
        if str(z["key"]) == key:
            return {k: z[k] for k in z.files if k != "key"}
    arrays = dataset_arrays(records, base)
    np.savez(cache, key=key, **arrays)
    return arrays


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=3000)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--data", default="runs/capture-data")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--fly-only", action="store_true", help="fly the base dataset and stop")
    ap.add_argument("--write", action="store_true")
    args = ap.parse_args()
    from tqdm import tqdm

    from ocnet.runs import RunDir
    from ocnet.solvers.capture_data import capture_dataset, fly_records, refinement_proposals
    from ocnet.solvers.capture_fit import fit_capture_model

    base = Scenario()
    data = Path(args.data)
    command = " ".join(["python", *sys.argv])

    def bar(total, desc):
        b = tqdm(total=total, unit="mission", desc=desc, file=sys.stderr)

        def progress(done, n):
            b.n = done
            b.refresh()
        return b, progress

    b, progress = bar(args.samples, "base")
    resume = data.exists() and any(data.iterdir())
    records = capture_dataset(args.samples, args.seed, data, scenario=base, resume=resume, workers=args.workers,
                              progress=progress)
    b.close()
    if args.fly_only:
        print(json.dumps({"flights": len(records)}))
        return 0
    groups = {"base": features(records, base, data / "features_base.npz")}
    parent = RunDir.open(data, "capture-data", {"samples": args.samples, "seed": args.seed, "scenario": base.to_dict()},
                         resume=True)
    for r in range(1, args.rounds + 1):
        model_path = data / f"model_before_round{r}.json"
        run = parent.child(f"round{r}", "capture-data (refinement)", {"round": r, "seed": args.seed}, seed=args.seed)
        if run.exists("proposals.json"):  # this round was proposed (from the model saved before it) already
            prop = run.read_json("proposals.json")
        else:
            fit_capture_model(groups, seed=args.seed, command=command, scenario=base).save(model_path)
            decisions, targets = refinement_proposals(model_path, r, args.seed, base, args.workers)
            prop = {"decisions": [d.to_dict() for d in decisions], "targets": targets}
            run.write_json("proposals.json", prop)
        from ocnet import Actions

        decisions = [Actions.from_dict(d) for d in prop["decisions"]]
        b, progress = bar(len(decisions), f"round {r}")
        recs = fly_records(run, "evaluations.jsonl", decisions, prop["targets"], base, workers=args.workers,
                           progress=progress)
        b.close()
        groups[f"round{r}"] = features(recs, base, run.path / "features.npz")
        captures = sum(1 for x in recs if x.get("outcome", {}).get("success"))
        print(json.dumps({"round": r, "flights": len(recs), "captures": captures}), file=sys.stderr)
    model = fit_capture_model(groups, seed=args.seed, command=command, scenario=base)
    from ocnet.viz.optimisation import reliability_figure

    part = "refinement" if "refinement" in model.calibration else "base"
    curves = ({f"P(capture), {k}": model.calibration[k]["capture"]["reliability"]
               for k in ("base", "refinement") if k in model.calibration}
              | {f"P(N_L >= 8), {part}": model.calibration[part]["locks_ok"]["reliability"]})
    reliability_figure(curves, str(data / "capture_model_reliability.png"))
    if args.write:
        from ocnet.problems import CAPTURE_MODEL_PATH

        model.save(CAPTURE_MODEL_PATH)
        reliability_figure(curves, "docs/figures/capture_model_reliability.png")
        print(f"wrote {CAPTURE_MODEL_PATH} and docs/figures/capture_model_reliability.png", file=sys.stderr)
    print(json.dumps(model.calibration))
    return 0


if __name__ == "__main__":
    with refusals("ship_capture_model"):
        raise SystemExit(main())
