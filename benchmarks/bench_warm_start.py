"""Warm-started against cold-started Bayesian optimisation at the same budget. Prints one JSON object.

For each case and seed it runs the pipeline (IPOPT → BO warm-started by seed points around IPOPT's
answer) and plain BO (Latin hypercube initial design), with the same initial-design size, budget and
seed, and reports the best verified fuel and the number of full-model evaluations to the first
verified capture. Every run writes its own directory under ``--out`` and is skipped when already
finished, so a killed benchmark resumes where it stopped (a half-finished run resumes too).

    python benchmarks/bench_warm_start.py --out runs/warm-vs-cold --figure docs/figures/warm_vs_cold.png
"""

from __future__ import annotations

import argparse
import json
import platform
from pathlib import Path

import numpy as np

from ocnet.errors import refusals
from ocnet.files import read_jsonl
from ocnet.problems.cases import PAPER_OPTIMUM_KG, case_study
from ocnet.solvers.bo import BayesianOptimisation, BOOptions
from ocnet.solvers.pipeline import Pipeline, PipelineOptions


def history(run_dir: Path) -> list[float | None]:
    """Best feasible fuel after each evaluation, in design order."""
    best, out = None, []
    for r in sorted(read_jsonl(run_dir / "evaluations.jsonl"), key=lambda r: r["index"]):
        if r.get("feasible"):
            best = r["fuel_per_mu_kg"] if best is None else min(best, r["fuel_per_mu_kg"])
        out.append(best)
    return out


def one(kind: str, case_no: int, seed: int, opts: dict, out: Path) -> dict:
    d = out / f"case{case_no}" / f"{kind}-seed{seed}"
    done = d / "result.json"
    bo_opts = BOOptions(seed=seed, **opts)
    resume = d.exists()
    if not done.exists():
        if kind == "warm":
            # the same budget as the cold run: no local refinement after a capture (the pipeline's default
            # stops 20 evaluations after the seed cloud's first capture; ocnet solve reports that one)
            Pipeline(case_study(case_no), PipelineOptions(bo=bo_opts, budget_after_capture=None)).run(d, resume=resume)
        else:
            BayesianOptimisation(case_study(case_no), bo_opts).run(d, resume=resume)
    res = json.loads(done.read_text())
    log_dir = d / "bo" if kind == "warm" else d
    h = history(log_dir)
    row = {"best_fuel_per_mu_kg": res["fuel_per_mu_kg"],
           "verified_success": None if res["verified"] is None else res["verified"]["success"],
           "first_capture_at": res["first_feasible_evaluation"], "evaluations": res["evaluations"],
           "wall_time_s": res["wall_time_s"], "history": h}
    if kind == "warm":
        ip = res["ipopt"]
        row["ipopt"] = {"status": ip["status"], "solve_time_s": ip["solve_time_s"], "build_time_s": ip["build_time_s"],
                        "predicted_fuel_per_mu_kg": ip["fuel_per_mu_kg"],
                        "full_model_success": None if ip["full_model"] is None else ip["full_model"]["success"]}
    return row


def figure(results: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cases = sorted(results, key=int)
    fig, axes = plt.subplots(1, len(cases) + 1, figsize=(4.2 * (len(cases) + 1), 3.6))
    for ax, c in zip(axes, cases):
        for kind, colour in (("warm", "tab:blue"), ("cold", "tab:orange")):
            for k, row in enumerate(results[c][kind]):
                h = np.array([np.nan if v is None else v for v in row["history"]])
                ax.plot(np.arange(1, len(h) + 1), h, color=colour, alpha=0.8, lw=1.3,
                        label=f"{kind} start" if k == 0 else None)
        ax.axhline(PAPER_OPTIMUM_KG[int(c)], color="grey", ls=":", label="paper's optimum")
        ax.set_ylim(0.03, 0.09)  # early feasible points burn up to 0.36 kg; the interesting part is below
        ax.set_title(f"Case {c}")
        ax.set_xlabel("full-model evaluations")
        ax.set_ylabel("best verified fuel per MU (kg)")
        ax.legend(fontsize=8)
    ax = axes[-1]
    w = 0.35
    x = np.arange(len(cases))
    for off, kind, colour in ((-w / 2, "warm", "tab:blue"), (w / 2, "cold", "tab:orange")):
        vals = [np.mean([r["first_capture_at"] or np.nan for r in results[c][kind]]) for c in cases]
        ax.bar(x + off, vals, w, color=colour, label=f"{kind} start")
    ax.set_xticks(x, [f"Case {c}" for c in cases])
    ax.set_ylabel("evaluations to first verified capture (mean)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=Path("runs/warm-vs-cold"), help="where the runs are written")
    ap.add_argument("--cases", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--init-points", type=int, default=20)
    ap.add_argument("--budget", type=int, default=100)
    ap.add_argument("--workers", type=int)
    ap.add_argument("--figure", type=Path, help="where to draw the comparison figure")
    args = ap.parse_args()
    opts = {"init_points": args.init_points, "budget": args.budget, "workers": args.workers}
    results: dict = {}
    for c in args.cases:
        results[str(c)] = {kind: [one(kind, c, s, opts, args.out) for s in args.seeds] for kind in ("warm", "cold")}
    summary = {}
    for c, r in results.items():
        row = {}
        for kind in ("warm", "cold"):
            fuels = [x["best_fuel_per_mu_kg"] for x in r[kind]]
            firsts = [x["first_capture_at"] for x in r[kind]]
            row[kind] = {"best_fuel_per_mu_kg": fuels,
                         "mean_best_fuel_per_mu_kg": None if None in fuels else float(np.mean(fuels)),
                         "first_capture_at": firsts,
                         "mean_first_capture_at": None if None in firsts else float(np.mean(firsts)),
                         "all_verified": all(x["verified_success"] for x in r[kind])}
        row["paper_fuel_per_mu_kg"] = PAPER_OPTIMUM_KG[int(c)]
        summary[c] = row
    out = {"machine": {"platform": platform.platform(), "python": platform.python_version()},
           "budget": {"init_points": args.init_points, "after_design": args.budget, "seeds": args.seeds},
           "summary": summary,
           "runs": {c: {k: [{kk: vv for kk, vv in x.items() if kk != "history"} for x in v] for k, v in r.items()}
                    for c, r in results.items()}}
    if args.figure is not None:
        figure(results, args.figure)
        out["figure"] = str(args.figure)
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    with refusals("bench_warm_start"):
        main()
