"""Policy inference, one decision: SB3's ``predict`` against the actor's mean computed directly
(:func:`ocnet.solvers.rl.evaluate.actor_mean`, what :class:`~ocnet.solvers.rl.evaluate.Policy` uses),
for every shipped policy, timed in the same run on the same observations. Prints one JSON object.

    python benchmarks/bench_inference.py [--repeats 2000] [--targets 500]

Each timing is the median wall time of ``--repeats`` single decisions (observation in, action out, in
[−1, 1]) at the nominal target, after 50 warm-up calls; ``identical`` counts the held-out targets
(seed 0, the whole observation table) on which both give the same action bit for bit.

The feedback policy (``--feedback PATH``, default the shipped ``ppo_feedback.zip`` when there is one)
is timed as the controller flies it: the network alone (NumPy, what
:class:`~ocnet.solvers.control.policy.PolicyGuidance` calls, against SB3's ``predict`` on the same
features), and a whole control call — filter, network, shaping — of the policy's controller and of
the LQR's, each replaying the observations of one LQR mission at the nominal target (default
sensing), the median call over ``--missions`` replays.
"""

from __future__ import annotations

import argparse
import json
import platform
from pathlib import Path

import numpy as np

from ocnet.problems import FEEDBACK_POLICY_PATH, decision_policies
from ocnet.problems.targets import HELD_OUT, NAMES, TargetDistribution, nominal_params, observe
from ocnet.solvers.rl.evaluate import Policy, decision_ms


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=2000, help="timed decisions per policy and method")
    ap.add_argument("--targets", type=int, default=500, help="held-out targets on which the actions are compared")
    ap.add_argument("--feedback", type=Path, default=None, help="a feedback policy's zip (default the shipped one)")
    ap.add_argument("--missions", type=int, default=20, help="replays of the mission per feedback controller")
    args = ap.parse_args()
    import torch

    nominal = observe(nominal_params())
    held_out = [observe(p) for p in TargetDistribution(NAMES).sample(args.targets, 0, HELD_OUT)]
    out = {"machine": platform.machine(), "python": platform.python_version(), "torch": torch.__version__,
           "torch_threads": torch.get_num_threads(), "repeats": args.repeats, "policies": {}}
    for path in decision_policies():
        policy = Policy(path)
        sb3 = decision_ms(policy.predicted_action, nominal, args.repeats)
        direct = decision_ms(policy.action, nominal, args.repeats)
        same = sum(bool(np.array_equal(policy.predicted_action(o), policy.action(o))) for o in held_out)
        out["policies"][path.name] = {"sb3_predict_ms": round(sb3, 4), "actor_mean_ms": round(direct, 4),
                                      "speed_up": round(sb3 / direct, 2), "identical": f"{same}/{len(held_out)}"}
    feedback = args.feedback or (FEEDBACK_POLICY_PATH if FEEDBACK_POLICY_PATH.exists() else None)
    if feedback is not None:
        out["feedback"] = feedback_timings(Path(feedback), args.repeats, args.missions)
    print(json.dumps(out, indent=2))


def feedback_timings(path: Path, repeats: int, missions: int) -> dict:
    """The feedback policy's network and its whole control call against the LQR's (module docstring)."""
    import statistics
    import time

    from stable_baselines3 import PPO

    from ocnet import Scenario, simulate
    from ocnet.problems import guidance_nominal_plan
    from ocnet.sensing import NoisySensor
    from ocnet.solvers.control import design_controller
    from ocnet.solvers.control.policy import load_policy

    sc, plan = Scenario(), guidance_nominal_plan()
    lqr = design_controller("lqr", sc, plan)
    seen = []

    class Recording:
        control_period_s = lqr.control_period_s

        def reset(self, scenario, p):
            lqr.reset(scenario, p)

        def __call__(self, obs):
            seen.append(obs)
            return lqr(obs)

    simulate(sc, plan, controller=Recording(), sensor=NoisySensor(sc.sensing, [0, 0, 0]))
    policy = design_controller(f"policy:{path}", sc, plan)

    def per_call_ms(controller) -> float:
        times = []
        for _ in range(missions):
            controller.reset(sc, plan.to_plan())
            for obs in seen:
                t0 = time.perf_counter()
                controller(obs)
                times.append(time.perf_counter() - t0)
        return 1e3 * statistics.median(times)

    policy.reset(sc, plan.to_plan())
    features = policy.features(seen[0])
    model = PPO.load(path, device="cpu")
    net = load_policy(path)
    return {"policy": str(path), "calls_per_mission": len(seen),
            "network_numpy_ms": round(decision_ms(net, features, repeats), 4),
            "network_sb3_predict_ms": round(decision_ms(lambda f: model.predict(f, deterministic=True), features,
                                                        repeats), 4),
            "policy_control_call_ms": round(per_call_ms(policy), 4),
            "lqr_control_call_ms": round(per_call_ms(lqr), 4)}


if __name__ == "__main__":
    main()
