"""Tutorial 7 — capture-aware planning: IPOPT with learned CQI / N_L constraints, and a robust plan.

The reduced-order model cannot compute the settled CQI or N_L (it has no contact and no closing), but
it predicts the state at the closing instant, after which the full model's capture phase is fixed.
ocnet ships models of the full model's outcome over that state (fitted on thousands of full-model
flights, refined where the planner goes; `python benchmarks/ship_capture_model.py` remakes them), as
CasADi expressions inside the NLP. This tutorial

1. prints the shipped models' calibration on their held-out flights (and draws the reliability plot),
2. solves Case 1 with the hand-set geometric stand-ins and with the learned constraints, and flies
   both answers on the full model,
3. solves a robust Case 1 plan — one decision flown by the reduced model against several targets over
   the paper's ± 5 m Z range — and verifies it on held-out full-model targets.

    python examples/07_capture_aware_planning.py          # robust plan verified on 50 held-out targets
    python examples/07_capture_aware_planning.py --fast   # what CI runs: 2 NLP targets, 4 held-out targets

From the command line: `ocnet solve --case 1 --method ipopt` and `ocnet solve --case 1 --robust`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from ocnet import simulate
from ocnet.problems.cases import case_study
from ocnet.problems.targets import HELD_OUT, TargetDistribution, scenario_for
from ocnet.solvers.capture_model import shipped_capture_model
from ocnet.solvers.ipopt import IpoptOptions, ReducedProblem
from ocnet.viz.optimisation import reliability_figure


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--fast", action="store_true", help="a 2-target robust NLP verified on 4 targets (CI)")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "output" / "07")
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


if __name__ == "__main__":
    main()
