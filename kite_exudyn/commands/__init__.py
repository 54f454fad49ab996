"""The command layer: ``kite-exudyn validate | identify | optimize | simulate | figures | campaign | run | replay``.

Entry point: :func:`main` (the ``kite-exudyn`` script and ``python -m kite_exudyn``). Each command lives in its
own module (``add_parser(sub)``, ``cli_main(args) -> exit status``): it parses and checks its arguments, calls
the library, prints the result and chooses the exit status. Argument parsing, progress printing, JSON output and
exit statuses live here and only here; the library below raises typed errors (:mod:`kite_exudyn.errors`) and
returns typed results. :mod:`kite_exudyn.commands.common` holds the shared conventions.
"""

from __future__ import annotations

import sys

from optim import TrajectoryError

from ..errors import InputError
from . import campaign, figures, identify, optimize, replay, run, simulate, validate
from .common import EXIT_BAD_INPUT, EXIT_INTERRUPTED, Parser

__all__ = ["main", "build_parser", "COMMANDS"]

#: the commands in the order ``kite-exudyn --help`` lists them
COMMANDS = {"validate": validate, "identify": identify, "optimize": optimize, "simulate": simulate,
            "figures": figures, "campaign": campaign, "run": run, "replay": replay}


def build_parser() -> Parser:
    parser = Parser(prog="kite-exudyn", description="Flexible kiteplane (Caverly & Forbes 2018) on Exudyn: "
                                                    "validate, plan, fly, draw, run campaigns")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    sub.required = True
    for module in COMMANDS.values():
        module.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run one command; bad input is one line on stderr and exit status 2, Ctrl-C exit status 130."""
    try:
        args = build_parser().parse_args(argv)
        code = int(COMMANDS[args.command].cli_main(args))
    except (InputError, TrajectoryError) as exc:
        sys.stderr.write(f"error: {exc}\n")
        code = EXIT_BAD_INPUT
    except KeyboardInterrupt:
        sys.stderr.write("interrupted\n")
        code = EXIT_INTERRUPTED
    sys.stdout.flush()
    return code
