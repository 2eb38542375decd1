"""Tutorial 8 — a learned feedback controller: the LQR distilled into a PPO policy by DAgger
===========================================================================================

The policy steers the MUs through the control hook, every control period.

The closed loop's environment is one full-model mission stepped one control period at a time: the
observation is the Kalman filter's estimate of the net's deviation from the guidance nominal path
(and where in the burn it is), the action the common thrust correction of the four MUs, the reward
the paper's at the end. This tutorial looks at one episode, trains a small policy by DAgger from the
LQR (round 0 flies the LQR, later rounds the student, the LQR labelling every state the student
reaches) with a short PPO fine-tuning, compares the gains the policy learnt with the LQR's, and flies
the LQR and the policies — the one just trained, and the shipped one — on the same held-out targets
of the paper's whole table.

Run it (from the repository root)::

    python examples/08_feedback_policy.py          # 4 DAgger rounds of 8 missions, 8 held-out targets
    python examples/08_feedback_policy.py --fast   # what CI runs: 2 rounds of 2 missions, 2 targets
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from ocnet import Scenario
from ocnet.problems import FEEDBACK_POLICY_PATH, guidance_nominal_plan
from ocnet.problems.targets import NAMES, TargetDistribution
from ocnet.solvers.closed_loop import closed_loop_campaign
from ocnet.solvers.control import design_controller
from ocnet.solvers.control.policy import ACTIONS, FEATURES
from ocnet.solvers.rl.feedback import FeedbackOptions, train_feedback
from ocnet.solvers.rl.feedback_env import FeedbackEnv
from ocnet.viz.learning import feedback_gains


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--fast", action="store_true", help="2 DAgger rounds of 2 missions, 2 targets (CI)")
    parser.add_argument("--out", type=Path, default=Path(sys.argv[0]).resolve().parent / "output" / "08")
    parser.add_argument("--workers", type=int, default=None, help="missions flown at once (default: all cores)")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)

    # 1. One episode: every step is one control period (0.1 s) of the full model, the LQR's action taken.
    env = FeedbackEnv()
    obs, info = env.reset(seed=0)
    print(f"observation {FEATURES}\n  at the first call {[round(float(x), 3) for x in obs]}")
    print(f"action {ACTIONS}, each in [-1, 1] of 2F; the LQR's here "
          f"{[round(float(x), 3) for x in info['expert_action']]}")
    steps, done = 0, False
    while not done:
        obs, reward, done, _, info = env.step(info.get("expert_action"))
        steps += 1
    print(f"episode: {steps} steps, captured {info['success']}, reward {reward:.2f} (the paper's, at the end)")

    # 2. DAgger from the LQR, then PPO: a run directory that resumes (run it again: nothing is flown twice).
    rounds, per_round = (2, 2) if args.fast else (4, 8)
    opts = FeedbackOptions(budget=rounds * per_round + (2 if args.fast else 16), rounds=rounds,
                           round_missions=per_round, n_steps=32 if args.fast else 128, n_envs=args.workers)
    run_dir = args.out / ("train-fast" if args.fast else "train")
    res = train_feedback(run_dir, opts, resume=(run_dir / "manifest.json").exists())
    for r in res["rounds"]:
        print(f"  DAgger round {r['round']} flown by the {r['flown_by']}: {r['successes']}/{r['missions']} captured; "
              f"student fitted on {r['samples']} labels (MSE {r['actor_mse']:.1e})")
    print(f"  PPO: {res['ppo_episodes']} episodes; {res['full_model_missions']} full-model missions in all")

    # 3. What the policy learnt: its gains on the nominal path against the LQR's scheduled gains.
    base, plan = Scenario(), guidance_nominal_plan()
    mine = design_controller(f"policy:{res['policy']}", base, plan)
    learnt = {"this run": mine.learnt_gains()}
    if FEEDBACK_POLICY_PATH.exists():
        learnt["shipped policy"] = design_controller(f"policy:{FEEDBACK_POLICY_PATH}", base, plan).learnt_gains()
    for name, g in learnt.items():
        err = np.linalg.norm(g - mine.gains) / np.linalg.norm(mine.gains)
        print(f"  {name}: learnt gains within {100 * err:.0f} % of the LQR's (Frobenius norm over the schedule)")
    feedback_gains(mine.schedule_s, mine.gains, learnt, args.out / "gains.png")

    # 4. The same held-out targets and sensor noise for the LQR and the policies.
    controllers = ["lqr", f"policy:{res['policy']}"] + ([f"policy:{FEEDBACK_POLICY_PATH}"]
                                                         if FEEDBACK_POLICY_PATH.exists() else [])
    n = 2 if args.fast else 8
    camp = args.out / f"campaign-{n}"
    out = closed_loop_campaign(plan, controllers, samples=n, seed=0, scenario=base,
                               distribution=TargetDistribution(vary=NAMES), sensing=base.sensing, out_dir=camp,
                               resume=(camp / "manifest.json").exists(), workers=args.workers)
    for name, r in out["controllers"].items():
        label = "shipped policy" if name.endswith(FEEDBACK_POLICY_PATH.name) else (
            "this run's policy" if name.startswith("policy:") else name)
        print(f"  {label:18} {r['successes']}/{r['samples']} captures, mean fuel {r['mean_fuel_per_mu_kg']:.4f} kg/MU, "
              f"{r['controller_ms_per_call']:.3f} ms per call")


if __name__ == "__main__":
    main()
