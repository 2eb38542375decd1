"""Why ocnet flies the paper's optima on ~3/4 of the paper's fuel: the burn taken apart by measurement.
Prints one JSON line per case and one JSON object at the end.

    python benchmarks/bench_fuel_ratio.py [--integrator fast]

For each of the paper's three optima (mirrored reading, model §3) at the nominal target:

* the burn flown with the paid-out tether's inertia (the default) and without it (``"massless"``);
* the state at ignition, flown by hand to 15 s on both tether models: the flying mass M (net and MUs), the distance from
  the centre of mass to the target's and the closing speed along it, and the thrust's acceleration of
  the centre of mass along that line;
* the burn time those three predict (default tether) for a point mass, constant thrust, straight line (how much of the
  flown burn is plain kinematics);
* what the paper's burn time, t_p = its fuel / 0.0121 kg/s (scaled with F), would need instead: the
  closing speed at ignition, or the acceleration (as an extra flying mass), holding the rest at ocnet's;
* the ratio if the paper's tabulated fuel carried the 1.2 safety factor of its reward's fuel term.
"""

from __future__ import annotations

import argparse
import json
import math
import platform

import numpy as np

from ocnet import Scenario
from ocnet.problems.cases import PAPER_OPTIMA, PAPER_OPTIMUM_KG
from ocnet.runs import git_commit
from ocnet.sim.mission import Stepper, simulate

REWARD_SAFETY_FACTOR = 1.2  # the paper's r_fuel = m0 - 1.2 * lambda * t_burn


def ignition_state(scenario: Scenario, actions) -> dict:
    """Fly ``actions`` to ignition by hand and measure the centre of mass's approach there."""
    st = Stepper.holding(scenario, actions)
    st.advance(int(round(scenario.thrusters.ignition_time_s / st.model.dt)), burning=False, closing=False,
               tether_locked=False, stop=False)
    n_fly = st.model.n_net + 4
    m = st.s.mass[:n_fly]
    M = float(m.sum())
    com = (m[:, None] * st.s.pos[:n_fly]).sum(0) / M
    vcom = (m[:, None] * st.s.vel[:n_fly]).sum(0) / M
    gap = st.s.target_pos - com
    d0 = float(np.linalg.norm(gap))
    e = gap / d0
    thrust = (st.thrust_mag[:, None] * st.thrust_dir).sum(0)
    return {"flying_mass_kg": M, "distance_m": d0, "closing_speed_m_s": float(vcom @ e),
            "thrust_along_n": float(thrust @ e), "accel_m_s2": float(thrust @ e) / M,
            "payout_m": float(st.s.scalars[1]), "payout_rate_m_s": float(st.s.scalars[9])}


def kinematic_burn(distance: float, speed: float, accel: float) -> float:
    """Time for a point mass at ``speed`` under ``accel`` to cover ``distance`` (m)."""
    return (-speed + math.sqrt(speed * speed + 2.0 * accel * distance)) / accel


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--integrator", default="fast", choices=["fast", "reference"])
    args = ap.parse_args()
    base = Scenario().with_changes(mission={"integrator": args.integrator})
    rows = []
    for n, a in PAPER_OPTIMA.items():
        flown, ignition = {}, {}
        for model in ("massless", "inertial"):
            sc = base.with_changes(tether={"mass_model": model})
            o = simulate(sc, a)
            flown[model] = {"fuel_per_mu_kg": o.fuel_per_mu_kg, "burn_time_s": o.burn_time_s,
                            "success": o.success, "cqi_settled": o.cqi_settled, "locked_pairs": o.locked_pairs,
                            "fuel_ratio_to_paper": o.fuel_per_mu_kg / PAPER_OPTIMUM_KG[n]}
            ignition[model] = ignition_state(sc, a)
        ign = ignition["massless"]  # the default model: what the paper's burn would need instead of it
        run = ign["distance_m"] - base.thrusters.closing_distance_m
        t_kin = kinematic_burn(run, ign["closing_speed_m_s"], ign["accel_m_s2"])
        rate = base.thrusters.propellant_rate_kg_s(a.thrust_n)
        t_paper = PAPER_OPTIMUM_KG[n] / rate
        accel_needed = 2.0 * (run - ign["closing_speed_m_s"] * t_paper) / t_paper**2
        rows.append({
            "case": n, "flown": flown, "ignition": ignition,
            "tether_inertia_fuel_change": flown["inertial"]["fuel_per_mu_kg"] / flown["massless"]["fuel_per_mu_kg"] - 1,
            "kinematic_burn_s": t_kin,
            "kinematic_over_flown": t_kin / flown["massless"]["burn_time_s"],
            "paper_burn_s": t_paper,
            "paper_needs_closing_speed_m_s": (run - 0.5 * ign["accel_m_s2"] * t_paper**2) / t_paper,
            "paper_needs_accel_ratio": accel_needed / ign["accel_m_s2"],
            "paper_needs_extra_flying_mass_kg": ign["thrust_along_n"] / accel_needed - ign["flying_mass_kg"],
            "ratio_if_paper_fuel_has_safety_factor": {m: REWARD_SAFETY_FACTOR * f["fuel_ratio_to_paper"]
                                                      for m, f in flown.items()},
        })
        print(json.dumps(rows[-1]), flush=True)
    print(json.dumps({"integrator": args.integrator, "rows": rows, "machine": platform.platform(),
                      "commit": git_commit()}))


if __name__ == "__main__":
    main()
