"""Tutorial 4 — the main job: Case 3 by IPOPT, warm-started BO and verification
============================================================================

IPOPT's answer on the reduced model puts the net's centre of mass on the target with the least fuel,
but the reduced model has no contact and no closing phase, so the pipeline flies it on the full model
first. When it or a seed point around it captures, Bayesian optimisation on the full model refines
locally (the seed cloud, m0 kept above the dry-mass constraint, then 20 evaluations); when none does
— on the paper's tether the net arriving there closes, then leaves the target — the rest of the
initial design (a Latin hypercube over the box) is flown and BO searches the whole box (100 more).
The final answer is the best verified capture.

Run it (from the repository root)::

    python examples/04_case3_pipeline.py          # the CLI's defaults (10 seeds + 10 of the hypercube, then 100)
    python examples/04_case3_pipeline.py --fast   # what CI runs: the same design, 2 evaluations after it

The same from the command line: `ocnet solve --case 3`.
"""

from __future__ import annotations

import argparse
import sys
import shutil
from pathlib import Path

from ocnet.problems.cases import case_study
from ocnet.solvers.bo import BOOptions
from ocnet.solvers.pipeline import Pipeline, PipelineOptions
from ocnet.viz.optimisation import convergence_figure


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--fast", action="store_true", help="a tiny BO budget (CI)")
    parser.add_argument("--out", type=Path, default=Path(sys.argv[0]).resolve().parent / "output" / "04")
    args = parser.parse_args(argv)

    # 1. Options: the BO budget and the seed cloud around IPOPT's answer.
    # (--fast keeps the default design, whose hypercube holds a capture at seed 0, and stops 2 after it)
    bo = BOOptions(init_points=20, budget=2 if args.fast else 100, seed=0)
    options = PipelineOptions(bo=bo, seed_points=10, seed_spread=0.05)

    pipeline = Pipeline(case_study(3), options)

    # 2. Run. IPOPT's answer is saved first (ipopt.json), then every full-model evaluation as it lands.
    out = args.out / ("fast" if args.fast else "full")
    shutil.rmtree(out, ignore_errors=True)
    result = pipeline.run(out, on_ipopt=lambda ip: print(f"IPOPT: {ip.status} in {ip.solve_time_s:.2f} s, "
                                                         f"predicted fuel {ip.fuel_per_mu_kg:.5f} kg"))

    # 3. Both stages side by side.
    d = result.to_dict()
    ip, full, gap = d["ipopt"], d["ipopt"]["full_model"], d["ipopt"]["gap"]
    print(f"IPOPT's answer on the full model: success {full['success']}, CQI {full['cqi_settled']:.2f}, "
          f"N_L {full['locked_pairs']} (fuel gap {100 * gap['fuel_per_mu_kg']['relative']:+.3f} %)")
    a, v = result.bo.best_actions, result.bo.verified
    print(f"final: psi = {tuple(round(p, 1) for p in a.psi_deg)} deg, theta = {a.theta_deg:.1f} deg, "
          f"m0 = {a.m0_kg:.3f} kg, F = {a.thrust_n:.2f} N")
    print(f"fuel per MU {result.bo.best_fuel_per_mu_kg:.5f} kg (IPOPT predicted {ip['fuel_per_mu_kg']:.5f} kg; "
          f"paper 0.058 kg); first verified capture at evaluation {result.bo.first_feasible_evaluation}")
    print(f"structure: m0 - 2.0 kg - fuel = {a.m0_kg - 2.0 - result.bo.best_fuel_per_mu_kg:+.4f} kg, F = {a.thrust_n:.2f} N")
    print(f"verified: success {v.success}, CQI {v.cqi_settled:.2f}, N_L {v.locked_pairs} -> answer {result.bo.answer}")
    print("figure:", convergence_figure({3: result.bo.history_best_fuel}, result.bo.out_dir / "convergence.png",
                                        init_points=result.bo.init_points))
    if result.bo.answer != "verified":
        raise SystemExit("the best point did not verify")


if __name__ == "__main__":
    main()
