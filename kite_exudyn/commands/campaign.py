"""``kite-exudyn campaign``: Monte-Carlo flights on dask.distributed.

Prints the statistics table (or, with ``--json``, the campaign summary); exit status 0 when every sample
completed or diverged, 1 when a sample failed, 2 for bad input, 130 when interrupted.
"""

from __future__ import annotations

from pathlib import Path

from optim import TrajectoryError, read_trajectory

from ..campaigns.campaign import campaign, read_sweep
from ..params import load_model
from ..runs import check_logs_writable
from .common import UsageError, add_model, emit, exit_status, positive_float, positive_int, progress


def add_parser(sub) -> None:
    p = sub.add_parser("campaign", help="Monte-Carlo flights over seeds and swept parameters on dask.distributed")
    add_model(p)
    p.add_argument("--seeds", default="0:20", metavar="A:B", help="gust seeds A..B-1 (or a comma list; default 0:20)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--trajectory", default=None, metavar="FILE", help="trajectory file to fly (from optimize)")
    g.add_argument("--plan", action="store_true", help="plan the pumping cycle once and fly it")
    p.add_argument("--cycles", type=int, default=1, help="cycles per flight (default 1)")
    p.add_argument("--duration", type=float, default=None, metavar="S", help="simulated time per flight in s")
    p.add_argument("--sweep", default=None, metavar="SWEEP.toml", help="model field paths and values to cross")
    p.add_argument("--workers", type=int, default=None, help="local worker processes (default: one per core)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on an existing Dask cluster (tcp://host:8786)")
    p.add_argument("--resume", default=None, metavar="DIR", help="complete the campaign in this folder")
    p.add_argument("--record", action="store_true", help="write each sample's rerun recording")
    p.add_argument("--logs", default="logs", help="folder that receives the campaign folder (default: logs)")


def parse_seeds(text: str) -> list[int]:
    """'A:B' -> A..B-1; 'a,b,c' -> those; 'n' -> [n]. Raises ValueError naming the form."""
    text = text.strip()
    try:
        if ":" in text:
            a, b = (int(v) for v in text.split(":", 1))
            seeds = list(range(a, b))
        else:
            seeds = [int(v) for v in text.split(",")]
    except ValueError:
        raise ValueError(f"--seeds: expected A:B or a comma list of integers, got {text!r}") from None
    if not seeds:
        raise ValueError(f"--seeds: {text!r} gives no seed (A:B runs A..B-1)")
    return seeds


def format_statistics(summary: dict) -> str:
    head = ("set", "parameters", "done", "diverged", "failed", "mean power [W]", "95 % CI [W]",
            "energy/cycle [J]", "95 % CI [J]")
    rows = []
    for s in summary["statistics"]:
        p, e = s["average_net_power_W"], s["energy_per_cycle_J"]

        def f(v, spec=".1f"):
            return "" if v is None else format(v, spec)
        rows.append((str(s["set_index"]), ", ".join(f"{k} = {v:g}" for k, v in s["parameters"].items()) or "-",
                     str(s["completed"]), str(s["diverged"]), str(s["failed"]), f(p["mean"]),
                     "" if p["ci95"][0] is None else f"{p['ci95'][0]:.1f} .. {p['ci95'][1]:.1f}", f(e["mean"], ".0f"),
                     "" if e["ci95"][0] is None else f"{e['ci95'][0]:.0f} .. {e['ci95'][1]:.0f}"))
    w = [max(len(r[i]) for r in [head] + rows) for i in range(len(head))]
    lines = ["  ".join(h.ljust(w[i]) for i, h in enumerate(head)), "  ".join("-" * x for x in w)]
    lines += ["  ".join(c.ljust(w[i]) for i, c in enumerate(r)) for r in rows]
    return "\n".join(lines)


def cli_main(args) -> int:
    try:
        seeds = parse_seeds(args.seeds)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    positive_int("--cycles", args.cycles, allow_none=False)
    positive_float("--duration", args.duration, "a time")
    positive_int("--workers", args.workers)
    if args.trajectory is not None:
        try:
            read_trajectory(args.trajectory)
        except (TrajectoryError, OSError) as exc:
            raise UsageError(f"--trajectory {args.trajectory!r}: {exc}") from None
    if args.resume is not None and not (Path(args.resume) / "campaign.json").is_file():
        raise UsageError(f"--resume {args.resume!r}: not a campaign folder (no campaign.json)")
    model = load_model(args.model)
    sweep = read_sweep(args.sweep) if args.sweep else None
    check_logs_writable(args.logs)
    res = campaign(model, seeds=seeds, sweep=sweep, trajectory=args.trajectory, plan=args.plan, cycles=args.cycles,
                   duration_s=args.duration, workers=args.workers, scheduler=args.scheduler, logs_dir=args.logs,
                   resume=args.resume, record=args.record, progress=progress)
    s = res.summary
    text = (f"campaign {s['status']} {s['message']}\n{s['samples']} samples: {s['completed']} completed, "
            f"{s['diverged']} diverged, {s['failed']} failed, {s['missing']} missing; {s['wall_s']:.1f} s wall "
            f"on {s['workers']} workers\n\n{format_statistics(s)}\n\ncampaign folder: {res.folder}\n"
            f"samples table: {s['samples_table']}\nopen the statistics: rerun {res.folder / 'recording.rrd'}")
    emit(args, s, text)
    return exit_status(s["status"])
