"""``ocnet solve``: the fuel-optimal plan of a case study (IPOPT on the reduced model, then BO on the
full model) — the main job."""

from __future__ import annotations

import argparse
import json

from . import common


def add_parser(sub) -> None:
    so = sub.add_parser(
        "solve",
        help="fuel-optimal thrust plan for a case study (IPOPT on the reduced model, then BO on the full model)",
        description=(
            "Minimise the fuel per MU of case study 1, 2 or 3 subject to settled CQI <= 2.5, N_L >= 8 and "
            "final MU mass >= 2.0 kg. Methods: pipeline (default) solves the case with IPOPT on the CasADi "
            "reduced-order model in about a second, flies that answer on the full model, then runs constrained "
            "Bayesian optimisation on the full model warm-started with seed points around it, and re-flies the "
            "best point; ipopt stops after IPOPT and the full-model flight of its answer; bo is Bayesian "
            "optimisation alone (cold start, the paper's method). Every full-model evaluation is appended to "
            "DIR/.../evaluations.jsonl as it finishes; --resume continues a killed run. "
            "Cases: 1 thrust angles; 2 + initial MU mass; 3 + thrust. Exit code 0 when the answer is a verified "
            "capture, 1 when there is none (IPOPT failed, or no feasible point), 2 for bad input."
        ),
    )
    so.add_argument("--case", type=int, required=True, metavar="N", help="case study: 1, 2 or 3")
    so.add_argument("--method", choices=("pipeline", "ipopt", "bo"), default="pipeline",
                    help="pipeline: IPOPT -> warm-started BO -> verification (default); ipopt: the reduced-order "
                         "IPOPT answer and its full-model outcome; bo: Bayesian optimisation alone")
    so.add_argument("--budget", type=int, metavar="N",
                    help="BO evaluations after the initial design (default 100 for pipeline, 500 for bo, the paper's); "
                         "may be raised on --resume")
    so.add_argument("--init-points", type=int, metavar="N",
                    help="size of the BO initial design, seed points included (default 20 for pipeline, 80 for bo)")
    so.add_argument("--seed-points", type=int, metavar="N",
                    help="pipeline: initial-design points around IPOPT's answer, the answer included (default 10)")
    so.add_argument("--bounds", choices=("paper", "default"), default="default",
                    help="bounds preset: paper (the paper's, read literally in ocnet's frame; no captures found "
                         "in it) or default (ocnet's, containing captures); see ocnet/problems/cases.py")
    so.add_argument("--seed", type=common.seed, default=0, metavar="S",
                    help="seed of the initial design, the seed cloud and the candidates, >= 0 (default 0)")
    common.add_scenario_flags(so)
    common.add_run_flags(so, "runs/solve-case<N>-<UTC time>", "the optimisation")
    so.add_argument("--no-plot", action="store_true", help="skip the convergence figure")
    so.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from ocnet.problems.cases import PAPER_OPTIMUM_KG, case_study
    from ocnet.solvers.pipeline import default_options, solve

    scenario = common.resolve_scenario(args)
    case = case_study(args.case, args.bounds, scenario)
    options = default_options(args.method)
    bo = replace(options.bo, seed=args.seed, workers=args.workers,
                 **{k: v for k, v in (("budget", args.budget), ("init_points", args.init_points)) if v is not None})
    options = replace(options, bo=bo, **({"seed_points": args.seed_points} if args.seed_points is not None else {}))
    out_dir = common.default_out(f"solve-case{args.case}-", args)
    say = (lambda *a: None) if args.json else print
    bar, progress = (None, None) if args.method == "ipopt" else \
        common.progress_bar(args, bo.init_points + bo.budget, f"case {args.case}", "mission")
    titles = {"pipeline": "pipeline (IPOPT on the reduced model -> BO on the full model)",
              "ipopt": "IPOPT on the reduced-order model", "bo": "Bayesian optimisation on the full model"}
    say(f"ocnet solve: {case.title}, {titles[args.method]}")
    out = solve(case, args.method, options, out_dir, resume=args.resume, progress=progress,
                on_ipopt=lambda ip: _print_ipopt(ip.to_dict(), say))
    if bar is not None:
        bar.close()
    if not args.no_plot and out.get("history_best_fuel") is not None:
        from ocnet.viz.optimisation import convergence_figure

        convergence_figure({case.number: out["history_best_fuel"]}, out_dir / "convergence.png",
                           init_points=out["init_points"])
    verified = out.get("verified")
    code = common.EXIT_OK if out["answer"] == "verified" else common.EXIT_UNVERIFIED
    if args.json:
        print(json.dumps(out))
        return code
    ip = out.get("ipopt")
    if ip is not None and ip.get("full_model") is not None:
        full = ip["full_model"]
        say(f"  IPOPT's answer on the full model: success {full['success']}, CQI {full['cqi_settled']:.3f}, "
            f"N_L {full['locked_pairs']}, fuel {full['fuel_per_mu_kg']:.5f} kg"
            + ("" if full["success"] else f" ({full['failure']})"))
        _print_gap(ip.get("gap"), say)
    if args.method == "pipeline":
        say(f"  warm-started BO: {'yes' if out['warm_started'] else 'no (IPOPT failed: cold start)'}")
    if args.method != "ipopt":
        say(f"  {out['evaluations']} full-model evaluations ({out['feasible_evaluations']} feasible, first at "
            f"evaluation {out['first_feasible_evaluation']}) in {out['wall_time_s']:.0f} s; surrogate time per "
            f"point: median {out['surrogate_time_s']['median_per_point']:.3f} s")
    if out["answer"] == "none":
        say("  no answer: " + ("IPOPT failed" if args.method == "ipopt" else
                                "no feasible point found within these bounds and budget"))
    else:
        label = "final answer" if out["answer"] == "verified" else "UNVERIFIED (not an answer)"
        say(f"  {label}: {common.actions_text(out['actions'])}")
        say(f"  fuel per MU {out['fuel_per_mu_kg']:.5f} kg (paper: {PAPER_OPTIMUM_KG[case.number]} kg)")
        say(f"  flown again on the full model: success {verified['success']}, CQI {verified['cqi_settled']:.3f}, "
            f"N_L {verified['locked_pairs']}, m_f {verified['final_mu_mass_kg']:.4f} kg, fuel "
            f"{verified['fuel_per_mu_kg']:.5f} kg" + ("" if verified["success"] else f" ({verified['failure']})"))
    say(f"  run directory {out['run_dir']}")
    return code


def _print_ipopt(ip: dict, say) -> None:
    if not ip["success"]:
        say(f"  IPOPT failed on the reduced model: {ip['status']} (after {ip['iterations']} iterations)")
        return
    say(f"  IPOPT: {ip['status']} in {ip['iterations']} iterations, {ip['solve_time_s']:.2f} s (model built in "
        f"{ip['build_time_s']:.2f} s)")
    say("  IPOPT's answer: " + common.actions_text(ip["actions"]))
    say(f"  predicted: fuel {ip['fuel_per_mu_kg']:.5f} kg per MU, burn {ip['burn_time_s']:.3f} s")


def _print_gap(gap, say) -> None:
    if gap is None:
        return
    say(f"  reduced vs full: burn time {gap['burn_time_s']['difference']:+.4f} s, fuel "
        f"{100 * gap['fuel_per_mu_kg']['relative']:+.3f} %, centre-of-mass miss at closing "
        f"{gap.get('com_miss_at_closing_m', float('nan')):.3f} m, MU positions "
        f"{gap.get('mu_position_error_at_closing_m', {}).get('mean', float('nan')):.2f} m (mean)")
