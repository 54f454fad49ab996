"""optim: pumping-cycle trajectory planning on the simplified planar point-mass model (SPEC §7).

Entry points, by role:

- model: :class:`PointMassModel` (``PointMassModel.from_model(model)``), :func:`trim`;
- problem: :class:`PumpingCycleProblem` (Radau IIA collocation), :func:`reintegrate` (solve_ivp check);
- solvers: :func:`solve_scp` / :class:`SCPOptions` (the SCP, the planner: its QP to Clarabel directly, cvxpy the
  reference), :func:`solve_nlp`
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

from .pointmass import PointMassModel, TrimResult, trim
from .problem import PumpingCycleProblem, reintegrate
from .scp import SCPOptions, SCPSolver, solve_scp
from .nlp import NLPResult, solve_nlp
from .globalise import GlobalOptions, GlobalResult, plan_global, random_start
from kite_exudyn.trajectory import (Trajectory, TrajectoryError, read_trajectory, trajectory_from_dict, write_trajectory)
from .outcome import Outcome
from .result import PAPER_ENERGY_J, PlanResult, SCPResult
from .planar import plan_planar
from .crosswind import plan_crosswind

__all__ = ["PointMassModel", "TrimResult", "trim", "PumpingCycleProblem", "reintegrate", "SCPOptions",
           "SCPResult", "SCPSolver", "solve_scp", "NLPResult", "solve_nlp", "GlobalOptions", "GlobalResult",
           "plan_global", "random_start", "Trajectory", "TrajectoryError", "read_trajectory", "trajectory_from_dict",
           "write_trajectory",
           "Outcome", "PlanResult", "plan", "PAPER_ENERGY_J"]

_PLAN_OPTIONS = {"segments", "solver", "max_iterations", "warm_start", "on_iteration", "verbose",
                 "intervals_per_segment", "nlp_steps", "start", "on_progress", "global_options", "pattern",
                 "planar_plan", "guesses", "periodic"}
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
    ``periodic=True`` plans the periodic variant (x(t1) = x(t0), the initial state free in the paper's box; planar,
    SCP; crosswind too) for repeated cycles; the paper's problem stays the default.
    ``pattern='crosswind'`` plans the 3-D crosswind cycle instead (:mod:`optim.crosswind`; it also takes
    ``planar_plan`` and ``guesses``, see :func:`optim.crosswind.plan_crosswind`).
    Unknown options raise TypeError.
    """
    unknown = set(options) - _PLAN_OPTIONS
    if unknown:
        raise TypeError(f"plan(): unknown option(s) {', '.join(sorted(unknown))}")
    pattern = options.get("pattern", "planar") or "planar"
    if pattern == "crosswind":
        return plan_crosswind(model, method=method, **{k: v for k, v in options.items() if k != "pattern"})
    if pattern != "planar":
        raise ValueError(f"pattern: expected 'planar' or 'crosswind', got {pattern!r}")
    extra = sorted(k for k in _CROSSWIND_ONLY if options.get(k) is not None)
    if extra:
        raise TypeError(f"plan(): option(s) {', '.join(extra)} need pattern='crosswind'")
    return plan_planar(model, method=method,
                       **{k: v for k, v in options.items() if k not in _CROSSWIND_ONLY and k != "pattern"})
