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


@settings(max_examples=200, deadline=None)
@given(st.floats(-10, 10), st.floats(-50, 50))
def test_never_pushes(e, edot):
    f = tension(e, edot, TETHER)
    assert f >= 0.0
    lin = TETHER.stiffness_N_m * e + TETHER.damping_N_s_m * edot
    assert f == pytest.approx(max(lin, 0.0), abs=1e-12)
    assert dissipated_power(e, edot, TETHER) >= -1e-12


def test_static_stretch_and_winch():
    T = 61.0
    e = T / TETHER.stiffness_N_m
    assert tension(e, 0.0, TETHER) == pytest.approx(T)
    assert drum_acceleration(tension(e, 0.0, TETHER), T, TETHER) == pytest.approx(0.0, abs=1e-12)
    assert winch_power(T, 2.0) == 122.0
    assert winch_torque(T, TETHER) == pytest.approx(T * TETHER.drum_radius_m)
    r = np.array([0.0, -800.0, 400.0])
    fv, f = force_on_kite(r, np.zeros(3), np.linalg.norm(r) - e, 0.0, TETHER)
    assert f == pytest.approx(T)
    assert np.allclose(fv, -T * r / np.linalg.norm(r))          # pulls toward the winch
    assert tension(np.array([-1.0, 0.1]), np.zeros(2), TETHER).shape == (2,)


def test_stretch_rate_is_derivative_of_stretch():
    r0, v = np.array([3.0, -700.0, 350.0]), np.array([1.0, 4.0, -2.0])
    s0, sdot, h = 780.0, 1.5, 1e-6
    fd = (stretch(r0 + h * v, s0 + h * sdot) - stretch(r0 - h * v, s0 - h * sdot)) / (2 * h)
    assert stretch_rate(r0, v, sdot) == pytest.approx(fd, rel=1e-7)


@pytest.mark.parametrize("damping", [TETHER.damping_N_s_m, 5.0])
def test_step_response_with_fixed_kite_is_damped_oscillator(damping):
    """Kite held at distance L, winch force step T0: m e'' + c e' + k e = T0 from rest, e(0) = 0."""
    tether = dataclasses.replace(TETHER, damping_N_s_m=damping)
    L, T0 = 894.0, 80.0

    def rhs(t, y):
        s, sdot = y
        f = tension(L - s, -sdot, tether)
        return [sdot, drum_acceleration(f, T0, tether)]

    t = np.linspace(0, 3.0, 301)
    sol = solve_ivp(rhs, (0, 3.0), [L, 0.0], t_eval=t, rtol=1e-10, atol=1e-12, method="DOP853")
    e = L - sol.y[0]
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
    assert W_kite == pytest.approx(balance, rel=1e-6, abs=1e-6 * abs(W_gen))
