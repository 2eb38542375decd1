"""What the closing does to the misses of a closed-loop campaign: each miss of ``ocnet evaluate
--controller ...`` re-flown with a recording (its outcome checked against the log, to the bit) and
measured by :func:`ocnet.diagnosis.closing_diagnosis`; prints one JSON document with a row per miss
and the table of causes per run (RESULTS.md, "The closing phase").

    python benchmarks/diagnose_closing.py runs/closing/lock-lqr-seed0 runs/closing/lock-lqr-seed1 ...
    python benchmarks/diagnose_closing.py RUN ... --figures docs/figures/closing   # two misses drawn

The missions are those of the run: its scenario, plan, controller options, the target of each record
and the campaign's sensor seed ``[seed, 0, index]`` (:mod:`ocnet.solvers.closed_loop`).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np


def _options(name: str, data: dict | None):
    if not data:
        return None
    from ocnet.solvers.control.closing import WrapOptions
    from ocnet.solvers.control.lqr import LQROptions
    from ocnet.solvers.control.mpc import MPCOptions
    from ocnet.solvers.control.pid import PIDOptions

    d = dict(data)
    if "wrap" in d:
        d["wrap"] = WrapOptions(**d["wrap"])
    cls = {"lqr": LQROptions, "mpc": MPCOptions, "pid": PIDOptions}.get(name, LQROptions)
    return cls(**d)


def _fly(job: tuple) -> dict:
    """Re-fly one logged mission with a recording; its diagnosis and, with ``draw``, its trajectory."""
    run, record, draw = job
    from ocnet.actions import ThrustPlan
    from ocnet.diagnosis import cause, closing_diagnosis
    from ocnet.problems.targets import scenario_for
    from ocnet.scenario import Scenario, SensingParams
    from ocnet.sensing import NoisySensor, PerfectSensor
    from ocnet.sim.mission import simulate
    from ocnet.solvers.control import design_controller

    settings = json.loads((Path(run) / "manifest.json").read_text())["settings"]
    base = Scenario.from_dict(settings["scenario"])
    plan = ThrustPlan.from_dict(settings["plan"]) if "durations_s" in settings["plan"] else None
    if plan is None:
        from ocnet.actions import Actions

        plan = Actions.from_dict(settings["plan"])
    c = record["controller"]
    ctl = design_controller(c, base, plan, _options(c, settings["options"].get(c)))
    sensing = settings["sensing"]
    sensor = PerfectSensor() if sensing is None else NoisySensor(SensingParams(**sensing),
                                                                   [settings["seed"], 0, record["index"]])
    sc = scenario_for(base, record["params"])
    out = simulate(sc, plan, controller=ctl, sensor=sensor, record=True)
    logged = {k: v for k, v in record["outcome"].items() if k not in ("wall_time_s", "controller_time_s",
                                                                        "deployment_cached")}
    same = all(out.mission_dict().get(k) == v for k, v in logged.items())
    d = closing_diagnosis(out.trajectory, out, sc)
    row = {"run": str(run), "index": record["index"], "controller": c, "same_as_logged": same,
           "success": out.success, "cqi": out.cqi_settled, "locked_pairs": out.locked_pairs,
           "cause": cause(out, d, sc), **d.to_dict()}
    if draw:
        row["_trajectory"] = out.trajectory
        row["_scenario"] = sc
    return row


def draw(rows: list[dict], folder: Path) -> list[str]:
    """Two typical misses: the mouth's depth past the target's centre and the net's distance from it over
    the closing, and the last frame seen along the target's axis."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for row in rows:
        tr, sc = row["_trajectory"], row["_scenario"]
        fig, (ax, side) = plt.subplots(1, 2, figsize=(10, 4))
        t = tr.time_s
        ax.plot(t, tr.com_distance_m, label="net centre to target centre (m)")
        ax.plot(t, tr.pair_locked.sum(axis=1), label="locked pairs")
        ax.set_xlabel("time (s)")
        ax.legend()
        pts = np.concatenate([tr.net_pos[-1], tr.mu_pos[-1]]).astype(float) - tr.target_pos[-1]
        side.scatter(pts[:, 0], pts[:, 2], s=3, label="net nodes and MUs")
        r = 0.5 * sc.target.diameter_m
        side.add_patch(plt.Circle((0.0, 0.0), r, fill=False, color="k", label="target (cross-section)"))
        side.set_aspect("equal")
        side.set_xlabel("x from the target (m)")
        side.set_ylabel("z from the target (m)")
        side.legend(loc="best", fontsize=7)
        fig.suptitle(f"{Path(row['run']).name} target {row['index']}: {row['cause']}, "
                     f"snap {row['snap_ratio']:.2f}, enclosed {row['enclosed_fraction']:.2f}")
        name = folder / f"miss-{Path(row['run']).name}-{row['index']}.png"
        fig.savefig(name, dpi=110, bbox_inches="tight")
        plt.close(fig)
        written.append(str(name))
    return written


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="+", type=Path, help="run folders of ocnet evaluate --controller ...")
    ap.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    ap.add_argument("--figures", type=Path, help="draw two typical misses into this folder")
    args = ap.parse_args(argv)
    jobs = []
    for run in args.runs:
        for line in (run / "evaluations.jsonl").read_text().splitlines():
            rec = json.loads(line)
            if "outcome" in rec and not rec["outcome"]["success"]:
                jobs.append((run, rec, False))
    with ProcessPoolExecutor(args.workers) as ex:
        rows = list(ex.map(_fly, jobs))
    table = {str(run): dict(Counter(r["cause"] for r in rows if r["run"] == str(run))) for run in args.runs}
    total = dict(Counter(r["cause"] for r in rows))
    doc = {"misses": len(rows), "causes": total, "by_run": table,
           "all_same_as_logged": all(r["same_as_logged"] for r in rows), "rows": rows}
    if args.figures is not None and rows:
        common = Counter(r["cause"] for r in rows).most_common(1)[0][0]
        picks = [j for j, r in zip(jobs, rows) if r["cause"] == common][:2]
        with ProcessPoolExecutor(args.workers) as ex:
            drawn = list(ex.map(_fly, [(run, rec, True) for run, rec, _ in picks]))
        doc["figures"] = draw(drawn, args.figures)
    json.dump(doc, sys.stdout, indent=1, default=float)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
