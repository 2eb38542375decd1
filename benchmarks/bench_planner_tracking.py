"""How closely each controller of a planner campaign (``ocnet evaluate --policy P --controller …``)
brings the net onto the path it was designed to track: for every mission, the path is re-derived
from the record (the planner's plan against the target measured at launch,
:func:`ocnet.solvers.control.nominal.design_flight`, deterministic), and the distance across the
approach between the full model's centre of mass at the closing instant and the path's end is
reported per controller (median, 90th percentile, largest), beside the captures. Prints one JSON object.

    python benchmarks/bench_planner_tracking.py runs/pl-lqr-table1-seed0 [more run directories]
"""

from __future__ import annotations

import argparse
import json
import platform
from pathlib import Path

import numpy as np

from ocnet.actions import Actions
from ocnet.errors import refusals
from ocnet.files import read_jsonl
from ocnet.problems.cases import case_study
from ocnet.runs import RunDir
from ocnet.solvers.control.nominal import design_flight


def tracking(run: Path) -> dict:
    with refusals("bench_planner_tracking"):
        manifest = RunDir.read(run, "evaluate").manifest
    planner = manifest["settings"]["plan"].get("planner")
    if planner is None:
        raise SystemExit(f"{run}: not a planner campaign (one nominal plan for every target)")
    scenario = case_study(planner["case"]).scenario
    by_key: dict[str, dict[str, dict]] = {}
    for r in read_jsonl(run / "evaluations.jsonl"):
        by_key.setdefault(r["key"], {})[r["controller"]] = r
    gaps: dict[str, list[float]] = {}
    captures: dict[str, int] = {}
    for recs in by_key.values():
        first = next(iter(recs.values()))
        end = design_flight(scenario, Actions.from_dict(first["plan"]), target=first["believed"]).path.com_m[-1, :2]
        for c, r in recs.items():
            if "outcome" not in r:
                continue
            o = r["outcome"]
            gaps.setdefault(c, []).append(float(np.hypot(*(np.asarray(o["com_offset_at_closing_m"][:2]) - end))))
            captures[c] = captures.get(c, 0) + bool(o["success"])
    return {c: {"missions": len(g), "captures": captures[c], "median_m": float(np.median(g)),
                "p90_m": float(np.percentile(g, 90)), "max_m": float(np.max(g))} for c, g in gaps.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", type=Path, nargs="+")
    args = ap.parse_args()
    out = {"machine": {"platform": platform.platform(), "python": platform.python_version()},
           "lateral_distance_from_path_end_at_closing": {str(d): tracking(d) for d in args.runs}}
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
