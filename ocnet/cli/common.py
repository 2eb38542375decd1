"""What every command shares: the parser that refuses in one line, number types, the flag groups,
turning flags into a scenario and actions, default run folders and progress bars.

Start-up stays light: only the standard library is imported here; each command imports what it
needs when it runs.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

EXIT_OK = 0
EXIT_UNVERIFIED = 1
EXIT_BAD_INPUT = 2


class Parser(argparse.ArgumentParser):
    """argparse with a one-line error message and exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"{self.prog}: error: {message} (see '{self.prog} --help')\n")
        raise SystemExit(EXIT_BAD_INPUT)


def number(text: str) -> float:
    """A float, keeping 'nan'/'inf' so that validation can refuse them by field name."""
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None


def _integer(text: str, lo: int, hi: int) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if not lo <= v <= hi:
        raise argparse.ArgumentTypeError(f"{v} is out of range; allowed [{lo}, {hi}]")
    return v


def seed(text: str) -> int:
    """A seed: an integer in [0, 2**32 - 1]."""
    return _integer(text, 0, 2**32 - 1)


def workers(text: str) -> int:
    """A number of worker processes: an integer in [1, 1024]."""
    return _integer(text, 1, 1024)


def add_run_flags(p: argparse.ArgumentParser, default_out: str, what: str) -> None:
    """Flags of a long, resumable run: where it writes, resuming it, parallelism and output."""
    p.add_argument("--out", type=Path, metavar="DIR",
                   help=f"run directory (default {default_out}); it must be new or empty unless --resume")
    p.add_argument("--resume", action="store_true",
                   help=f"continue {what} in --out, made by this command with the same settings: finished "
                        "missions are neither repeated nor lost")
    p.add_argument("--workers", type=workers, metavar="N", help="missions flown at once, 1 ... 1024 (default: all cores)")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")


def add_action_flags(p: argparse.ArgumentParser) -> None:
    act = p.add_argument_group("actions (degrees, kg, N); any flag left out comes from the known-good capture")
    act.add_argument("--psi", nargs=4, type=number, metavar=("P1", "P2", "P3", "P4"),
                     help="in-plane thrust angle of MU 1..4, degrees from +X in the X-Y plane "
                          "(MU 1 at the (+X,+Y) corner, then counter-clockwise seen from +Z); allowed [-360, 360]")
    act.add_argument("--theta", type=number, metavar="T",
                     help="thrust angle from the deployment axis -Z, shared by all MUs, degrees; allowed [0, 180]")
    act.add_argument("--m0", type=number, metavar="KG",
                     help="initial (wet) mass of each MU in kg; at least the dry mass, where the tanks are empty and any "
                          "burn fails the dry-mass rule (default 2.5)")
    act.add_argument("--thrust", type=number, metavar="N", help="thrust magnitude per MU in N; allowed (0, 1000] (default 8.9)")


def add_scenario_flags(p: argparse.ArgumentParser, z_offset: bool = True) -> None:
    scn = p.add_argument_group("scenario")
    scn.add_argument("--scenario", type=Path, metavar="FILE",
                     help="a complete scenario TOML file (default: the built-in problems/scenarios/default.toml)")
    if z_offset:
        scn.add_argument("--z-offset", type=number, metavar="M",
                         help="target Z deviation from its nominal position in m (the noise of the learning task, "
                              "-5 ... +5 m there); overrides the scenario's target.z_offset_m")
    scn.add_argument("--integrator", choices=("fast", "reference", "mujoco"),
                     help="fast: XPBD at mission.fast_time_step_s (1 ms); reference: explicit Kelvin-Voigt at "
                          "mission.reference_time_step_s (1e-4 s), the ground truth; mujoco: the same scenario in "
                          "MuJoCo at mission.mujoco_time_step_s (1 ms; the optional extra, pip install -e "
                          "\".[mujoco]\"; about 40 s a mission), an independent check; default: the scenario's (fast)")
    scn.add_argument("--winch", choices=("lock", "brake"),
                     help="the winch once the closing starts: lock (the paper's: the line's length held) or brake "
                          "(the drum pays out above --brake-tension); default: the scenario's [winch] (lock)")
    scn.add_argument("--brake-tension", type=number, metavar="N",
                     help="with a braked winch: the line tension in N above which the drum pays out, 0 ... 10000 "
                          "(0: a free spool); default: the scenario's winch.brake_tension_n")


CONTROLLER_NAMES = ("open-loop", "pid", "lqr", "mpc")  # ocnet.solvers.control.CONTROLLERS, kept import-free here
POLICY_PREFIX = "policy:"  # ocnet.solvers.control.POLICY_PREFIX
CLOSED_LOOP = ("pid", "lqr", "mpc")


def controller_name(text: str) -> str:
    """A ``--controller`` value: one of :data:`CONTROLLER_NAMES` or ``policy:PATH`` (PATH an existing
    file, checked with the rest of the input before anything is flown)."""
    if text in CONTROLLER_NAMES or (text.startswith(POLICY_PREFIX) and len(text) > len(POLICY_PREFIX)):
        return text
    raise argparse.ArgumentTypeError(f"{text!r} is not a controller; allowed {', '.join(CONTROLLER_NAMES)} or "
                                     "policy:PATH")


def is_closed_loop(name: str | None) -> bool:
    """Whether ``name`` measures and steers (pid, lqr, mpc, a feedback policy), unlike open loop."""
    return name is not None and (name in CLOSED_LOOP or name.startswith(POLICY_PREFIX))


def check_controller_names(names) -> None:
    """Every ``policy:PATH`` names a file (one line, exit 2, before anything is flown or written)."""
    from ocnet.solvers.control import check_name

    for n in names:
        check_name(n)


def add_control_flags(p: argparse.ArgumentParser, *, many: bool) -> None:
    """``--controller`` (one, or several to compare) and ``--sensing``."""
    ctl = p.add_argument_group("closed loop")
    if many:
        ctl.add_argument("--controller", nargs="+", type=controller_name, metavar="NAME",
                         help="fly the nominal plan under these controllers on the same targets: open-loop (the plan "
                              "as it is), pid (decentralised PID per MU), lqr (gain-scheduled LQR with a Kalman "
                              "filter, designed on the linearised reduced model), mpc (a shrinking-horizon QP to "
                              "the closing distance on the LQR's filter), policy:PATH (a feedback policy of "
                              "ocnet train --feedback on the LQR's filter, e.g. "
                              "policy:problems/policies/ppo_feedback.zip)")
    else:
        ctl.add_argument("--controller", type=controller_name, metavar="NAME",
                         help="who steers the burn: open-loop (default: the plan as it is), pid (decentralised PID "
                              "per MU), lqr (gain-scheduled LQR with a Kalman filter, designed on the linearised "
                              "reduced model), mpc (a shrinking-horizon QP to the closing distance on the LQR's "
                              "filter), policy:PATH (a feedback policy of ocnet train --feedback, e.g. "
                              "policy:problems/policies/ppo_feedback.zip); the closed-loop ones follow the shipped "
                              "guidance nominal plan unless action flags or --plan give another")
    add_plan_flag(ctl)
    ctl.add_argument("--control-rate", type=number, default=None, metavar="HZ",
                     help="calls per second of a closed-loop controller during the burn, at most the integrator's "
                          "rate (1000 Hz for the fast integrator; default 10)")
    add_closing_flags(ctl)
    ctl.add_argument("--sensing", metavar="none|default|FILE", default=None,
                     help="what a closed-loop controller measures: none (the truth), default (the scenario's [sensing] "
                          "section: seeded noise, 0.1 s latency, 10 Hz; see model §6) or a TOML file with a [sensing] "
                          "table (fields left out keep their defaults); default: default")


def add_closing_flags(ctl) -> None:
    """The closed-loop controllers' trigger and closing flags (``controller_options`` reads them)."""
    ctl.add_argument("--trigger", choices=("distance", "time_to_go"), default=None,
                     help="when a closed-loop controller starts the closing: distance (the paper's: the scenario's "
                          "closing distance) or time_to_go (lqr, mpc, policy: once the filtered range and range rate "
                          "put the closing distance at most --trigger-lead away); default: the controller's (distance)")
    ctl.add_argument("--trigger-lead", type=number, default=None, metavar="S",
                     help="time_to_go: seconds before the closing distance the closing starts, 0 ... 10 (default 0.2)")
    ctl.add_argument("--closing", choices=("off", "centroid", "wrap"), default=None,
                     help="what a closed-loop controller's MUs fly after the closing trigger: off (the paper's: "
                          "thrusters off), centroid (each pushed towards the four's centroid) or wrap (around the far "
                          "side of the target, then together behind it; ocnet.solvers.control.closing); default: "
                          "the controller's")
    ctl.add_argument("--closing-time", type=number, default=None, metavar="S",
                     help="seconds after the trigger the MUs fly --closing, 0 ... the capture phase; default: the "
                          "controller's")
    ctl.add_argument("--closing-throttle", type=number, default=None, metavar="X",
                     help="largest thrust of an MU through the closing as a fraction of F, 0 ... 1; default: the "
                          "controller's")


def add_plan_flag(p) -> None:
    """``--plan FILE``: the nominal plan of the closed loop, from a file."""
    p.add_argument("--plan", type=Path, metavar="FILE",
                   help="the nominal plan a closed-loop controller follows (and open loop flies): a TOML file with a "
                        "[plan] table (a ThrustPlan: durations_s, psi_deg, theta_deg, throttle, m0_kg, thrust_n), "
                        "e.g. the plan.toml that ocnet solve --case 4 writes; default: the shipped guidance nominal "
                        "plan, or the action flags")


def check_control_rate(args: argparse.Namespace, scenario, names) -> None:
    """``--control-rate`` checked before anything is flown or written: it needs a closed-loop controller
    among ``names`` (open loop is called only at its switches) and lies in (0, the integrator's rate]."""
    from ocnet.errors import OcnetInputError

    rate = getattr(args, "control_rate", None)
    if rate is None:
        return
    if not any(is_closed_loop(n) for n in names):
        raise OcnetInputError("--control-rate", "applies to a closed-loop controller (pid, lqr, mpc, policy:PATH); open loop "
                                                "measures nothing and is called only at its switches")
    from ocnet.solvers.control import check_control_rate as check_rate  # the design's own rule

    check_rate(rate, scenario)


CLOSING_FLAGS = (("--control-rate", "control_rate", "control_rate_hz"), ("--closing-time", "closing_time", "closing_assist_s"),
                 ("--closing-throttle", "closing_throttle", "assist_throttle"), ("--trigger", "trigger", "trigger"),
                 ("--trigger-lead", "trigger_lead", "trigger_lead_s"))


def control_flags(args: argparse.Namespace) -> list[tuple[str, object]]:
    """(flag, value) of every closed-loop flag: ``--sensing``, ``--control-rate``, the trigger and the
    closing flags (they apply only with a closed-loop controller)."""
    pairs = [("--sensing", "sensing"), *((f, a) for f, a, _ in CLOSING_FLAGS), ("--closing", "closing")]
    return [(flag, getattr(args, attr, None)) for flag, attr in pairs]


def controller_options(args: argparse.Namespace, names) -> dict:
    """Options per closed-loop controller from ``--control-rate`` and the ``--closing`` flags (empty:
    their defaults), checked by the options' own ranges."""
    given = {field: getattr(args, attr) for _, attr, field in CLOSING_FLAGS if getattr(args, attr, None) is not None}
    closing = getattr(args, "closing", None)
    if closing == "off":
        given["closing_assist_s"] = 0.0
    elif closing is not None:
        given["closing"] = closing
    if not given:
        return {}
    if not any(is_closed_loop(n) for n in names):
        flag = next(f for f, attr, _ in (*CLOSING_FLAGS, ("--closing", "closing", "")) if getattr(args, attr, None) is not None)
        from ocnet.errors import OcnetInputError

        raise OcnetInputError(flag, "applies to a closed-loop controller (pid, lqr, mpc, policy:PATH)")
    from ocnet.solvers.control.lqr import LQROptions
    from ocnet.solvers.control.mpc import MPCOptions
    from ocnet.solvers.control.pid import PIDOptions

    made = {"lqr": LQROptions, "pid": PIDOptions, "mpc": MPCOptions}
    out = {n: made[n](**given).check() for n in names if n in made}
    out.update({n: LQROptions(**given).check() for n in names if n.startswith(POLICY_PREFIX)})
    return out



def resolve_sensing(args: argparse.Namespace, scenario):
    """``SensingParams`` for ``--sensing`` (``None`` for none: the controller sees the truth)."""
    choice = "default" if args.sensing is None else args.sensing
    if not choice.strip():
        from ocnet.errors import OcnetInputError

        raise OcnetInputError("--sensing", f"{choice!r} is empty; give none, default or a TOML file")
    if choice == "none":
        return None
    if choice == "default":
        return scenario.sensing
    from ocnet.scenario import load_sensing

    return load_sensing(choice)


def resolve_nominal(args: argparse.Namespace, scenario):
    """The plan a closed-loop controller follows: ``--plan FILE`` if given (never beside the action
    flags), else the action flags if any, else the shipped guidance nominal plan."""
    plan_file = getattr(args, "plan", None)
    if plan_file is not None:
        if has_action_flags(args):
            from ocnet.errors import OcnetInputError

            raise OcnetInputError("--plan", "give a plan file or the action flags, not both")
        plan = load_plan(plan_file, "--plan")
    elif has_action_flags(args):
        return resolve_actions(args, scenario)
    else:
        from ocnet.problems import guidance_nominal_plan

        plan = guidance_nominal_plan()
    plan.check_for(scenario.mu.dry_mass_kg)
    return plan


def load_plan(path: Path, field: str):
    """The :class:`~ocnet.ThrustPlan` of a TOML file's ``[plan]`` table, read like any input file."""
    from ocnet.actions import ThrustPlan
    from ocnet.errors import OcnetInputError
    from ocnet.files import parse_toml, read_input_text

    data = parse_toml(read_input_text(path, field), field, str(path))
    if not isinstance(data.get("plan"), dict):
        raise OcnetInputError(field, f"{path} holds no [plan] table")
    return ThrustPlan.from_dict(data["plan"], source=str(path))


def has_action_flags(args: argparse.Namespace) -> bool:
    return any(getattr(args, f, None) is not None for f in ("psi", "theta", "m0", "thrust"))


def resolve_scenario(args: argparse.Namespace):
    """The scenario from ``--scenario``, ``--z-offset``, ``--integrator``, ``--winch`` and
    ``--brake-tension`` (validated)."""
    from ocnet.errors import OcnetInputError
    from ocnet.problems import default_scenario
    from ocnet.scenario import Scenario

    scenario = Scenario.load(args.scenario) if args.scenario else default_scenario()
    changes = {}
    if getattr(args, "z_offset", None) is not None:
        changes["target"] = {"z_offset_m": args.z_offset}
    if args.integrator is not None:
        changes["mission"] = {"integrator": args.integrator}
    winch = {k: v for k, v in (("mode", getattr(args, "winch", None)),
                               ("brake_tension_n", getattr(args, "brake_tension", None))) if v is not None}
    if "brake_tension_n" in winch and winch.get("mode", scenario.winch.mode) != "brake":
        raise OcnetInputError("--brake-tension", "applies to a braked winch: add --winch brake")
    if winch:
        changes["winch"] = winch
    return scenario.with_changes(**changes) if changes else scenario


def resolve_actions(args: argparse.Namespace, scenario):
    """Actions from the action flags, each missing one from the known-good capture (validated)."""
    from ocnet.actions import Actions
    from ocnet.problems import known_good_actions

    base = known_good_actions()
    actions = Actions(
        psi_deg=tuple(args.psi) if args.psi is not None else base.psi_deg,
        theta_deg=args.theta if args.theta is not None else base.theta_deg,
        m0_kg=args.m0 if args.m0 is not None else base.m0_kg,
        thrust_n=args.thrust if args.thrust is not None else base.thrust_n,
    )
    actions.check_for(scenario.mu.dry_mass_kg)
    return actions


def default_out(prefix: str, args: argparse.Namespace) -> Path:
    """``--out``, or ``runs/<prefix><UTC time>`` for a new run (a resume needs ``--out``)."""
    from ocnet.errors import OcnetInputError

    if args.out is not None:
        return args.out
    if getattr(args, "resume", False):
        raise OcnetInputError("--resume", "needs --out DIR, the run to continue")
    from datetime import datetime, timezone

    return Path("runs") / (prefix + datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ"))


def progress_bar(args: argparse.Namespace, total: int, desc: str, unit: str):
    """A tqdm bar on stderr (None when quiet, --json or not a terminal) and its ``progress(done, total,
    *extra)`` callback (``extra``: a best value shown beside the bar)."""
    if args.no_progress or args.json or not sys.stderr.isatty():
        return None, None
    from tqdm import tqdm

    bar = tqdm(total=total, unit=unit, desc=desc, file=sys.stderr)

    def progress(done: int, total: int, *extra) -> None:
        bar.total = total
        bar.n = done
        if extra:
            best = extra[0]
            bar.set_postfix_str("best feasible " + (f"{best:.4f} kg" if best is not None else "-"), refresh=False)
        bar.refresh()

    return bar, progress


def actions_text(a: dict) -> str:
    """One line of actions from their JSON form (``psi``/``theta``/``m0``/``thrust`` or ``*_deg``/``*_kg``)."""
    psi = a.get("psi", a.get("psi_deg"))
    return (f"psi = ({', '.join(f'{p:.1f}' for p in psi)}) deg, theta = {a.get('theta', a.get('theta_deg')):.1f} deg, "
            f"m0 = {a.get('m0', a.get('m0_kg')):.3f} kg, F = {a.get('thrust', a.get('thrust_n')):.2f} N")
