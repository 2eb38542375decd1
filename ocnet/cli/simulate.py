"""``ocnet simulate``: fly one mission on the full model and report its outcome."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from . import common

COMMAND = "simulate"


def add_parser(sub) -> None:
    sim = sub.add_parser(
        "simulate",
        help="fly one mission on the full model and report its outcome",
        description=(
            "Fly one capture mission (ejection, deployment, thruster-steered approach, contact, closing and "
            "20 s of capture) on the full lumped-mass model and report the outcome. Without action flags it "
            "flies ocnet's known-good capture of the default scenario; any action flag left out is taken from "
            "that known-good action. With --controller pid|lqr|mpc a closed-loop controller steers the burn through "
            "the control hook at 10 Hz, following the shipped guidance nominal plan (or the action flags), and "
            "sees the target and the MUs through --sensing."
        ),
    )
    common.add_action_flags(sim)
    common.add_scenario_flags(sim)
    common.add_control_flags(sim, many=False)
    sim.add_argument("--seed", type=common.seed, default=0, metavar="S",
                     help="seed of the sensing noise, >= 0 (default 0); the mission is otherwise deterministic")
    sim.add_argument("--reuse-deployment", action="store_true",
                     help="start from a cached state at ignition for this (scenario, m0) if one exists, else fly "
                          "the deployment and cache it (in $OCNET_CACHE_DIR or ~/.cache/ocnet); the JSON's "
                          "deployment_cached says which")
    out = sim.add_argument_group("output")
    out.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    out.add_argument("--out", type=Path, metavar="DIR",
                     help="a new (or empty) run directory for outcome.json, scenario.toml, manifest.json (settings, "
                          "versions, git commit), trajectory.npz and figures; default runs/simulate-<UTC time> when "
                          "--plot/--animate is given")
    out.add_argument("--plot", action="store_true",
                     help="write the paper-style figures: net and target at t = 15, 17, 20, 28 s, CQI over time, MU tracks")
    out.add_argument("--animate", action="store_true", help="write mission.gif, an animation of the mission")
    out.add_argument("--vtk", type=Path, metavar="DIR",
                     help="write the recorded mission as a ParaView time series into DIR (new or empty): "
                          "mission.pvd and one .vtu per recorded instant — net nodes and threads (with their "
                          "strain and tension), MUs, chaser, tether and the target's cylinder in its pose")
    out.add_argument("--record-interval", type=common.number, metavar="S",
                     help="sampling interval of the recorded trajectory in s (default: the scenario's, 0.1 s)")
    out.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    sim.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ocnet.errors import check_range

    scenario = common.resolve_scenario(args)
    closed = args.controller not in (None, "open-loop")
    for flag, value in common.control_flags(args):
        if value is not None and not closed:
            from ocnet.errors import OcnetInputError

            raise OcnetInputError(flag, "applies to a closed-loop controller (--controller pid|lqr|mpc|policy:PATH); open loop "
                                        "measures nothing and is called only at its switches")
    plan_given = getattr(args, "plan", None) is not None
    actions = common.resolve_nominal(args, scenario) if closed or plan_given else common.resolve_actions(args, scenario)
    sensing = common.resolve_sensing(args, scenario) if closed else None
    if closed:
        common.check_controller_names([args.controller])
        common.check_control_rate(args, scenario, [args.controller])
    if args.record_interval is not None:
        check_range("--record-interval", args.record_interval, scenario.time_step_s, 100.0, unit="s")
    if args.vtk is not None:
        from ocnet.runs import check_output_folder

        check_output_folder(args.vtk, "--vtk")
    wants_files = args.plot or args.animate
    out_dir = args.out if args.out is not None else (common.default_out("simulate-", args) if wants_files else None)
    run_dir = None
    if out_dir is not None:
        from ocnet.runs import RunDir

        settings = {"scenario_file": str(args.scenario) if args.scenario else "builtin:default.toml",
                    "scenario": scenario.to_dict(), "actions": actions.to_dict(),
                    "controller": args.controller or "open-loop", "sensing": args.sensing}
        # an open-loop mission is deterministic; a closed-loop one draws its sensing noise from --seed
        run_dir = RunDir.open(out_dir, COMMAND, settings, scenario=scenario, resumable=False,
                              seed=args.seed if closed else None)

    from ocnet.sim.mission import ensure_compiled, simulate

    compile_s = ensure_compiled()
    bar = progress = None
    if not args.no_progress and not args.json and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=100, unit="%", desc="simulating", file=sys.stderr, leave=False)

        def progress(t: float, t_max: float) -> None:
            bar.n = round(100 * t / t_max, 1)
            bar.refresh()

    cache = None
    if args.reuse_deployment:
        from ocnet.sim.cache import DeploymentCache, default_cache_dir

        cache = DeploymentCache(default_cache_dir())
    controller = sensor = None
    if closed:
        from ocnet.sensing import NoisySensor, PerfectSensor
        from ocnet.solvers.control import design_controller

        controller = design_controller(args.controller, scenario, actions,
                                       common.controller_options(args, [args.controller]).get(args.controller),
                                       cache=cache)

        sensor = PerfectSensor() if sensing is None else NoisySensor(sensing, seed=[args.seed, 0, 0])
    outcome = simulate(scenario, actions, controller=controller, sensor=sensor,
                       record=run_dir is not None or args.vtk is not None,
                       record_interval_s=args.record_interval, progress=progress, deployment_cache=cache)
    if bar is not None:
        bar.close()
    result = {**outcome.to_dict(), "compile_time_s": compile_s, "actions": actions.to_dict(),
              "z_offset_m": scenario.target.z_offset_m, "sensing": args.sensing if closed else None}
    if run_dir is not None:
        result["run_dir"] = str(run_dir.path)
        run_dir.write_json("outcome.json", result)
        outcome.trajectory.save_npz(str(run_dir.file("trajectory.npz")))
        if wants_files:
            from ocnet.viz.figures import mission_figures

            mission_figures(outcome.trajectory, scenario, run_dir.path, plot=args.plot, animate=args.animate)
    if args.vtk is not None:
        from ocnet.runs import make_output_folder
        from ocnet.viz.paraview import write_paraview

        result["vtk"] = str(write_paraview(outcome.trajectory, scenario, make_output_folder(args.vtk, "--vtk"),
                                           m0_kg=actions.m0_kg))
    if args.json:
        print(json.dumps(result))

        return common.EXIT_OK
    from ocnet.actions import Actions

    if isinstance(actions, Actions):
        psi = ", ".join(f"{p:g}" for p in actions.psi_deg)
        print(f"ocnet simulate: psi = ({psi}) deg, theta = {actions.theta_deg:g} deg, "
              f"m0 = {actions.m0_kg:g} kg, F = {actions.thrust_n:g} N")
    else:
        print(f"ocnet simulate: {args.controller} guidance on the shipped nominal plan ({actions.n_intervals} "
              f"intervals), m0 = {actions.m0_kg:g} kg, F = {actions.thrust_n:g} N, sensing {args.sensing or 'default'}")
    rows = outcome.summary_rows(scenario)
    if run_dir is not None:
        rows.append(("run directory", str(run_dir.path)))
    if args.vtk is not None:
        rows.append(("ParaView series", result["vtk"]))

    width = max(len(k) for k, _ in rows)
    for k, v in rows:
        print(f"  {k:<{width}}  {v}")
    return common.EXIT_OK
