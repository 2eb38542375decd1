"""Tutorial 6 — closed-loop guidance: an LQR and a Kalman filter on an offset, tumbling target
===========================================================================================

The MUs are steered through noisy sensors.

Designs the LQR guidance (python-control, on ocnet's reduced model linearised about the shipped
nominal plan, against the *nominal* target only), looks at its gains, flies one offset and tumbling
target open loop, with PID and with LQR through the default sensing, and compares the three on a few
held-out targets of the paper's whole table. The MUs' tracks of the LQR mission are drawn.

Run it (from the repository root)::

    python examples/06_closed_loop.py            # 12 held-out targets, figures in examples/output/06
    python examples/06_closed_loop.py --fast     # what CI runs: 3 targets
"""

from __future__ import annotations

import argparse
import sys
import math
from pathlib import Path

from ocnet import Scenario, simulate
from ocnet.problems import guidance_nominal_plan
from ocnet.problems.targets import NAMES, TargetDistribution, nominal_params, scenario_for
from ocnet.sensing import NoisySensor
from ocnet.solvers.closed_loop import closed_loop_campaign
from ocnet.solvers.control import design_controller
from ocnet.viz import figures


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--fast", action="store_true", help="3 held-out targets instead of 12 (CI)")
    parser.add_argument("--out", type=Path, default=Path(sys.argv[0]).resolve().parent / "output" / "06")
    parser.add_argument("--workers", type=int, default=None, help="missions flown at once (default: all cores)")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)

    # 1. The nominal plan: full thrust for a few seconds, then coast (problems/scenarios/guidance_nominal.toml).
    base, plan = Scenario(), guidance_nominal_plan()
    print(f"nominal plan: {plan.n_intervals} intervals, first {plan.durations_s[0]:g} s at F = {plan.thrust_n:g} N")

    # 2. Design: the controller sees the base scenario's nominal target, never the one it will meet.
    lqr = design_controller("lqr", base, plan)
    pid = design_controller("pid", base, plan)
    k = lqr.gains[0]
    print(f"LQR gains at ignition: {k[0, 0]:.2f} N/m, {k[0, 2]:.2f} N per m/s laterally; "
          f"{k[2, 4]:.2f} N per m/s along the approach ({len(lqr.gains)} scheduled points)")

    # 3. One hard target: 5 m off in X (the table's edge), 4 m in Y, tumbling 3 deg/s about X (across the
    #    approach). Open loop misses it by far (CQI about 11); a milder one is a coin toss for open loop.
    p = nominal_params(base)
    p.update(x_offset_m=5.0, y_offset_m=4.0, spin_x_rad_s=math.radians(3.0))
    target = scenario_for(base, p)
    for name, controller in (("open loop", None), ("PID", pid), ("LQR", lqr)):
        sensor = NoisySensor(seed=[0, 0, 0]) if controller is not None else None
        out = simulate(target, plan, controller=controller, sensor=sensor, record=name == "LQR")
        print(f"  {name:9} success {out.success}  CQI {out.cqi_settled:6.2f}  N_L {out.locked_pairs:2d}  "
              f"fuel {out.fuel_per_mu_kg:.4f} kg/MU (max {out.fuel_per_mu_max_kg:.4f})")
    figures.mu_tracks(out.trajectory, target, args.out / "lqr_mu_tracks.png")

    # 4. A small campaign on held-out targets of the whole table (the same targets and noise for all three).
    n = 3 if args.fast else 12
    run_dir = args.out / f"campaign-{n}"  # a second run continues (resumes) the first: nothing is flown twice
    res = closed_loop_campaign(plan, ["open-loop", "pid", "lqr"], samples=n, seed=0, scenario=base,
                               distribution=TargetDistribution(vary=NAMES), sensing=base.sensing, out_dir=run_dir,
                               resume=(run_dir / "manifest.json").exists(), workers=args.workers)

    for name, r in res["controllers"].items():
        print(f"  {name:9} {r['successes']}/{r['samples']} captures, mean fuel {r['mean_fuel_per_mu_kg']:.4f} kg/MU, "
              f"{r['controller_ms_per_call']:.3f} ms per call")


if __name__ == "__main__":
    main()
