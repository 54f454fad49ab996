"""Tests of kite_exudyn.tether: slack law, static stretch, damped-oscillator closed form, energy (SPEC §5)."""

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.integrate import solve_ivp

from kite_exudyn.params import load_model
from kite_exudyn.tether import (dissipated_power, drum_acceleration, force_on_kite, stretch, stretch_rate,
                                tension, tether_energy, winch_power, winch_torque)

MODEL = load_model()
TETHER = MODEL.tether
EPS = np.finfo(float).eps


@settings(max_examples=200, deadline=None)
@given(st.floats(-10, 10), st.floats(-50, 50))
def test_never_pushes(e, edot):
    f = tension(e, edot, TETHER)
    assert f >= 0.0
    k_e, c_edot = TETHER.stiffness_N_m * e, TETHER.damping_N_s_m * edot
    lin = k_e + c_edot
    # two products and a sum, each rounded once (or fused by a compiler): <= 2 eps (|k e| + |c e'|)
    assert f == pytest.approx(max(lin, 0.0), rel=0, abs=2 * EPS * (abs(k_e) + abs(c_edot)))
    # P_diss = (f - k e) e' >= 0: f - fl(k e) is c e' rounded onto the grid of k e (same sign), unless a compiler
    # fused k e + c e' (then it can be off by half an ulp of k e): bound eps |k e| |e'|
    assert dissipated_power(e, edot, TETHER) >= -EPS * abs(k_e * edot)


def test_static_stretch_and_winch():
    T = 61.0
    e = T / TETHER.stiffness_N_m
    # k (T / k): a division and a product, <= 2 eps relative; the drum's f - T then <= 2 eps T
    assert tension(e, 0.0, TETHER) == pytest.approx(T, rel=2 * EPS, abs=0)
    assert drum_acceleration(tension(e, 0.0, TETHER), T, TETHER) == pytest.approx(0.0, abs=4 * EPS * T / TETHER.mass_kg)
    assert winch_power(T, 2.0) == 122.0                              # a product by 2: exact
    assert winch_torque(T, TETHER) == pytest.approx(T * TETHER.drum_radius_m, rel=EPS, abs=0)
    r = np.array([0.0, -800.0, 400.0])
    L = np.linalg.norm(r)
    fv, f = force_on_kite(r, np.zeros(3), L - e, 0.0, TETHER)
    # e = |r| - s with s = |r| - e: |r| ~ 894 m is rounded to eps |r| in both, so e carries ~2 eps L: relative
    # 2 eps L / e ~ 2e-12 (894 m minus 894 m - 0.17 m loses log10(L / e) = 3.7 digits); 4 eps L / e with margin
    cancel = 4 * EPS * L / e
    assert f == pytest.approx(T, rel=cancel, abs=0)
    assert np.allclose(fv, -T * r / L, rtol=0, atol=cancel * T)     # pulls toward the winch
    assert tension(np.array([-1.0, 0.1]), np.zeros(2), TETHER).shape == (2,)


def test_stretch_rate_is_derivative_of_stretch():
    """Central difference with h = 1e-3: truncation h^2/6 |d3L/dh3| <= h^2/6 x 3 |v|^3 / L^2 ~ 8e-11 m/s; rounding of
    the two stretches of ~783 m, 2 eps L each, over 2 h: 3.5e-10 m/s. Against |de/dt| = 6 m/s: 7e-11 relative (measured
    4e-12); asserted 1e-9. (At h = 1e-6 the rounding alone is 3.5e-7 m/s, 6e-8 relative.)"""
    r0, v = np.array([3.0, -700.0, 350.0]), np.array([1.0, 4.0, -2.0])
    s0, sdot, h = 780.0, 1.5, 1e-3
    fd = (stretch(r0 + h * v, s0 + h * sdot) - stretch(r0 - h * v, s0 - h * sdot)) / (2 * h)
    assert stretch_rate(r0, v, sdot) == pytest.approx(fd, rel=1e-9)


@pytest.mark.parametrize("damping", [TETHER.damping_N_s_m, 5.0])
def test_step_response_with_fixed_kite_is_damped_oscillator(damping):
    """Kite held at distance L, winch force step T0: m e'' + c e' + k e = T0 from rest, e(0) = 0.

    The drum coordinate is integrated relative to L (u = s - L = -e, the kite fixed): integrating s ~ 894 m itself
    would let the solver's rtol 1e-10 x 894 m = 9e-8 m per step swamp the 0.23 m stretch. Local error <= 1e-12 +
    1e-10 |u| <= 5e-11 m per step; over DOP853's < 300 steps the global error stays below 1.5e-8 m = 7e-8 T0/k
    (measured 2e-10 T0/k). Asserted 1e-6 T0/k."""
    tether = dataclasses.replace(TETHER, damping_N_s_m=damping)
    T0 = 80.0

    def rhs(t, y):
        u, udot = y                        # stretch e = L - s = -u, its rate -udot
        return [udot, drum_acceleration(tension(-u, -udot, tether), T0, tether)]

    t = np.linspace(0, 3.0, 301)
    sol = solve_ivp(rhs, (0, 3.0), [0.0, 0.0], t_eval=t, rtol=1e-10, atol=1e-12, method="DOP853")
    assert sol.nfev < 300 * 12                                       # DOP853: 12 evaluations per step
    e = -sol.y[0]
    m, c, k = tether.mass_kg, tether.damping_N_s_m, tether.stiffness_N_m
    wn, zeta = np.sqrt(k / m), c / (2 * np.sqrt(k * m))
    wd = wn * np.sqrt(1 - zeta ** 2)
    exact = T0 / k * (1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta ** 2) * np.sin(wd * t)))
    assert np.max(np.abs(e - exact)) <= 1e-6 * T0 / k


def test_energy_bookkeeping_random_kite_motion():
    """Work of the kite on the tether (= minus the tether force's work on the kite) equals generator
    work + strain + drum kinetic energy + dissipated energy; with slack phases."""
    rng = np.random.default_rng(4)
    amp, freq, ph = rng.uniform(0.5, 2.0, (3, 3)), rng.uniform(0.3, 1.5, (3, 3)), rng.uniform(0, 6.3, (3, 3))
    r0 = np.array([0.0, -800.0, 400.0])

    def kite(t):
        arg = 2 * np.pi * freq * t + ph
        return r0 + (amp * np.sin(arg)).sum(1), (amp * 2 * np.pi * freq * np.cos(arg)).sum(1)

    def winch(t):
        return 40.0 + 30.0 * np.sin(0.7 * t) ** 2

    def rhs(t, y):
        s, sdot = y[0], y[1]
        r, v = kite(t)
        fv, f = force_on_kite(r, v, s, sdot, TETHER)
        e, edot = stretch(r, s), stretch_rate(r, v, sdot)
        Tw = winch(t)
        return [sdot, drum_acceleration(f, Tw, TETHER), -np.dot(fv, v), winch_power(Tw, sdot),
                tether_energy(e, edot, sdot, TETHER).dissipated_W]

    r, _ = kite(0.0)
    y0 = [np.linalg.norm(r) - winch(0.0) / TETHER.stiffness_N_m, 0.0, 0.0, 0.0, 0.0]
    t_end = 8.0
    ts = np.linspace(0, t_end, 801)
    sol = solve_ivp(rhs, (0, t_end), y0, t_eval=ts, rtol=1e-10, atol=1e-10, method="DOP853", max_step=0.02)
    assert sol.success

    def energy(i):
        r, v = kite(ts[i])
        s, sdot = sol.y[0, i], sol.y[1, i]
        E = tether_energy(stretch(r, s), stretch_rate(r, v, sdot), sdot, TETHER)
        return E.strain_J + E.drum_kinetic_J

    slack = [force_on_kite(*kite(ts[i]), sol.y[0, i], sol.y[1, i], TETHER)[1] == 0 for i in range(len(ts))]
    assert any(slack) and not all(slack)                       # both branches exercised
    W_kite, W_gen, E_diss = sol.y[2, -1], sol.y[3, -1], sol.y[4, -1]
    balance = W_gen + (energy(-1) - energy(0)) + E_diss
    assert E_diss > 0
    # DOP853's local error <= rtol |y| ~ 3.6e-7 J per step on the ~3.6 kJ work integrals, over >= 400 steps
    # (max_step 0.02 s): <= 1.5e-4 J = 4e-8 relative, plus what the slack kinks cost (measured 1.1e-8 in all): 1e-6
    assert W_kite == pytest.approx(balance, rel=1e-6)
