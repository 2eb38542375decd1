"""Benchmark: one full mission of the default scenario on the reference integrator.

Prints one JSON object: compile (or cache-load) time, per-mission wall time (median, min, max over
``--repeats`` runs after warm-up), the per-phase split, and integration steps per second.

    python benchmarks/bench_sim.py --repeats 5
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time

from ocnet.model.system import build_model
from ocnet.problems import default_scenario, known_good_actions
from ocnet.sim import kernels as K
from ocnet.sim.mission import Stepper, ensure_compiled, simulate


def phase_split(scenario, actions) -> dict[str, float]:
    """Wall time of deploy / burn / capture for one mission, run phase by phase."""
    st = Stepper(build_model(scenario, actions), scenario)
    dt = st.model.dt
    out = {}
    t0 = time.perf_counter()
    st.advance(int(round(scenario.thrusters.ignition_time_s / dt)), burning=False, closing=False,
               tether_locked=False, stop=False)
    out["deploy_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    st.advance(int(round(scenario.thrusters.closing_cap_s / dt)), burning=True, closing=False,
               tether_locked=False, stop=True)
    out["burn_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    st.advance(int(round(scenario.mission.capture_duration_s / dt)), burning=False, closing=True,
               tether_locked=True, stop=False)
    out["capture_s"] = time.perf_counter() - t0
    out["steps"] = int(st.s.scalars[K.S_STEP])
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=5, help="timed missions after one warm-up (default 5)")
    args = ap.parse_args()
    scenario, actions = default_scenario(), known_good_actions()
    compile_s = ensure_compiled()
    simulate(scenario, actions)  # warm-up
    walls, outcome = [], None
    for _ in range(args.repeats):
        outcome = simulate(scenario, actions)
        walls.append(outcome.wall_time_s)
    split = phase_split(scenario, actions)
    med = statistics.median(walls)
    print(json.dumps({
        "benchmark": "full mission, default scenario, known-good actions, reference integrator",
        "machine": {"platform": platform.platform(), "processor": platform.processor() or platform.machine(),
                    "cpus": os.cpu_count()},
        "time_step_s": scenario.mission.time_step_s,
        "compile_or_cache_load_s": compile_s,
        "mission_wall_s": {"median": med, "min": min(walls), "max": max(walls), "repeats": len(walls)},
        "sim_time_s": outcome.sim_time_s,
        "realtime_factor": outcome.sim_time_s / med,
        "phase_split_s": split,
        "steps_per_s": split["steps"] / (split["deploy_s"] + split["burn_s"] + split["capture_s"]),
        "paper_vortex_s_per_mission": 105.0,
        "speedup_vs_paper": 105.0 / med,
        "outcome": {"success": outcome.success, "cqi_settled": outcome.cqi_settled, "locked_pairs": outcome.locked_pairs},
    }, indent=2))


if __name__ == "__main__":
    main()
