"""optim.globalise and the SCvx discipline of optim.scp: the equilibrium trap is escaped, a problem
with a closed-form optimum is solved to it, infeasible problems end infeasible, the plan's records.
"""

import math

import numpy as np
import pytest

from kite_exudyn.params import load_model
from optim import GlobalOptions, PointMassModel, PumpingCycleProblem, SCPOptions, plan, plan_global, solve_scp
from optim.globalise import random_start, resample, sobol_starts
from optim.scp import project_controls


@pytest.fixture(scope="module")
def model():
    return load_model()


def _constant_tension_model(model, tension_N=61.0):
    return model.replace(optimisation__tension_min_N=tension_N, optimisation__tension_max_N=tension_N)


def _corner_energy(pm, tension_N):
    """Closed form: with T held constant, E = int T d|r|/dt dt = T (|r(t1)| - |r(0)|), largest at the
    terminal-box corner farthest from the winch (y0 - dy, z0 + dz) (y0 < 0 < z0)."""
    far = math.hypot(pm.y0_m - pm.terminal_y_tol_m, pm.z0_m + pm.terminal_z_tol_m)
    return tension_N * (far - math.hypot(pm.y0_m, pm.z0_m))


def test_the_trivial_equilibrium_stationary_point_is_escaped(model):
    # From the trim inputs the kite can only drift inside the terminal box at the trim tension:
    # that trivial point is worth at most T_eq (|r_corner| - |r0|) = 547 J (closed form above).
    # The local SCP (exact reduced curvature, second-order correction) leaves it by itself.
    pm = PointMassModel.from_model(model)
    trivial = _corner_energy(pm, 61.0)
    assert trivial < 600
    r = solve_scp(PumpingCycleProblem(pm, segments=10), SCPOptions(), start="equilibrium")
    assert r.status == "optimal" and r.stop == "converged"
    assert r.energy_J > 5 * trivial


@pytest.mark.parametrize("segments", [4, 10])
def test_constant_tension_problem_is_solved_to_its_closed_form(model, segments):
    m = _constant_tension_model(model)
    pm = PointMassModel.from_model(m)
    E_star = _corner_energy(pm, 61.0)
    res = plan(m, segments=segments)
    assert res.status == "optimal"
    # Tolerance: the stopping test leaves at most pred_tol (1 + |phi|) = 1e-5 x 1.55 kJ = 0.016 J of
    # predicted gain, and a feasible end point may lie up to one tolerance unit (1e-2 m, problem
    # .tolerance_scales) outside the box in y and z: T (0.01 + 0.01) m = 1.2 J. The collocation
    # quadrature of d|r|/dt (order 5 on intervals of 2 s or more, |r| nearly constant) adds < 1e-3 J.
    assert res.energy_J == pytest.approx(E_star, abs=0.016 + 61.0 * 0.02 + 1e-3)
    y_T, z_T = res.node_states[-1, :2]
    assert abs(y_T - (pm.y0_m - pm.terminal_y_tol_m)) <= 0.02 and abs(z_T - (pm.z0_m + pm.terminal_z_tol_m)) <= 0.02


def test_infeasible_problem_ends_infeasible_through_the_globalised_plan(model):
    m = model.replace(optimisation__tension_max_N=0.0)   # no tether force: the kite cannot come back
    res = plan(m, segments=3, max_iterations=10, global_options=GlobalOptions(explore_starts=3))
    assert res.status == "infeasible"
    assert "terminal" in res.message
    assert all(not r["feasible"] for r in res.starts)


def test_result_reports_stop_condition_buffers_and_subproblem_times(model):
    pm = PointMassModel.from_model(model)
    pr = PumpingCycleProblem(pm, segments=5)
    seen = []
    r = solve_scp(pr, SCPOptions(), start="equilibrium", on_iteration=seen.append)
    assert r.stop == "converged" and r.status == "optimal"
    assert len(r.subproblem_s) >= r.iterations - 2 and all(s > 0 for s in r.subproblem_s)
    # SCvx: the buffers (virtual controls of the nonconvex constraints) are zero at convergence,
    # up to the QP solver's accuracy (Clarabel's default gap tolerance 1e-8, merit units)
    assert r.virtual_control_norm <= SCPOptions().buffer_tol * SCPOptions().mu
    for key in ("virtual_control_norm", "dynamics_defect", "subproblem_s", "accepted", "ratio", "mu", "start",
                "worst_constraint", "iteration", "trust_radius"):
        assert key in seen[-1]
    # every iterate is a trajectory: collocation defects at Newton's tolerance (1e-11 m, m/s) up to
    # rounding of states ~1e3 m (1e3 x 2.2e-16 x a few operations ~ 1e-12)
    assert max(h["dynamics_defect"] for h in r.history) < 1e-9


def test_plan_global_progress_and_records(model):
    pm = PointMassModel.from_model(model)
    prog = []
    g = plan_global(pm, method="scp", segments=6, options=GlobalOptions(levels=(3,), explore_starts=3, keep=(2,)),
                    on_progress=prog.append)
    assert [p["stage"] for p in prog] == ["explore"] * 4 + ["refine"] * 2
    assert prog[0]["start"] == "equilibrium" and prog[0]["starts"] == 4 and prog[-1]["segments"] == 6
    # the best so far never decreases and ends at the plan's energy
    best = [p["best_energy_J"] for p in prog]
    assert all(b2 >= b1 for b1, b2 in zip(best, best[1:]))
    assert best[-1] == pytest.approx(g.best_record.energy_J, rel=1e-12)
    assert g.iterations == sum(r.iterations for r in g.records)


def test_starts_lie_in_the_input_box_and_are_deterministic(model):
    pm = PointMassModel.from_model(model)
    a, b = sobol_starts(pm, 5, 4, seed=0), sobol_starts(pm, 5, 4, seed=0)
    assert all(np.array_equal(x, y) for x, y in zip(a, b)) and len(a) == 5
    U = np.vstack(a + [random_start(pm, 3, 4)])
    assert np.all(U[:, 0] >= pm.theta_min_rad) and np.all(U[:, 0] <= pm.theta_max_rad)
    assert np.all(U[:, 1] >= pm.tension_min_N) and np.all(U[:, 1] <= pm.tension_max_N)
    P = project_controls(pm, U[:5])
    assert abs(P[0, 0]) <= pm.alpha_max_rad and abs(P[-1, 1] - P[0, 1]) <= pm.cyclic_tension_tol_N


def test_resample_is_exact_for_piecewise_linear_controls():
    # a piecewise-linear control on 4 segments is represented exactly on 8 or 20 segments
    U = np.array([[0.0, 10.0], [0.2, 300.0], [-0.1, 0.0], [0.3, 500.0], [0.0, 20.0]])
    fine = resample(U, 20)
    assert np.allclose(resample(fine, 4), U, rtol=0, atol=1e-12)   # interp of exact nodes: rounding only
    assert np.allclose(fine[::5], U, rtol=0, atol=1e-12)
