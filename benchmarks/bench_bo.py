"""Benchmark of the Bayesian optimiser. Prints one JSON object.

* ``--overhead LOG``: the surrogate's own cost per proposed point at 100, 300 and 500 evaluations,
  taken from a real run's ``evaluations.jsonl`` (hyperparameter refit and proposal timed apart), next
  to scikit-optimize's vanilla ``Optimizer`` (GP, EI, default settings) told the same data.
* ``--summarise DIR [DIR ...]``: the results of finished ``ocnet solve`` runs (one per case) beside
  the paper's, and the combined convergence figure (``--figure PATH``).

    python benchmarks/bench_bo.py --overhead runs/case1/evaluations.jsonl
    python benchmarks/bench_bo.py --summarise runs/case1 runs/case2 runs/case3 --figure docs/figures/bo_convergence.png
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np

from ocnet.files import read_jsonl
from ocnet.problems.cases import PAPER_OPTIMUM_KG, PAPER_WALL_TIME_H, case_study
from ocnet.solvers.bo import BayesianOptimisation, BOOptions, _Data, _Surrogate


def overhead(log: Path, sizes=(100, 300, 500)) -> dict:
    recs = sorted(read_jsonl(log), key=lambda r: r["index"])
    case_no = 1 if len(recs[0]["u"]) == 5 else (2 if len(recs[0]["u"]) == 6 else 3)
    case = case_study(case_no)
    bo = BayesianOptimisation(case, BOOptions(workers=2))
    out = {}
    for n in sizes:
        if n > len(recs):
            continue
        data = _Data()
        for r in recs[:n]:
            data.add(r)
        U, y, m, _ = data.arrays()
        f_gp, c_gp = _Surrogate(case.dim, 0), _Surrogate(case.dim, 1)
        t0 = time.perf_counter()
        f_gp.optimise(U, y)
        c_gp.optimise(U, m)
        refit = time.perf_counter() - t0
        t0 = time.perf_counter()
        bo._propose(data, f_gp, c_gp, 2, n, [0])
        propose = (time.perf_counter() - t0) / 2
        row = {"hyperparameter_refit_s": refit, "proposal_per_point_s": propose,
               "amortised_per_point_s": propose + refit / bo.options.refit_every}
        row["skopt_vanilla_ask_tell_s"] = _vanilla(U, y, case.dim) if n <= 300 else None
        out[str(n)] = row
    return out


def _vanilla(U: np.ndarray, y: np.ndarray, dim: int) -> float:
    """One tell + ask of skopt's default GP/EI optimiser holding the same data."""
    from skopt import Optimizer

    opt = Optimizer([(0.0, 1.0)] * dim, base_estimator="GP", acq_func="EI", random_state=0, n_initial_points=1)
    opt.tell([list(u) for u in U[:-1]], list(y[:-1]), fit=False)
    t0 = time.perf_counter()
    opt.tell(list(U[-1]), float(y[-1]))
    opt.ask()
    return time.perf_counter() - t0


def summarise(dirs: list[Path], figure: Path | None) -> dict:
    rows, histories = {}, {}
    for d in dirs:
        res = json.loads((d / "result.json").read_text())
        c = res["case"]
        histories[c] = []
        best = None
        for r in sorted(read_jsonl(d / "evaluations.jsonl"), key=lambda r: r["index"]):
            if r.get("feasible"):
                best = r["fuel_per_mu_kg"] if best is None else min(best, r["fuel_per_mu_kg"])
            histories[c].append(best)
        first = next((i + 1 for i, v in enumerate(histories[c]) if v is not None), None)
        rows[c] = {
            "fuel_per_mu_kg": res["fuel_per_mu_kg"], "paper_fuel_per_mu_kg": PAPER_OPTIMUM_KG[c],
            "actions": res["actions"], "verified_success": res["verified"]["success"],
            "verified_fuel_per_mu_kg": res["verified"]["fuel_per_mu_kg"],
            "verified_cqi": res["verified"]["cqi_settled"], "verified_locked_pairs": res["verified"]["locked_pairs"],
            "verified_final_mu_mass_kg": res["verified"]["final_mu_mass_kg"],
            "evaluations": res["evaluations"], "feasible_evaluations": res["feasible_evaluations"],
            "first_feasible_at": first, "wall_time_min": res["wall_time_s"] / 60,
            "paper_wall_time_h": PAPER_WALL_TIME_H[c], "surrogate_time_s": res["surrogate_time_s"],
        }
    fuels = [rows[c]["fuel_per_mu_kg"] for c in sorted(rows)]
    out = {"cases": rows, "case3_lt_case2_lt_case1": len(fuels) == 3 and fuels[2] < fuels[1] < fuels[0]}
    if figure is not None:
        from ocnet.viz.optimisation import convergence_figure

        convergence_figure(histories, figure, init_points=80)
        out["figure"] = str(figure)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--overhead", type=Path, metavar="LOG", help="an evaluations.jsonl of a finished run")
    ap.add_argument("--summarise", type=Path, nargs="+", metavar="DIR", help="finished ocnet solve run directories")
    ap.add_argument("--figure", type=Path, help="where to draw the combined convergence figure")
    args = ap.parse_args()
    out: dict = {"machine": {"platform": platform.platform(), "python": platform.python_version()}}
    if args.overhead:
        out["overhead"] = overhead(args.overhead)
    if args.summarise:
        out["results"] = summarise(args.summarise, args.figure)
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
