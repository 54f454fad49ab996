"""kite_exudyn.fastkernel against the pure-law modules (the independent reference), to 1e-12 relative.

Each law on random inputs: the strip law (AeroSurfaces.evaluate), the wind (Wind.velocity), the DCM PID
(DcmPid.torque_and_rate with desired_dcm), the tether (tether.force_on_kite), Exudyn's Euler-parameter
kinematics; then the whole pass (FastFlight, plain Python and compiled) against FlightLoads' numpy
reference pass on random states, with and without elastic twist; and the FlightLoads cache checked
against a full state comparison during a real solve.
"""

from __future__ import annotations

import numpy as np
import pytest

from kite_exudyn import load_model
from kite_exudyn import fastkernel as fk
from kite_exudyn.aero import AeroSurfaces
from kite_exudyn.control import DcmPid, desired_dcm
from kite_exudyn.tether import force_on_kite
from kite_exudyn.wind import Wind

RTOL = 1e-12
COMPILED = [False] + ([True] if fk.kernel_nb is not None else [])


def close(a, b, rtol=RTOL):
    """max |a - b| <= rtol * max |a| (relative to the field's scale; exact zeros must stay zero-ish)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    assert a.shape == b.shape, (a.shape, b.shape)
    scale = max(np.max(np.abs(a)) if a.size else 0.0, 1e-300)
    err = np.max(np.abs(a - b)) / scale if a.size else 0.0
    assert err <= rtol, f"relative error {err:.3e} > {rtol:g}"


@pytest.fixture(scope="module")
def model():
    return load_model()


def random_rotation(rng):
    Q, R = np.linalg.qr(rng.normal(size=(3, 3)))
    Q = Q * np.sign(np.diag(R))
    if np.linalg.det(Q) < 0:
        Q[:, 0] = -Q[:, 0]
    return Q


def test_aero_point_matches_evaluate(model):
    sf = AeroSurfaces.from_model(model)
    rng = np.random.default_rng(3)
    fns = [fk.aero_point] + ([fk.aero_point_nb] if fk.kernel_nb is not None else [])
    for trial in range(200):
        n = sf.n_points
        scale = 10.0 ** rng.uniform(-2, 1.5)                       # airspeeds from cm/s to ~30 m/s
        v_qc = rng.normal(size=(n, 3)) * scale
        v_mc = v_qc + rng.normal(size=(n, 3)) * 0.3 * scale
        C = [random_rotation(rng) for _ in range(n)]
        e_s = np.array([c[:, 0] for c in C])
        e_c = np.array([c[:, 1] for c in C])
        x = rng.normal(size=(n, 3)) * np.array([1.0, 20.0, 0.5])
        rho, om = 1.225 * rng.uniform(0.8, 1.2), rng.uniform(1.0, 100.0)
        ref = sf.evaluate(v_qc, v_mc, e_s, e_c, x, rho, om)
        for fn in fns:
            rows = np.array([fn(*v_qc[k], *v_mc[k], *e_s[k], *e_c[k], *x[k], sf.area_m2[k], sf.C2[k], sf._bC1[k],
                                sf.drag_a[k], sf.drag_b[k], sf._side[k], sf._inv_b[k], 0.5 * rho, om, sf.u_min_m_s)
                             for k in range(n)])
            close(ref.force_N, rows[:, 0:3])
            close(ref.state_rate, rows[:, 3:6])
            close(ref.alpha_qc_rad, rows[:, 6])
            close(ref.C_L, rows[:, 7])
            close(ref.lift_N, rows[:, 8:11])
            close(ref.drag_N, rows[:, 11:14])
            close(ref.C_D, rows[:, 14])
            close(ref.airspeed_m_s, rows[:, 15])


@pytest.mark.parametrize("gusts,shear", [(True, True), (False, True), (True, False), (False, False)])
def test_fast_wind_matches_velocity(model, gusts, shear):
    w = Wind.from_model(model, seed=4, duration_s=20.0, gusts=gusts, shear=shear)
    fw = fk.FastWind(w)
    rng = np.random.default_rng(5)
    for t in rng.uniform(max(w.t_min_s, -5.0), min(w.t_max_s, 25.0), 300):
        P = rng.uniform([-50, -900, 0.5], [50, 0, 600], size=(10, 3))
        g = fw.gust(t)
        fast = np.array([(g[0], g[1] - fw.shear_speed(p[2]), g[2]) for p in P])
        close(w.velocity(t, P), fast)


def test_fast_wind_errors_as_pure_module(model):
    w = Wind.from_model(model, seed=0, duration_s=5.0)
    fw = fk.FastWind(w)
    with pytest.raises(ValueError, match="outside the sampled range"):
        fw.gust(w.t_max_s + 1.0)
    with pytest.raises(ValueError, match="not above the ground"):
        fw.shear_speed(-1.0)


@pytest.mark.parametrize("per_axis", [False, True])
def test_fast_pid_matches_dcm_pid(model, per_axis):
    pid = DcmPid.from_model(model)
    if per_axis:
        pid = DcmPid(np.array([1.0, 2.0, 3.0]) * pid.kp_N_m, np.array([0.5, 1.0, 2.0]) * pid.kd_N_m_s,
                     np.array([3.0, 1.0, 0.2]) * pid.ki_N_m_s, pid.k_s)
    fp = fk.FastPid(pid)
    rng = np.random.default_rng(6)
    for _ in range(300):
        C_af = random_rotation(rng)
        w, xi, th = rng.normal(size=3), rng.normal(size=3), rng.uniform(-1.5, 1.5)
        tau, rate = pid.torque_and_rate(C_af.T, desired_dcm(th), w, xi)
        ftau, frate = fp.torque_and_rate(tuple(C_af.ravel()), tuple(w), tuple(xi), th)
        close(tau, ftau)
        close(rate, frate)


def test_tether_law_matches_force_on_kite(model):
    tp = model.tether
    rng = np.random.default_rng(7)
    n_slack = 0
    for _ in range(500):
        r = rng.normal(size=3) * 500
        v = rng.normal(size=3) * 10
        L = np.linalg.norm(r)
        s, st = L + rng.normal() * 0.05, rng.normal() * 3
        f_vec, f = force_on_kite(r, v, s, st, tp)
        for law in [fk.tether_law] + ([fk._tether_nb] if fk.kernel_nb is not None else []):
            ff, e, edot, d = law(*r, *v, s, st, tp.stiffness_N_m, tp.damping_N_s_m)
            close([f], [ff])
            if f > 0:
                close(f_vec, -ff / d * r)
        n_slack += f == 0.0
    assert 0 < n_slack < 500        # both branches exercised


def test_ep_kinematics_matches_assembly():
    from kite_exudyn.assembly import _ep_kinematics
    rng = np.random.default_rng(8)
    for _ in range(200):
        ep, ep_t = rng.normal(size=4), rng.normal(size=4)
        A, w = _ep_kinematics(ep, ep_t)
        fA, fw = fk.ep_kinematics(*ep, *ep_t)
        close(A.ravel(), fA)
        close(w, fw)


# -- the whole pass ------------------------------------------------------------------------------------

def _build(model, **kw):
    from kite_exudyn.assembly import BuildOptions, build
    wind = Wind.from_model(model, gusts=True, seed=0, duration_s=5)
    base = dict(aero=True, control=True, wind=wind, pitch_schedule=lambda t: 0.0113 + 0.05 * np.sin(t),
                winch_force=lambda t: 61.0, initial_tether_tension_N=61.0)
    base.update(kw)
    return build(model, BuildOptions(**base))


def _compare_pass(fl, rng, compiled, n=20):
    sd = fl.ks.mbs.systemData
    q0, qt0 = np.asarray(sd.GetODE2Coordinates()), np.asarray(sd.GetODE2Coordinates_t())
    x0 = np.asarray(sd.GetODE1Coordinates()) if fl.n_ode1 else np.zeros(0)
    kern = fk.FastFlight(fl, compiled=compiled)
    fl.fast = False
    try:
        for _ in range(n):
            q = q0 + rng.normal(size=q0.shape) * 0.05
            qt = qt0 + rng.normal(size=qt0.shape) * 2.0
            x = x0 + rng.normal(size=x0.shape) * 0.2
            t = rng.uniform(0.0, 4.0)
            ref, fast = fl.compute(t, q, qt, x), kern.compute(t, q, qt, x)
            assert set(ref) == set(fast)
            for k, v in ref.items():
                if k == "aero":
                    for f in v._fields:
                        close(getattr(v, f), getattr(fast[k], f))
                else:
                    close(v, fast[k])
    finally:
        fl.fast = True


@pytest.mark.parametrize("compiled", COMPILED)
@pytest.mark.parametrize("twist", [False, True])
def test_fast_flight_matches_reference_pass(model, compiled, twist):
    ks = _build(model)
    fl = ks.extra["flight"]
    fl.twist = twist
    _compare_pass(fl, np.random.default_rng(9), compiled)


@pytest.mark.parametrize("compiled", COMPILED)
@pytest.mark.parametrize("kw", [dict(control=False), dict(aero=False, wind=None), dict(tether=False)],
                         ids=["no-control", "control-only", "no-tether"])
def test_fast_flight_option_subsets(model, compiled, kw):
    ks = _build(model, **kw)
    _compare_pass(ks.extra["flight"], np.random.default_rng(10), compiled, n=5)


def test_cache_never_stale_during_a_solve(model):
    """verify_cache re-reads the full state on every reuse of the drum-opened ODE2 pass and raises if it
    changed: a solve including Jacobian updates passes, and gives the uncached result bit for bit."""
    ks = _build(model)
    fl = ks.extra["flight"]
    fl.verify_cache = True
    assert ks.solve(0.06)
    q1 = np.asarray(ks.mbs.systemData.GetODE2Coordinates())
    ks2 = _build(model)
    ks2.extra["flight"]._leader = None     # no pass is opened: full state check on every call
    assert ks2.solve(0.06)
    q2 = np.asarray(ks2.mbs.systemData.GetODE2Coordinates())
    np.testing.assert_array_equal(q1, q2)


@pytest.mark.parametrize("compiled", COMPILED)
def test_fast_flight_raises_like_the_pure_modules(model, compiled):
    ks = _build(model)
    fl = ks.extra["flight"]
    sd = ks.mbs.systemData
    q, qt, x = (np.asarray(v) for v in (sd.GetODE2Coordinates(), sd.GetODE2Coordinates_t(), sd.GetODE1Coordinates()))
    kern = fk.FastFlight(fl, compiled=compiled)
    with pytest.raises(ValueError, match="outside the sampled range"):
        kern.compute(1e3, q, qt, x)
    q2 = q.copy()
    q2[fl.i_f + 2] -= fl.ref_f[2] + 10.0          # fuselage 10 m below the ground
    with pytest.raises(ValueError, match="not above the ground"):
        kern.compute(0.5, q2, qt, x)


def test_flight_loads_follow_the_twist_switch(model):
    ks = _build(model)
    fl = ks.extra["flight"]
    sd = ks.mbs.systemData
    rng = np.random.default_rng(11)
    q = np.asarray(sd.GetODE2Coordinates()) + rng.normal(size=sd.ODE2Size()) * 0.05
    qt, x = np.asarray(sd.GetODE2Coordinates_t()), np.asarray(sd.GetODE1Coordinates())
    fl.compute(0.1, q, qt, x)                       # kernel built with twist off
    fl.twist = True
    fast = fl.compute(0.1, q, qt, x)
    fl.fast = False
    ref = fl.compute(0.1, q, qt, x)
    close(ref["point_forces"], fast["point_forces"])


def test_flight_loads_fast_switch(model):
    ks = _build(model)
    fl = ks.extra["flight"]
    sd = ks.mbs.systemData
    q, qt, x = (np.asarray(v) for v in (sd.GetODE2Coordinates(), sd.GetODE2Coordinates_t(), sd.GetODE1Coordinates()))
    outs = {}
    for mode in [False, "python", True] + (["compiled"] if fk.kernel_nb is not None else []):
        fl.fast = mode
        outs[mode] = fl.compute(0.2, q, qt, x)
        if mode:
            assert fl._fast.compiled == (mode == "compiled" or (mode is True and fk.kernel_nb is not None))
    for mode, out in outs.items():
        close(outs[False]["point_forces"], out["point_forces"])
        close(outs[False]["torque"], out["torque"])
