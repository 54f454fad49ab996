"""optim: pumping-cycle trajectory planning on the simplified planar point-mass model (SPEC §7).

Entry points, by role:

- model: :class:`PointMassModel` (``PointMassModel.from_model(model)``), :func:`trim`;
- problem: :class:`PumpingCycleProblem` (Radau IIA collocation), :func:`reintegrate` (solve_ivp check);
- solvers: :func:`solve_scp` / :class:`SCPOptions` (cvxpy SCP, the planner), :func:`solve_nlp`
  (scipy SLSQP cross-check);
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
from .trajectory import Trajectory, TrajectoryError, read_trajectory, write_trajectory

__all__ = ["PointMassModel", "TrimResult", "trim", "PumpingCycleProblem", "reintegrate", "SCPOptions",
           "SCPResult", "SCPSolver", "solve_scp", "NLPResult", "solve_nlp", "Trajectory", "TrajectoryError",
           "read_trajectory", "write_trajectory", "PlanResult", "plan", "PAPER_ENERGY_J"]

#: the paper's optimum on the simplified model (SPEC §10): 19.6 kJ over 40 s (490 W)
PAPER_ENERGY_J = 19600.0


@dataclass
class PlanResult:
    """Result of :func:`plan`: nodal controls and node states, energy (J), status, figures.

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

    @property
    def average_power_W(self) -> float:
        return self.energy_J / float(self.t_s[-1] - self.t_s[0])

    def to_json(self) -> dict:
        X = self.node_states
        return {"t_s": self.t_s.tolist(), "theta_rad": self.theta_rad.tolist(), "tension_N": self.tension_N.tolist(),
                "y_m": X[:, 0].tolist(), "z_m": X[:, 1].tolist(), "ydot_m_s": X[:, 2].tolist(),
                "zdot_m_s": X[:, 3].tolist(), "energy_J": float(self.energy_J),
                "average_power_W": float(self.average_power_W), "method": self.method,
                "iterations": int(self.iterations), "wall_s": float(self.wall_s),
                "max_constraint_violation": float(self.max_constraint_violation), "status": self.status,
                "message": self.message, "start": self.start, "starts": self.starts, "point_mass_model": self.point_mass_model}


_PLAN_OPTIONS = {"segments", "solver", "max_iterations", "warm_start", "on_iteration", "verbose",
                 "intervals_per_segment", "nlp_steps", "start"}


def plan(model, method: str = "scp", **options) -> PlanResult:
    """plan(model, method='scp', segments=None, solver='CLARABEL', max_iterations=None,
    warm_start=None, on_iteration=None, verbose=True, start='multistart') -> PlanResult

    Plan the pumping cycle of SPEC §7 on ``model`` (kite_exudyn.params.Model). ``method`` is 'scp'
    (cvxpy SCP, homotopy from the equilibrium, or one run from ``warm_start``: a Trajectory or
    U[N+1, 2]) or 'nlp' (scipy SLSQP multistart). Unknown options raise TypeError.
    """
    unknown = set(options) - _PLAN_OPTIONS
    if unknown:
        raise TypeError(f"plan(): unknown option(s) {', '.join(sorted(unknown))}")
    pm = PointMassModel.from_model(model)
    segments = options.get("segments") or pm.segments
    t0 = time.perf_counter()
    if method == "scp":
        pr = PumpingCycleProblem(pm, segments=segments, intervals_per_segment=options.get("intervals_per_segment", 2))
        kw = {"solver": options.get("solver") or "CLARABEL", "verbose": options.get("verbose", True)}
        if options.get("max_iterations"):
            kw["max_iterations"] = int(options["max_iterations"])
        ws = options.get("warm_start")
        warm = None
        if ws is not None:
            if isinstance(ws, Trajectory):
                U = np.stack([ws.theta_at(pr.t_nodes), ws.tension_at(pr.t_nodes)], axis=1)
            else:
                U = np.asarray(ws, dtype=float)
            warm = (None, U)
        r = solve_scp(pr, SCPOptions(**kw), warm_start=warm, on_iteration=options.get("on_iteration"),
                      start=options.get("start", "multistart"))
        nodes = pr.node_states(r.X)
        return PlanResult(t_s=pr.t_nodes, theta_rad=r.U[:, 0], tension_N=r.U[:, 1], node_states=nodes,
                          energy_J=r.energy_J, method="scp", iterations=r.iterations,
                          wall_s=time.perf_counter() - t0, max_constraint_violation=_physical_violation(r.violations),
                          status=r.status, message=r.message, point_mass_model=pm.to_dict(), start=r.start,
                          history=r.history, starts=r.starts)
    if method == "nlp":
        kw = {}
        if options.get("max_iterations"):
            kw["max_iterations"] = int(options["max_iterations"])
        r = solve_nlp(pm, segments=segments, steps=options.get("nlp_steps"), verbose=options.get("verbose", True), **kw)
        return PlanResult(t_s=r.t_nodes, theta_rad=r.U[:, 0], tension_N=r.U[:, 1], node_states=r.Xn,
                          energy_J=r.energy_J, method="nlp", iterations=r.iterations,
                          wall_s=time.perf_counter() - t0, max_constraint_violation=r.max_violation,
                          status=r.status, message=r.message, point_mass_model=pm.to_dict(), start=r.start,
                          starts=r.starts)
    raise ValueError(f"method: expected 'scp' or 'nlp', got {method!r}")


def _physical_violation(v: dict) -> float:
    """Largest violation over the constraint groups, each in its own unit (m, m/s, rad, N)."""
    return float(max(v.values())) if v else 0.0
