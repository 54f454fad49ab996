"""Command-line front end: ``kite-exudyn validate | optimize | simulate | figures | run``.

Conventions shared by every command (DEVELOPERS.md): MODEL defaults to the built-in
``models/caverly2018.toml``; ``--json`` prints exactly one JSON object on stdout while progress
goes to stderr; exit status 0 success, 1 the job ran but failed, 2 bad input (one line), 130
interrupted. Each command's work lives in its own module; this file only parses and dispatches.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from .params import ModelError

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130


class UsageError(Exception):
    """Bad arguments or input detected by a command: printed as one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2 (argparse prints usage + message by default)
        raise UsageError(f"{self.prog}: {message}")


def _json_default(obj):
    import numpy as np
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def _clean(obj):
    """Replace non-finite floats by None so the output is strict JSON."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    return obj


def dumps(obj) -> str:
    """Strict JSON text of a result object (numpy scalars/arrays allowed, NaN -> null)."""
    return json.dumps(_clean(json.loads(json.dumps(obj, default=_json_default))), indent=2, allow_nan=False)


def emit(args, obj: dict, text: str) -> None:
    """Print the result: one JSON object on stdout with --json, else the human-readable text."""
    if getattr(args, "json", False):
        sys.stdout.write(dumps(obj) + "\n")
    else:
        sys.stdout.write(text.rstrip("\n") + "\n")
    sys.stdout.flush()


def progress(message: str) -> None:
    """A progress line on stderr (never stdout)."""
    sys.stderr.write(message + "\n")
    sys.stderr.flush()


def _add_model(p):
    p.add_argument("model", nargs="?", default=None, metavar="MODEL",
                   help="model file (TOML); default: the built-in models/caverly2018.toml")
    p.add_argument("--json", action="store_true", help="print exactly one JSON object on stdout")


def _add_run_folder(p):
    p.add_argument("--logs", default="logs", help="folder that receives the run folder <run-id>/ (default: logs)")
    p.add_argument("--no-rerun", action="store_true", help="do not write the rerun recording")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="kite-exudyn", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    p = sub.add_parser("validate", help="cross-validate the Exudyn model against the paper's energies")
    _add_model(p)
    _add_run_folder(p)

    p = sub.add_parser("optimize", help="plan the optimal pumping cycle on the point-mass model")
    _add_model(p)
    p.add_argument("--method", choices=["scp", "nlp"], default="scp",
                   help="scp: convexified sequential cvxpy planner (default); nlp: scipy SLSQP cross-check")
    p.add_argument("--segments", type=int, default=None, help="control segments N (default: model file, 40)")
    p.add_argument("--solver", default="CLARABEL", help="cvxpy solver of the SCP subproblems (default CLARABEL)")
    p.add_argument("--max-iterations", type=int, default=None, help="iteration limit of each SCP/NLP run")
    p.add_argument("--warm-start", default=None, metavar="FILE", help="trajectory file to start from")
    p.add_argument("-o", "--output", default=None, metavar="FILE", help="also write the trajectory file here")
    _add_run_folder(p)

    p = sub.add_parser("simulate", help="fly the high-fidelity model")
    _add_model(p)
    p.add_argument("--trajectory", default=None, metavar="FILE", help="trajectory file (JSON) from optimize")
    p.add_argument("--cycles", type=int, default=1, help="repeat the trajectory N times (default 1)")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="simulated time in s (default: cycles x trajectory duration; 40 s without one)")
    p.add_argument("--seed", type=int, default=0, help="gust seed (default 0)")
    p.add_argument("--no-gusts", action="store_true", help="shear wind only")
    _add_run_folder(p)
    p.add_argument("--exaggeration", type=float, default=1.0, help="wing deflection scale in the 3-D view")

    p = sub.add_parser("figures", help="render the paper's figures of a run folder")
    p.add_argument("run_dir", metavar="RUN_DIR")
    p.add_argument("--out", default=None, metavar="DIR", help="output folder (default: the run folder)")
    p.add_argument("--json", action="store_true", help="print exactly one JSON object on stdout")

    p = sub.add_parser("campaign", help="Monte-Carlo flights over seeds and swept parameters on dask.distributed")
    _add_model(p)
    p.add_argument("--seeds", default="0:20", metavar="A:B", help="gust seeds A..B-1 (or a comma list; default 0:20)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--trajectory", default=None, metavar="FILE", help="trajectory file to fly (from optimize)")
    g.add_argument("--plan", action="store_true", help="plan the pumping cycle once and fly it")
    p.add_argument("--cycles", type=int, default=1, help="cycles per flight (default 1)")
    p.add_argument("--duration", type=float, default=None, metavar="S", help="simulated time per flight in s")
    p.add_argument("--sweep", default=None, metavar="SWEEP.toml", help="model field paths and values to cross")
    p.add_argument("--workers", type=int, default=None, help="local worker processes (default: one per core)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="run on an existing Dask cluster (tcp://host:8786)")
    p.add_argument("--resume", default=None, metavar="DIR", help="complete the campaign in this folder")
    p.add_argument("--record", action="store_true", help="write each sample's rerun recording")
    p.add_argument("--logs", default="logs", help="folder that receives the campaign folder (default: logs)")

    p = sub.add_parser("run", help="the main job: plan, fly 1 and 3 cycles, record, figures, table")
    _add_model(p)
    p.add_argument("--seed", type=int, default=0, help="gust seed of both flights (default 0)")
    p.add_argument("--cycles", type=int, default=3, help="cycles of the long flight (default 3)")
    p.add_argument("--segments", type=int, default=None, help="planner control segments (default 40)")
    _add_run_folder(p)
    return parser


def _dispatch(args) -> int:
    if args.command == "validate":
        from .validate import cli_main
    elif args.command == "optimize":
        from optim.cli import cli_main
    elif args.command == "simulate":
        from .simulate import cli_main
    elif args.command == "figures":
        from .figures import cli_main
    elif args.command == "campaign":
        from .campaign_cli import cli_main
    elif args.command == "run":
        from .mainjob import cli_main
    else:  # pragma: no cover - argparse restricts the choices
        raise UsageError(f"unknown command {args.command!r}")
    return int(cli_main(args))


def main(argv: list[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        code = _dispatch(args)
    except (UsageError, ModelError) as exc:
        sys.stderr.write(f"error: {exc}\n")
        code = EXIT_BAD_INPUT
    except KeyboardInterrupt:
        sys.stderr.write("interrupted\n")
        code = EXIT_INTERRUPTED
    sys.stdout.flush()
    return code


if __name__ == "__main__":  # pragma: no cover - prefer `python -m kite_exudyn` (one module identity)
    from kite_exudyn.cli import main as _main
    sys.exit(_main())
