"""The ``ocnet`` command line: one module per command (parse, call the domain code, print).

Start-up stays light: only the standard library is imported here; each command imports what it needs
when it runs (``simulate`` never loads torch, Stable-Baselines3 or CasADi).

Exit codes: 0 the command ran (a simulated miss is still a result: see ``success`` in its output);
1 ``ocnet solve`` ran but has no verified capture to offer (IPOPT failed, no feasible point, or the
final re-flight did not capture; the JSON says which); 2 bad input (an out-of-range or non-finite
value, a broken scenario file, an unknown flag, a run directory that is not this run's), with a
one-line message naming the field and the allowed range, and nothing written.
"""

from __future__ import annotations

import sys
from typing import Sequence

from . import common, evaluate, simulate, solve, study, train

EXIT_BAD_INPUT = common.EXIT_BAD_INPUT


def build_parser() -> common.Parser:
    import argparse

    parser = common.Parser(
        prog="ocnet",
        description="Tether-net capture of space debris: simulate a thruster-steered net mission, plan its "
                    "thrusters, learn and evaluate policies.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="Run 'ocnet COMMAND --help' for a command's flags.",
    )
    parser.add_argument("--version", action="store_true", help="print ocnet's version and exit")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=common.Parser)
    for command in (simulate, evaluate, train, solve, study):
        command.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.version:
        from ocnet import __version__

        print(__version__)
        return 0
    if args.command is None:
        parser.print_help()
        return 0
    from ocnet.errors import OcnetInputError

    try:
        from ocnet.sim.cache import disk_budget_bytes

        disk_budget_bytes()  # the environment's settings, refused before any work
        return int(args.func(args) or 0)
    except OcnetInputError as exc:
        sys.stderr.write(f"ocnet {args.command}: error: {exc}\n")
        return EXIT_BAD_INPUT
