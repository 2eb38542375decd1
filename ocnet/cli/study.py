"""``ocnet study``: the closed-loop studies — ``tumbling`` (success over tumbling axis × rate) and
``sensing`` (success against the sensing noise level) for open loop, PID and LQR — and ``sensitivity``
(Sobol' indices of the capture with respect to the paper-silent defaults and the mission's
uncertainties)."""

from __future__ import annotations

import argparse
import json

from . import common

AXES = ("x", "y", "z", "xz", "xy", "yz")  # ocnet.solvers.closed_loop.AXES, kept import-free here
AROUND = ("known-good", "case1-optimum")


def add_parser(sub) -> None:
    st = sub.add_parser("study", help="studies: tumbling targets and sensing noise (closed loop), Sobol' sensitivity",
                        description="Studies of the closed-loop controllers on held-out targets; each is resumable "
                                    "(--resume) and writes summary.json and its figure in --out.")
    kinds = st.add_subparsers(dest="study", metavar="STUDY", parser_class=common.Parser, required=True)
    tu = kinds.add_parser(
        "tumbling", help="success over tumbling axis x rate for each controller",
        description="Fly the guidance nominal plan (or the action flags) under each --controller against targets "
                    "tumbling about each of --axes (x: across the approach and the body; y: along the body; z: along "
                    "the approach; xz, xy, yz: between) at each of --rates, --samples held-out targets per cell (their "
                    "Z position drawn with the paper's noise). Writes summary.json (map: controller -> axis -> success "
                    "rate per rate) and tumbling_map.png.")
    tu.add_argument("--axes", nargs="+", choices=AXES, default=["x", "xz", "z", "y"], metavar="AXIS",
                    help="tumbling axes (default x xz z y)")
    tu.add_argument("--rates", nargs="+", type=common.number, default=[0.0, 1.0, 2.0, 5.0, 10.0], metavar="DEG_S",
                    help="tumbling rates in deg/s, distinct, each in [0, 572.957] (the scenario's 10 rad/s; default 0 1 2 5 10)")
    _shared(tu, samples=10)
    tu.set_defaults(func=_tumbling)
    se = kinds.add_parser(
        "sensing", help="success against the sensing noise level for each controller",
        description="Fly the guidance nominal plan under each --controller against the same held-out targets "
                    "(--vary) with every standard deviation of the scenario's [sensing] multiplied by each of "
                    "--scales (the controllers stay designed for the default noise). Writes summary.json (curve: "
                    "controller -> success rate per scale) and sensing_curve.png.")
    se.add_argument("--scales", nargs="+", type=common.number, default=[0.0, 0.5, 1.0, 2.0, 4.0], metavar="K",
                    help="noise multiples, distinct, each in [0, 100] and, times the scenario's sensing.noise_scale, at "
                         "most 100 (default 0 0.5 1 2 4)")
    se.add_argument("--vary", default="z,x,y,spin_x,spin_z", metavar="LIST",
                    help="the target parameters drawn (default z,x,y,spin_x,spin_z: the paper's whole table)")
    _shared(se, samples=20)
    se.set_defaults(func=_sensing)
    sn = kinds.add_parser(
        "sensitivity", help="Sobol' indices of CQI, N_L and capture over the paper-silent defaults and uncertainties",
        description="Vary the defaults the paper leaves open (closing force, contact frequency and damping, friction, "
                    "node radius, knot mass, tether damping) and the mission's uncertainties (ejection speed and "
                    "angle, target Z and Y offset and spin about X, MU thrust error) uniformly over their ranges "
                    "(--list-factors) around one decision, fly Saltelli's design (N x (D + 2) full-model missions for "
                    "D factors, resumable) and estimate first-order and total Sobol' indices with 95 %% bootstrap "
                    "intervals (SALib) of log10 CQI, N_L and the capture indicator. Writes summary.json and "
                    "sensitivity.png.")
    sn.add_argument("--around", choices=AROUND, default="known-good",
                    help="the decision the study is centred on: known-good (the shipped capture) or case1-optimum "
                         "(ocnet's fuel-optimal Case 1 answer, problems/scenarios/case1_optimum.toml; default "
                         "known-good)")
    sn.add_argument("--base-samples", type=int, default=256, metavar="N",
                    help="Saltelli's base sample count, a power of two in [8, 65536] (default 256: 3840 missions "
                         "for the 13 factors)")
    sn.add_argument("--factors", nargs="+", metavar="NAME", default=None,
                    help="vary only these factors (two or more; default all, see --list-factors)")
    sn.add_argument("--list-factors", action="store_true", help="print the factors and their ranges and exit")
    sn.add_argument("--seed", type=common.seed, default=0, metavar="S", help="seed of the design (default 0)")
    common.add_scenario_flags(sn, z_offset=False)
    common.add_run_flags(sn, "runs/study-sensitivity-<UTC time>", "the study")
    sn.add_argument("--no-plot", action="store_true", help="skip the figure")
    sn.set_defaults(func=_sensitivity)


def _shared(p: argparse.ArgumentParser, samples: int) -> None:
    p.add_argument("--controller", nargs="+", type=common.controller_name, default=list(common.CONTROLLER_NAMES),
                   metavar="NAME", help="controllers to compare: open-loop, pid, lqr, mpc, policy:PATH (a feedback policy of "
                                        "ocnet train --feedback); default open-loop pid lqr")
    common.add_action_flags(p)
    common.add_plan_flag(p)
    common.add_closing_flags(p.add_argument_group("closed loop's closing"))
    common.add_scenario_flags(p, z_offset=False)
    p.add_argument("--samples", type=int, default=samples, metavar="N",
                   help=f"held-out targets per cell, 1 ... 100000 (default {samples})")
    p.add_argument("--seed", type=common.seed, default=0, metavar="S", help="seed of the targets and the noise (default 0)")
    common.add_run_flags(p, "runs/study-<UTC time>", "the study")
    p.add_argument("--no-plot", action="store_true", help="skip the figure")


FIGURES = {"tumbling_map": "ocnet.viz.closed_loop", "sensing_curve": "ocnet.viz.closed_loop",
           "sensitivity_figure": "ocnet.viz.sensitivity"}


def _finished(args: argparse.Namespace, bar, res: dict, figure: str) -> bool:
    """What every study does once it has flown: close the bar, draw ``figure`` into the run directory
    (unless --no-plot) and, with --json, print the result (then True: nothing else to print)."""
    if bar is not None:
        bar.close()
    if not args.no_plot:
        import importlib

        getattr(importlib.import_module(FIGURES[figure]), figure)(res, res["run_dir"])
    if args.json:
        print(json.dumps(res))
        return True
    return False


def _tumbling(args: argparse.Namespace) -> int:
    from ocnet.solvers.closed_loop import tumbling_study

    scenario = common.resolve_scenario(args)
    plan = common.resolve_nominal(args, scenario)
    out_dir = common.default_out("study-tumbling-", args)
    n = len(args.axes) * len(args.rates) * max(args.samples, 0) * len(args.controller)
    bar, progress = common.progress_bar(args, n, "tumbling study", "mission")
    res = tumbling_study(plan, args.controller, axes=args.axes, rates_deg_s=args.rates, samples=args.samples,
                         seed=args.seed, scenario=scenario, sensing=scenario.sensing, out_dir=out_dir,
                         resume=args.resume, workers=args.workers, progress=progress,
                         options=common.controller_options(args, args.controller))
    if _finished(args, bar, res, "tumbling_map"):
        return common.EXIT_OK
    print(f"ocnet study tumbling: {args.samples} held-out targets per cell, seed {args.seed}; captures in %")
    head = " ".join(f"{r:>6g}" for r in res["rates_deg_s"])
    for name, rows in res["map"].items():
        print(f"  {name:10} axis \\ deg/s {head}")
        for axis, row in rows.items():
            print(f"  {'':10} {axis:>12} " + " ".join(f"{100 * v:>6.0f}" for v in row))
    print(f"  run directory {res['run_dir']}")
    return common.EXIT_OK


def _sensing(args: argparse.Namespace) -> int:
    from ocnet.problems.targets import TargetDistribution, parse_vary
    from ocnet.solvers.closed_loop import sensing_study

    scenario = common.resolve_scenario(args)
    plan = common.resolve_nominal(args, scenario)
    distribution = TargetDistribution(vary=parse_vary(args.vary))
    out_dir = common.default_out("study-sensing-", args)
    bar, progress = common.progress_bar(args, len(args.scales) * max(args.samples, 0) * len(args.controller),
                                        "sensing study", "mission")
    res = sensing_study(plan, args.controller, scales=args.scales, samples=args.samples, seed=args.seed,
                        scenario=scenario, distribution=distribution, out_dir=out_dir, resume=args.resume,
                        workers=args.workers, progress=progress, options=common.controller_options(args, args.controller))
    if _finished(args, bar, res, "sensing_curve"):
        return common.EXIT_OK
    print(f"ocnet study sensing: {args.samples} held-out targets, seed {args.seed}; captures in % per noise multiple")
    print("  " + f"{'':10}" + " ".join(f"{k:>6g}" for k in res["scales"]))
    for name, rates in res["curve"].items():
        print(f"  {name:10}" + " ".join(f"{100 * v:>6.0f}" for v in rates))
    print(f"  run directory {res['run_dir']}")
    return common.EXIT_OK


def _sensitivity(args: argparse.Namespace) -> int:
    from ocnet.problems import case1_optimum_actions, known_good_actions
    from ocnet.solvers.sensitivity import check_base_samples, factor_named, sensitivity_study

    factors = factor_named(args.factors)
    if args.list_factors:
        for f in factors:
            print(f"  {f.name:18} [{f.low:g}, {f.high:g}] {f.unit:6} {f.doc}")
        return common.EXIT_OK
    check_base_samples(args.base_samples)
    scenario = common.resolve_scenario(args)
    around = known_good_actions() if args.around == "known-good" else case1_optimum_actions()
    out_dir = common.default_out("study-sensitivity-", args)
    bar, progress = common.progress_bar(args, args.base_samples * (len(factors) + 2), "sensitivity study", "mission")
    res = sensitivity_study(around, base_samples=args.base_samples, seed=args.seed, factors=factors,
                            scenario=scenario, out_dir=out_dir, resume=args.resume, workers=args.workers,
                            progress=progress)
    if _finished(args, bar, res, "sensitivity_figure"):
        return common.EXIT_OK
    print(f"ocnet study sensitivity around {args.around}: {res['missions']} missions (N = {args.base_samples}), "
          f"seed {args.seed}; capture rate over the design {100 * res['capture_rate']:.0f} %")
    for output, ix in res["indices"].items():
        print(f"  {output}: total (first-order) index, ± 95 % half-width")
        for name in ix.get("ranking", [])[:6]:
            print(f"    {name:18} {ix['ST'][name]:6.3f} ± {ix['ST_conf'][name]:.3f}  "
                  f"({ix['S1'][name]:6.3f} ± {ix['S1_conf'][name]:.3f})")
    print(f"  run directory {res['run_dir']}")
    return common.EXIT_OK
