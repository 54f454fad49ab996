"""The planner never reports 'optimal' for a plan that breaks a constraint of its own problem.

Every plan reported optimal is re-integrated here with scipy's solve_ivp (Radau, tight tolerances) from
its nodal controls (piecewise linear in time), and every constraint of SPEC §7 is checked on that
independent trajectory: |alpha| <= alpha_max (alpha from its closed form, at the problem's collocation
points, where the problem constrains it, and at t = 0, where the kite is at rest and alpha = theta), the terminal box, the input bounds and
the cyclic input tolerances. The problems are coarse (10 s cycles on 1 s segments) so the test costs
seconds; they include variants whose bounds are active (a low tension cap, a small alpha_max, narrow
pitch bounds).
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from kite_exudyn.params import load_model
from optim import GlobalOptions, PointMassModel, PumpingCycleProblem, plan
from optim.problem import initial_layer_s

DEG = math.pi / 180.0
VARIANTS = {
    "default": {},
    "tension cap 300 N": {"optimisation__tension_max_N": 300.0},
    "alpha_max 15 deg": {"optimisation__alpha_max_rad": 15 * DEG},
    "pitch +-25 deg": {"optimisation__theta_min_rad": -25 * DEG, "optimisation__theta_max_rad": 25 * DEG},
}


def _short(model, change):
    return model.replace(optimisation__duration_s=10.0, optimisation__segments=10, **change)


def _alpha(pm, x, theta):
    """Closed form of alpha for a pitch about the span axis: alpha = theta - (direction of the apparent
    velocity v = r' + U(z) y_hat), wrapped to (-pi, pi]."""
    vy = x[2] + pm.wind_reference_m_s * (max(x[1], 1e-3) / pm.wind_reference_height_m) ** pm.wind_exponent
    a = theta - math.atan2(x[3], vy)
    return (a + math.pi) % (2 * math.pi) - math.pi


def _integrate(pm, t_nodes, U, t_check):
    """solve_ivp (Radau) of the controls U at t_nodes, segment by segment: (end state, alpha at t_check)."""
    x = pm.x0.copy()
    alpha = np.full(len(t_check), np.nan)
    for k in range(len(t_nodes) - 1):
        ta, tb, ua, ub = t_nodes[k], t_nodes[k + 1], U[k], U[k + 1]

        def u(t):
            return ua + (ub - ua) * (t - ta) / (tb - ta)

        sol = solve_ivp(lambda t, s: pm.rhs(s, u(t)), (ta, tb), x, method="Radau", rtol=1e-10, atol=1e-9,
                        dense_output=True)
        assert sol.success, sol.message
        inside = (t_check > ta) & (t_check <= tb)
        for i in np.flatnonzero(inside):
            alpha[i] = _alpha(pm, sol.sol(t_check[i]), u(t_check[i])[0])
        x = sol.y[:, -1]
    return x, alpha


@pytest.fixture(scope="module")
def plans():
    base = load_model()
    opts = GlobalOptions(levels=(5,), explore_starts=1, keep=(1,))
    out = {}
    for name, change in VARIANTS.items():
        m = _short(base, change)
        out[name] = (PointMassModel.from_model(m), plan(m, global_options=opts))
    return out


def test_some_coarse_plans_are_optimal(plans):
    # the check below must not pass vacuously
    assert sum(p.status == "optimal" for _, p in plans.values()) >= 3


def _reintegrated(plans, name):
    pm, p = plans[name]
    if p.status != "optimal":
        pytest.skip(f"{name}: status {p.status} (not claimed optimal, nothing to check)")
    U = np.column_stack([p.theta_rad, p.tension_N])
    # the planner's own problem (its first segment graded for the layer after the release at rest)
    t_points = PumpingCycleProblem(pm, segments=len(U) - 1, first_interval_s=initial_layer_s(pm)).t_points
    x_end, alpha = _integrate(pm, p.t_s, U, t_points)
    return pm, U, x_end, alpha


# Tolerances: the problem's own (PumpingCycleProblem.tolerance_scales): alpha 1e-3 rad at its collocation
# points, terminal box 1e-2 m, input bounds 1e-6 rad and 1e-4 N, cyclic inputs 1e-3 rad and 1e-2 N.
# At t = 0 the kite is at rest, so alpha = theta(0): that bound is active in these plans (theta(0) = alpha_max).
@pytest.mark.parametrize("name", list(VARIANTS))
def test_an_optimal_plan_meets_alpha_input_and_cyclic_constraints_when_reintegrated(plans, name):
    pm, U, x_end, alpha = _reintegrated(plans, name)
    assert abs(U[0, 0]) <= pm.alpha_max_rad + 1e-3
    worst = float(np.max(np.abs(alpha)))
    assert worst <= pm.alpha_max_rad + 1e-3, f"{name}: max |alpha| {worst / DEG:.4f} deg"
    assert np.all(U[:, 0] <= pm.theta_max_rad + 1e-6) and np.all(U[:, 0] >= pm.theta_min_rad - 1e-6)
    assert np.all(U[:, 1] <= pm.tension_max_N + 1e-4) and np.all(U[:, 1] >= pm.tension_min_N - 1e-4)
    assert abs(U[-1, 0] - U[0, 0]) <= pm.cyclic_theta_tol_rad + 1e-3
    assert abs(U[-1, 1] - U[0, 1]) <= pm.cyclic_tension_tol_N + 1e-2


# The terminal box failed this test on a uniform mesh (2 Radau intervals per 1 s segment): the stiff layer after
# the release at rest with theta(0) = +-alpha_max, far from trim, was not resolved; re-integrated, plans that ended
# on the box edge were 1.9 to 2.9 cm outside it (the default 40 s plan 9.1 cm). The planner's first segment is now
# graded from the fastest mode's time constant at rest (optim.problem.initial_layer_s, graded_intervals).
def test_every_optimal_plan_ends_in_the_terminal_box_when_reintegrated(plans):
    outside = {}
    for name, (pm, p) in plans.items():
        if p.status != "optimal":
            continue
        _, _, x_end, _ = _reintegrated(plans, name)
        excess = max(abs(x_end[0] - pm.y0_m) - pm.terminal_y_tol_m, abs(x_end[1] - pm.z0_m) - pm.terminal_z_tol_m)
        if excess > 1e-2:
            outside[name] = excess
    assert not outside, f"re-integrated end outside the terminal box by (m): {outside}"


def test_an_iteration_capped_plan_is_not_reported_optimal_unless_it_is(plans):
    # a cap of 2 iterations per run cannot converge the SCP: the status must say so
    m = _short(load_model(), {})
    p = plan(m, max_iterations=2, global_options=GlobalOptions(levels=(5,), explore_starts=1, keep=(1,)))
    assert p.status != "optimal"
