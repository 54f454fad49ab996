"""``kite-exudyn optimize``: plan the pumping cycle and write a run folder (entry point :func:`cli_main`).

Writes ``logs/<run-id>/`` with ``model.toml`` (copy of the input), ``trajectory.json`` (the
:mod:`optim.trajectory` format) and ``summary.json`` (figures + provenance); ``-o FILE`` writes the
trajectory there too. Exit status 0 for a feasible plan, 1 if the plan is infeasible or the solver
failed, 2 for bad options (one line). ``--max-iterations`` bounds each SCP run of the multistart
(or each SLSQP start of the NLP); progress goes to stderr; a rerun recording is written through
``kite_exudyn.recording.PlannerRecorder`` when that module is present, unless ``--no-rerun``.
"""

from __future__ import annotations

from pathlib import Path


def plan_stage(model, run, *, method="scp", segments=None, solver=None, max_iterations=None, warm_start=None,
               record=True, output=None):
    """plan_stage(model, run: RunDir, ...) -> (PlanResult, summary dict)

    Plan into an existing run folder: copy of the model, ``trajectory.json`` (and ``output`` if given),
    the rerun recording of the iterations (unless ``record=False``) and ``summary.json``. Shared by
    ``kite-exudyn optimize`` and the planning stage of ``kite-exudyn run``.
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
                   warm_start=warm_start, on_iteration=recorder.log_iteration if recorder is not None else None)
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
               "provenance": provenance(model)}
    run.write_summary(summary)
    return res, summary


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
    run = new_run(args.logs, kind="optimize")
    progress(f"optimize: run folder {run.path}")
    res, summary = plan_stage(model, run, method=args.method, segments=args.segments, solver=args.solver,
                              max_iterations=args.max_iterations, warm_start=warm, record=not args.no_rerun,
                              output=args.output)
    text = (f"optimize ({res.method}): {res.status} - E = {res.energy_J / 1000:.2f} kJ "
            f"({res.average_power_W:.0f} W; paper {PAPER_ENERGY_J / 1000:.1f} kJ), {res.iterations} iterations, "
            f"{res.wall_s:.1f} s, max violation {res.max_constraint_violation:.3g}\n  {res.message}\n"
            f"  run folder {run.path}")
    emit(args, summary, text)
    return EXIT_OK if res.status in ("optimal", "max_iterations") else EXIT_FAILED
