"""Tutorial 3 — the reduced-order model and IPOPT: each case study in about a second
=================================================================================

The reduced model keeps what decides the approach: the net's centre of mass (driven exactly by the
four thrusts, as in the full model), the four MUs and a 3 x 3 coarse net with smooth tension-only
threads, started from the full model's own state at ignition. The case study is the same object BO
uses; on the reduced model it becomes a free-final-time NLP (fuel = propellant rate x burn time,
closing distance reached, exact dry-mass constraint, and stand-ins for CQI and N_L: net centred,
MUs past the target, mouth open around it; tutorial 7 poses learned ones instead). Then the answer is
flown on the full model and the gap between the two models is printed, never hidden.

Run it (from the repository root)::

    python examples/03_reduced_order_ipopt.py          # all three cases + the approach figure
    python examples/03_reduced_order_ipopt.py --fast   # what CI runs: the same, Case 1 and 3 only

From the command line: `ocnet solve --case 3 --method ipopt`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from ocnet import simulate
from ocnet.problems.cases import PAPER_OPTIMUM_KG, case_study
from ocnet.solvers.ipopt import IpoptOptions, ReducedProblem
from ocnet.solvers.pipeline import reduced_full_gap


def approach_figure(problem: ReducedProblem, result, path: Path) -> None:
    """Side view (X–Z) of the burn: the reduced model's centre of mass and MUs over the full model's."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    case = problem.case
    flight = problem.reduced.simulate(result.actions)
    full = simulate(case.scenario, result.actions, record=True, record_interval_s=0.05)
    tr = full.trajectory
    burn = (tr.time_s >= case.scenario.thrusters.ignition_time_s) & (tr.time_s <= full.closing_time_s + 1e-9)
    B = problem.reduced.n_bodies
    pos = flight.states[: 3 * B].T.reshape(-1, B, 3)
    fig, ax = plt.subplots(figsize=(7, 5))
    for q in range(4):
        ax.plot(tr.mu_pos[burn, q, 0], tr.mu_pos[burn, q, 2], color="tab:blue", lw=1.5,
                label="full model: MUs" if q == 0 else None)
        ax.plot(pos[:, problem.reduced.C + q, 0], pos[:, problem.reduced.C + q, 2], "--", color="tab:orange",
                lw=1.5, label="reduced model: MUs" if q == 0 else None)
    coms = np.array([problem.reduced.com(flight.states[:, k], t, result.actions.m0_kg, result.actions.thrust_n)
                     for k, t in enumerate(flight.time_s)])
    ax.plot(coms[:, 0], coms[:, 2], "k--", lw=2, label="reduced model: centre of mass")
    t = case.scenario.target
    ax.add_patch(plt.Circle((t.centre_m[0], t.centre_m[2]), t.diameter_m / 2, color="grey", alpha=0.5,
                            label="target (seen along its axis)"))
    ax.add_patch(plt.Circle((t.centre_m[0], t.centre_m[2]), problem.reduced.closing_distance_m, fill=False,
                            ls=":", color="k", label="closing distance"))
    ax.set_aspect("equal")
    ax.set_xlabel("X (m)")
    ax.set_ylabel("Z (m)")
    ax.set_title(f"Case {case.number}: the burn in both models (IPOPT's answer)\n"
                 "side view: MUs 2 and 3 (−Y side) lie under MUs 1 and 4, mirror images across Y = 0",
                 fontsize=9)

    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--fast", action="store_true", help="Cases 1 and 3 only (CI)")
    parser.add_argument("--out", type=Path, default=Path(sys.argv[0]).resolve().parent / "output" / "03")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)

    for n in ((1, 3) if args.fast else (1, 2, 3)):
        # 1. The problem: a case study posed on the reduced model (built once; the target is a parameter).
        case = case_study(n)
        problem = ReducedProblem(case, IpoptOptions())
        print(f"{case.title}: reduced model with {problem.reduced.n_bodies} bodies, built in "
              f"{problem.build_time_s:.2f} s")

        # 2. Solve. A failed solve comes back with success False and no actions, never as an answer.
        result = problem.solve()
        print(f"  IPOPT: {result.status}, {result.iterations} iterations, {result.solve_time_s:.2f} s")
        if not result.success:
            raise SystemExit("IPOPT failed")
        a = result.actions
        print(f"  answer: psi = {tuple(round(p, 1) for p in a.psi_deg)} deg, theta = {a.theta_deg:.1f} deg, "
              f"m0 = {a.m0_kg:.3f} kg, F = {a.thrust_n:.2f} N")
        print(f"  predicted fuel per MU {result.fuel_per_mu_kg:.5f} kg (paper, its own model: "
              f"{PAPER_OPTIMUM_KG[n]} kg); m0 - fuel = {a.m0_kg - result.fuel_per_mu_kg:.4f} kg")

        # 3. The same decision on the full model, and the gap between the two.
        full = simulate(case.scenario, a)
        gap = reduced_full_gap(result, full.to_dict(), case.scenario.target.centre_m)
        print(f"  full model: success {full.success}, CQI {full.cqi_settled:.2f}, N_L {full.locked_pairs}, "
              f"fuel {full.fuel_per_mu_kg:.5f} kg")
        print(f"  gap: fuel {100 * gap['fuel_per_mu_kg']['relative']:+.3f} %, burn time "
              f"{gap['burn_time_s']['difference']:+.4f} s, centre of mass at closing {gap['com_miss_at_closing_m']:.3f} m"
              f", MUs {gap['mu_position_error_at_closing_m']['mean']:.2f} m (mean)")
        if n == 3:
            approach_figure(problem, result, args.out / "approach_case3.png")
            print("figure:", args.out / "approach_case3.png")


if __name__ == "__main__":
    main()
