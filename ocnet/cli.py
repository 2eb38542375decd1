"""The ``ocnet`` command line.

Start-up stays light: this module imports only the standard library at the top; each command imports
what it needs when it runs (``simulate`` never loads torch, Stable-Baselines3 or CasADi).

Exit codes: 0 the command ran (a simulated miss is still a result: see ``success`` in its output),
2 bad input (an out-of-range or non-finite value, a broken scenario file, an unknown flag), with a
one-line message naming the field and the allowed range.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Sequence

EXIT_BAD_INPUT = 2


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error message and exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"{self.prog}: error: {message} (see '{self.prog} --help')\n")
        raise SystemExit(EXIT_BAD_INPUT)


def _float(text: str) -> float:
    """Parse a float, keeping 'nan'/'inf' so that validation can refuse them by field name."""
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="ocnet",
        description="Tether-net capture of space debris: simulate a thruster-steered net mission.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="Run 'ocnet COMMAND --help' for a command's flags.",
    )
    parser.add_argument("--version", action="store_true", help="print ocnet's version and exit")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    sim = sub.add_parser(
        "simulate",
        help="fly one mission on the full model and report its outcome",
        description=(
            "Fly one capture mission (ejection, deployment, thruster-steered approach, contact, closing and "
            "20 s of capture) on the full lumped-mass model and report the outcome. Without action flags it "
            "flies ocnet's known-good capture of the default scenario; any action flag left out is taken from "
            "that known-good action."
        ),
    )
    _add_action_flags(sim)
    _add_scenario_flags(sim)
    sim.add_argument("--reuse-deployment", action="store_true",
                     help="start from a cached state at ignition for this (scenario, m0) if one exists, else fly "
                          "the deployment and cache it (in $OCNET_CACHE_DIR or ~/.cache/ocnet); the JSON's "
                          "deployment_cached says which")
    out = sim.add_argument_group("output")
    out.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    out.add_argument("--out", type=Path, metavar="DIR",
                     help="run directory for outcome.json, scenario.toml, manifest.json (config, seed, versions, "
                          "git commit) and figures; default runs/simulate-<UTC time> when --plot/--animate is given")
    out.add_argument("--plot", action="store_true",
                     help="write the paper-style figures: net and target at t = 15, 17, 20, 28 s, CQI over time, MU tracks")
    out.add_argument("--animate", action="store_true", help="write mission.gif, an animation of the mission")
    out.add_argument("--record-interval", type=_float, metavar="S",
                     help="sampling interval of the recorded trajectory in s (default: the scenario's, 0.1 s)")
    out.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    sim.set_defaults(func=cmd_simulate)

    ev = sub.add_parser(
        "evaluate",
        help="robustness test: a policy (or one fixed action) against many targets with Z noise",
        description=(
            "The paper's robustness test on --samples targets whose Z position gets U(-5, +5) m noise drawn "
            "from --seed. Without action flags it compares, on the same held-out targets, a PPO policy (--policy, "
            "default the one shipped with ocnet), the fixed Case 1 optimum and the per-scenario IPOPT expert: "
            "success rate, fuel and the policy's inference time. With action flags (--psi/--theta/--m0/--thrust) "
            "it flies that one fixed action instead. Each finished mission is appended to DIR/evaluations.jsonl "
            "at once; a killed campaign continues with --resume. Writes result.json or summary.json and the "
            "distribution figures."
        ),
    )
    ev.add_argument("--policy", type=Path, metavar="PATH",
                    help="a trained policy (policy.zip from ocnet train); default: the shipped "
                         "ocnet/problems/policies/ppo_case1.zip")
    _add_action_flags(ev)
    _add_scenario_flags(ev, z_offset=False)
    ev.add_argument("--samples", type=int, default=50, metavar="N", help="number of noisy scenarios (default 50)")
    ev.add_argument("--seed", type=int, default=0, metavar="S", help="seed of the Z-offset draws (default 0)")
    ev.add_argument("--z-range", type=_float, nargs=2, default=(-5.0, 5.0), metavar=("MIN", "MAX"),
                    help="range of the uniform Z offset in m (default -5 5)")
    _add_run_flags(ev, "runs/evaluate-<UTC time>", "the campaign")
    ev.add_argument("--scheduler", metavar="ADDR", help="run on this Dask distributed scheduler, e.g. tcp://host:8786")
    ev.add_argument("--no-plot", action="store_true", help="skip the figures")
    ev.set_defaults(func=cmd_evaluate)

    tr = sub.add_parser(
        "train",
        help="distil a PPO policy from the IPOPT expert and fine-tune it on the full model",
        description=(
            "Train the paper's policy (PPO, MLP 2 x 64) for Case 1 (the four psi angles and theta) against targets "
            "with Z noise U(-5, +5) m: the reduced-order IPOPT expert solves --expert-samples targets (each flown "
            "on the full model), PPO's actor mean is pretrained on its captures and its critic on its rewards, "
            "then PPO fine-tunes on the full model with one environment per core until --budget full-model "
            "episodes (expert flights included) are spent. --from-scratch trains the same PPO with no expert, "
            "the baseline. Every episode is appended to DIR/episodes.jsonl; the model is checkpointed after each "
            "PPO update and --resume continues a killed run. Writes DIR/policy.zip, result.json and rewards.png."
        ),
    )
    tr.add_argument("--budget", type=int, default=3000, metavar="EPISODES",
                    help="full-model episodes in all, expert flights included (default 3000; the paper: 11712)")
    tr.add_argument("--from-scratch", action="store_true", help="no expert: plain PPO, the baseline")
    tr.add_argument("--expert-samples", type=int, default=128, metavar="N",
                    help="targets the IPOPT expert solves (default 128)")
    tr.add_argument("--lr-schedule", choices=("constant", "paper"), default="constant",
                    help="constant (--learning-rate) or paper (1e-4, then 1e-3, then 5e-4, over the paper's "
                         "1600/8000/2112 episode fractions)")
    tr.add_argument("--learning-rate", type=_float, default=1e-4, metavar="LR", help="PPO's learning rate (default 1e-4)")
    tr.add_argument("--n-steps", type=int, default=32, metavar="N",
                    help="episodes per environment per PPO update (default 32; with 2 cores: 64 per update)")
    tr.add_argument("--seed", type=int, default=0, metavar="S", help="seed of the training targets and PPO (default 0)")
    _add_run_flags(tr, "runs/train-<UTC time>", "the training")
    tr.set_defaults(func=cmd_train)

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
            "Cases: 1 thrust angles; 2 + initial MU mass; 3 + thrust."
        ),
    )
    so.add_argument("--case", type=int, required=True, metavar="N", help="case study: 1, 2 or 3")
    so.add_argument("--method", choices=("pipeline", "ipopt", "bo"), default="pipeline",
                    help="pipeline: IPOPT -> warm-started BO -> verification (default); ipopt: the reduced-order "
                         "IPOPT answer and its full-model outcome; bo: Bayesian optimisation alone")
    so.add_argument("--budget", type=int, metavar="N",
                    help="BO evaluations after the initial design (default 100 for pipeline, 500 for bo, the paper's)")
    so.add_argument("--init-points", type=int, metavar="N",
                    help="size of the BO initial design, seed points included (default 20 for pipeline, 80 for bo)")
    so.add_argument("--seed-points", type=int, default=10, metavar="N",
                    help="pipeline: initial-design points around IPOPT's answer, the answer included (default 10)")
    so.add_argument("--bounds", choices=("paper", "default"), default="default",
                    help="bounds preset: paper (the paper's, read literally in ocnet's frame; no captures found "
                         "in it) or default (ocnet's, containing captures); see ocnet/problems/cases.py")
    so.add_argument("--seed", type=int, default=0, metavar="S",
                    help="seed of the initial design, the seed cloud and the candidates (default 0)")
    _add_scenario_flags(so)
    _add_run_flags(so, "runs/solve-case<N>-<UTC time>", "the optimisation")
    so.set_defaults(func=cmd_solve)
    return parser


def _add_run_flags(p: argparse.ArgumentParser, default_out: str, what: str) -> None:
    """Flags of a long, resumable run: where it writes, resuming it, parallelism and output."""
    p.add_argument("--out", type=Path, metavar="DIR", help=f"run directory (default {default_out})")
    p.add_argument("--resume", action="store_true",
                   help=f"continue {what} in --out: finished missions are neither repeated nor lost")
    p.add_argument("--workers", type=int, metavar="N", help="missions flown at once (default: all cores)")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")


def _add_action_flags(p: argparse.ArgumentParser) -> None:
    act = p.add_argument_group("actions (degrees, kg, N); any flag left out comes from the known-good capture")
    act.add_argument("--psi", nargs=4, type=_float, metavar=("P1", "P2", "P3", "P4"),
                     help="in-plane thrust angle of MU 1..4, degrees from +X in the X-Y plane "
                          "(MU 1 at the (+X,+Y) corner, then counter-clockwise seen from +Z); allowed [-360, 360]")
    act.add_argument("--theta", type=_float, metavar="T",
                     help="thrust angle from the deployment axis -Z, shared by all MUs, degrees; allowed [0, 180]")
    act.add_argument("--m0", type=_float, metavar="KG",
                     help="initial (wet) mass of each MU in kg; must exceed the dry mass (default 2.5)")
    act.add_argument("--thrust", type=_float, metavar="N", help="thrust magnitude per MU in N; allowed (0, 1000] (default 8.9)")


def _add_scenario_flags(p: argparse.ArgumentParser, z_offset: bool = True) -> None:
    scn = p.add_argument_group("scenario")
    scn.add_argument("--scenario", type=Path, metavar="FILE",
                     help="a complete scenario TOML file (default: the built-in problems/scenarios/default.toml)")
    if z_offset:
        scn.add_argument("--z-offset", type=_float, metavar="M",
                         help="target Z deviation from its nominal position in m (the noise of the learning task, "
                              "-5 ... +5 m there); overrides the scenario's target.z_offset_m")
    scn.add_argument("--integrator", choices=("fast", "reference"),
                     help="fast: XPBD at mission.fast_time_step_s (1 ms); reference: explicit Kelvin-Voigt at "
                          "mission.reference_time_step_s (1e-4 s), the ground truth; default: the scenario's (fast)")


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.version:
        from . import __version__

        print(__version__)
        return 0
    if args.command is None:
        parser.print_help()
        return 0
    from .errors import OcnetInputError

    try:
        return int(args.func(args) or 0)
    except OcnetInputError as exc:
        sys.stderr.write(f"ocnet {args.command}: error: {exc}\n")
        return EXIT_BAD_INPUT


def _resolve_inputs(args: argparse.Namespace):
    """Scenario and Actions from the flags; every check happens here, before anything is written."""
    from .actions import Actions
    from .problems import default_scenario, known_good_actions
    from .scenario import Scenario

    scenario = Scenario.load(args.scenario) if args.scenario else default_scenario()
    if getattr(args, "z_offset", None) is not None:
        scenario = scenario.with_changes(target={"z_offset_m": args.z_offset})
    if args.integrator is not None:
        scenario = scenario.with_changes(mission={"integrator": args.integrator})
    base = known_good_actions()
    actions = Actions(
        psi_deg=tuple(args.psi) if args.psi is not None else base.psi_deg,
        theta_deg=args.theta if args.theta is not None else base.theta_deg,
        m0_kg=args.m0 if args.m0 is not None else base.m0_kg,
        thrust_n=args.thrust if args.thrust is not None else base.thrust_n,
    )
    actions.check_for(scenario.mu.dry_mass_kg)
    if getattr(args, "record_interval", None) is not None:
        from .errors import check_range

        check_range("--record-interval", args.record_interval, scenario.time_step_s, 100.0, unit="s")
    return scenario, actions


def cmd_simulate(args: argparse.Namespace) -> int:
    scenario, actions = _resolve_inputs(args)
    from .sim.mission import ensure_compiled, simulate

    wants_files = args.plot or args.animate
    out_dir = args.out
    if out_dir is None and wants_files:
        from datetime import datetime, timezone

        out_dir = Path("runs") / ("simulate-" + datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ"))
    compile_s = ensure_compiled()
    progress = None
    bar = None
    if not args.no_progress and not args.json and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=100, unit="%", desc="simulating", file=sys.stderr, leave=False)

        def progress(t: float, t_max: float) -> None:
            bar.n = round(100 * t / t_max, 1)
            bar.refresh()

    cache = None
    if args.reuse_deployment:
        from .sim.cache import DeploymentCache, default_cache_dir

        cache = DeploymentCache(default_cache_dir())
    outcome = simulate(scenario, actions, record=wants_files, record_interval_s=args.record_interval,
                       progress=progress, deployment_cache=cache)
    if bar is not None:
        bar.close()
    result = {**outcome.to_dict(), "compile_time_s": compile_s, "actions": actions.to_dict(),
              "z_offset_m": scenario.target.z_offset_m}
    if out_dir is not None:
        _write_run(Path(out_dir), args, scenario, actions, outcome, result)
        result["run_dir"] = str(out_dir)
    if args.json:
        print(json.dumps(result))
    else:
        _print_table(outcome, actions, out_dir)
    return 0


def cmd_evaluate(args: argparse.Namespace) -> int:
    from .errors import OcnetInputError, check_range

    fixed = any(getattr(args, f) is not None for f in ("psi", "theta", "m0", "thrust"))
    if args.policy is not None and fixed:
        raise OcnetInputError("--policy", "evaluates a policy; leave out the action flags (they fly one fixed action)")
    if not fixed:
        return _evaluate_policy(args)
    scenario, actions = _resolve_inputs(args)

    if not 1 <= args.samples <= 100_000:
        raise OcnetInputError("--samples", f"{args.samples} is out of range; allowed [1, 100000]")
    if args.workers is not None and not 1 <= args.workers <= 1024:
        raise OcnetInputError("--workers", f"{args.workers} is out of range; allowed [1, 1024]")
    z_lo = check_range("--z-range MIN", args.z_range[0], -1e3, 1e3, unit="m")
    z_hi = check_range("--z-range MAX", args.z_range[1], z_lo, 1e3, unit="m")
    out_dir = _default_out("evaluate-", args)
    from .campaign import robustness_campaign

    bar, progress = _bar(args, args.samples, "evaluating", "mission")
    res = robustness_campaign(actions, samples=args.samples, seed=args.seed, scenario=scenario,
                              z_range_m=(z_lo, z_hi), out_dir=out_dir, resume=args.resume, workers=args.workers,
                              scheduler=args.scheduler, progress=progress, plot=not args.no_plot)
    if bar is not None:
        bar.close()
    summary = {**res.summary, "run_dir": str(out_dir)}
    if args.json:
        print(json.dumps(summary))
    else:
        s = res.summary
        print(f"ocnet evaluate: {s['samples']} scenarios, Z offset U({z_lo:g}, {z_hi:g}) m, seed {args.seed}")
        print(f"  captures            {s['successes']} / {s['samples']}  ({100 * s['success_rate']:.0f} %)")
        fuel = s["mean_fuel_per_mu_kg"]
        print(f"  mean fuel per MU    {fuel:.4f} kg" if fuel is not None else "  mean fuel per MU    -")
        print(f"  diverged / errors   {s['diverged']} / {s['errors']}")
        print(f"  campaign wall time  {s['campaign_wall_time_s']:.1f} s ({s['resumed_from']} from an earlier run)")
        print(f"  run directory       {out_dir}")
    return 0


def _default_out(prefix: str, args) -> Path:
    from .errors import OcnetInputError

    if args.out is not None:
        return args.out
    if args.resume:
        raise OcnetInputError("--resume", "needs --out DIR, the run to continue")
    from datetime import datetime, timezone

    return Path("runs") / (prefix + datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ"))


def _bar(args, total: int, desc: str, unit: str):
    """A tqdm bar on stderr (None when quiet, --json or not a terminal) and its progress callback."""
    if args.no_progress or args.json or not sys.stderr.isatty():
        return None, None
    from tqdm import tqdm

    bar = tqdm(total=total, unit=unit, desc=desc, file=sys.stderr)

    def progress(done: int, total: int) -> None:
        bar.total = total
        bar.n = done
        bar.refresh()

    return bar, progress


def _evaluate_policy(args: argparse.Namespace) -> int:
    from .errors import OcnetInputError
    from .problems import SHIPPED_POLICY_PATH

    if not 1 <= args.samples <= 100_000:
        raise OcnetInputError("--samples", f"{args.samples} is out of range; allowed [1, 100000]")
    if tuple(args.z_range) != (-5.0, 5.0) or args.scenario or args.integrator or args.scheduler:
        raise OcnetInputError("--policy", "the policy study runs on the default scenario with Z noise U(-5, 5) m; "
                                          "--z-range/--scenario/--integrator/--scheduler apply to fixed actions")
    path = args.policy or SHIPPED_POLICY_PATH
    if not Path(path).is_file():
        raise OcnetInputError("--policy", f"{path} is not a file (a policy.zip written by ocnet train)")
    out_dir = _default_out("evaluate-policy-", args)
    from .solvers.rl.evaluate import compare

    bar, progress = _bar(args, 3 * args.samples, "evaluating", "mission")
    res = compare(path, out_dir, samples=args.samples, seed=args.seed, workers=args.workers, resume=args.resume,
                  progress=progress)
    if bar is not None:
        bar.close()
    if not args.no_plot:
        from .viz.learning import distribution_figures

        distribution_figures(res, out_dir)
    res["run_dir"] = str(out_dir)
    if args.json:
        print(json.dumps(res))
        return 0
    print(f"ocnet evaluate: {args.samples} held-out targets, Z position U(-55, -45) m, seed {args.seed}; policy {path}")
    print(f"  {'':22} {'captures':>10} {'success':>8} {'mean fuel':>11} {'mean reward':>12}")
    for key, label in (("policy", "PPO policy"), ("fixed_optimum", "fixed Case 1 optimum"), ("expert", "IPOPT expert")):
        r = res[key]
        fuel = f"{r['mean_fuel_per_mu_kg']:.4f} kg" if r["mean_fuel_per_mu_kg"] is not None else "-"
        print(f"  {label:22} {r['captures']:>5} / {r['samples']:<3} {100 * r['success_rate']:>6.0f} % {fuel:>11} "
              f"{r['mean_reward']:>12.2f}")
    print(f"  policy inference     {res['policy']['inference_ms']:.3f} ms per decision (paper: 41 ms)")
    print(f"  run directory        {out_dir}")
    return 0


def cmd_train(args: argparse.Namespace) -> int:
    from .solvers.rl.distil import TrainOptions, train

    opts = TrainOptions(budget=args.budget, from_scratch=args.from_scratch, expert_samples=args.expert_samples,
                        seed=args.seed, n_envs=args.workers, lr_schedule=args.lr_schedule,
                        learning_rate=args.learning_rate, n_steps=args.n_steps)
    opts.check()
    out_dir = _default_out("train-", args)
    bar, progress = _bar(args, args.budget, "training", "episode")
    res = train(out_dir, opts, resume=args.resume, progress=progress)
    if bar is not None:
        bar.close()
    from .runs import read_jsonl
    from .viz.learning import reward_curves

    reward_curves({res["mode"]: read_jsonl(Path(out_dir) / "episodes.jsonl")}, Path(out_dir) / "rewards.png")
    res["run_dir"] = str(out_dir)
    if args.json:
        print(json.dumps(res))
        return 0
    print(f"ocnet train: {res['mode']} PPO, {res['full_model_episodes']} full-model episodes ({res['expert_flights']} expert "
          f"flights) in {res['wall_time_s'] / 60:.1f} min (paper: 11712 episodes, 511 h)")
    if res["pretrain"]:
        print(f"  behaviour cloning: {res['pretrain']['cloned_samples']} expert captures, actor MSE "
              f"{res['pretrain']['actor_mse']:.4f}")
    print(f"  last 256 episodes: {100 * res['success_rate_last_256']:.0f} % captures, mean reward "
          f"{res['mean_reward_last_256']:.2f}")
    print(f"  policy {res['policy']}; evaluate it with: ocnet evaluate --policy {res['policy']}")
    return 0


def cmd_solve(args: argparse.Namespace) -> int:
    from .problems import default_scenario
    from .problems.cases import PAPER_OPTIMUM_KG, case_study
    from .scenario import Scenario

    scenario = Scenario.load(args.scenario) if args.scenario else default_scenario()
    changes = {}
    if args.z_offset is not None:
        changes["target"] = {"z_offset_m": args.z_offset}
    if args.integrator is not None:
        changes["mission"] = {"integrator": args.integrator}
    case = case_study(args.case, args.bounds, scenario.with_changes(**changes) if changes else scenario)
    from .solvers.bo import BayesianOptimisation, BOOptions
    from .solvers.pipeline import PipelineOptions

    plain = args.method == "bo"
    opts = BOOptions(budget=args.budget if args.budget is not None else (500 if plain else 100),
                     init_points=args.init_points if args.init_points is not None else (80 if plain else 20),
                     seed=args.seed, workers=args.workers)
    opts.check()
    popts = PipelineOptions(bo=opts, seed_points=args.seed_points)
    if args.method == "pipeline":
        popts.check()
    out_dir = _default_out(f"solve-case{args.case}-", args)
    say = (lambda *a: None) if args.json else print
    if args.method == "ipopt":
        return _solve_ipopt(case, popts, out_dir, args, say)

    bar = None
    progress = None
    if not args.no_progress and not args.json and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=opts.init_points + opts.budget, unit="mission", desc=f"case {args.case}", file=sys.stderr)

        def progress(done: int, total: int, best: float | None) -> None:
            bar.n = done
            bar.set_postfix_str("best feasible " + (f"{best:.4f} kg" if best is not None else "-"), refresh=True)

    if plain:
        result = BayesianOptimisation(case, opts).run(out_dir, resume=args.resume, progress=progress)
        out, bo = result.to_dict(), result
    else:
        from .solvers.pipeline import Pipeline

        def on_ipopt(ip) -> None:
            say(f"ocnet solve: {case.title}, pipeline (IPOPT on the reduced model -> BO on the full model)")
            _print_ipopt(ip, say)

        pres = Pipeline(case, popts).run(out_dir, resume=args.resume, progress=progress, on_ipopt=on_ipopt)
        out, bo = pres.to_dict(), pres.bo
    if bar is not None:
        bar.close()
    if args.json:
        print(json.dumps(out))
        return 0
    if not plain:
        full = out["ipopt"]["full_model"]
        if full is not None:
            say(f"  IPOPT's answer on the full model: success {full['success']}, CQI {full['cqi_settled']:.3f}, "
                f"N_L {full['locked_pairs']}, fuel {full['fuel_per_mu_kg']:.5f} kg")
            _print_gap(out["ipopt"]["gap"], say)
        say(f"  warm-started BO: {'yes' if out['warm_started'] else 'no (IPOPT failed: cold start)'}")
    say(f"ocnet solve: {case.title}, bounds '{args.bounds}', {bo.evaluations} full-model evaluations "
        f"({bo.feasible_evaluations} feasible, first at evaluation {bo.first_feasible_evaluation}) "
        f"in {out['wall_time_s']:.0f} s")
    if bo.best_actions is None:
        say("  no feasible point found: no capture within these bounds and budget")
    else:
        say("  final optimum: " + _actions_text(bo.best_actions))
        say(f"  fuel per MU {bo.best_fuel_per_mu_kg:.5f} kg (paper: {PAPER_OPTIMUM_KG[case.number]} kg)")
        v = bo.verified
        say(f"  verified on the full model: success {v.success}, CQI {v.cqi_settled:.3f}, N_L {v.locked_pairs}, "
            f"m_f {v.final_mu_mass_kg:.4f} kg")
    say(f"  surrogate time per point: median {bo.surrogate_time_s['median_per_point']:.3f} s")
    say(f"  run directory {out_dir}")
    return 0


def _actions_text(a) -> str:
    return (f"psi = ({', '.join(f'{p:.1f}' for p in a.psi_deg)}) deg, theta = {a.theta_deg:.1f} deg, "
            f"m0 = {a.m0_kg:.3f} kg, F = {a.thrust_n:.2f} N")


def _print_ipopt(ip, say) -> None:
    if not ip.success:
        say(f"  IPOPT failed on the reduced model: {ip.status} (after {ip.iterations} iterations)")
        return
    say(f"  IPOPT: {ip.status} in {ip.iterations} iterations, {ip.solve_time_s:.2f} s (model built in "
        f"{ip.build_time_s:.2f} s)")
    say("  IPOPT's answer: " + _actions_text(ip.actions))
    say(f"  predicted: fuel {ip.fuel_per_mu_kg:.5f} kg per MU, burn {ip.burn_time_s:.3f} s")


def _print_gap(gap, say) -> None:
    if gap is None:
        return
    say(f"  reduced vs full: burn time {gap['burn_time_s']['difference']:+.4f} s, fuel "
        f"{100 * gap['fuel_per_mu_kg']['relative']:+.3f} %, centre-of-mass miss at closing "
        f"{gap.get('com_miss_at_closing_m', float('nan')):.3f} m, MU positions "
        f"{gap.get('mu_position_error_at_closing_m', {}).get('mean', float('nan')):.2f} m (mean)")


def _solve_ipopt(case, popts, out_dir: Path, args, say) -> int:
    from .runs import RunDir, write_json
    from .solvers.pipeline import Pipeline, fly_ipopt, reduced_full_gap

    run = RunDir(out_dir)
    if run.file("result.json").exists() and not args.resume:
        from .errors import OcnetInputError

        raise OcnetInputError("--out", f"{run.path} already holds a run; choose another folder")
    run.write_manifest("solve --method ipopt", Pipeline(case, popts).config(), None)
    case.scenario.save(run.file("scenario.toml"))
    say(f"ocnet solve: {case.title}, IPOPT on the reduced-order model")
    ip = Pipeline(case, popts).solve_reduced()
    write_json(run.file("ipopt.json"), ip.to_dict())
    _print_ipopt(ip, say)
    d = ip.to_dict()
    out = {"case": case.number, "method": "ipopt", "actions": d["actions"], "fuel_per_mu_kg": None,
           "verified": None, "ipopt": d, "run_dir": str(run.path)}
    if ip.success:
        outcome = fly_ipopt(case, ip)
        d["full_model"] = outcome.to_dict()
        d["gap"] = reduced_full_gap(ip, d["full_model"], case.scenario.target.centre_m)
        out.update(fuel_per_mu_kg=outcome.fuel_per_mu_kg, verified=d["full_model"])
        say(f"  on the full model: success {outcome.success}, CQI {outcome.cqi_settled:.3f}, N_L "
            f"{outcome.locked_pairs}, fuel {outcome.fuel_per_mu_kg:.5f} kg"
            + ("" if outcome.success else f" ({outcome.failure})"))
        _print_gap(d["gap"], say)
    write_json(run.file("result.json"), out)
    say(f"  run directory {run.path}")
    if args.json:
        print(json.dumps(out))
    return 0 if ip.success else 1


def _write_run(out_dir: Path, args, scenario, actions, outcome, result) -> None:
    from .runs import RunDir, write_json

    run = RunDir(out_dir)
    scenario.save(run.file("scenario.toml"))
    config = {"scenario_file": str(args.scenario) if args.scenario else "builtin:default.toml",
              "scenario": scenario.to_dict(), "actions": actions.to_dict()}
    # The mission is deterministic (no random draw), so there is no seed to record.
    run.write_manifest("simulate", config, seed=None)
    write_json(run.file("outcome.json"), result)
    tr = outcome.trajectory
    if tr is None:
        return
    tr.save_npz(str(run.file("trajectory.npz")))
    from .viz import figures

    if args.plot:
        figures.snapshots(tr, scenario, run.file("snapshots.png"))
        figures.cqi_history(tr, run.file("cqi.png"), scenario.capture_quality.max_settled_cqi)
        figures.mu_tracks(tr, scenario, run.file("mu_tracks.png"))
    if args.animate:
        figures.animate(tr, scenario, run.file("mission.gif"), every=max(1, int(round(0.5 / tr.interval_s))))


def _print_table(outcome, actions, out_dir) -> None:
    psi = ", ".join(f"{p:g}" for p in actions.psi_deg)
    print(f"ocnet simulate: psi = ({psi}) deg, theta = {actions.theta_deg:g} deg, "
          f"m0 = {actions.m0_kg:g} kg, F = {actions.thrust_n:g} N")
    rows = outcome.summary_rows()
    width = max(len(k) for k, _ in rows)
    for k, v in rows:
        print(f"  {k:<{width}}  {v}")
    if out_dir is not None:
        print(f"  {'run directory':<{width}}  {out_dir}")


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
