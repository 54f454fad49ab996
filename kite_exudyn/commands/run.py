"""``kite-exudyn run``: the main job's command — its arguments, printing and exit status.

The job itself is :func:`kite_exudyn.jobs.main.run_main_job` (planar, the default) or
:func:`kite_exudyn.jobs.crosswind.run_crosswind_job` (``--pattern crosswind``).
"""

from __future__ import annotations



from ..comparison import format_protocols, format_table
from ..params import load_model
from ..runs import check_logs_writable
from ..jobs.crosswind import format_rows, run_crosswind_job
from ..jobs.main import run_main_job
from .common import add_model, add_run_folder, emit, exit_status, positive_int, progress

__all__ = ['add_parser', 'cli_main']


def add_parser(sub) -> None:
    p = sub.add_parser("run", help="the main job: plan, fly 1 and 3 cycles, record, figures, table")
    add_model(p)
    p.add_argument("--pattern", choices=["planar", "crosswind"], default="planar",
                   help="planar pumping cycle (default, the paper's) or a 3-D crosswind cycle flown beside the "
                        "planar one")
    p.add_argument("--seed", type=int, default=0, help="gust seed of both flights (default 0)")
    p.add_argument("--cycles", type=int, default=3, help="cycles of the long flight (default 3)")
    p.add_argument("--segments", type=int, default=None, help="planner control segments (default 40)")
    p.add_argument("--open-loop-only", action="store_true",
                   help="only the paper's open-loop protocol (skip the identified periodic plan flown closed loop)")
    add_run_folder(p)


def cli_main(args) -> int:
    positive_int("--cycles", args.cycles, allow_none=False)
    positive_int("--segments", args.segments)
    model = load_model(args.model)
    check_logs_writable(args.logs)
    if args.pattern == "crosswind":
        res = run_crosswind_job(model, seed=args.seed, cycles=args.cycles, segments=args.segments, logs_dir=args.logs,
                                record=not args.no_rerun, log=progress)
    else:
        res = run_main_job(model, seed=args.seed, cycles=args.cycles, segments=args.segments, logs_dir=args.logs,
                           record=not args.no_rerun, log=progress, closed_loop=not args.open_loop_only)
    s = res.summary
    if args.pattern == "crosswind":
        walls = "\n".join(f"wall time, {k}: {v:.1f} s" for k, v in s["wall_s_per_stage"].items())
        table = (format_rows(s["comparison"]) + "\n\n" + walls) if s["comparison"] else walls
    else:
        table = format_table(s["comparison"], s["wall_s_per_stage"])
        if s.get("protocols"):
            table += "\n\n" + format_protocols(s["protocols"], s["cycles"])
    rec = "\n".join(f"  rerun {p}" for p in s.get("recordings", {}).values())
    text = (f"kite-exudyn run: {s['status']} {s['message']}\n\n{table}\n\ntotal wall time {s['wall_s']:.1f} s\n"
            f"run folder: {res.run_dir}\nopen the recordings:\n{rec}")
    emit(args, s, text)
    return exit_status(s["status"])
