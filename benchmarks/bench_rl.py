"""The learning task's figures: distilled against from-scratch PPO at the same simulator budget, and
the robustness study of a policy. Prints one JSON object.

    python benchmarks/bench_rl.py --distilled runs/train-distilled --scratch runs/train-scratch \\
        --evaluations runs/eval-distilled runs/eval-scratch --figures docs/figures

Reads finished ``ocnet train`` and ``ocnet evaluate --policy`` run directories; draws the paper's
reward-curve figure for both runs (``rewards.png``) and the distribution figures of the first
evaluation (``captures_vs_z.png``, ``capture_positions.png``).
"""

from __future__ import annotations

import argparse
import json
import platform
from pathlib import Path

import numpy as np

from ocnet.files import read_jsonl
from ocnet.viz.learning import distribution_figures, reward_curves


def run_summary(d: Path) -> dict:
    res = json.loads((d / "result.json").read_text())
    eps = read_jsonl(d / "episodes.jsonl")
    ppo = [e for e in eps if e["phase"] == "ppo"]
    out = {k: res[k] for k in ("mode", "episodes", "expert_flights", "ppo_episodes", "wall_time_s", "expert_time_s")}
    for name, part in (("first_256_ppo", ppo[:256]), ("last_256_ppo", ppo[-256:])):
        out[name] = {"success_rate": float(np.mean([e["success"] for e in part])) if part else None,
                     "mean_reward": float(np.mean([e["reward"] for e in part])) if part else None}
    exp = [e for e in eps if e["phase"] == "expert"]
    if exp:
        out["expert"] = {"samples": len(exp), "success_rate": float(np.mean([e["success"] for e in exp]))}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--distilled", type=Path, required=True)
    ap.add_argument("--scratch", type=Path, required=True)
    ap.add_argument("--evaluations", type=Path, nargs="*", default=[])
    ap.add_argument("--figures", type=Path, help="where to write the figures")
    args = ap.parse_args()
    out = {"machine": {"platform": platform.platform(), "python": platform.python_version()},
           "distilled": run_summary(args.distilled), "from_scratch": run_summary(args.scratch), "evaluations": {}}
    for d in args.evaluations:
        r = json.loads((d / "result.json").read_text())
        out["evaluations"][str(d)] = {k: {kk: vv for kk, vv in r[k].items() if kk != "per_target"}
                                      for k in r["contenders"]}
    if args.figures is not None:
        reward_curves({"distilled (expert + PPO)": read_jsonl(args.distilled / "episodes.jsonl"),
                       "PPO from scratch": read_jsonl(args.scratch / "episodes.jsonl")},
                      args.figures / "rewards.png")
        if args.evaluations:
            distribution_figures(json.loads((args.evaluations[0] / "result.json").read_text()), args.figures)
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
