"""Which expert captures where: IPOPT's per-target answer against shipped plans aimed by the reduced
model, on the same training targets of the observation table. Prints one JSON object.

    python benchmarks/bench_experts.py --case 1 --vary z,x,y,spin_x,spin_z --samples 48 --seed 0 --out runs/experts

Each source flies every target once on the full model (``refine`` off: its first decision only):

* ``ipopt``: the learning expert's IPOPT answer (the first stand-in variant, as ``ocnet evaluate``'s
  IPOPT contender);
* ``aimed_robust`` / ``aimed_known_good``: the robust Case 1 plan / the known-good action aimed at the
  target (:mod:`ocnet.solvers.aim`);
* ``robust`` / ``known_good``: the same plans as they are, not aimed.

``any`` counts the targets one of them captures: with ``--expert-anchors robust,known_good`` the
training expert flies the aimed plans in that order, then IPOPT's variants, and stops at the first
capture, so it captures at least the targets where an aimed plan or IPOPT's first answer does.
Each source's records are a resumable log under ``--out`` (training targets: the TRAIN stream).
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

from ocnet.problems import known_good_actions, robust_case1_actions
from ocnet.problems.cases import case_study
from ocnet.problems.targets import TRAIN, TargetDistribution, params_key, parse_vary, scenario_for
from ocnet.runs import RunDir
from ocnet.sim.batch import simulate_many
from ocnet.solvers.rl.expert import ExpertOptions, expert_dataset


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--case", type=int, default=1)
    ap.add_argument("--vary", default="z,x,y,spin_x,spin_z")
    ap.add_argument("--samples", type=int, default=48)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args()
    vary = parse_vary(args.vary)
    case = case_study(args.case)
    params = TargetDistribution(vary).sample(args.samples, args.seed, TRAIN)
    settings = {"case": args.case, "vary": list(vary), "samples": args.samples, "seed": args.seed}
    run = RunDir.open(args.out, "bench_experts", settings, resume=(args.out / "manifest.json").exists(), seed=args.seed)
    sources = {
        "ipopt": ExpertOptions(case=args.case, refine=False, workers=args.workers),
        "aimed_robust": ExpertOptions(case=args.case, refine=False, anchors=("robust",), variants=(),
                                      workers=args.workers),
        "aimed_known_good": ExpertOptions(case=args.case, refine=False, anchors=("known_good",), variants=(),
                                          workers=args.workers),
    }
    out = {"machine": {"platform": platform.platform(), "python": platform.python_version()}, **settings,
           "sources": {}}
    captured: dict[str, set[str]] = {}
    for name, options in sources.items():
        t0 = time.perf_counter()
        recs = expert_dataset(params, run, options, log=f"{name}.jsonl")
        captured[name] = {r.key for r in recs if r.success}
        out["sources"][name] = {"captures": len(captured[name]), "unplanned": sum(r.action is None for r in recs),
                                "wall_s_this_run": time.perf_counter() - t0}
    for name, actions in (("robust", robust_case1_actions()), ("known_good", known_good_actions())):
        t0 = time.perf_counter()
        outs = simulate_many([(scenario_for(case.scenario, p), actions) for p in params], workers=args.workers)
        captured[name] = {params_key(p) for p, o in zip(params, outs) if getattr(o, "success", False)}
        out["sources"][name] = {"captures": len(captured[name]), "wall_s_this_run": time.perf_counter() - t0}
    out["any_aimed_or_ipopt"] = len(captured["ipopt"] | captured["aimed_robust"] | captured["aimed_known_good"])
    out["any_aimed"] = len(captured["aimed_robust"] | captured["aimed_known_good"])
    run.write_json("summary.json", out)
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
