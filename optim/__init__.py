"""optim: pumping-cycle trajectory planning on the simplified planar point-mass model (SPEC §7).

Entry points, by role:

- model: :class:`PointMassModel` (``PointMassModel.from_model(model)``), :func:`trim`;
- problem: :class:`PumpingCycleProblem` (Radau IIA collocation), :func:`reintegrate` (solve_ivp check);
- solvers: :func:`solve_scp` / :class:`SCPOptions` (cvxpy SCP, the planner), :func:`solve_nlp`
  (scipy SLSQP cross-check), both globalised by :func:`plan_global` (:mod:`optim.globalise`:
  coarse exploration from the equilibrium and a Sobol cover of the inputs, refinement of the best);
- file format: :class:`Trajectory`, :func:`read_trajectory`, :func:`write_trajectory`;
- front end: :func:`plan` -> :class:`PlanResult` (``to_json()`` gives the trajectory file's dict).

Example::

    from kite_exudyn.params import load_model
    from optim import plan
    res = plan(load_model(), method="scp")
    print(res.energy_J, res.status)
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .pointmass import PointMassModel, TrimResult, trim
from .problem import PumpingCycleProblem, reintegrate
from .scp import SCPOptions, SCPResult, SCPSolver, solve_scp
from .nlp import NLPResult, solve_nlp
from .globalise import GlobalOptions, GlobalResult, plan_global, random_start
from .trajectory import Trajectory, TrajectoryError, read_trajectory, trajectory_from_dict, write_trajectory

__all__ = ["PointMassModel", "TrimResult", "trim", "PumpingCycleProblem", "reintegrate", "SCPOptions",
           "SCPResult", "SCPSolver", "solve_scp", "NLPResult", "solve_nlp", "GlobalOptions", "GlobalResult",
           "plan_global", "random_start", "Trajectory", "TrajectoryError", "read_trajectory", "trajectory_from_dict",
           "write_trajectory",
           "PlanResult", "plan", "PAPER_ENERGY_J"]

#: the paper's optimum on the simplified model (SPEC §10): 19.6 kJ over 40 s (490 W)
PAPER_ENERGY_J = 19600.0


@dataclass
class PlanResult:
    """Result of :func:`plan`: nodal controls and node states, energy (J), status, figures.

    ``stop`` names the stopping condition of the final local run (:mod:`optim.scp`);
    ``starts`` holds one record per local run of the globalised plan (stage, grid, start, energy,
    status, iterations, wall time); ``subproblem_s`` the QP time per iteration of the final run.
    ``to_json()`` returns the trajectory-file dict (:mod:`optim.trajectory`).
    """

    t_s: np.ndarray
    theta_rad: np.ndarray
    tension_N: np.ndarray
    node_states: np.ndarray
    energy_J: float
    method: str
    iterations: int
    wall_s: float
    max_constraint_violation: float
    status: str
    message: str
    point_mass_model: dict
    start: str = ""
    history: list = field(default_factory=list)
    starts: list = field(default_factory=list)
    stop: str = ""
    subproblem_s: list = field(default_factory=list)
    pattern: str = "planar"
    extra: dict = field(default_factory=dict)

    @property
    def average_power_W(self) -> float:
        return self.energy_J / float(self.t_s[-1] - self.t_s[0])

    def to_json(self) -> dict:
        X = self.node_states
        d = {"t_s": self.t_s.tolist(), "theta_rad": self.theta_rad.tolist(), "tension_N": self.tension_N.tolist(),
             "y_m": X[:, 0].tolist(), "z_m": X[:, 1].tolist(), "ydot_m_s": X[:, 2].tolist(),
             "zdot_m_s": X[:, 3].tolist(), "energy_J": float(self.energy_J),
             "average_power_W": float(self.average_power_W), "method": self.method,
             "iterations": int(self.iterations), "wall_s": float(self.wall_s),
             "max_constraint_violation": float(self.max_constraint_violation), "status": self.status,
             "message": self.message, "start": self.start, "starts": self.starts,
             "point_mass_model": self.point_mass_model, "stop": self.stop, "pattern": self.pattern}
        if self.pattern == "planar":
            # the planned body attitude of a planar plan: wings level, nose pitched by theta (C_fa = C_1(theta))
            from .pointmass3d import dcm_from_euler
            z = np.zeros_like(self.theta_rad)
            U = np.column_stack([self.theta_rad, self.tension_N])
            d.update({"x_m": z.tolist(), "xdot_m_s": z.tolist(), "roll_rad": z.tolist(),
                      "pitch_rad": self.theta_rad.tolist(), "yaw_rad": z.tolist(),
                      "C_fa": dcm_from_euler(z, self.theta_rad, z).tolist(),
                      "alpha_rad": PointMassModel(**self.point_mass_model).alpha(X, U).tolist()})
        d.update(self.extra)
        return d

    @property
    def trajectory(self) -> Trajectory:
        """The plan as the :class:`Trajectory` record that the file format and the simulator share."""
        return trajectory_from_dict(self.to_json(), "plan")


_PLAN_OPTIONS = {"segments", "solver", "max_iterations", "warm_start", "on_iteration", "verbose",
                 "intervals_per_segment", "nlp_steps", "start", "on_progress", "global_options", "pattern",
                 "planar_plan", "guesses"}
#: options only the crosswind planner takes (optim.crosswind.plan_crosswind)
_CROSSWIND_ONLY = {"planar_plan", "guesses"}


def plan(model, method: str = "scp", **options) -> PlanResult:
    """plan(model, method='scp', pattern='planar', segments=None, solver='CLARABEL', max_iterations=None,
    warm_start=None, on_iteration=None, on_progress=None, verbose=False, start='global',
    global_options=None) -> PlanResult

    Plan the pumping cycle of SPEC §7 on ``model`` (kite_exudyn.params.Model). ``method`` is 'scp'
    (cvxpy SCP) or 'nlp' (scipy SLSQP cross-check); both run the globalised plan of
    :mod:`optim.globalise` (``global_options``: a :class:`GlobalOptions`) from the paper's
    equilibrium guess, or, for 'scp', one local run from ``warm_start`` (a Trajectory or U[N+1, 2])
    or from the equilibrium alone (``start='equilibrium'``). ``max_iterations`` caps every local
    run. ``on_progress(info)`` is called after every local run (:func:`plan_global`).
    ``pattern='crosswind'`` plans the 3-D crosswind cycle instead (:mod:`optim.crosswind`; it also takes
    ``planar_plan`` and ``guesses``, see :func:`optim.crosswind.plan_crosswind`).
    Unknown options raise TypeError.
    """
    unknown = set(options) - _PLAN_OPTIONS
    if unknown:
        raise TypeError(f"plan(): unknown option(s) {', '.join(sorted(unknown))}")
    pattern = options.get("pattern", "planar") or "planar"
    if pattern == "crosswind":
        from .crosswind import plan_crosswind
        return plan_crosswind(model, method=method, **{k: v for k, v in options.items() if k != "pattern"})
    if pattern != "planar":
        raise ValueError(f"pattern: expected 'planar' or 'crosswind', got {pattern!r}")
    extra = sorted(k for k in _CROSSWIND_ONLY if options.get(k) is not None)
    if extra:
        raise TypeError(f"plan(): option(s) {', '.join(extra)} need pattern='crosswind'")
    if method not in ("scp", "nlp"):
        raise ValueError(f"method: expected 'scp' or 'nlp', got {method!r}")
    pm = PointMassModel.from_model(model)
    segments = options.get("segments") or pm.segments
    K = options.get("intervals_per_segment", 2)
    t0 = time.perf_counter()
    cap = int(options["max_iterations"]) if options.get("max_iterations") else None
    gopt = options.get("global_options") or GlobalOptions()
    if cap is not None:
        from dataclasses import replace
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
                          wall_s=time.perf_counter() - t0, max_constraint_violation=_physical_violation(r.violations),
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


def _physical_violation(v: dict) -> float:
    """Largest violation over the constraint groups, each in its own unit (m, m/s, rad, N)."""
    return float(max(v.values())) if v else 0.0
