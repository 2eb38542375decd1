"""``ocnet evaluate``: the robustness test — a policy beside the shipped fixed actions and the expert,
or one fixed action, or controllers — on held-out targets."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from . import common


def add_parser(sub) -> None:
    ev = sub.add_parser(
        "evaluate",
        help="robustness test: a policy, fixed actions or controllers against many held-out targets (--vary)",
        description=(
            "The paper's robustness test on --samples held-out targets whose Z position gets U(-5, +5) m noise "
            "(and, with --vary, any other parameter of the paper's table its own range) drawn from --seed (the "
            "held-out seed stream: the same targets in every mode, never a training one). "
            "Without action flags it compares, on the same targets (over --vary, default Z alone), a PPO policy "
            "(--policy, default the one shipped with ocnet; its case is read from its action size), the shipped "
            "fixed actions (ocnet's Case 1 optimum, the known-good action, the robust Case 1 plan) and two "
            "per-target planners of the policy's case (the robust plan aimed by the reduced model, IPOPT's answer): "
            "success rate, fuel, mean reward, which fixed action scores best and the policy's inference time "
            "(--against narrows the contenders: 'none' flies the policy alone, one mission per target). "
            "With action flags (--psi/--theta/--m0/--thrust) it flies that one "
            "fixed action instead. Each finished mission is appended to DIR/evaluations.jsonl at once; a killed "
            "campaign continues with --resume. Writes result.json (policy) or summary.json (fixed action) and "
            "the distribution figures. With --controller it flies the guidance nominal plan (or the action flags) "
            "under each named controller on the same held-out targets of --vary, through --sensing: success rate, "
            "mean and largest fuel per MU and the controller's time per call, one entry per controller. With "
            "--controller and --policy the policy is the planner: it chooses each mission's plan from the target "
            "as measured at launch (--sensing's target noise) and each controller is designed to track that plan."
        ),
    )
    ev.add_argument("--policy", type=Path, metavar="PATH",
                    help="a trained policy (policy.zip from ocnet train); default: the shipped "
                         "ocnet/problems/policies/ppo_case1.zip. With --controller: the planner whose plan, chosen "
                         "per target at launch, the controllers track")
    common.add_action_flags(ev)
    common.add_scenario_flags(ev, z_offset=False)
    ev.add_argument("--samples", type=int, default=50, metavar="N", help="number of held-out targets, 1 ... 100000 (default 50)")
    ev.add_argument("--seed", type=common.seed, default=0, metavar="S", help="seed of the target draws, >= 0 (default 0)")
    ev.add_argument("--z-range", type=common.number, nargs=2, default=None, metavar=("MIN", "MAX"),
                    help="fixed action only: range of the target's Z offset from its nominal position in m "
                         "(default -5 5)")
    common.add_control_flags(ev, many=True)
    ev.add_argument("--vary", default=None, metavar="LIST",
                    help="the target parameters drawn, comma-separated from z, x, y, spin_x, spin_z "
                         "(the paper's table: Z -55 ... -45 m, X and Y offsets +-5 m, spins +-0.1 rad/s; default z)")
    common.add_run_flags(ev, "runs/evaluate-<UTC time>", "the campaign")
    ev.add_argument("--scheduler", metavar="ADDR", help="fixed action only: run on this Dask distributed scheduler, "
                                                        "tcp://HOST:PORT (e.g. tcp://host:8786); it must answer "
                                                        "within 10 s")
    ev.add_argument("--against", metavar="LIST",
                    help="policy only: the contenders flown beside it, comma-separated from fixed_optimum, "
                         "known_good, robust (the shipped fixed actions), aimed, expert (the per-target planners, "
                         "one or more IPOPT solves per target), or none (default: all five)")
    ev.add_argument("--no-plot", action="store_true", help="skip the figures")
    ev.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ocnet.errors import OcnetInputError

    fixed = common.has_action_flags(args)
    if args.policy is not None and fixed:
        raise OcnetInputError("--policy", "evaluates a policy; leave out the action flags (they fly one fixed action)")
    if args.against is not None and (fixed or args.controller):
        raise OcnetInputError("--against", "applies to a policy's comparison (--policy, or none of the action flags "
                                           "and no --controller)")
    if args.plan is not None and args.policy is not None:
        raise OcnetInputError("--plan", "a policy plans each mission itself; give --plan or --policy, not both")
    if args.controller:
        return _closed_loop(args)
    for flag, value in (*common.control_flags(args), ("--plan", args.plan)):
        if value is not None:
            raise OcnetInputError(flag, "applies with --controller")
    return _fixed(args) if fixed else _policy(args)


def _vary(args: argparse.Namespace) -> tuple[str, ...]:
    """The parameters ``--vary`` names (default the Z position alone, the paper's noise)."""
    from ocnet.problems.targets import parse_vary

    return parse_vary(args.vary) if args.vary is not None else ("z_position_m",)


def _fixed(args: argparse.Namespace) -> int:
    from ocnet.problems.targets import TargetDistribution
    from ocnet.solvers.robustness import check_samples, robustness_campaign

    scenario = common.resolve_scenario(args)
    actions = common.resolve_actions(args, scenario)
    check_samples(args.samples)
    ranges = {"z_position_m": tuple(args.z_range)} if args.z_range is not None else {}
    vary = _vary(args)
    distribution = TargetDistribution(vary=vary, ranges=ranges)
    if args.scheduler is not None:
        from ocnet.sim.batch import check_scheduler

        check_scheduler(args.scheduler)
    out_dir = common.default_out("evaluate-", args)
    bar, progress = common.progress_bar(args, args.samples, "evaluating", "mission")
    res = robustness_campaign(actions, samples=args.samples, seed=args.seed, scenario=scenario,
                              distribution=distribution, out_dir=out_dir, resume=args.resume, workers=args.workers,
                              scheduler=args.scheduler, progress=progress)
    if bar is not None:
        bar.close()
    if not args.no_plot:
        from ocnet.viz.campaign import campaign_figures

        campaign_figures(res.records, res.out_dir, scenario.capture_quality.max_settled_cqi)
    summary = {**res.summary, "run_dir": str(res.out_dir)}
    if args.json:
        print(json.dumps(summary))
        return common.EXIT_OK
    s = res.summary
    lo, hi = distribution.offset_range("z_position_m")
    others = [n for n in vary if n != "z_position_m"]
    print(f"ocnet evaluate: {s['samples']} held-out targets, Z offset U({lo:g}, {hi:g}) m"
          f"{', varying ' + ', '.join(others) if others else ''}, seed {args.seed}")
    print(f"  captures            {s['successes']} / {s['samples']}  ({100 * s['success_rate']:.0f} %)")
    fuel = s["mean_fuel_per_mu_kg"]
    print(f"  mean fuel per MU    {fuel:.4f} kg" if fuel is not None else "  mean fuel per MU    -")
    print(f"  diverged / errors   {s['diverged']} / {s['errors']}")
    print(f"  campaign wall time  {s['campaign_wall_time_s']:.1f} s ({s['resumed_from']} from an earlier run)")
    print(f"  run directory       {res.out_dir}")
    return common.EXIT_OK


def _policy(args: argparse.Namespace) -> int:
    from ocnet.errors import OcnetInputError
    from ocnet.problems import SHIPPED_POLICY_PATH

    vary = _vary(args)
    if args.z_range is not None or args.scenario or args.integrator or args.scheduler:
        raise OcnetInputError("--policy", "the policy study runs on the default scenario over the paper's table "
                                          "(--vary); --z-range/--scenario/--integrator/--scheduler apply to fixed "
                                          "actions")
    path = args.policy or SHIPPED_POLICY_PATH
    out_dir = common.default_out("evaluate-policy-", args)
    from ocnet.solvers.rl.evaluate import CONTENDERS, check_against, compare

    against = CONTENDERS[1:] if args.against is None else check_against(
        () if args.against.strip() == "none" else [n.strip() for n in args.against.split(",")])
    bar, progress = common.progress_bar(args, (1 + len(against)) * max(args.samples, 0), "evaluating", "mission")
    res = compare(path, out_dir, samples=args.samples, seed=args.seed, vary=vary, against=against,
                  workers=args.workers, resume=args.resume, progress=progress)
    if bar is not None:
        bar.close()
    if not args.no_plot:
        from ocnet.viz.learning import distribution_figures

        distribution_figures(res, out_dir)
    res["run_dir"] = str(out_dir)
    if args.json:
        print(json.dumps(res))
        return common.EXIT_OK
    print(f"ocnet evaluate: {args.samples} held-out targets varying {', '.join(vary)}, seed {args.seed}; "
          f"Case {res['case']} policy {path}")
    print(f"  {'':22} {'captures':>10} {'success':>8} {'mean fuel':>11} {'mean reward':>12}")
    for key, label in res["contenders"].items():
        r = res[key]
        fuel = f"{r['mean_fuel_per_mu_kg']:.4f} kg" if r["mean_fuel_per_mu_kg"] is not None else "-"
        reward = f"{r['mean_reward']:.2f}" if r["mean_reward"] is not None else "-"
        note = f"  ({r['unplanned']} without a decision: IPOPT failed)" if r["unplanned"] else ""
        print(f"  {label:22} {r['captures']:>5} / {r['samples']:<3} {100 * r['success_rate']:>6.0f} % {fuel:>11} "
              f"{reward:>12}{note}")
    best = res["best_fixed"]
    if best is not None:
        print(f"  best fixed action    {res['contenders'][best['who']]} (mean reward {best['mean_reward']:.2f}); the "
              f"policy's is {'above' if best['policy_above'] else 'not above'} it")
    print(f"  policy inference     {res['policy']['inference_ms']:.3f} ms per decision (paper: 41 ms)")
    print(f"  run directory        {out_dir}")
    return common.EXIT_OK


def _closed_loop(args: argparse.Namespace) -> int:
    from ocnet.errors import OcnetInputError
    from ocnet.problems.targets import TargetDistribution
    from ocnet.solvers.closed_loop import closed_loop_campaign
    from ocnet.solvers.robustness import check_samples

    if args.scheduler:
        raise OcnetInputError("--scheduler", "closed-loop campaigns run on the local pool")
    if args.policy is not None:  # the policy plans each mission at launch; the controllers track its plan
        if args.scenario or args.integrator:
            raise OcnetInputError("--policy", "a policy flies the default scenario it was trained on; "
                                              "--scenario/--integrator apply without --policy")
        from ocnet.solvers.rl.evaluate import Policy

        planner = Policy(args.policy)
        scenario = planner.case.scenario
        plan = planner
    else:
        scenario = common.resolve_scenario(args)
        plan = common.resolve_nominal(args, scenario)
    sensing = common.resolve_sensing(args, scenario)
    common.check_control_rate(args, scenario, args.controller)
    vary = _vary(args)
    ranges = {"z_position_m": tuple(args.z_range)} if args.z_range is not None else {}
    distribution = TargetDistribution(vary=vary, ranges=ranges)
    check_samples(args.samples)
    out_dir = common.default_out("evaluate-", args)
    bar, progress = common.progress_bar(args, args.samples * len(args.controller), "evaluating", "mission")
    res = closed_loop_campaign(plan, args.controller, samples=args.samples, seed=args.seed, scenario=scenario,
                               distribution=distribution, sensing=sensing, out_dir=out_dir, resume=args.resume,
                               workers=args.workers, progress=progress,
                               options=common.controller_options(args, args.controller))
    if args.policy is not None:
        planner.warn_model()
    if bar is not None:
        bar.close()
    if args.json:
        print(json.dumps(res))
        return common.EXIT_OK
    who = f"; each plan chosen at launch by the policy {args.policy}" if args.policy is not None else ""
    print(f"ocnet evaluate: {args.samples} held-out targets varying {', '.join(vary)}, seed {args.seed}, "
          f"sensing {args.sensing or 'default'}{who}")
    w = max(12, *(len(n) for n in res["controllers"]))
    print(f"  {'controller':{w}} {'captures':>10} {'success':>8} {'mean fuel':>11} {'max fuel':>10} {'ms/call':>8}")
    for name, r in res["controllers"].items():
        fuel = f"{r['mean_fuel_per_mu_kg']:.4f} kg" if r["mean_fuel_per_mu_kg"] is not None else "-"
        top = f"{r['max_fuel_per_mu_kg']:.4f}" if r["max_fuel_per_mu_kg"] is not None else "-"
        ms = f"{r['controller_ms_per_call']:.3f}" if r["controller_ms_per_call"] is not None else "-"
        print(f"  {name:{w}} {r['successes']:>5} / {r['samples']:<3} {100 * r['success_rate']:>6.0f} % {fuel:>11} "
              f"{top:>10} {ms:>8}")
    print(f"  run directory  {res['run_dir']}")
    return common.EXIT_OK
