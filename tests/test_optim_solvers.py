"""optim SCP and NLP: independent re-integration, SCP vs scipy NLP, warm start, infeasible problem.

Reduced configuration (N = 10 segments over the full 40 s) so that the file runs in about a minute;
the default N = 40 comparison lives in bench/planner.py, the robustness over starts and models in
bench/planner_robustness.py.
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from kite_exudyn.params import load_model
from optim import PointMassModel, PumpingCycleProblem, SCPOptions, plan, solve_nlp, solve_scp, trim

N = 10


@pytest.fixture(scope="module")
def model():
    return load_model()


@pytest.fixture(scope="module")
def pm(model):
    return PointMassModel.from_model(model)


@pytest.fixture(scope="module")
def scp(model):
    return plan(model, method="scp", segments=N, verbose=False)


def _switch_guesses(pm, n, fractions):
    """Structured starts (name, U[n+1, 2]): reel out at 0.8 x the pitch bound and half the tension bound until
    fraction x t1, then reel in at zero pitch and the least tension; both ends at the trim inputs (cyclic)."""
    tr = trim(pm)
    t = np.linspace(0, pm.duration_s, n + 1)
    out = []
    for f in fractions:
        out_phase = t < f * pm.duration_s
        U = np.column_stack([np.where(out_phase, 0.8 * min(pm.alpha_max_rad, pm.theta_max_rad), 0.0),
                             np.where(out_phase, 0.5 * pm.tension_max_N, pm.tension_min_N)])
        U[0] = U[-1] = [tr.theta_rad, tr.tension_N]
        out.append((f"switch {f * pm.duration_s:g} s", U))
    return out


@pytest.fixture(scope="module")
def nlp(pm):
    # two structured starts (the equilibrium start is slow and ends poorer; it is covered by
    # test_nlp_default_start_is_the_equilibrium_alone and by the bench)
    return solve_nlp(pm, segments=N, guesses=_switch_guesses(pm, N, (0.4, 0.5)))


def _resimulate(pm, t, theta, tension):
    """Own solve_ivp (Radau, tight) of the SPEC §7 point mass with piecewise-linear inputs."""
    def u(tt):
        return np.array([np.interp(tt, t, theta), np.interp(tt, t, tension)])

    def f(tt, s):
        uu = u(tt)
        return np.concatenate([pm.rhs(s[:4], uu), [pm.radial_power(s[:4], uu)]])

    s = np.concatenate([pm.x0, [0.0]])
    amax = abs(theta[0])
    for k in range(len(t) - 1):
        ts = np.linspace(t[k], t[k + 1], 41)
        sol = solve_ivp(f, (t[k], t[k + 1]), s, method="Radau", rtol=1e-10, atol=1e-9, t_eval=ts)
        assert sol.success
        uu = np.array([u(tt) for tt in ts])
        amax = max(amax, float(np.max(np.abs(pm.alpha(sol.y[:4].T, uu)))))
        s = sol.y[:, -1]
    return s[4], s[:4], amax


def _violation(pm, theta, tension, xe, amax):
    """Largest constraint excess of a re-integrated trajectory (m for the box, else scaled to m)."""
    return max(0.0, abs(xe[0] - pm.y0_m) - pm.terminal_y_tol_m, abs(xe[1] - pm.z0_m) - pm.terminal_z_tol_m,
               (amax - pm.alpha_max_rad) * 400, (abs(theta[-1] - theta[0]) - pm.cyclic_theta_tol_rad) * 100,
               abs(tension[-1] - tension[0]) - pm.cyclic_tension_tol_N,
               np.max(theta - pm.theta_max_rad) * 100, np.max(pm.theta_min_rad - theta) * 100,
               np.max(tension - pm.tension_max_N), np.max(pm.tension_min_N - tension))


def _check(pm, t, theta, tension, energy):
    E, xe, amax = _resimulate(pm, np.asarray(t), np.asarray(theta), np.asarray(tension))
    # the solvers' energies are their own discretisations' (collocation / Radau steps on 4 s segments) against this
    # Radau at rtol 1e-10: measured 1.8e-4 relative (SCP); 5e-3 allows the sensitive dive below
    assert E == pytest.approx(energy, rel=5e-3)
    v = _violation(pm, np.asarray(theta), np.asarray(tension), xe, amax)
    # 0.2 m on the terminal box (0.5 mrad on alpha, 2 mrad / 0.2 N cyclic): the end point of these
    # trajectories moves by ~0.1 m between 1e-4-accurate integrations (a sensitive dive at the
    # alpha limit), so this is the discretisation error of the solvers' own integrators
    assert v <= 0.2
    return E, v


def test_scp_reintegrates(pm, scp):
    assert scp.status == "optimal"
    assert scp.energy_J > 15000
    _check(pm, scp.t_s, scp.theta_rad, scp.tension_N, scp.energy_J)


def test_nlp_reintegrates(pm, nlp):
    assert nlp.status == "optimal"
    _check(pm, nlp.t_nodes, nlp.U[:, 0], nlp.U[:, 1], nlp.energy_J)


def test_scp_matches_the_best_nlp_optimum(pm, scp, nlp):
    E_s, v_s = _check(pm, scp.t_s, scp.theta_rad, scp.tension_N, scp.energy_J)
    E_n, v_n = _check(pm, nlp.t_nodes, nlp.U[:, 0], nlp.U[:, 1], nlp.energy_J)
    assert E_s >= 0.99 * E_n
    assert v_s <= max(v_n, 0.02)


def test_scp_plan_starts_from_the_equilibrium_and_records_every_run(scp):
    # the globalised plan's first run is the paper's equilibrium start; every run is recorded
    assert scp.starts[0]["start"] == "equilibrium" and scp.starts[0]["stage"] == "explore"
    assert {r["stage"] for r in scp.starts} == {"explore", "refine"}
    final = [r for r in scp.starts if r["segments"] == N and r["feasible"]]
    best = max(final, key=lambda r: r["energy_J"])
    assert best["energy_J"] == scp.energy_J and best["start"] == scp.start and scp.stop == "converged"
    assert scp.iterations == sum(r["iterations"] for r in scp.starts)
    assert len(scp.subproblem_s) == best["iterations"] and min(scp.subproblem_s) > 0


def test_nlp_default_start_is_the_equilibrium_alone(pm):
    # no tuned switch-time grid any more: the globalisation supplies the other starts (what ran is in the result)
    r = solve_nlp(pm, segments=4, max_iterations=1)
    assert [st["start"] for st in r.starts] == ["equilibrium"]


def test_warm_start_from_the_optimum_converges_at_once(model, scp):
    U = np.stack([scp.theta_rad, scp.tension_N], axis=1)
    r = plan(model, method="scp", segments=N, warm_start=U, verbose=False)
    assert r.status == "optimal"
    assert r.iterations <= 2
    # restarted at its own optimum, the SCP stops after at most two steps within its stopping tolerance (predicted
    # gain 1e-5 (1 + |E|)) and the QP solver's gap (1e-8): measured 6e-6 relative; 1e-4
    assert r.energy_J == pytest.approx(scp.energy_J, rel=1e-4)


def test_on_iteration_callback_gets_the_documented_fields(model):
    seen = []
    plan(model, method="scp", segments=4, max_iterations=3, start="equilibrium", on_iteration=seen.append,
         verbose=False)
    assert seen
    keys = {"iteration", "t_s", "y_m", "z_m", "theta_rad", "tension_N", "energy_J", "violation",
            "trust_radius", "subproblem_s"}
    assert keys <= set(seen[0])
    assert len(seen[0]["theta_rad"]) == 5


def test_zero_tension_is_reported_infeasible(model):
    m = model.replace(optimisation__tension_max_N=0.0)
    pr = PumpingCycleProblem(PointMassModel.from_model(m), segments=5)
    r = solve_scp(pr, SCPOptions(max_iterations=40, verbose=False), start="equilibrium")
    assert r.status == "infeasible"
    assert "terminal" in r.message
    assert r.iterations <= 40


def test_plan_rejects_unknown_options_and_methods(model):
    with pytest.raises(TypeError, match="segmnts"):
        plan(model, segmnts=3)
    with pytest.raises(ValueError, match="method"):
        plan(model, method="magic")
