"""The planner's result: the plan (a :class:`kite_exudyn.trajectory.Trajectory` through ``.trajectory``) and the record
of the run that found it (method, iterations, starts, history, status).

Entry points: :class:`PlanResult`, :class:`SCPResult` (one local SCP run's result), :data:`PAPER_ENERGY_J`,
:func:`physical_violation`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from kite_exudyn.comparison import PAPER
from kite_exudyn.frames import dcm_from_euler
from kite_exudyn.trajectory import Trajectory, trajectory_from_dict

from .outcome import Outcome
from .pointmass import PointMassModel

__all__ = ["PlanResult", "SCPResult", "PAPER_ENERGY_J", "physical_violation"]

#: the paper's optimum on the simplified model (SPEC §10): 19.6 kJ over 40 s (490 W)
PAPER_ENERGY_J = PAPER["plan_energy_J"]


@dataclass
class SCPResult(Outcome):
    """Result of an SCP run: states X[P, 4] at the collocation points, nodal controls U[N+1, 2].

    status: 'optimal' | 'infeasible' | 'max_iterations' | 'solver_error'; stop: the condition that
    ended the run ('converged', 'trust_region', 'iteration_limit', 'solver_error', 'infeasible');
    message in words. energy_J (J), max_violation (tolerance units, <= 1 is feasible), violations
    (per group, own units), iterations (subproblems solved), wall_s (s), subproblem_s (s per
    iteration), virtual_control_norm (sum of the last subproblem's buffers, scaled units), history
    (one dict per iteration), start (name of the start), starts (records of every start of a
    globalised plan).

    >>> from kite_exudyn.params import load_model
    >>> from optim import PointMassModel, PumpingCycleProblem, solve_scp
    >>> pr = PumpingCycleProblem(PointMassModel.from_model(load_model()), segments=3)
    >>> res = solve_scp(pr)
    >>> res.U.shape, res.X.shape        # N+1 = 4 nodes; 3 segments x 2 intervals x 3 Radau points
    ((4, 2), (18, 4))
    >>> res.status, res.max_violation <= 1, len(res.history) == res.iterations
    ('optimal', True, True)
    """

    X: np.ndarray
    U: np.ndarray
    max_violation: float
    violations: dict
    history: list = field(default_factory=list)
    stop: str = ""
    subproblem_s: list = field(default_factory=list)
    virtual_control_norm: float = 0.0


@dataclass
class PlanResult(Outcome):
    """Result of :func:`plan`: nodal controls and node states, energy (J), status, figures.

    ``stop`` names the stopping condition of the final local run (:mod:`optim.scp`);
    ``starts`` holds one record per local run of the globalised plan (stage, grid, start, energy,
    status, iterations, wall time); ``subproblem_s`` the QP time per iteration of the final run.
    ``to_json()`` returns the trajectory-file dict (:mod:`kite_exudyn.trajectory`).

    A quick 3-segment plan (3 starts on 2 segments, the best refined on 3): its trajectory record carries the
    same controls and energy, and the average power is the energy over the paper's 40 s cycle:

    >>> from kite_exudyn.params import load_model
    >>> from optim import GlobalOptions, plan
    >>> res = plan(load_model(), segments=3, global_options=GlobalOptions(levels=(2,), explore_starts=2, keep=(1,)))
    >>> print(res.status, f"{res.energy_J / 1e3:.2f} kJ", f"{res.average_power_W:.0f} W")
    optimal 4.36 kJ 109 W
    >>> tr = res.trajectory
    >>> tr.energy_J == res.energy_J, tr.tension_N.tolist() == res.tension_N.tolist(), tr.duration_s
    (True, True, 40.0)
    >>> print(f"{res.energy_J / PAPER_ENERGY_J:.0%} of the paper's 40-segment optimum")
    22% of the paper's 40-segment optimum
    """

    t_s: np.ndarray
    theta_rad: np.ndarray
    tension_N: np.ndarray
    node_states: np.ndarray
    method: str
    max_constraint_violation: float
    point_mass_model: dict
    history: list = field(default_factory=list)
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




def physical_violation(v: dict) -> float:
    """Largest violation over the constraint groups, each in its own unit (m, m/s, rad, N)."""
    return float(max(v.values())) if v else 0.0
