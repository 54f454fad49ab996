"""What every command shares: exit statuses, the one-line usage error, output on stdout/stderr, common flags.

Conventions (README, "Command-line reference"): MODEL defaults to the built-in ``models/caverly2018.toml``; ``--json`` prints
exactly one JSON object on stdout while progress goes to stderr; exit status 0 success, 1 the job ran but failed,
2 bad input (one line), 130 interrupted.
"""

from __future__ import annotations

import argparse
import sys

from ..errors import InputError
from ..reporting import progress
from ..runs import dumps

__all__ = ["EXIT_OK", "EXIT_FAILED", "EXIT_BAD_INPUT", "EXIT_INTERRUPTED", "UsageError", "Parser", "emit",
           "progress", "add_model", "add_run_folder", "exit_status", "positive_int", "positive_float"]

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130


class UsageError(InputError):
    """Bad arguments or input detected by a command: printed as one line, exit status 2."""


class Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2 (argparse prints usage + message by default)
        raise UsageError(f"{self.prog}: {message}")


def emit(args, obj, text: str) -> None:
    """Print the result: one JSON object on stdout with --json, else the human-readable text."""
    if getattr(args, "json", False):
        sys.stdout.write(dumps(obj) + "\n")
    else:
        sys.stdout.write(text.rstrip("\n") + "\n")
    sys.stdout.flush()


def exit_status(status: str) -> int:
    """The exit status of a run's status: completed 0, interrupted 130, anything else (diverged, failed,
    infeasible) 1."""
    return {"completed": EXIT_OK, "interrupted": EXIT_INTERRUPTED}.get(status, EXIT_FAILED)


def add_model(p) -> None:
    p.add_argument("model", nargs="?", default=None, metavar="MODEL",
                   help="model file (TOML); default: the built-in models/caverly2018.toml")
    p.add_argument("--json", action="store_true", help="print exactly one JSON object on stdout")


def add_run_folder(p) -> None:
    p.add_argument("--logs", default="logs", help="folder that receives the run folder <run-id>/ (default: logs)")
    p.add_argument("--no-rerun", action="store_true", help="do not write the rerun recording")


def positive_int(flag: str, value, allow_none: bool = True) -> None:
    if value is None and allow_none:
        return
    if value is None or value < 1:
        raise UsageError(f"{flag}: expected an integer >= 1, got {value}")


def positive_float(flag: str, value, what: str = "a value", allow_none: bool = True) -> None:
    if value is None and allow_none:
        return
    if value is None or not value > 0:
        raise UsageError(f"{flag}: expected {what} > 0, got {value}")
