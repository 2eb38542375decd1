"""Does the fast integrator converge to the reference as its step shrinks? Prints one JSON object.

For each net (the default 22 m deployment to ignition at 15 s, and small, stiff, violent ones: a
3.5 m net of 0.25 m mesh, 15 × 15 nodes, snapping taut from a 0.35 m stowed square, flown 3 s), the
deployment is flown by the reference at 0.1 ms and 0.05 ms and by the fast integrator at 1, 0.5, 0.25,
0.1 and 0.05 ms (small nets: the reference at 25, 12.5 and 6.25 µs, the fast one down to 10 µs).
Reported: the RMS distance of the net's nodes from the reference's at its finest step (m and % of the
net's deployed span), the reference's own gap at its coarser steps (does the truth itself converge?),
and the order between successive fast steps (log2 of the ratio of gaps per halving of the step).
Sections (``--sections``, all by default):

* ``tether_snap``: the restitution of the one-node net-on-tether snap probe per integrator and step;
* ``closing_snap``: the whole net snapping on the tether as the winch locks at the known-good action's
  closing (the state flown by the reference and by the fast integrator; each snap flown by both at
  several steps, and again with the tether's damping at the ζ ≈ 0.0028 the old law gave);
* ``first_snaps``: the deployment gap at the first snaps (a few tenths of a second after the net
  starts drawing taut, before the deployment's chaos amplifies differences), per fast step with the
  threads' h·ω, against a reference truth at a step far inside its own convergence;
* ``nets``: the gap after the whole deployment (chaos included).

    python benchmarks/bench_convergence.py
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import time

import numpy as np

from ocnet import Scenario
from ocnet.model.system import build_model
from ocnet.problems import known_good_actions
from ocnet.sim.mission import Stepper, ensure_compiled
from ocnet.sim.probes import closing_snap, closing_state, tether_snap

SMALL = {"side_length_m": 3.5, "mesh_length_m": 0.25, "stowed_side_length_m": 0.35}
# name: (scenario changes, seconds flown, reference steps (the last is the truth), fast steps). The
# explicit reference is stable only below ≈ 1.5e-4 s × the mesh (m), hence its smaller steps on 0.25 m.
NETS = {
    "default_22m": ({}, 15.0, (1e-4, 5e-5, 2.5e-5), (1e-3, 5e-4, 2.5e-4, 1e-4, 5e-5)),
    "small_violent_15x15": ({"net": SMALL}, 3.0, (2.5e-5, 1.25e-5, 6.25e-6), (1e-3, 5e-4, 2.5e-4, 1e-4, 5e-5, 1e-5)),
    "small_violent_fast_ejection": ({"net": SMALL, "mu": {"ejection_speed_m_s": 6.0}}, 2.0, (2.5e-5, 1.25e-5, 6.25e-6),
                                    (1e-3, 5e-4, 2.5e-4, 1e-4, 5e-5, 1e-5)),
}


# name: (scenario changes, the first snaps' horizon (s), reference truth step, fast steps)
FIRST_SNAPS = {
    "default_22m": ({}, 0.7, 6.25e-6, (1e-3, 5e-4, 2.5e-4, 1e-4, 5e-5, 2.5e-5, 1.25e-5, 6.25e-6)),
    "default_mesh_6m": ({"net": {"side_length_m": 6.0, "stowed_side_length_m": 0.6}}, 0.6, 3.125e-6,
                        (1e-3, 5e-4, 2.5e-4, 1e-4, 5e-5, 2.5e-5, 1.25e-5, 6.25e-6)),
    "small_violent_15x15": ({"net": SMALL}, 0.6, 3.125e-6, (1e-3, 2.5e-4, 1e-4, 5e-5, 2.5e-5, 1e-5, 5e-6)),
}


def _scenario(changes: dict, integrator: str, h: float) -> Scenario:
    return Scenario().with_changes(**changes).flown_by(integrator, h)


def thread_omega(changes: dict) -> float:
    """Median ω = √(k/m_red) of the net's threads at ejection, rad/s (h·ω ≪ 1: the step resolves them)."""
    model = build_model(_scenario(changes, "fast", 1e-3), m0_kg=2.5, thrust_n=8.9)
    m = model.initial.mass
    m_red = m[model.thread_i] * m[model.thread_j] / (m[model.thread_i] + m[model.thread_j])
    return float(np.median(np.sqrt(model.thread_k / m_red)))


def deploy(changes: dict, seconds: float, integrator: str, h: float) -> tuple[np.ndarray, float]:
    """Node positions after ``seconds`` of free deployment (tether spooling, no thrust), and the wall time."""
    sc = _scenario(changes, integrator, h)
    model = build_model(sc, m0_kg=2.5, thrust_n=8.9)
    r = Stepper(model, sc)
    t0 = time.perf_counter()
    r.advance(int(round(seconds / h)), burning=False, closing=False, tether_locked=False, stop=False)
    return r.s.pos[: model.n_net].copy(), time.perf_counter() - t0


def study(changes: dict, seconds: float, reference_steps: tuple, fast_steps: tuple) -> dict:
    ref = {h: deploy(changes, seconds, "reference", h)[0] for h in reference_steps}
    truth = ref[reference_steps[-1]]
    span = float(np.ptp(truth[:, 0]))
    rms = lambda a: float(np.sqrt(np.mean(np.sum((a - truth) ** 2, axis=1))))  # noqa: E731
    rows, prev = [], None
    for h in fast_steps:
        pos, wall = deploy(changes, seconds, "fast", h)
        gap = rms(pos)
        rows.append({"step_s": h, "node_rms_m": gap, "node_rms_pct_span": 100 * gap / span, "wall_s": wall,
                     "order_vs_previous": None if prev is None or gap == 0 else math.log2(prev / gap)})
        prev = gap
    halving = {f"{h:g}": rms(ref[h]) for h in reference_steps[:-1]}
    return {"seconds": seconds, "span_m": span, "truth": f"reference at {reference_steps[-1]:g} s",
            "reference_rms_m": halving, "fast": rows}


def snap_table() -> dict:
    """Restitution of the net-on-tether snap (:func:`ocnet.sim.probes.tether_snap`, 2 m/s) per integrator
    and step, at the tether's ζ = 0.106 and at the ζ ≈ 0.0028 the old damping law (sized on the 10 g
    centre node) gave this mode."""
    rows = {}
    for zeta in (0.106, 0.0028):
        for integrator, steps in (("reference", (1e-4, 5e-5)), ("fast", (1e-3, 5e-4, 2.5e-4, 1e-4, 1e-5))):
            for h in steps:
                v, omega = tether_snap(integrator, h, zeta=zeta)
                rows[f"zeta={zeta:g} {integrator} {h:g}"] = {"restitution": v / 2.0, "omega_h": omega * h}
    return rows


def closing_snap_table() -> dict:
    """Restitution of the whole net's snap at the known-good closing (:func:`ocnet.sim.probes.closing_snap`)
    from the closing state of each integrator, per integrator and step, at the tether's ζ = 0.106 and
    at ζ = 0.0028 (the old law's effective damping of the one-node mode)."""
    plan = known_good_actions()
    rows = {}
    for zeta in (0.106, 0.0028):
        sc = Scenario().with_changes(tether={"damping_ratio": zeta})
        for source in ("reference", "fast"):
            state = closing_state(sc.with_changes(mission={"integrator": source}), plan)
            for integrator, steps in (("reference", (1e-4, 5e-5)), ("fast", (2e-3, 1e-3, 5e-4, 2.5e-4, 1e-4))):
                for h in steps:
                    snap = closing_snap(sc, plan, state, integrator, h)
                    rows[f"zeta={zeta:g} from {source} {integrator} {h:g}"] = {
                        "speed_in_m_s": snap.speed_in, "speed_back_m_s": snap.speed_back,
                        "restitution": snap.restitution, "turnaround_s": snap.turnaround_s}
    return rows


def first_snaps(changes: dict, seconds: float, truth_step: float, fast_steps: tuple) -> dict:
    """The deployment gap at ``seconds``, the first snaps: per fast step its h·ω, the RMS gap of the
    nodes from the reference at ``truth_step``, and the order against the previous step; also the
    reference's own gap at twice and four times its truth step (the floor of the truth)."""
    truth = deploy(changes, seconds, "reference", truth_step)[0]
    rms = lambda a: float(np.sqrt(np.mean(np.sum((a - truth) ** 2, axis=1))))  # noqa: E731
    omega = thread_omega(changes)
    rows, prev = [], None
    for h in fast_steps:
        gap = rms(deploy(changes, seconds, "fast", h)[0])
        order = None if prev is None or gap == 0 else math.log(prev[1] / gap) / math.log(prev[0] / h)
        rows.append({"step_s": h, "omega_h": omega * h, "node_rms_m": gap, "order_vs_previous": order})
        prev = (h, gap)
    floor = {f"{k * truth_step:g}": rms(deploy(changes, seconds, "reference", k * truth_step)[0]) for k in (2, 4)}
    return {"seconds": seconds, "thread_omega_rad_s": omega, "truth": f"reference at {truth_step:g} s",
            "reference_rms_m": floor, "fast": rows}


SECTIONS = ("tether_snap", "closing_snap", "first_snaps", "nets")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sections", nargs="+", choices=SECTIONS, default=list(SECTIONS),
                    help="which measurements to run (default: all)")
    ap.add_argument("--nets", nargs="+", choices=list(NETS), default=list(NETS),
                    help="the nets of the whole-deployment section (default: all)")
    args = ap.parse_args()
    ensure_compiled()
    out = {"machine": platform.platform()}
    if "tether_snap" in args.sections:
        out["tether_snap"] = snap_table()
    if "closing_snap" in args.sections:
        out["closing_snap"] = closing_snap_table()
    if "first_snaps" in args.sections:
        out["first_snaps"] = {n: first_snaps(*FIRST_SNAPS[n]) for n in FIRST_SNAPS}
    if "nets" in args.sections:
        out["nets"] = {n: study(*NETS[n]) for n in args.nets}
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
