"""Closure metrics on channels built here with a known drift, and Fig. 8's per-cycle averages against them."""

import math

import numpy as np
import pytest

from kite_exudyn.flight import figures
from kite_exudyn.closure import CLOSURE_TOLERANCE, cycle_closure, energy_trend

EPS = np.finfo(float).eps


def _drifting(cycles=4, period=40.0, dt=0.02, drift_m=3.0, climb_m=2.0):
    """A flight that reels out 60 m and back each cycle, drifting drift_m of tether and climbing climb_m per
    cycle; its power is a sine (zero mean) plus a constant that grows 10 % per cycle, so cycle c harvests
    P_c = 1000 (1 + 0.1 c) W x period exactly (the sine integrates to zero over a cycle)."""
    t = np.arange(0.0, cycles * period + 0.5 * dt, dt)
    c = np.floor(t / period + 1e-12)
    ph = (t % period) / period
    L = 900.0 + 60.0 * np.sin(math.pi * ph) ** 2 + drift_m * t / period
    r = np.column_stack([np.zeros_like(t), -800.0 - 5.0 * np.sin(2 * math.pi * ph), 400.0 + climb_m * t / period])
    # energy in closed form: e(t) = sum of the completed cycles + the running part of this one
    base = 1000.0 * (1 + 0.1 * np.minimum(c, cycles - 1))
    done = np.array([sum(1000.0 * (1 + 0.1 * k) * period for k in range(int(ci))) for ci in np.minimum(c, cycles)])
    tau = t - np.minimum(c, cycles) * period
    e = done + base * tau + 500.0 * period / (2 * math.pi) * (1 - np.cos(2 * math.pi * tau / period))
    p = base + 500.0 * np.sin(2 * math.pi * tau / period)
    return t, L, r, e, p


def test_drift_per_cycle_and_closed_cycles():
    t, L, r, e, _ = _drifting()
    out = cycle_closure(t, L, r, e, 40.0)
    # every boundary falls on a sample (t = k 40 s on the 20 ms grid up to ~1e-14 s): interpolation returns the
    # sample itself to within that time rounding times the slopes (3/40 m/s, 1e3 W): ~1e-12 absolute
    assert out["cycle_tether_change_m"] == pytest.approx([3.0] * 4, abs=1e-9)
    assert out["cycle_end_tether_offset_m"] == pytest.approx([3.0, 6.0, 9.0, 12.0], abs=1e-9)
    # the fuselage is back at y = -800 at every cycle end, 2 m higher per cycle
    assert out["cycle_end_offset_m"] == pytest.approx([2.0, 4.0, 6.0, 8.0], abs=1e-9)
    # closed: tether within 5 m and position within 10 m -> cycle 1 only (cycle 2 has drifted 6 m of tether)
    assert out["closed_cycles"] == 1 and [c["closed"] for c in out["cycles"]] == [True, False, False, False]
    assert out["closure_tolerance"] == CLOSURE_TOLERANCE
    # energies: 40 (1 + 0.1 c) kJ, the sum the flight's energy (the boundary sample counted once)
    assert out["cycle_energy_J"] == pytest.approx([40e3, 44e3, 48e3, 52e3], rel=1e-12)
    assert sum(out["cycle_energy_J"]) == pytest.approx(e[-1] - e[0], rel=1e-12)
    # a straight line through 40, 44, 48, 52 kJ has slope 4 kJ per cycle on a mean of 46 kJ
    assert out["energy_trend_per_cycle"] == pytest.approx(4.0 / 46.0, rel=1e-10)


def test_no_drift_closes_every_cycle_and_incomplete_last_cycle():
    t, L, r, e, _ = _drifting(cycles=3, drift_m=0.0, climb_m=0.0)
    keep = t <= 100.0                      # 2.5 cycles: the last one ends at the last sample
    out = cycle_closure(t[keep], L[keep], r[keep], e[keep], 40.0)
    assert len(out["cycles"]) == 3 and out["cycles"][-1]["end_s"] == pytest.approx(100.0, abs=1e-9)
    assert out["closed_cycles"] == 2       # the half cycle ends 60 m of tether out (sin^2 at half phase)
    assert out["cycle_end_tether_offset_m"][:2] == pytest.approx([0.0, 0.0], abs=1e-9)


def test_energy_trend_flat_and_degenerate():
    assert energy_trend([5.0, 5.0, 5.0]) == pytest.approx(0.0, abs=1e-12)
    assert energy_trend([5.0]) is None and energy_trend([]) is None


def test_fig8_cycle_averages_agree_with_the_energy_channel():
    t, L, r, e, p = _drifting(cycles=3)
    ch = {"time_s": t, "p_net_W": p, "e_net_J": e}
    idx, cycles, length = figures._cycle_index(t, {"cycles": 3, "duration_s": 120.0})
    pw = figures._cycle_powers(ch, idx, cycles, length)
    out = cycle_closure(t, L, r, e, 40.0)
    assert pw == pytest.approx([E / 40.0 for E in out["cycle_energy_J"]], rel=1e-12)
    # and the exact values of the built channels: 1000, 1100, 1200 W
    assert pw == pytest.approx([1000.0, 1100.0, 1200.0], rel=1e-9)


def test_fig8_power_axis_ignores_a_one_sample_spike():
    plt = figures.pyplot()
    t, L, r, e, p = _drifting(cycles=2)
    p = p.copy()
    p[len(p) // 2] = -55e3                   # the one-step spike at the wrap
    fig, ax = plt.subplots()
    figures._cycle_scale_ylim(ax, p)
    lo, hi = ax.get_ylim()
    plt.close(fig)
    assert lo > -2000.0 and hi < 3000.0 and lo < 500.0 and hi > 1500.0
