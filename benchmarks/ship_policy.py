"""Ship a trained policy: copy a training run's ``policy.zip`` into ``problems/policies/`` and write
its record from the run directories themselves — the training's manifest and result, and the
held-out evaluation of the copied file by ``ocnet evaluate`` (with its own manifest). Refuses a
training or an evaluation made from a dirty tree, or an evaluation of another file.

    ocnet train --budget 2000 --expert-samples 128 --seed 0 --out runs/train-shipped
    ocnet evaluate --policy runs/train-shipped/policy.zip --samples 50 --seed 0 --out runs/eval-shipped
    python benchmarks/ship_policy.py runs/train-shipped runs/eval-shipped
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

from ocnet.problems import SHIPPED_POLICY_PATH
from ocnet.solvers.rl.evaluate import CONTENDERS, file_sha256


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("train_run", type=Path)
    ap.add_argument("eval_run", type=Path)
    args = ap.parse_args()
    train_m = json.loads((args.train_run / "manifest.json").read_text())
    eval_m = json.loads((args.eval_run / "manifest.json").read_text())
    policy = args.train_run / "policy.zip"
    for what, m in (("training", train_m), ("evaluation", eval_m)):
        if not m.get("git_commit") or m["git_commit"].endswith("+dirty"):
            sys.exit(f"the {what} was made from {m.get('git_commit')!r}, not a clean commit")
    if eval_m["command"] != "evaluate --policy" or eval_m["settings"]["policy_sha256"] != file_sha256(policy):
        sys.exit("the evaluation is not an `ocnet evaluate --policy` of this policy.zip")
    result = json.loads((args.train_run / "result.json").read_text())
    evaluation = json.loads((args.eval_run / "result.json").read_text())
    shutil.copyfile(policy, SHIPPED_POLICY_PATH)
    record = {
        "what": "PPO MlpPolicy (actor and critic 2 x 64, tanh) for Case 1 (psi1..psi4, theta), distilled from the "
                "reduced-order IPOPT expert and fine-tuned with PPO on the full model",
        "command": "ocnet " + " ".join(train_m["argv"][1:]),
        "git_commit": train_m["git_commit"],
        "made_utc": train_m["created_utc"],
        "platform": train_m["platform"],
        "package_versions": train_m["versions"],
        "settings": train_m["settings"],
        "policy_sha256": file_sha256(SHIPPED_POLICY_PATH),
        "result": {k: result[k] for k in ("mode", "full_model_episodes", "expert_flights", "ppo_episodes",
                                          "wall_time_s", "pretrain", "success_rate_last_256", "mean_reward_last_256")},
        "paper": {"episodes": 11712, "hours": 511.0, "held_out_success_rate": 0.88, "inference_ms": 41},
        "held_out_evaluation": {
            "command": "ocnet " + " ".join(eval_m["argv"][1:]),
            "git_commit": eval_m["git_commit"],
            "made_utc": eval_m["created_utc"],
            **{who: {k: v for k, v in evaluation[who].items() if k != "per_target"} for who in CONTENDERS},
            "fixed_actions": evaluation["fixed_actions"],
        },
        "made_by": "python benchmarks/ship_policy.py " + " ".join(sys.argv[1:]),
    }
    SHIPPED_POLICY_PATH.with_suffix(".json").write_text(json.dumps(record, indent=2) + "\n")
    print(json.dumps({"shipped": str(SHIPPED_POLICY_PATH), "policy_sha256": record["policy_sha256"],
                      "held_out": {w: record["held_out_evaluation"][w]["captures"]
                                   for w in CONTENDERS}}))


if __name__ == "__main__":
    main()
