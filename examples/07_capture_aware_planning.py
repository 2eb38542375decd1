"""Tutorial 7 — capture-aware planning: IPOPT with learned CQI / N_L constraints, and a robust plan
================================================================================================

The reduced-order model cannot compute the settled CQI or N_L (it has no contact and no closing), but
it predicts the state at the closing instant, after which the full model's capture phase is fixed.
ocnet ships models of the full model's outcome over that state (fitted on thousands of full-model
flights, refined where the planner goes; `python benchmarks/ship_capture_model.py` remakes them), as
CasADi expressions inside the NLP. This tutorial

1. prints the shipped models' calibration on their held-out flights (and draws the reliability plot),
2. solves Case 1 with the hand-set geometric stand-ins and with the learned constraints, and flies
   both answers on the full model,
3. solves a robust Case 1 plan — one decision flown by the reduced model against several targets over
   the paper's ± 5 m Z range — and verifies it on held-out full-model targets,
4. solves the same robust plan by BO on the full model (every evaluation the decision flown against
   21 targets over the range, feasible when it captures them all) and verifies it the same way: the
   plan RESULTS.md reports (96–98 % of held-out targets), about 6 minutes on 2 cores.

Run it (from the repository root)::

    python examples/07_capture_aware_planning.py          # both robust plans verified on 50 held-out targets
    python examples/07_capture_aware_planning.py --fast   # what CI runs: 2 NLP targets, a 6-evaluation
                                                          # BO over 3 targets, 4 held-out targets

From the command line: `ocnet solve --case 1 --method ipopt`, `ocnet solve --case 1 --robust --method ipopt`
and `ocnet solve --case 1 --robust` (robust BO, the default method with --robust).
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from ocnet import simulate
from ocnet.problems.cases import case_study
from ocnet.problems.targets import HELD_OUT, TargetDistribution, scenario_for
from ocnet.solvers.capture_model import shipped_capture_model
from ocnet.solvers.ipopt import IpoptOptions, ReducedProblem
from ocnet.solvers.pipeline import RobustOptions, default_robust_options, run_robust
from ocnet.viz.optimisation import reliability_figure


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--fast", action="store_true", help="a 2-target robust NLP verified on 4 targets (CI)")
    parser.add_argument("--out", type=Path, default=Path(sys.argv[0]).resolve().parent / "output" / "07")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)

    # 1. The shipped models and how well they are calibrated on flights they were not fitted on.
    model = shipped_capture_model()
    for part in ("base", "refinement"):
        cal = model.calibration.get(part)
        if cal:
            c = cal["capture"]
            print(f"P(capture) on {cal['held_out_samples']} held-out {part} flights: AUC {c['auc']:.3f}, Brier "
                  f"{c['brier']:.3f} (the base rate's {c['brier_base_rate']:.3f})")
    path = reliability_figure({"P(capture), " + k: model.calibration[k]["capture"]["reliability"]
                               for k in ("base", "refinement") if k in model.calibration}, args.out / "reliability.png")
    print("figure:", path)

    # 2. Case 1 with the stand-ins and with the learned constraints, each answer flown on the full model.
    case = case_study(1)
    for how in ("stand-ins", "learned"):
        res = ReducedProblem(case, IpoptOptions(capture_constraints=how)).solve()
        if not res.success:
            raise SystemExit(f"IPOPT failed with the {how}: {res.status}")
        full = simulate(case.scenario, res.actions)
        print(f"Case 1, {how:9s}: psi = {tuple(round(p, 1) for p in res.actions.psi_deg)} deg, theta = "
              f"{res.actions.theta_deg:.1f} deg, fuel {res.fuel_per_mu_kg:.4f} kg -> full model: success "
              f"{full.success}, CQI {full.cqi_settled:.2f}, N_L {full.locked_pairs}")

    # 3. A robust plan over the Z range, verified on held-out targets it never saw.
    k, samples = (2, 4) if args.fast else (5, 50)
    centre = np.asarray(case.scenario.target.centre_m)
    targets = [centre + [0.0, 0.0, dz] for dz in np.linspace(-5.0, 5.0, k)]
    robust = ReducedProblem(case, IpoptOptions(capture_constraints="learned"), n_targets=k).solve(targets)
    if not robust.success:
        raise SystemExit(f"IPOPT failed on the robust plan: {robust.status}")
    print(f"robust Case 1 plan ({k} targets): psi = {tuple(round(p, 1) for p in robust.actions.psi_deg)} deg, theta = "
          f"{robust.actions.theta_deg:.1f} deg, predicted mean fuel {robust.fuel_per_mu_kg:.4f} kg")
    held_out = TargetDistribution().sample(samples, seed=0, stream=HELD_OUT, base=case.scenario)
    outs = [simulate(scenario_for(case.scenario, p), robust.actions) for p in held_out]
    print(f"  on {samples} held-out targets: {sum(o.success for o in outs)} captures, mean fuel "
          f"{np.mean([o.fuel_per_mu_kg for o in outs]):.4f} kg per MU")

    # 4. The robust plan by BO on the full model: the same problem, another method.
    robust_opts = RobustOptions(flights=3, samples=samples) if args.fast else RobustOptions(samples=samples)
    options = default_robust_options()
    if args.fast:
        options = replace(options, bo=replace(options.bo, init_points=4, budget=2))
    run_dir = args.out / ("robust-bo-fast" if args.fast else "robust-bo")  # a second run picks it up again
    res = run_robust(case, options, robust_opts, run_dir, method="bo", resume=(run_dir / "manifest.json").exists())
    bo = res["bo"]
    print(f"robust BO ({robust_opts.flights} targets per evaluation): {bo['evaluations']} evaluations, "
          f"{bo['feasible_evaluations']} capturing every target")
    if res["verified"] is None:
        print("  no decision captured every target within this budget")
    else:
        v = res["verified"]
        print(f"  plan psi = {tuple(round(p, 1) for p in res['actions']['psi'])} deg, theta = "
              f"{res['actions']['theta']:.1f} deg: on {v['samples']} held-out targets {v['successes']} captures, "
              f"mean fuel {v['mean_fuel_per_mu_kg']:.4f} kg per MU")


if __name__ == "__main__":
    main()
