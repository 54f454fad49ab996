"""The planning stage of a run: plan the pumping cycle into a run folder, with its recording and summary.

Entry points: :func:`plan_stage` ``(model, run, method="scp", ...) -> (PlanResult, summary)`` (used by
``kite-exudyn optimize`` and by the main job), :func:`progress_line` (one compact line per local run of the
globalised plan, from :func:`optim.plan`'s ``on_progress``).

The run folder gets ``model.toml`` (or ``model.json``), ``trajectory.json`` (the :mod:`kite_exudyn.trajectory`
format), ``recording.rrd`` (the iterations, :class:`kite_exudyn.plan.recording.PlannerRecorder`) and
``summary.json`` (figures, the start that won, provenance).
"""

from __future__ import annotations

from optim import PAPER_ENERGY_J, plan, write_trajectory

from .recording import PlannerRecorder
from ..runs import provenance

__all__ = ["plan_stage", "progress_line"]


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
               record=True, output=None, on_progress=None, verbose=False, pattern="planar", planar_plan=None,
               periodic=False):
    """plan_stage(model, run: RunDir, ...) -> (PlanResult, summary dict)

    Plan into an existing run folder: copy of the model, ``trajectory.json`` (and ``output`` if given),
    the rerun recording of the iterations (unless ``record=False``) and ``summary.json``. Shared by
    ``kite-exudyn optimize`` and the planning stage of ``kite-exudyn run``. ``on_progress`` receives
    one dict per local run (:func:`progress_line` formats it); ``verbose`` prints every SCP iteration.
    ``planar_plan``: for ``pattern="crosswind"``, a planar plan already made (lifted, not planned again).
    ``periodic``: the periodic variant (:func:`optim.plan` ``periodic=True``; planar or crosswind).
    """
    run.copy_model(model)
    recorder = PlannerRecorder(run.path, run.run_id) if record else None
    try:
        res = plan(model, method=method, segments=segments, solver=solver, max_iterations=max_iterations,
                   warm_start=warm_start, on_iteration=recorder.log_iteration if recorder is not None else None,
                   on_progress=on_progress, verbose=verbose, pattern=pattern,
                   **({"planar_plan": planar_plan} if planar_plan is not None else {}),
                   **({"periodic": True} if periodic else {}))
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
               "periodic": bool(periodic), "pointmass_source": model.pointmass.source,
               "provenance": provenance(model)}
    summary.update({k: v for k, v in getattr(res, "extra", {}).items() if k in _SUMMARY_EXTRA})
    run.write_summary(summary)
    return res, summary


_SUMMARY_EXTRA = ("power_bound_W", "fraction_of_bound", "max_wind_speed_m_s", "max_height_m", "steady_cycle_estimate_W",
                  "fraction_of_estimate")
