"""Policy inference, one decision: SB3's ``predict`` against the actor's mean computed directly
(:func:`ocnet.solvers.rl.evaluate.actor_mean`, what :class:`~ocnet.solvers.rl.evaluate.Policy` uses),
for every shipped policy, timed in the same run on the same observations. Prints one JSON object.

    python benchmarks/bench_inference.py [--repeats 2000] [--targets 500]

Each timing is the median wall time of ``--repeats`` single decisions (observation in, action out, in
[−1, 1]) at the nominal target, after 50 warm-up calls; ``identical`` counts the held-out targets
(seed 0, the whole observation table) on which both give the same action bit for bit.
"""

from __future__ import annotations

import argparse
import json
import platform

import numpy as np

from ocnet.problems import POLICY_DIR
from ocnet.problems.targets import HELD_OUT, NAMES, TargetDistribution, nominal_params, observe
from ocnet.solvers.rl.evaluate import Policy, decision_ms


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=2000, help="timed decisions per policy and method")
    ap.add_argument("--targets", type=int, default=500, help="held-out targets on which the actions are compared")
    args = ap.parse_args()
    import torch

    nominal = observe(nominal_params())
    held_out = [observe(p) for p in TargetDistribution(NAMES).sample(args.targets, 0, HELD_OUT)]
    out = {"machine": platform.machine(), "python": platform.python_version(), "torch": torch.__version__,
           "torch_threads": torch.get_num_threads(), "repeats": args.repeats, "policies": {}}
    for path in sorted(POLICY_DIR.glob("*.zip")):
        policy = Policy(path)
        sb3 = decision_ms(policy.predicted_action, nominal, args.repeats)
        direct = decision_ms(policy.action, nominal, args.repeats)
        same = sum(bool(np.array_equal(policy.predicted_action(o), policy.action(o))) for o in held_out)
        out["policies"][path.name] = {"sb3_predict_ms": round(sb3, 4), "actor_mean_ms": round(direct, 4),
                                      "speed_up": round(sb3 / direct, 2), "identical": f"{same}/{len(held_out)}"}
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
