"""Tutorial 1 — simulate one capture mission on the full model
===========================================================

Builds a scenario (the paper's, with the target 2 m nearer than nominal), flies ocnet's known-good
thrust angles, prints the outcome and saves the paper-style figures.

Run it (from the repository root)::

    python examples/01_simulate_capture.py            # full: figures + animation in examples/output/01
    python examples/01_simulate_capture.py --fast     # what CI runs: figures, no animation
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ocnet import Actions, Scenario, simulate
from ocnet.problems import known_good_actions
from ocnet.viz import figures


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--fast", action="store_true", help="skip the animation (CI)")
    parser.add_argument("--out", type=Path, default=Path(sys.argv[0]).resolve().parent / "output" / "01")
    args = parser.parse_args(argv)

    # 1. A scenario: every physical parameter of the mission, the paper's values by default.
    #    Scenarios are immutable; with_changes() returns a validated copy.
    scenario = Scenario().with_changes(target={"z_offset_m": 2.0})
    print(f"target centre: {scenario.target.centre_m} m, net {scenario.nodes_per_side}x{scenario.nodes_per_side} nodes")

    # 2. The decisions: four in-plane thrust angles, the shared angle from -Z, m0 and F.
    known = known_good_actions()
    actions = Actions(psi_deg=known.psi_deg, theta_deg=known.theta_deg, m0_kg=2.5, thrust_n=8.9)

    # 3. Fly it. record=True keeps a trajectory sampled every record_interval_s.
    outcome = simulate(scenario, actions, record=True, record_interval_s=0.1)
    for label, value in outcome.summary_rows(scenario):
        print(f"  {label:<24} {value}")

    # 4. Figures: snapshots at t = 15, 17, 20, 28 s, the CQI history and the MU tracks.
    for path in figures.mission_figures(outcome.trajectory, scenario, args.out, animate=not args.fast):
        print("wrote", path)
    if not outcome.success:
        raise SystemExit(f"expected a capture, got: {outcome.failure}")


if __name__ == "__main__":
    main()
