"""Ship a trained policy: copy a training run's ``policy.zip`` into ``problems/policies/NAME.zip``
and write its record (``NAME.json``) from the run directories themselves — the training's manifest
and result, and the held-out evaluation of the copied file by ``ocnet evaluate`` (with its own
manifest). Refuses a training or an evaluation made from a dirty tree, or an evaluation of another
file. ``NAME`` defaults to ``ppo_case1``, the policy ``ocnet evaluate`` flies by default.

    ocnet train --budget 2000 --expert-samples 128 --seed 0 --out runs/train-shipped
    ocnet evaluate --policy runs/train-shipped/policy.zip --samples 50 --seed 0 --out runs/eval-shipped
    python benchmarks/ship_policy.py runs/train-shipped runs/eval-shipped
    python benchmarks/ship_policy.py runs/train-table2 runs/eval-table2-seed0 --name ppo_case2_table
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

from ocnet.errors import OcnetInputError, refusals
from ocnet.problems import POLICY_DIR
from ocnet.problems.cases import case_study
from ocnet.runs import RunDir
from ocnet.solvers.rl.evaluate import CONTENDERS, file_sha256


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("train_run", type=Path)
    ap.add_argument("eval_run", type=Path)
    ap.add_argument("--name", default="ppo_case1", help="the shipped file's name, without .zip (default ppo_case1)")
    args = ap.parse_args()
    with refusals("ship_policy"):
        if not args.name.replace("_", "").isalnum():
            raise OcnetInputError("--name", f"{args.name!r}: letters, digits and _ only")
        train = RunDir.read(args.train_run, "train", field="train_run")
        ev = RunDir.read(args.eval_run, "evaluate --policy", field="eval_run")
        train_m, eval_m = train.manifest, ev.manifest
        for field, what, m in (("train_run", "training", train_m), ("eval_run", "evaluation", eval_m)):
            if not m.get("git_commit") or m["git_commit"].endswith("+dirty"):
                raise OcnetInputError(field, f"the {what} was made from {m.get('git_commit')!r}, not a clean commit")
        policy = args.train_run / "policy.zip"
        if eval_m["settings"].get("policy_sha256") != file_sha256(policy):
            raise OcnetInputError("eval_run", "not an `ocnet evaluate --policy` of this policy.zip")
    target = POLICY_DIR / f"{args.name}.zip"
    result, evaluation = train.read_json("result.json"), ev.read_json("result.json")
    shutil.copyfile(policy, target)
    case = case_study(result.get("case", 1))
    vary = result.get("vary", ["z_position_m"])
    anchors = train_m["settings"]["expert"].get("anchors") or []
    expert = (f"the shipped plans {', '.join(anchors)} aimed at each target by the reduced model, then the "
              "reduced-order IPOPT expert" if anchors else "the reduced-order IPOPT expert")
    record = {
        "what": f"PPO MlpPolicy (actor and critic 2 x 64, tanh) for {case.title} ({', '.join(case.names)}) over targets "
                f"varying {', '.join(vary)}, distilled from {expert} and fine-tuned with PPO on the full model",
        "case": case.number,
        "vary": vary,
        "command": "ocnet " + " ".join(train_m["argv"][1:]),
        "git_commit": train_m["git_commit"],
        "made_utc": train_m["created_utc"],
        "platform": train_m["platform"],
        "package_versions": train_m["versions"],
        "settings": train_m["settings"],
        "policy_sha256": file_sha256(target),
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
    target.with_suffix(".json").write_text(json.dumps(record, indent=2) + "\n")
    print(json.dumps({"shipped": str(target), "policy_sha256": record["policy_sha256"],
                      "held_out": {w: record["held_out_evaluation"][w]["captures"]
                                   for w in CONTENDERS}}))


if __name__ == "__main__":
    main()
