"""``kite-exudyn validate``: the cross-validation of the Exudyn assembly against the paper's analytic model.

Prints the table of checks (value, tolerance, unit, pass/fail); exit status 0 when every check passes, else 1.
"""

from __future__ import annotations

from ..params import load_model
from ..validation.checks import run_validation
from .common import EXIT_FAILED, EXIT_OK, add_model, add_run_folder, emit, progress


def add_parser(sub) -> None:
    p = sub.add_parser("validate", help="cross-validate the Exudyn model against the paper's energies")
    add_model(p)
    add_run_folder(p)


def cli_main(args) -> int:
    res = run_validation(load_model(args.model), logs_dir=args.logs, record=not args.no_rerun, log=progress)
    emit(args, res.summary, res.report.table() + f"\nrun folder: {res.run_dir}")
    return EXIT_OK if res.report.passed else EXIT_FAILED
