"""ocnet's physics checked against an independent engine: the same scenarios flown by MuJoCo.

    python benchmarks/bench_engines.py [--samples 50] [--seed 0] [--engines mujoco fast reference]
                                       [--plans known_good robust_case1 guidance_lqr] [--out runs/engines]
                                       [--workers N] [--skip-deployment] [--parts PART ...] [--timing N]

1. **Deployment without contact**: the default scenario's net flown from t = 0 by MuJoCo and by ocnet's
   fast integrator, each compared with ocnet's reference integrator — the RMS distance of the net's
   nodes and MUs at 5 s, 10 s and ignition (15 s), as a fraction of the net's side.
2. **Capture statistics** on the same held-out targets (``--samples`` at ``--seed``): the known-good
   action and the robust Case 1 plan open loop against targets varied along Z; the guidance nominal plan
   under the LQR (default sensing) over the paper's whole table. Per engine: successes with their 95 %
   Clopper–Pearson interval, the median settled CQI and locked pairs, the mean fuel, the mean wall time
   per mission; whether MuJoCo's rate lies inside the interval of each of ocnet's integrators, and
   Fisher's exact test of MuJoCo's rate against each (two-sided p).

3. **Wall time** (``--timing N``): the known-good mission from t = 0 on each engine, median of N.
4. **Parts switched one at a time** (``--parts``): campaigns (``--part-plans``, default the known-good)
   flown again on ocnet's engines (``--part-engines``) with one modelling part changed — the contact at
   the twin's capped stiffness (``contact_500``: MuJoCo's own contact at 1 ms is that already), or no
   friction (``frictionless``) — to find which part a difference comes from.

Each campaign is an ``ocnet evaluate``-style run folder under ``--out/ENGINE/PLAN``: a killed run
continues where it stopped when started again with the same arguments. MuJoCo's version and the twin's
settings are recorded. Prints one JSON object.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time
from pathlib import Path

import numpy as np
from scipy.stats import binomtest, fisher_exact

from ocnet import Scenario
from ocnet.model.system import build_model
from ocnet.problems import guidance_nominal_plan, known_good_actions, robust_case1_actions
from ocnet.problems.targets import TargetDistribution, parse_vary
from ocnet.runs import git_commit
from ocnet.sim import mujoco as twin
from ocnet.sim.mission import ensure_compiled, stepper
from ocnet.solvers.closed_loop import LOG_NAME, closed_loop_campaign

ENGINES = ("mujoco", "fast", "reference")
PLANS = {"known_good": (known_good_actions, "open-loop", "z"),
         "robust_case1": (robust_case1_actions, "open-loop", "z"),
         "guidance_lqr": (guidance_nominal_plan, "lqr", "z,x,y,spin_x,spin_z")}
DEPLOYMENT_TIMES_S = (5.0, 10.0, 15.0)
PARTS = {
    # the twin's contact at its 1 ms step: ω_c capped at 0.5/Δt = 500 rad/s (ocnet's default 2000)
    "contact_500": {"contact": {"frequency_rad_s": 500.0}},
    # friction off on every engine
    "frictionless": {"contact": {"friction_coefficient": 0.0}},
}


def flown_by(engine: str, part: str | None = None) -> Scenario:
    return Scenario().with_changes(mission={"integrator": engine}, **(PARTS[part] if part else {}))


def deployment(engines: list[str]) -> dict:
    """Node RMS of each engine's deployment against the reference at DEPLOYMENT_TIMES_S."""
    ensure_compiled()
    states: dict[str, list[np.ndarray]] = {}
    wall: dict[str, float] = {}
    for engine in ["reference", *[e for e in engines if e != "reference"]]:
        sc = flown_by(engine)
        model = build_model(sc, m0_kg=known_good_actions().m0_kg, thrust_n=known_good_actions().thrust_n)
        runner = stepper(model, sc)
        n = model.n_net + 4
        states[engine] = []
        t0 = time.perf_counter()
        for t in DEPLOYMENT_TIMES_S:
            steps = int(round(t / model.dt)) - runner.step
            runner.advance(steps, burning=False, closing=False, tether_locked=False, stop=False)
            states[engine].append(runner.s.pos[:n].copy())
        wall[engine] = time.perf_counter() - t0
    side = Scenario().net.side_length_m
    out = {"times_s": list(DEPLOYMENT_TIMES_S), "net_side_m": side, "wall_time_s": wall, "engines": {}}
    for engine in engines:
        if engine == "reference":
            continue
        rms = [float(np.sqrt(((a - b) ** 2).sum(axis=1).mean())) for a, b in zip(states[engine], states["reference"])]
        out["engines"][engine] = {"node_rms_m": rms, "node_rms_of_side": [r / side for r in rms]}
    return out


def mission_time(engines: list[str], repeats: int) -> dict:
    """Median wall time of the default scenario's known-good mission on each engine from t = 0 (no
    deployment cache), the engines alternating, ``repeats`` times each."""
    from ocnet import simulate
    from ocnet.sim.cache import DeploymentCache

    ensure_compiled()
    times: dict[str, list[float]] = {e: [] for e in engines}
    for _ in range(repeats):
        for e in engines:
            t0 = time.perf_counter()
            simulate(flown_by(e), known_good_actions(), deployment_cache=DeploymentCache())
            times[e].append(time.perf_counter() - t0)
    med = {e: statistics.median(v) for e, v in times.items()}
    return {"repeats": repeats, "median_s": med,
            "ratio_to_fast": {e: med[e] / med["fast"] for e in engines} if "fast" in med else None}


def captures(engine: str, name: str, samples: int, seed: int, out: Path, workers: int | None,
             part: str | None = None) -> dict:
    make, controller, vary = PLANS[name]
    folder = out / engine / name if part is None else out / "parts" / part / engine / name
    res = closed_loop_campaign(make(), [controller], samples=samples, seed=seed, scenario=flown_by(engine, part),
                               distribution=TargetDistribution(vary=parse_vary(vary)),
                               sensing=Scenario().sensing if controller != "open-loop" else None,
                               out_dir=folder, resume=(folder / "manifest.json").exists(), workers=workers)
    lines = (Path(res["run_dir"]) / LOG_NAME).read_text().splitlines()
    outs = [r["outcome"] for r in map(json.loads, lines) if "outcome" in r]
    s = res["controllers"][controller]
    ci = binomtest(s["successes"], s["samples"]).proportion_ci(0.95, method="exact")
    finite = [o["cqi_settled"] for o in outs if np.isfinite(o["cqi_settled"])]
    return {"successes": s["successes"], "samples": s["samples"], "success_rate": s["success_rate"],
            "ci95": [float(ci.low), float(ci.high)], "diverged": s["diverged"],
            "median_settled_cqi": float(statistics.median(finite)) if finite else None,
            "median_locked_pairs": float(statistics.median(o["locked_pairs"] for o in outs)),
            "mean_fuel_per_mu_kg": s["mean_fuel_per_mu_kg"], "mean_wall_time_s": s["mean_wall_time_s"]}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=50, help="held-out targets per campaign (default 50)")
    ap.add_argument("--seed", type=int, default=0, help="the targets' draw (default 0)")
    ap.add_argument("--engines", nargs="+", choices=ENGINES, default=list(ENGINES), help="engines to fly")
    ap.add_argument("--plans", nargs="*", choices=list(PLANS), default=list(PLANS),
                    help="campaigns to fly (none: only the other sections)")
    ap.add_argument("--out", type=Path, default=Path("runs/engines"), help="run folders (resumable)")
    ap.add_argument("--workers", type=int, default=None, help="processes per campaign (default: all cores)")
    ap.add_argument("--skip-deployment", action="store_true", help="leave out the deployment comparison")
    ap.add_argument("--timing", type=int, default=0, metavar="N",
                    help="also time one mission per engine from t = 0, N times alternating (default 0: not)")
    ap.add_argument("--parts", nargs="+", choices=list(PARTS), default=[],
                    help="also fly campaigns with one modelling part switched (4.): " + ", ".join(PARTS))
    ap.add_argument("--part-engines", nargs="+", choices=ENGINES, default=["reference", "fast"],
                    help="the engines the parts are switched on (default: reference fast)")
    ap.add_argument("--part-plans", nargs="+", choices=list(PLANS), default=["known_good"],
                    help="the campaigns flown with a part switched (default: known_good)")
    args = ap.parse_args()
    twin.require()
    result: dict = {"commit": git_commit(), "machine": platform.processor() or platform.machine(),
                    "mujoco": {"version": twin.version(), "settings": twin.DEFAULT_SETTINGS.to_dict(),
                               "time_step_s": flown_by("mujoco").time_step_s},
                    "samples": args.samples, "seed": args.seed}
    if not args.skip_deployment:
        result["deployment"] = deployment(args.engines)
    result["captures"] = {}
    for name in args.plans:
        row = {e: captures(e, name, args.samples, args.seed, args.out, args.workers) for e in args.engines}
        if "mujoco" in row:
            rate, mj = row["mujoco"]["success_rate"], row["mujoco"]
            others = [e for e in row if e in ("fast", "reference")]
            row["mujoco_inside_ci95_of"] = {e: row[e]["ci95"][0] <= rate <= row[e]["ci95"][1] for e in others}
            # the two rates compared as such: Fisher's exact test, two-sided
            row["fisher_p_mujoco_vs"] = {e: float(fisher_exact(
                [[mj["successes"], mj["samples"] - mj["successes"]],
                 [row[e]["successes"], row[e]["samples"] - row[e]["successes"]]])[1]) for e in others}
        result["captures"][name] = row
    if args.parts:
        result["parts"] = {part: {name: {e: captures(e, name, args.samples, args.seed, args.out, args.workers, part)
                                         for e in args.part_engines} for name in args.part_plans}
                           for part in args.parts}
    if args.timing:
        result["mission_wall_time"] = mission_time(args.engines, args.timing)
    print(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
