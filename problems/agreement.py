"""The five scenarios on which the fast integrator is checked against the reference.

Nominal, the target 4 m nearer and farther, a target spinning at 0.05 rad/s about X, all flown with the
known-good actions, and a deliberate miss (every MU thrusting towards −X and back towards the chaser).
The agreement test and ``benchmarks/bench_sim.py`` both read them from here.
"""

from __future__ import annotations

from ocnet.actions import Actions
from ocnet.problems import known_good_actions
from ocnet.scenario import Scenario

MISS_ACTIONS = Actions(psi_deg=(180.0, 180.0, 180.0, 180.0), theta_deg=120.0)
TARGETS = {
    "nominal": {},
    "z-4": {"z_offset_m": -4.0},
    "z+4": {"z_offset_m": 4.0},
    "spinning": {"angular_velocity_rad_s": (0.05, 0.0, 0.0)},
    "miss": {},
}


def agreement_cases(integrator: str = "fast", **mission) -> dict[str, tuple[Scenario, Actions]]:
    """``name -> (scenario, actions)`` for the five scenarios, on ``integrator``."""
    kg = known_good_actions()
    return {
        name: (Scenario().with_changes(target=target, mission={"integrator": integrator, **mission}),
               MISS_ACTIONS if name == "miss" else kg)
        for name, target in TARGETS.items()
    }
