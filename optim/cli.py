"""``kite-exudyn optimize``: plan the pumping cycle and write a run folder (entry point :func:`cli_main`).

Writes ``logs/<run-id>/`` with ``model.toml`` (copy of the input), ``trajectory.json`` (the
:mod:`optim.trajectory` format) and ``summary.json`` (figures + provenance); ``-o FILE`` writes the
trajectory there too. Exit status 0 for a feasible plan, 1 if the plan is infeasible or the solver
failed, 2 for bad options (one line). ``--max-iterations`` bounds each local run of the globalised
plan (SCP or SLSQP); a rerun recording is written through ``kite_exudyn.recording.PlannerRecorder``
when that module is present, unless ``--no-rerun``.

Progress (stderr): one compact line per local run of the plan, from :func:`progress_line` (stage,
run k of n, grid, its energy, the best so far); with ``args.verbose`` also every SCP iteration.
``args.pattern`` ('planar' default, or 'crosswind') and ``args.verbose`` are read with getattr, so
parsers without those flags still work.
"""

from __future__ import annotations

from pathlib import Path


def progress_line(info: dict) -> str:
    """One compact progress line from a :func:`optim.globalise.plan_global` ``on_progress`` dict."""
    best = info.get("best_energy_J", float("nan"))
    best_txt = f"{best / 1000:.2f} kJ" if best > -1e300 else "none feasible"
    return (f"plan ({info.get('method', '?')}): {info.get('stage', '?')} {info.get('segments', '?')} segments, "
            f"run {info.get('start_index', 0) + 1}/{info.get('starts', '?')} [{info.get('start', '')}]: "
            f"{info.get('energy_J', float('nan')) / 1000:.2f} kJ {info.get('status', '')}, "
            f"{info.get('iterations', 0)} it, {info.get('wall_s', 0.0):.1f} s; best {best_txt} "
            f"({info.get('elapsed_s', 0.0):.1f} s)")


def plan_stage(model, run, *, method="scp", segments=None, solver=None, max_iterations=None, warm_start=None,
               record=True, output=None, on_progress=None, verbose=False, pattern="planar"):
    """plan_stage(model, run: RunDir, ...) -> (PlanResult, summary dict)

    Plan into an existing run folder: copy of the model, ``trajectory.json`` (and ``output`` if given),
    the rerun recording of the iterations (unless ``record=False``) and ``summary.json``. Shared by
    ``kite-exudyn optimize`` and the planning stage of ``kite-exudyn run``. ``on_progress`` receives
    one dict per local run (:func:`progress_line` formats it); ``verbose`` prints every SCP iteration.
    """
    import json
    from kite_exudyn.params import model_to_dict
    from kite_exudyn.runs import provenance
    from . import PAPER_ENERGY_J, plan
    from .trajectory import write_trajectory

    if Path(model.source).is_file():
        run.copy_input(model.source, "model.toml")
    else:
        (run.path / "model.json").write_text(json.dumps(model_to_dict(model), indent=1))
    recorder = None
    if record:
        try:
            from kite_exudyn.recording import PlannerRecorder
            recorder = PlannerRecorder(run.path, run.run_id)
        except ImportError:
            recorder = None
    try:
        res = plan(model, method=method, segments=segments, solver=solver, max_iterations=max_iterations,
                   warm_start=warm_start, on_iteration=recorder.log_iteration if recorder is not None else None,
                   on_progress=on_progress, verbose=verbose, pattern=pattern)
        traj = res.to_json()
        write_trajectory(run.file("trajectory.json"), traj)
        if output:
            write_trajectory(output, traj)
        if recorder is not None:
            recorder.log_final(traj, PAPER_ENERGY_J)
    finally:
        if recorder is not None:
            recorder.close()
    summary = {"command": "optimize", "run_id": run.run_id, "run_dir": str(run.path), "method": res.method,
               "status": res.status, "message": res.message, "energy_J": res.energy_J,
               "average_power_W": res.average_power_W, "paper_energy_J": PAPER_ENERGY_J,
               "iterations": res.iterations, "wall_s": res.wall_s,
               "max_constraint_violation": res.max_constraint_violation, "start": res.start,
               "segments": len(res.t_s) - 1, "trajectory": str(run.file("trajectory.json")), "starts": getattr(res, "starts", []),
               "stop": getattr(res, "stop", ""), "pattern": getattr(res, "pattern", "planar"),
               "provenance": provenance(model)}
    summary.update({k: v for k, v in getattr(res, "extra", {}).items() if k in _SUMMARY_EXTRA})
    run.write_summary(summary)
    return res, summary


_SUMMARY_EXTRA = ("power_bound_W", "fraction_of_bound", "max_wind_speed_m_s", "max_height_m")


def cli_main(args) -> int:
    """cli_main(args: argparse.Namespace) -> exit status (see module docstring)."""
    from kite_exudyn.cli import EXIT_FAILED, EXIT_OK, UsageError, emit, progress
    from kite_exudyn.params import load_model
    from kite_exudyn.runs import new_run

    from . import PAPER_ENERGY_J
    from .trajectory import TrajectoryError, read_trajectory

    if args.segments is not None and args.segments < 1:
        raise UsageError(f"--segments: expected an integer >= 1, got {args.segments}")
    if args.max_iterations is not None and args.max_iterations < 1:
        raise UsageError(f"--max-iterations: expected an integer >= 1, got {args.max_iterations}")
    if args.method == "scp":
        import cvxpy as cp
        name = (args.solver or "CLARABEL").upper()
        if name not in cp.installed_solvers():
            raise UsageError(f"--solver: unknown or not installed cvxpy solver {args.solver!r} "
                             f"(installed: {', '.join(cp.installed_solvers())})")
        args.solver = name
    model = load_model(args.model)
    warm = None
    if args.warm_start:
        try:
            warm = read_trajectory(args.warm_start)
        except TrajectoryError as exc:
            raise UsageError(f"--warm-start: {exc}") from None
    pattern = getattr(args, "pattern", "planar") or "planar"
    if pattern not in ("planar", "crosswind"):
        raise UsageError(f"--pattern: expected 'planar' or 'crosswind', got {pattern!r}")
    verbose = bool(getattr(args, "verbose", False))
    run = new_run(args.logs, kind="optimize")
    progress(f"optimize: run folder {run.path}")
    res, summary = plan_stage(model, run, method=args.method, segments=args.segments, solver=args.solver,
                              max_iterations=args.max_iterations, warm_start=warm, record=not args.no_rerun,
                              output=args.output, on_progress=lambda info: progress(progress_line(info)),
                              verbose=verbose, pattern=pattern)
    bound = ""
    if "power_bound_W" in summary:
        bound = (f"\n  physical bound T_max x U(highest point) = {summary['power_bound_W']:.0f} W: "
                 f"plan at {100 * summary['fraction_of_bound']:.1f} % of it")
    text = (f"optimize ({res.method}, {pattern}): {res.status} ({res.stop}) - E = {res.energy_J / 1000:.2f} kJ "
            f"({res.average_power_W:.0f} W; paper {PAPER_ENERGY_J / 1000:.1f} kJ), {res.iterations} iterations, "
            f"{res.wall_s:.1f} s, max violation {res.max_constraint_violation:.3g}{bound}\n  {res.message}\n"
            f"  run folder {run.path}")
    emit(args, summary, text)
    return EXIT_OK if res.status in ("optimal", "max_iterations") else EXIT_FAILED
