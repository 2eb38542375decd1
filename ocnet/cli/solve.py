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
            "reduced-order model (the settled CQI and N_L stood in for by geometric constraints, or learned "
            "ones with --capture-constraints learned) in a few seconds, flies that answer on the full model, then runs constrained Bayesian optimisation on the "
            "full model warm-started with seed points around it — only a short local refinement when IPOPT's "
            "answer already captures — and re-flies the best point; ipopt stops after IPOPT and the full-model "
            "flight of its answer; bo is Bayesian optimisation alone (cold start, the paper's method). --robust "
            "plans one fixed decision for a range of target positions instead (ipopt: the multi-target NLP; bo: "
            "robust BO on the full model, every evaluation flown against --robust-flights targets; pipeline: the "
            "NLP's answer seeds the robust BO), verified on held-out targets. Every full-model evaluation is "
            "appended to DIR/.../evaluations.jsonl as it finishes; --resume continues a killed run. "
            "Cases: 1 thrust angles; 2 + initial MU mass; 3 + thrust. Exit code 0 when the answer is a verified "
            "capture, 1 when there is none (IPOPT failed, or no feasible point), 2 for bad input."
        ),
    )
    so.add_argument("--case", type=int, required=True, metavar="N",
                    help="case study: 1, 2 or 3 (the paper's constant decisions), or 4: a thrust plan for the closed "
                         "loop — each MU's thrust over N equal intervals of a free burn, solved by multiple shooting "
                         "on the reduced model, its settings (intervals, headroom, arrival speed, spread margin) "
                         "chosen by Bayesian optimisation with the LQR flying each answer on the full model against "
                         "--targets training targets, then verified on --samples held-out targets of the whole table")
    so.add_argument("--targets", type=int, default=None, metavar="K",
                    help="--case 4: training targets (all five target parameters varying) each evaluation of the "
                         "settings search flies, 1 ... 200 (default 10)")
    so.add_argument("--jit", choices=("off", "O0", "O1"), default=None,
                    help="--case 4: compile the multiple-shooting NLP to C with CasADi's JIT at this optimisation "
                         "level (needs cc or gcc; default off): minutes of compiling per interval count, then each "
                         "solve 3 x (O0) to 9 x (O1) faster — for long searches; a run resumes only with its own "
                         "--jit, since a faster solve may finish within IPOPT's wall-time limit where a slower one "
                         "does not")
    so.add_argument("--method", choices=("pipeline", "ipopt", "bo"), default=None,
                    help="pipeline: IPOPT -> warm-started BO -> verification (the default); ipopt: the reduced-order "
                         "IPOPT answer and its full-model outcome; bo: Bayesian optimisation alone (the default "
                         "with --robust)")
    so.add_argument("--budget", type=int, metavar="N",
                    help="BO evaluations after the initial design (default 100 for pipeline, 500 for bo, the paper's); "
                         "may be raised on --resume")
    so.add_argument("--init-points", type=int, metavar="N",
                    help="size of the BO initial design, seed points included (default 20 for pipeline, 80 for bo)")
    so.add_argument("--budget-after-capture", type=int, metavar="N",
                    help="pipeline: when one of the seed points (IPOPT's answer or a neighbour) captures on the "
                         "full model, the BO stage only refines around it: the seed points alone as its initial "
                         "design and at most N evaluations after them (default 20)")
    so.add_argument("--seed-points", type=int, metavar="N",
                    help="pipeline: initial-design points around IPOPT's answer, the answer included (default 10)")
    so.add_argument("--bounds", choices=("paper", "paper-literal", "default"), default="default",
                    help="bounds preset: paper (the paper's box under the mirrored reading of its angles, model §3: "
                         "psi1 35..55, psi2 70..90, psi3 -90..-70, psi4 -55..-35, theta 35..55 deg), paper-literal "
                         "(the same numbers read literally in ocnet's frame; nothing in it captures) or default "
                         "(ocnet's wider box, containing the others' captures); see ocnet/problems/cases.py")
    so.add_argument("--capture-constraints", choices=("stand-ins", "learned"), default=None,
                    help="how IPOPT sees the settled CQI and N_L, which the reduced model cannot compute: stand-ins "
                         "(hand-set geometric bounds; the default) or learned (models of the full model's outcome "
                         "over the reduced model's closing state, shipped in problems/models/capture_model.json; "
                         "the default and the only choice with --robust, where IPOPT is used)")
    so.add_argument("--robust", action="store_true",
                    help="one fixed plan for a range of target Z positions. --method ipopt: IPOPT flies the decision "
                         "against --robust-targets targets spread over --z-range, each with the learned "
                         "constraints; bo (the default): robust BO on the full model, each evaluation the decision flown "
                         "against --robust-flights targets over --z-range, feasible when it captures them all, its "
                         "fuel their mean (default budget 20 + 60 evaluations); pipeline: IPOPT's answer and "
                         "--seed-points around it start the robust BO. The plan is then verified on the full model "
                         "over --samples held-out targets; exit 0 when at least 95 %% of them capture")
    so.add_argument("--z-range", type=common.number, nargs=2, metavar=("LO", "HI"), default=(-5.0, 5.0),
                    help="--robust: target Z offsets from the nominal, m (default -5 5, the paper's noise)")
    so.add_argument("--robust-targets", type=int, default=5, metavar="K",
                    help="--robust: targets of the multi-target NLP, evenly spaced over --z-range (default 5)")
    so.add_argument("--robust-flights", type=int, default=21, metavar="K",
                    help="--robust with bo or pipeline: full-model targets every BO evaluation flies, evenly spaced "
                         "over --z-range, ends included (default 21: every half metre of -5 ... 5)")
    so.add_argument("--samples", type=int, default=50, metavar="N",
                    help="--robust: held-out full-model targets of the verification (default 50)")
    so.add_argument("--seed", type=common.seed, default=0, metavar="S",
                    help="seed of the initial design, the seed cloud and the candidates, >= 0 (default 0)")
    common.add_scenario_flags(so)
    common.add_run_flags(so, "runs/solve-case<N>-<UTC time>", "the optimisation")
    so.add_argument("--no-plot", action="store_true", help="skip the convergence figure")
    so.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from ocnet.problems.cases import PAPER_OPTIMUM_KG, case_study
    from ocnet.solvers.pipeline import default_options, default_robust_options, solve

    scenario = common.resolve_scenario(args)
    if args.case == 4:
        return _run_case4(args, scenario)
    for flag, given in (("--targets", args.targets), ("--jit", args.jit)):
        if given is not None:
            from ocnet.errors import OcnetInputError

            raise OcnetInputError(flag, "applies to --case 4")
    case = case_study(args.case, args.bounds, scenario)
    args.method = args.method or ("bo" if args.robust else "pipeline")
    options = default_robust_options() if args.robust else default_options(args.method)
    constraints = args.capture_constraints or ("learned" if args.robust else "stand-ins")
    options = replace(options, ipopt=replace(options.ipopt, capture_constraints=constraints))
    bo = replace(options.bo, seed=args.seed, workers=args.workers,
                 **{k: v for k, v in (("budget", args.budget), ("init_points", args.init_points)) if v is not None})
    options = replace(options, bo=bo, **{k: v for k, v in (("seed_points", args.seed_points),
                                                           ("budget_after_capture", args.budget_after_capture))
                                         if v is not None})
    if args.robust:
        return _run_robust(args, case, options)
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


def _run_robust(args: argparse.Namespace, case, options) -> int:
    from ocnet.solvers.pipeline import RobustOptions, run_robust

    if args.capture_constraints == "stand-ins" and args.method != "bo":
        from ocnet.errors import OcnetInputError

        raise OcnetInputError("--robust", "a robust plan is posed with the learned capture constraints, not the stand-ins")
    robust = RobustOptions(z_range_m=tuple(args.z_range), targets=args.robust_targets, flights=args.robust_flights,
                           samples=args.samples, seed=args.seed)
    robust.check()
    bo = options.bo
    if args.method == "pipeline":  # the seed points are the pipeline's
        options.check()
    else:
        options.bo.check()
    out_dir = common.default_out(f"solve-case{args.case}-robust-", args)
    say = (lambda *a: None) if args.json else print
    how = {"ipopt": f"{args.robust_targets} targets in the NLP",
           "bo": f"robust BO, {args.robust_flights} full-model targets per evaluation",
           "pipeline": f"{args.robust_targets} targets in the NLP, then robust BO over {args.robust_flights}"}
    say(f"ocnet solve: {case.title}, a robust plan over Z offsets {args.z_range[0]:g} ... {args.z_range[1]:g} m "
        f"({how[args.method]}; {args.samples} held-out targets to verify)")
    bo_bar, bo_progress = (None, None) if args.method == "ipopt" else \
        common.progress_bar(args, bo.init_points + bo.budget, "robust BO", "evaluation")
    verify_bar: list = []  # (bar, callback) of the verification, opened when it starts

    def progress(done: int, total: int) -> None:
        if not verify_bar:
            if bo_bar is not None:
                bo_bar.close()
            verify_bar.extend(common.progress_bar(args, total, "verification", "mission"))
        if verify_bar[1] is not None:
            verify_bar[1](done, total)

    out = run_robust(case, options, robust, out_dir, method=args.method, resume=args.resume, progress=progress,
                     bo_progress=bo_progress, on_ipopt=lambda ip: _print_ipopt(ip.to_dict(), say))
    for bar in (bo_bar, verify_bar[0] if verify_bar else None):
        if bar is not None:
            bar.close()
    code = common.EXIT_OK if out["answer"] == "verified" else common.EXIT_UNVERIFIED
    if args.json:
        print(json.dumps(out))
        return code
    b = out.get("bo")
    if b is not None:
        say(f"  robust BO: {b['evaluations']} evaluations ({b['feasible_evaluations']} capturing every target) in "
            f"{b['wall_time_s']:.0f} s; best: " + ("none" if b["actions"] is None else
                                                    f"{common.actions_text(b['actions'])}, mean fuel "
                                                    f"{b['fuel_per_mu_kg']:.5f} kg per MU ({b['answer']})"))
    v = out["verified"]
    if v is not None:
        say(f"  full model, {v['samples']} held-out targets: {v['successes']} captures "
            f"({100 * v['success_rate']:.0f} %), mean fuel {v['mean_fuel_per_mu_kg']:.5f} kg per MU, the most "
            f"{v['max_fuel_per_mu_kg']:.5f} kg")
    if out["actions"] is None:
        say("  NOT an answer: " + ("IPOPT failed" if args.method == "ipopt" else
                                    "no decision captured every target within these bounds and budget"))
    else:
        say(f"  {'answer' if code == common.EXIT_OK else 'NOT an answer (below 95 % captures)'}: "
            + common.actions_text(out["actions"]))
    say(f"  run directory {out['run_dir']}")
    return code


def _run_case4(args: argparse.Namespace, scenario) -> int:
    from ocnet.errors import OcnetInputError
    from ocnet.solvers.plan_search import SearchOptions, solve_case4

    for flag, given in (("--robust", args.robust), ("--capture-constraints", args.capture_constraints),
                        ("--seed-points", args.seed_points), ("--budget-after-capture", args.budget_after_capture),
                        ("--bounds", args.bounds != "default"), ("--method", args.method not in (None, "pipeline"))):
        if given:
            raise OcnetInputError(flag, "does not apply to --case 4 (its stages are the multiple-shooting NLP and "
                                        "the closed-loop search of its settings)")
    given = {k: v for k, v in (("budget", args.budget), ("targets", args.targets)) if v is not None}
    if args.init_points is not None:
        given["initial_points"] = args.init_points
    elif isinstance(args.budget, int) and args.budget >= 1:  # the default initial design fits a smaller budget
        given["initial_points"] = min(SearchOptions.initial_points, args.budget)
    search = SearchOptions(**given, seed=args.seed).check()
    from ocnet.solvers.shooting import ShootingOptions

    shooting = ShootingOptions(jit=args.jit or "off").check()
    out_dir = common.default_out("solve-case4-", args)
    say = (lambda *a: None) if args.json else print
    say(f"ocnet solve: Case 4, a thrust plan for the closed loop (multiple shooting on the reduced model; "
        f"{search.budget} settings flown by the LQR against {search.targets} training targets each; "
        f"{args.samples} held-out targets to verify)")
    bars: dict[str, tuple] = {}

    def progress(stage: str, done: int, total: int) -> None:
        if stage not in bars:
            for b, _ in bars.values():
                if b is not None:
                    b.close()
            bars[stage] = common.progress_bar(args, total, "settings search" if stage == "search" else "verification",
                                              "evaluation" if stage == "search" else "mission")
        if bars[stage][1] is not None:
            bars[stage][1](done, total)

    def stage1(s1: dict) -> None:
        ip = s1["ipopt"]
        if not ip["success"]:
            say(f"  stage 1, the NLP at its default settings: {ip['status']} after {ip['iterations']} iterations")
            return
        say(f"  stage 1, the NLP at its default settings ({_settings_text(s1['settings'])}): {ip['status']} in "
            f"{ip['iterations']} iterations, {ip['solve_time_s']:.1f} s (built in {ip['build_time_s']:.1f} s); "
            f"predicted fuel {ip['fuel_per_mu_kg']:.5f} kg per MU, burn {ip['burn_time_s']:.2f} s, arrival "
            f"{ip['closing_speed_m_s']:.2f} m/s")
        f = s1.get("nominal_target")
        if f is not None:
            say(f"    its plan with the LQR on the full model, nominal target: success {f['success']}, fuel "
                f"{f['fuel_per_mu_kg']:.5f} kg per MU" + (f", CQI {f['cqi_settled']:.2f}, N_L {f['locked_pairs']}"
                                                          if "cqi_settled" in f else ""))

    out = solve_case4(scenario, out_dir, search=search, shooting=shooting, samples=args.samples, resume=args.resume,
                      workers=args.workers, on_stage1=stage1, progress=progress)
    for b, _ in bars.values():
        if b is not None:
            b.close()
    code = common.EXIT_OK if out["answer"] == "verified" else common.EXIT_UNVERIFIED
    if args.json:
        print(json.dumps(out))
        return code
    best = out["search"]["best"]
    say(f"  stage 2, the settings search: {out['search']['evaluations']} evaluations in "
        f"{out['search']['wall_time_s']:.0f} s; best {_settings_text(best['settings'])}: {best['captures']} of "
        f"{best['flown']} training targets, mean fuel "
        + (f"{best['mean_fuel_per_mu_kg']:.5f} kg per MU" if best["mean_fuel_per_mu_kg"] is not None else "-"))
    v = out["verified"]
    if v is None:
        say("  NOT an answer: no settings gave the NLP an answer")
    else:
        say(f"  held out ({v['samples']} targets, the whole table, LQR with the default sensing): {v['successes']} "
            f"captures ({100 * v['success_rate']:.0f} %), mean fuel {v['mean_fuel_per_mu_kg']:.5f} kg per MU — "
            + ("the answer" if code == common.EXIT_OK else f"NOT an answer (below {100 * v['threshold']:.0f} %)"))
        say(f"  the plan: {out['run_dir']}/plan.toml (fly it with --plan FILE --controller lqr)")
    say(f"  run directory {out['run_dir']}")
    return code


def _settings_text(s: dict) -> str:
    return (f"N = {s['intervals']}, headroom {s['headroom']:.2f}, arrival >= {s['min_arrival_speed_m_s']:.2f} m/s, "
            f"spread margin {s['spread_margin_m']:.2f} m, MUs at most {-s['mu_depth_m']:.2f} m short of the target's "
            "centre plane")


def _print_ipopt(ip: dict, say) -> None:
    if not ip["success"]:
        say(f"  IPOPT failed on the reduced model: {ip['status']} (after {ip['iterations']} iterations)")
        return
    how = {"hit": "compiled NLP from the cache", "compiled": "NLP compiled to C for later runs"}.get(ip.get("compiled"))
    say(f"  IPOPT: {ip['status']} in {ip['iterations']} iterations, {ip['solve_time_s']:.2f} s (model built in "
        f"{ip['build_time_s']:.2f} s{', ' + how if how else ''})")
    say("  IPOPT's answer: " + common.actions_text(ip["actions"]))
    say(f"  predicted: fuel {ip['fuel_per_mu_kg']:.5f} kg per MU, burn {ip['burn_time_s']:.3f} s")
    for t in ip.get("per_target") or []:
        if "predicted_cqi" in t:
            say(f"    target Z {t['target_m'][2]:.2f} m: burn {t['burn_time_s']:.3f} s, predicted CQI "
                f"{t['predicted_cqi']:.2f}, P(N_L >= 8) {t['predicted_lock_probability']:.2f}, P(capture) "
                f"{t['predicted_capture_probability']:.2f}")


def _print_gap(gap, say) -> None:
    if gap is None:
        return
    say(f"  reduced vs full: burn time {gap['burn_time_s']['difference']:+.4f} s, fuel "
        f"{100 * gap['fuel_per_mu_kg']['relative']:+.3f} %, centre-of-mass miss at closing "
        f"{gap.get('com_miss_at_closing_m', float('nan')):.3f} m, MU positions "
        f"{gap.get('mu_position_error_at_closing_m', {}).get('mean', float('nan')):.2f} m (mean)")
