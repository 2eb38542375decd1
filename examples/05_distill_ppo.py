"""Tutorial 5 — a PPO policy distilled from the IPOPT expert, fine-tuned on the full model
=======================================================================================

The paper trained PPO from scratch: 11 712 episodes, 511 h. ocnet has an optimiser that solves a
target in a second, so it uses it as the teacher:

1. the expert: for each of N training targets (Z position U(-55, -45) m) IPOPT solves Case 1 on the
   reduced model and the answer is flown on the full model, so its real reward is known;
2. behaviour cloning: PPO's actor mean regresses the expert's captures, its critic the expert's
   rewards; the exploration noise is then set small on purpose;
3. PPO fine-tunes on the full model (one environment per core) until the episode budget is spent;
4. the policy, the fixed Case 1 optimum and the expert are flown on the same held-out targets.

Run it (from the repository root)::

    python examples/05_distill_ppo.py           # the shipped policy's recipe: 2000 episodes (~15 min on 2 cores)
    python examples/05_distill_ppo.py --fast    # what CI runs: 18 episodes, 1 held-out target, the
                                                # shipped fixed actions as the only contenders

The same from the command line: `ocnet train --budget 2000`, then `ocnet evaluate --policy DIR/policy.zip`.
"""

from __future__ import annotations

import argparse
import sys
import shutil
from pathlib import Path

from ocnet.solvers.rl.distil import TrainOptions, train
from ocnet.solvers.rl.evaluate import CONTENDERS, compare


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--fast", action="store_true", help="a tiny budget (CI)")
    parser.add_argument("--out", type=Path, default=Path(sys.argv[0]).resolve().parent / "output" / "05")
    args = parser.parse_args(argv)
    out = args.out / ("fast" if args.fast else "full")
    shutil.rmtree(out, ignore_errors=True)

    # 1-3. Expert, cloning and fine-tuning in one call; every episode lands in episodes.jsonl as it goes.
    options = (TrainOptions(budget=18, expert_samples=2, n_steps=8, n_envs=1) if args.fast
               else TrainOptions(budget=2000, expert_samples=128))
    result = train(out / "train", options, progress=lambda n, total: print(f"\r  {n}/{total} (expert targets, then PPO episodes)", end="",
                                                                           flush=True))
    print()
    print(f"trained: {result['full_model_episodes']} full-model episodes ({result['expert_flights']} expert flights), "
          f"{result['wall_time_s'] / 60:.1f} min; cloned {result['pretrain']['cloned_samples']} expert captures "
          f"(actor MSE {result['pretrain']['actor_mse']:.2e})")

    # 4. The robustness study on held-out targets (their seed stream is not the training one).
    samples = 1 if args.fast else 50
    # the full run also flies the two per-target planners (IPOPT solves per target); the fast one skips them
    against = ("fixed_optimum", "known_good", "robust") if args.fast else CONTENDERS[1:]
    res = compare(result["policy"], out / "evaluate", samples=samples, seed=0, against=against,
                  workers=1 if args.fast else None)

    for who, label in res["contenders"].items():
        r = res[who]
        print(f"  {label:22} {r['captures']}/{r['samples']} captures, mean fuel {r['mean_fuel_per_mu_kg']:.4f} kg, "
              f"mean reward {r['mean_reward']:.2f}")
    print(f"  best fixed action here: {res['contenders'][res['best_fixed']['who']]}; the policy's mean reward is "
          f"{'above' if res['best_fixed']['policy_above'] else 'not above'} it")
    print(f"  policy inference {res['policy']['inference_ms']:.3f} ms per decision (paper: 41 ms)")


if __name__ == "__main__":
    main()
