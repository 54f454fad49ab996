"""``kite-exudyn campaign``: Monte-Carlo flights on dask.distributed (entry point :func:`cli_main`).

Prints the statistics table (or, with ``--json``, the campaign summary); exit status 0 when every sample
completed or diverged, 1 when a sample failed, 2 for bad input, 130 when interrupted.
"""

from __future__ import annotations

from pathlib import Path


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
    from .campaigns import campaign, read_sweep
    from .cli import EXIT_FAILED, EXIT_INTERRUPTED, EXIT_OK, UsageError, emit, progress
    from .params import load_model
    from .runs import check_logs_writable

    try:
        seeds = parse_seeds(args.seeds)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    if args.cycles < 1:
        raise UsageError(f"--cycles: expected an integer >= 1, got {args.cycles}")
    if args.duration is not None and not args.duration > 0:
        raise UsageError(f"--duration: expected a time > 0 s, got {args.duration}")
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers: expected an integer >= 1, got {args.workers}")
    if args.trajectory is not None:
        from optim import TrajectoryError, read_trajectory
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
    return {"completed": EXIT_OK, "interrupted": EXIT_INTERRUPTED}.get(s["status"], EXIT_FAILED)
