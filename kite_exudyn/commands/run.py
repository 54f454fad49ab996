"""``kite-exudyn run``: the main job — plan the pumping cycle, fly it 1 and N cycles, record, draw, compare.

Prints the comparison with the paper (SPEC §10) and the wall time of each stage; exit status 0 when every stage
completed, 1 when a stage failed, 130 when interrupted.
"""

from __future__ import annotations

from ..mainjob import format_table, run_main_job
from ..params import load_model
from ..runs import check_logs_writable
from .common import add_model, add_run_folder, emit, exit_status, positive_int, progress


def add_parser(sub) -> None:
    p = sub.add_parser("run", help="the main job: plan, fly 1 and 3 cycles, record, figures, table")
    add_model(p)
    p.add_argument("--seed", type=int, default=0, help="gust seed of both flights (default 0)")
    p.add_argument("--cycles", type=int, default=3, help="cycles of the long flight (default 3)")
    p.add_argument("--segments", type=int, default=None, help="planner control segments (default 40)")
    add_run_folder(p)


def cli_main(args) -> int:
    positive_int("--cycles", args.cycles, allow_none=False)
    positive_int("--segments", args.segments)
    model = load_model(args.model)
    check_logs_writable(args.logs)
    res = run_main_job(model, seed=args.seed, cycles=args.cycles, segments=args.segments, logs_dir=args.logs,
                       record=not args.no_rerun, log=progress)
    s = res.summary
    table = format_table(s["comparison"], s["wall_s_per_stage"])
    rec = "\n".join(f"  rerun {p}" for p in s.get("recordings", {}).values())
    text = (f"kite-exudyn run: {s['status']} {s['message']}\n\n{table}\n\ntotal wall time {s['wall_s']:.1f} s\n"
            f"run folder: {res.run_dir}\nopen the recordings:\n{rec}")
    emit(args, s, text)
    return exit_status(s["status"])
