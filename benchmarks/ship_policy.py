"""Ship a trained policy: copy a training run's ``policy.zip`` into ``problems/policies/NAME.zip``
and write its record (``NAME.json``) from the run directories themselves — the training's manifest
and result, and the held-out evaluation of the copied file by ``ocnet evaluate`` (with its own
manifest). Refuses a training or an evaluation made from a dirty tree, or an evaluation of another
file. ``NAME`` defaults to ``ppo_case1``, the policy ``ocnet evaluate`` flies by default.

    ocnet train --budget 2000 --expert-samples 128 --seed 0 --out runs/train-shipped
    ocnet evaluate --policy runs/train-shipped/policy.zip --samples 50 --seed 0 --out runs/eval-shipped
    python benchmarks/ship_policy.py runs/train-shipped runs/eval-shipped
    python benchmarks/ship_policy.py runs/train-table2 runs/eval-table2-seed0 --name ppo_case2_table

A feedback policy (``ocnet train --feedback``) ships with ``--feedback`` and its closed-loop
evaluations (``ocnet evaluate --controller lqr policy:TRAIN/policy.zip``, one run per seed); its
record holds, per seed, the policy's and its expert's captures and fuel on the same targets:

    python benchmarks/ship_policy.py runs/feedback runs/feedback-eval-seed0 runs/feedback-eval-seed1 \
        runs/feedback-eval-seed2 --feedback --name ppo_feedback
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
from ocnet.files import file_sha256
from ocnet.solvers.rl.evaluate import CONTENDERS


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("train_run", type=Path)
    ap.add_argument("eval_run", type=Path, nargs="+")
    ap.add_argument("--name", default="ppo_case1", help="the shipped file's name, without .zip (default ppo_case1)")
    ap.add_argument("--feedback", action="store_true", help="a feedback policy with its closed-loop evaluations")
    args = ap.parse_args()
    if args.feedback:
        return ship_feedback(args)
    with refusals("ship_policy"):
        if len(args.eval_run) != 1:
            raise OcnetInputError("eval_run", "a one-decision policy ships with one evaluation run")
        args.eval_run = args.eval_run[0]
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


def _clean(field: str, what: str, manifest: dict) -> None:
    if not manifest.get("git_commit") or manifest["git_commit"].endswith("+dirty"):
        raise OcnetInputError(field, f"the {what} was made from {manifest.get('git_commit')!r}, not a clean commit")


def ship_feedback(args: argparse.Namespace) -> None:
    """Ship a feedback policy with the closed-loop evaluations of exactly its file (module docstring)."""
    with refusals("ship_policy"):
        if not args.name.replace("_", "").isalnum():
            raise OcnetInputError("--name", f"{args.name!r}: letters, digits and _ only")
        train = RunDir.read(args.train_run, "train --feedback", field="train_run")
        _clean("train_run", "training", train.manifest)
        policy = args.train_run / "policy.zip"
        sha = file_sha256(policy)
        evals = []
        for path in args.eval_run:
            ev = RunDir.read(path, "evaluate", field="eval_run")
            _clean("eval_run", "evaluation", ev.manifest)
            named = [c for c, h in ev.manifest["settings"].get("policies", {}).items() if h == sha]
            if len(named) != 1 or "lqr" not in ev.manifest["settings"]["controllers"]:
                raise OcnetInputError("eval_run", f"{path} is not an `ocnet evaluate --controller lqr policy:...` of "
                                                  "this policy.zip")
            evals.append((ev, named[0]))
    target = POLICY_DIR / f"{args.name}.zip"
    shutil.copyfile(policy, target)
    result = train.read_json("result.json")
    m = train.manifest
    per_seed = []
    for ev, name in evals:
        summary = ev.read_json("summary.json")
        keep = ("samples", "successes", "success_rate", "mean_fuel_per_mu_kg", "max_fuel_per_mu_kg",
                "min_final_mu_mass_kg", "below_dry_mass", "diverged", "controller_ms_per_call")
        per_seed.append({"seed": summary["seed"], "command": "ocnet " + " ".join(ev.manifest["argv"][1:]),
                         "git_commit": ev.manifest["git_commit"], "made_utc": ev.manifest["created_utc"],
                         "policy": {k: summary["controllers"][name][k] for k in keep},
                         "lqr": {k: summary["controllers"]["lqr"][k] for k in keep}})
    record = {
        "what": "PPO MlpPolicy (actor and critic 2 x 64, tanh), a feedback controller on the LQR's Kalman filter: "
                "the common thrust correction from the filtered deviation from the guidance nominal path, "
                f"distilled by DAgger from the {result['expert']} over targets varying {', '.join(result['vary'])} "
                "and fine-tuned with PPO on the full model",
        "vary": result["vary"],
        "command": "ocnet " + " ".join(m["argv"][1:]),
        "git_commit": m["git_commit"], "made_utc": m["created_utc"], "platform": m["platform"],
        "package_versions": m["versions"], "settings": m["settings"], "policy_sha256": file_sha256(target),
        "result": {k: result[k] for k in ("mode", "expert", "dagger_missions", "ppo_episodes", "full_model_missions",
                                          "rounds", "critic", "ppo_success_rate", "wall_time_s")},
        "held_out_evaluation": per_seed,
        "made_by": "python benchmarks/ship_policy.py " + " ".join(sys.argv[1:]),
    }
    target.with_suffix(".json").write_text(json.dumps(record, indent=2) + "\n")
    print(json.dumps({"shipped": str(target), "policy_sha256": record["policy_sha256"],
                      "held_out": {s["seed"]: {"policy": s["policy"]["successes"], "lqr": s["lqr"]["successes"]}
                                   for s in per_seed}}))


if __name__ == "__main__":
    main()
