"""The planar pumping cycle of SPEC §7: the globalised SCP (or the scipy cross-check) on the planar point mass.

Entry point: :func:`plan_planar` (what :func:`optim.plan` runs for ``pattern='planar'``).
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from optim.globalise import GlobalOptions, plan_global
from optim.pointmass import PointMassModel
from optim.problem import PumpingCycleProblem
from optim.result import PlanResult, physical_violation
from optim.scp import SCPOptions, solve_scp
from kite_exudyn.trajectory import Trajectory

__all__ = ["plan_planar"]


def plan_planar(model, method: str = "scp", **options) -> PlanResult:
    """plan_planar(model, method='scp', segments=None, solver='CLARABEL', max_iterations=None, warm_start=None,
    on_iteration=None, on_progress=None, verbose=False, start='global', global_options=None,
    intervals_per_segment=2, nlp_steps=None) -> PlanResult: the options of :func:`optim.plan`."""
    if method not in ("scp", "nlp"):
        raise ValueError(f"method: expected 'scp' or 'nlp', got {method!r}")
    pm = PointMassModel.from_model(model)
    segments = options.get("segments") or pm.segments
    K = options.get("intervals_per_segment", 2)
    t0 = time.perf_counter()
    cap = int(options["max_iterations"]) if options.get("max_iterations") else None
    gopt = options.get("global_options") or GlobalOptions()
    if cap is not None:
        gopt = replace(gopt, max_iterations=(cap,))
    kw = {"solver": options.get("solver") or "CLARABEL", "verbose": bool(options.get("verbose", False))}
    if cap is not None:
        kw["max_iterations"] = cap
    scp_opt = SCPOptions(**kw)
    start = options.get("start", "global")
    if options.get("periodic"):
        if method != "scp":
            raise ValueError("periodic: the periodic variant is planned by the SCP (method='scp')")
        return _plan_periodic(model, pm, segments, K, scp_opt, options, t0)
    if method == "scp":
        pr = PumpingCycleProblem(pm, segments=segments, intervals_per_segment=K)
        ws = options.get("warm_start")
        if ws is not None or start == "equilibrium":
            if ws is not None:
                U = (np.stack([ws.theta_at(pr.t_nodes), ws.tension_at(pr.t_nodes)], axis=1)
                     if isinstance(ws, Trajectory) else np.asarray(ws, dtype=float))
                r = solve_scp(pr, scp_opt, warm_start=(None, U), on_iteration=options.get("on_iteration"))
            else:
                r = solve_scp(pr, scp_opt, start="equilibrium", on_iteration=options.get("on_iteration"))
            starts = [{"stage": "local", "segments": pr.N, "start": r.start, "energy_J": r.energy_J,
                       "max_violation": r.max_violation, "status": r.status, "stop": r.stop,
                       "iterations": r.iterations, "wall_s": r.wall_s}]
        elif start == "global":
            g = plan_global(pm, method="scp", segments=segments, intervals_per_segment=K, options=gopt,
                            scp_options=scp_opt, on_iteration=options.get("on_iteration"),
                            on_progress=options.get("on_progress"))
            r = g.best_scp
            starts = r.starts
        else:
            raise ValueError(f"start: expected 'global' or 'equilibrium', got {start!r}")
        nodes = pr.node_states(r.X)
        return PlanResult(t_s=pr.t_nodes, theta_rad=r.U[:, 0], tension_N=r.U[:, 1], node_states=nodes,
                          energy_J=r.energy_J, method="scp", iterations=r.iterations,
                          wall_s=time.perf_counter() - t0, max_constraint_violation=physical_violation(r.violations),
                          status=r.status, message=r.message, point_mass_model=pm.to_dict(), start=r.start,
                          history=r.history, starts=starts, stop=r.stop, subproblem_s=list(r.subproblem_s))
    nlp_kw = {"steps": options.get("nlp_steps")}
    g = plan_global(pm, method="nlp", segments=segments, options=gopt, nlp_options=nlp_kw,
                    on_progress=options.get("on_progress"))
    r = g.best
    return PlanResult(t_s=r.t_nodes, theta_rad=r.U[:, 0], tension_N=r.U[:, 1], node_states=r.Xn,
                      energy_J=r.energy_J, method="nlp", iterations=g.iterations,
                      wall_s=time.perf_counter() - t0, max_constraint_violation=r.max_violation,
                      status=r.status, message=r.message, point_mass_model=pm.to_dict(), start=g.best_record.start,
                      starts=[rec.to_dict() for rec in g.records], stop=g.best_record.stop)


def _plan_periodic(model, pm, segments, K, scp_opt, options, t0) -> PlanResult:
    """The periodic variant (:class:`PumpingCycleProblem` ``periodic=True``): one local SCP run with x(t0) free in
    the paper's box and x(t1) = x(t0), from ``warm_start`` or from the paper's problem's globalised optimum (the
    best non-periodic cycle, which ends near the box's edge moving: the SCP's buffers close the gap)."""
    ws = options.get("warm_start")
    starts = []
    if ws is None:
        base = plan_planar(model, method="scp", **{k: v for k, v in options.items() if k != "periodic"})
        U0, x0, label = np.column_stack([base.theta_rad, base.tension_N]), None, "paper's problem optimum"
        starts = list(base.starts)
    elif isinstance(ws, Trajectory):
        U0 = np.column_stack([ws.theta_rad, ws.tension_N])
        x0 = np.array([ws.y_m[0], ws.z_m[0], ws.ydot_m_s[0], ws.zdot_m_s[0]]) if getattr(ws, "periodic", False) else None
        label = "warm start"
    else:
        U0, x0, label = np.asarray(ws, dtype=float), None, "warm start"
    pr = PumpingCycleProblem(pm, segments=segments, intervals_per_segment=K, periodic=True)
    if U0.shape[0] != pr.N + 1:                 # a start on another grid: its controls at this grid's nodes
        tt = np.linspace(0.0, pr.duration_s, U0.shape[0])
        U0 = np.column_stack([np.interp(pr.t_nodes, tt, U0[:, k]) for k in range(2)])
    if x0 is not None:
        pr.x0 = x0
    r = solve_scp(pr, scp_opt, warm_start=(None, U0), on_iteration=options.get("on_iteration"))
    starts.append({"stage": "periodic", "segments": pr.N, "start": label, "energy_J": r.energy_J,
                   "max_violation": r.max_violation, "status": r.status, "stop": r.stop, "iterations": r.iterations,
                   "wall_s": r.wall_s})
    nodes = pr.node_states(r.X)
    return PlanResult(t_s=pr.t_nodes, theta_rad=r.U[:, 0], tension_N=r.U[:, 1], node_states=nodes,
                      energy_J=r.energy_J, method="scp", iterations=r.iterations, wall_s=time.perf_counter() - t0,
                      max_constraint_violation=physical_violation(r.violations), status=r.status, message=r.message,
                      point_mass_model=pm.to_dict(), start=label, history=r.history, starts=starts, stop=r.stop,
                      subproblem_s=list(r.subproblem_s), extra={"periodic": True})
