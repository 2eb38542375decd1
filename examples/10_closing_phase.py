"""Tutorial 10 — the closing phase: a miss turned into a capture
================================================================

Capture is decided after the closing trigger.

On the paper's tether most closed-loop misses are not loose captures: the net reaches the target, the
winch locks hard and the net snaps back off the line, out through the mouth it went in by. This
tutorial flies one such held-out target under the LQR with the paper's closing, measures what
happened (:func:`ocnet.diagnosis.closing_diagnosis`: the mouth's depth past the target, the snap, the
line's pull, the share of the target inside the closed net), then flies the same mission — the same
target, the same sensor noise — with the winch braked at 5 N, and with the shipped capture scenario
(the brake and a 10 N drawstring) and the MUs' wrap manoeuvre, the closed-loop controllers' default
closing. Both distances and the locked pairs are drawn.

Run it (from the repository root)::

    python examples/10_closing_phase.py          # figures in examples/output/10
    python examples/10_closing_phase.py --fast   # what CI runs (the same three missions)
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ocnet import Scenario, simulate
from ocnet.diagnosis import cause, closing_diagnosis
from ocnet.problems import capture_scenario, guidance_nominal_plan
from ocnet.problems.targets import HELD_OUT, TargetDistribution, parse_vary, scenario_for
from ocnet.sensing import NoisySensor
from ocnet.solvers.control import design_controller
from ocnet.solvers.control.lqr import LQROptions
from ocnet.viz.closing import closing_figure

SEED, INDEX = 1, 4
"""A held-out target of the whole table (``ocnet evaluate --controller lqr --vary z,x,y,spin_x,spin_z
--seed 1``, target 4) that the paper's closing loses."""


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--fast", action="store_true", help="what CI runs (the same three missions)")
    parser.add_argument("--out", type=Path, default=Path(sys.argv[0]).resolve().parent / "output" / "10")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)

    plan = guidance_nominal_plan()
    paper = Scenario()
    target = TargetDistribution(vary=parse_vary("z,x,y,spin_x,spin_z")).sample(50, SEED, HELD_OUT, paper)[INDEX]
    print("target:", ", ".join(f"{k} {v:+.3f}" for k, v in target.items()))

    def fly(base: Scenario, options: LQROptions):
        sc = scenario_for(base, target)
        lqr = design_controller("lqr", base, plan, options)
        out = simulate(sc, plan, controller=lqr, sensor=NoisySensor(base.sensing, [SEED, 0, INDEX]), record=True)
        d = closing_diagnosis(out.trajectory, out, sc)
        print(f"  success {out.success}  CQI {out.cqi_settled:5.2f}  N_L {out.locked_pairs:2d}  "
              f"fuel {out.fuel_per_mu_kg:.4f} kg/MU  -> {cause(out, d, sc)}")
        print(f"    mouth {d.max_depth_m:.1f} m past the target's centre at most, {d.final_depth_m:+.1f} m at the end; "
              f"snap back {d.snap_back_m_s:.2f} m/s ({100 * d.snap_ratio:.0f} % of {d.approach_speed_m_s:.1f} m/s); "
              f"line pull up to {d.peak_tension_n:.0f} N; enclosed {d.enclosed_fraction:.2f}")
        return out

    # 1. The paper's closing: hard lock, 5 N drawstring, thrusters off at the trigger.
    print("the paper's closing:")
    lock = fly(paper, LQROptions(closing_assist_s=0.0))
    # 2. The winch braked at 5 N: the line pays out above it, so the net runs on over the target.
    print("the winch braked at 5 N:")
    brake = fly(paper.with_changes(winch={"mode": "brake", "brake_tension_n": 5.0}), LQROptions(closing_assist_s=0.0))
    print(f"    the brake paid out {brake.brake_payout_m:.1f} m and dissipated {brake.brake_work_j:.0f} J")
    # 3. What a user gets: problems/scenarios/capture.toml and the controllers' default closing (the wrap).
    print("capture.toml and the wrap manoeuvre (the default closing):")
    wrap = fly(capture_scenario(), LQROptions())
    written = closing_figure({"paper's closing": lock, "brake 5 N": brake, "capture.toml + wrap": wrap},
                             args.out / "closing.png")
    print("figure:", written.name)


if __name__ == "__main__":
    main()
