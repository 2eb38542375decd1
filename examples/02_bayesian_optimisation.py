"""Tutorial 2 — fuel-optimal thrust angles by Bayesian optimisation (Case 1)
=========================================================================

A case study is an object that says what is decided (variables and bounds), what is minimised (fuel
per MU) and what must hold (settled CQI <= 2.5, N_L >= 8, m_f >= 2.0 kg). The optimiser only sees its
unit box; every point it proposes is a whole mission on the full model, logged as it finishes.

Run it (from the repository root)::

    python examples/02_bayesian_optimisation.py          # 40 initial points + 60 iterations (~1 min)
    python examples/02_bayesian_optimisation.py --fast   # what CI runs: 12 + 6

The paper's budget (80 + 500) is `ocnet solve --case 1`.
"""

from __future__ import annotations

import argparse
import sys
import shutil
from pathlib import Path

from ocnet.problems import known_good_actions
from ocnet.problems.cases import case_study
from ocnet.solvers.bo import BayesianOptimisation, BOOptions
from ocnet.viz.optimisation import convergence_figure


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--fast", action="store_true", help="a tiny budget (CI)")
    parser.add_argument("--out", type=Path, default=Path(sys.argv[0]).resolve().parent / "output" / "02")
    args = parser.parse_args(argv)

    # 1. The problem: Case 1 (four in-plane angles and theta; m0 = 2.5 kg, F = 8.9 N fixed).
    case = case_study(1, bounds="default")
    for v in case.variables:
        print(f"  {v.name:<10} in [{v.lo:g}, {v.hi:g}] {v.unit}")

    # 2. The solver, built up from its options; warm-started from a known capture.
    options = BOOptions(init_points=12, budget=6, seed=0) if args.fast else BOOptions(init_points=40, budget=60, seed=0)
    bo = BayesianOptimisation(case, options, warm_start=[known_good_actions()])

    # 3. Solve. Each evaluation lands in out/evaluations.jsonl; resume=True would continue a killed run
    #    (a run directory is never overwritten: this tutorial starts its own afresh).
    out = args.out / ("fast" if args.fast else "full")
    shutil.rmtree(out, ignore_errors=True)
    result = bo.run(out, progress=lambda n, total, best: print(f"\r  {n}/{total} missions, best feasible "
                                                                 f"{best if best is None else round(best, 4)} kg",
                                                                 end="", flush=True))
    print()

    # 4. The answer, re-flown on the full model.
    a, v = result.best_actions, result.verified
    print(f"best: psi = {tuple(round(p, 1) for p in a.psi_deg)} deg, theta = {a.theta_deg:.1f} deg")
    print(f"fuel per MU {result.best_fuel_per_mu_kg:.4f} kg (paper's Case 1 optimum, its own model: 0.079 kg)")
    print(f"verified: success {v.success}, CQI {v.cqi_settled:.2f}, N_L {v.locked_pairs} -> answer {result.answer}")
    print("figure:", convergence_figure({case.number: result.history_best_fuel}, out / "convergence.png",
                                        init_points=options.init_points))
    if result.answer != "verified":
        raise SystemExit("the best point did not verify")


if __name__ == "__main__":
    main()
