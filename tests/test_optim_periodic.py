"""The periodic pumping cycle: x(t1) = x(t0) with the start free in the paper's box, checked by an independent
re-integration; the paper's problem unchanged by the option."""

import numpy as np
import pytest

from kite_exudyn.params import load_model
from optim import PointMassModel, PumpingCycleProblem, plan, reintegrate, trajectory_from_dict
from optim.scp import project_controls


@pytest.fixture(scope="module")
def model():
    return load_model()


@pytest.fixture(scope="module")
def periodic(model):
    pm = PointMassModel.from_model(model)
    pr = PumpingCycleProblem(pm, segments=8)
    _, U = pr.switch_guess(16.0, reel_in_theta_rad=-0.5, reel_out_tension_N=400.0, reel_in_tension_N=60.0)
    return plan(model, segments=8, periodic=True, warm_start=U, max_iterations=150)


def test_periodic_plan_returns_to_its_start(model, periodic):
    r = periodic
    assert r.status in ("optimal", "max_iterations"), r.message          # feasible (max_iterations: at the cap)
    pm = PointMassModel(**r.point_mass_model)
    x0 = r.node_states[0]
    # the start is free inside the paper's box around (y0, z0) ...
    assert abs(x0[0] - pm.y0_m) <= pm.terminal_y_tol_m + 1e-9 and abs(x0[1] - pm.z0_m) <= pm.terminal_z_tol_m + 1e-9
    # ... the inputs exactly cyclic ...
    assert r.theta_rad[-1] == r.theta_rad[0] and r.tension_N[-1] == r.tension_N[0]
    # ... and an independent integration (solve_ivp Radau, rtol 1e-10) of the controls from x0 comes back to x0: the
    # collocation's periodicity (1 cm) plus its discretisation error against the reference (order 5 on 0.5 s
    # intervals, measured ~1e-3 m on the default problem): 3 cm / 3 cm/s
    ri = reintegrate(pm, r.t_s, np.column_stack([r.theta_rad, r.tension_N]), x0=x0)
    assert np.allclose(ri["final_state"], x0, rtol=0, atol=3e-2)
    assert ri["energy_J"] == pytest.approx(r.energy_J, rel=2e-3)
    assert r.energy_J > 5000.0                                    # a pumping cycle, not the trivial hold


def test_periodic_trajectory_file_round_trip(periodic):
    d = periodic.to_json()
    assert d["periodic"] is True
    tr = trajectory_from_dict(d)
    assert tr.periodic is True
    assert tr.y_m[0] == periodic.node_states[0, 0]


def test_the_papers_problem_is_the_default(model):
    pm = PointMassModel.from_model(model)
    pr = PumpingCycleProblem(pm, segments=4)
    assert pr.periodic is False and np.array_equal(pr.x0, pm.x0)
    assert "periodic" not in pr.tolerance_scales()
    U = np.array([[0.1, 50.0]] * 5)
    U[-1] = [0.3, 80.0]
    P = project_controls(pm, U)
    assert P[-1, 1] == pytest.approx(U[0, 1] + pm.cyclic_tension_tol_N)   # the paper's cyclic tolerance, not equality
    assert np.array_equal(project_controls(pm, U, periodic=True)[-1], U[0])
