"""``kite-exudyn figures RUN_DIR [--out DIR]``: the paper's figures of a run folder as PNG files."""

from __future__ import annotations

from ..jobs.figures import render_run
from .common import EXIT_OK, emit, progress


def add_parser(sub) -> None:
    p = sub.add_parser("figures", help="render the paper's figures of a run folder")
    p.add_argument("run_dir", metavar="RUN_DIR")
    p.add_argument("--out", default=None, metavar="DIR", help="output folder (default: the run folder)")
    p.add_argument("--json", action="store_true", help="print exactly one JSON object on stdout")


def cli_main(args) -> int:
    paths = render_run(args.run_dir, args.out)
    progress(f"figures: {len(paths)} file(s) from {args.run_dir}")
    emit(args, {"figures": [str(p) for p in paths]}, "\n".join(str(p) for p in paths))
    return EXIT_OK
