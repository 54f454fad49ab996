"""The planar pumping cycle of SPEC §7: the globalised SCP (or the scipy cross-check) on the planar point mass.

Entry point: :func:`plan_planar` (what :func:`optim.plan` runs for ``pattern='planar'``).
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from .globalise import GlobalOptions, plan_global
from .pointmass import PointMassModel
from .problem import PumpingCycleProblem
from .result import PlanResult, physical_violation
from .scp import SCPOptions, solve_scp
from .trajectory import Trajectory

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
