"""The attached-flow range: the Kirchhoff static stall law against its closed forms, and the angle-of-attack
monitor on constructed channels (kite_exudyn.aero.stall_law, kite_exudyn.attached_flow)."""

import math

import numpy as np
import pytest

from kite_exudyn.aero import (LOAD_POINT_NAMES, SEPARATION_F_BREAK, SEPARATION_F_MIN, separation_point_law,
                              static_stall_coefficients, stall_parameters)
from kite_exudyn.attached_flow import SURFACE_GROUPS, alpha_warning, attached_flow_summary, time_beyond_s
from kite_exudyn.params import load_model

MODEL = load_model().replace(aerodynamics__stall="kirchhoff")
AERO = MODEL.aerodynamics
STALL = stall_parameters(AERO)
C2, A, B = MODEL.wing.lift_slope_per_rad, MODEL.wing.drag_a, MODEL.wing.drag_b
EPS = np.finfo(float).eps


def polar(alpha):
    cl, cd = static_stall_coefficients(np.asarray(alpha, float), C2, A, B, STALL)
    return cl, cd


def test_the_stall_curve_is_the_linear_law_at_small_alpha():
    # near 0, 1 - f = 0.3 (e^(|a|/S_1) - 1) / (e^(a_1/S_1) - 1) ~ c |a| with c = 0.3 / (S_1 (e^(a_1/S_1) - 1)) = 0.0073
    # per rad, so C_L = C2 a (1 - c |a| / 2 + ...) and the central difference (C_L(h) - C_L(-h)) / 2h is C2 (1 - c h / 2):
    # 4e-10 relative at h = 1e-7; rounding eps |C_L(h)| / h ~ 1e-15 relative. 1e-9 holds both.
    h = 1e-7
    cl, _ = polar([h, -h])
    assert (cl[0] - cl[1]) / (2 * h) == pytest.approx(C2, rel=1e-9)
    # f(0) = 1 exactly: the Kirchhoff factor is 1 and C_L = C2 alpha to rounding at a thousandth of a degree
    assert separation_point_law(0.0, *STALL[1:4]) == 1.0
    a = math.radians(1e-3)
    assert polar([a])[0][0] == pytest.approx(C2 * a, rel=1e-6)   # 1 - f ~ 0.3 a / S_1 e^(-a_1/S_1) ~ 1e-7 here


@pytest.mark.parametrize("deg", [90.0, -90.0, 60.0, 120.0, 178.0, -135.0])
def test_the_stall_curve_is_the_flat_plate_at_high_alpha(deg):
    a = math.radians(deg)
    cl, cd = polar([a])
    # the plate alone (w = 1): C_L = 2 sin a cos a, C_D = 2 sin^2 a + a; a few ulps of sin/cos
    assert cl[0] == pytest.approx(2 * math.sin(a) * math.cos(a), abs=4 * EPS)
    assert cd[0] == pytest.approx(2 * math.sin(a) ** 2 + A, abs=4 * EPS)
    if abs(deg) == 90.0:
        assert abs(cl[0]) < 4 * EPS and cd[0] == pytest.approx(2.0 + A, abs=4 * EPS)   # broadside: all drag


def test_the_separation_point_is_monotone_and_meets_its_stated_values():
    a1, s1, s2 = STALL[1:4]
    alpha = np.linspace(0.0, math.pi, 20001)
    f = np.array([separation_point_law(x, a1, s1, s2) for x in alpha])
    assert np.all(np.diff(f) <= 0.0) and f[0] == 1.0
    assert separation_point_law(a1, a1, s1, s2) == pytest.approx(SEPARATION_F_BREAK, abs=4 * EPS)
    above = separation_point_law(a1 * (1 + 1e-12), a1, s1, s2)
    assert above == pytest.approx(SEPARATION_F_BREAK, abs=1e-9)             # continuous at the break
    assert f[-1] == pytest.approx(SEPARATION_F_MIN, abs=1e-12)               # fully separated: 0.04 + 0.66 e^-60


def test_the_lift_is_continuous_across_the_blend_and_everywhere():
    # sample C_L and C_D every 1e-5 rad over (-pi, pi]: the largest step is bounded by the steepest slope x 1e-5.
    # The steepest is the Kirchhoff fall past the break, |d C_L/d alpha| <= C2 alpha_1 K'(f) |f'| + C2 ~ 6 * 0.35 *
    # 0.6 * 0.66 / S_2 + 6 ~ 27 per rad -> steps <= 3e-4; a jump (a missing blend) would be >= 0.1.
    alpha = np.linspace(-math.pi, math.pi, 628319)
    cl, cd = polar(alpha)
    assert np.max(np.abs(np.diff(cl))) < 3e-4 and np.max(np.abs(np.diff(cd))) < 3e-4
    # at both ends of the blend the values meet the pure laws (w = 0 and w = 1)
    b0, b1 = STALL[4], STALL[5]
    r = 0.5 * (1 + math.sqrt(separation_point_law(b0, *STALL[1:4])))
    assert polar([b0])[0][0] == pytest.approx(C2 * b0 * r * r, rel=4 * EPS)
    assert polar([b1])[0][0] == pytest.approx(math.sin(2 * b1), rel=4 * EPS)
    # one-sided slopes at the blend's end agree (smoothstep: C1), to the difference step's O(h) curvature error (the
    # start is the break angle, where the separation fit itself has a corner: f' = -0.3/S_1 below, -0.66/S_2 above)
    for x in (b1,):
        h = 1e-6
        left = (polar([x])[0][0] - polar([x - h])[0][0]) / h
        right = (polar([x + h])[0][0] - polar([x])[0][0]) / h
        assert right == pytest.approx(left, abs=1e-3)


def test_the_default_model_keeps_the_linear_law():
    assert load_model().aerodynamics.stall == "none" and stall_parameters(load_model().aerodynamics)[0] == 0.0


def _channels(t, alpha_of, default=0.0):
    ch = {"time_s": t}
    for p in LOAD_POINT_NAMES:
        ch[f"alpha_{p}_rad"] = alpha_of.get(p, np.full_like(t, default))
    return ch


def test_time_beyond_range_of_a_triangle_wave_is_its_closed_form():
    # a triangle wave of amplitude 30 deg and period 4 s, sampled at its corners and between them: piecewise linear, so
    # the interpolation is exact. Beyond 20 deg for (30 - 20) / 30 of each half period around each peak, i.e. 1/3 of
    # the time -> 4/3 s per period, 4 s in 3 periods (two peaks per period: +30 and -30 deg).
    lim = AERO.alpha_attached_max_rad
    t = np.linspace(0.0, 12.0, 12 * 50 + 1)
    tri = math.radians(30.0) * (2 / math.pi) * np.arcsin(np.sin(2 * math.pi * t / 4.0))
    assert time_beyond_s(t, np.abs(tri), lim) == pytest.approx(4.0, rel=1e-9)
    s = attached_flow_summary(_channels(t, {"fin": tri}), MODEL)
    assert s["alpha_beyond_range_s"] == pytest.approx(4.0, rel=1e-9)
    assert s["alpha_beyond_range_by_group_s"] == {"wings": 0.0, "stabilisers": 0.0, "fin": pytest.approx(4.0, rel=1e-9),
                                                  "fuselage": 0.0}
    assert s["max_alpha_rad"]["fin"] == pytest.approx(math.radians(30.0), rel=1e-12)
    assert s["attached_flow_valid"] is False and "fin beyond" in s["attached_flow_note"]


def test_the_monitor_takes_the_union_over_surfaces_and_flags_a_clean_flight_valid():
    lim = AERO.alpha_attached_max_rad
    t = np.linspace(0.0, 10.0, 501)
    ramp = lambda t0: np.clip(t - t0, 0.0, 1.0) * 2 * lim     # crosses the limit half-way through its 1 s rise
    # wing_r3 beyond from t = 2.5 s, the left tail half from t = 6.5 s: together 7.5 s beyond (overlap counted once)
    ch = _channels(t, {"wing_r3": ramp(2.0), "htail_l": -ramp(6.0)})
    s = attached_flow_summary(ch, MODEL)
    assert s["alpha_beyond_range_s"] == pytest.approx(7.5, rel=1e-9)
    assert s["alpha_beyond_range_by_group_s"]["wings"] == pytest.approx(7.5, rel=1e-9)
    assert s["alpha_beyond_range_by_group_s"]["stabilisers"] == pytest.approx(3.5, rel=1e-9)
    assert set(s["max_alpha_rad"]) == set(SURFACE_GROUPS) and s["stall"] == "kirchhoff"
    msg = alpha_warning(t, ch, lim, "kirchhoff")
    assert msg.startswith("warning: the angle of attack of the wings") and "t = 2.52 s" in msg and "\n" not in msg
    calm = attached_flow_summary(_channels(t, {}, default=0.5 * lim), MODEL)
    assert calm["attached_flow_valid"] is True and calm["alpha_beyond_range_s"] == 0.0
    assert calm["attached_flow_note"] == "" and alpha_warning(t, _channels(t, {}), lim) is None


@pytest.mark.parametrize("deg", [10.0, 24.0, 35.0, 70.0])
def test_the_strip_law_of_a_kirchhoff_model_flies_the_stall_polar_in_steady_flow(deg):
    from kite_exudyn.aero import AeroSurfaces
    surf = AeroSurfaces.from_model(MODEL)
    a = math.radians(deg)
    n = surf.n_points
    e_s, e_c = np.tile([1.0, 0, 0], (n, 1)), np.tile([0, 1.0, 0], (n, 1))
    v = np.tile([0.0, 20.0 * math.cos(a), -20.0 * math.sin(a)], (n, 1))    # velocity relative to the air, air from below
    x = surf.initial_state(a)                                                # steady Jones states and filter
    res = surf.evaluate(v, v, e_s, e_c, x, 1.225, AERO.alpha_rate_filter_rad_s)
    for k in range(n):
        ref_cl, ref_cd = static_stall_coefficients(np.array([a]), surf.C2[k], surf.drag_a[k], surf.drag_b[k], STALL)
        # the steady states reproduce C_circ = alpha_e to the Jones constants' rounding (a few ulps of 0.01365-scaled
        # states): 1e-12 relative
        assert res.alpha_qc_rad[k] == pytest.approx(a, abs=1e-14)
        assert res.C_L[k] == pytest.approx(ref_cl[0], rel=1e-12) and res.C_D[k] == pytest.approx(ref_cd[0], rel=1e-12)


def test_a_flight_carries_the_monitor_and_warns_once_when_it_leaves_the_range(tmp_path):
    """2.5 s from the full model's trim without gusts (wings at the trim's 0.64 deg; two flushes of the samples, so
    the warning is checked across batches): inside the default 20 deg, and beyond a limit of 0.1 deg, which the
    flight reports once on stderr and in its summary and then completes."""
    from kite_exudyn.flight.simulate import FlightCallbacks, simulate
    from kite_exudyn.attached_flow import group_alpha_magnitude
    for limit, valid in ((load_model().aerodynamics.alpha_attached_max_rad, True), (math.radians(0.1), False)):
        model = load_model().replace(aerodynamics__alpha_attached_max_rad=limit)
        said = []
        res = simulate(model, duration_s=2.5, gusts=False, logs_dir=tmp_path, record=False,
                       callbacks=FlightCallbacks(warning=said.append))
        s, c = res.summary, res.channels
        assert s["status"] == "completed" and s["attached_flow_valid"] is valid and s["stall"] == "none"
        mags = group_alpha_magnitude(c)
        assert s["max_alpha_rad"] == {g: float(m.max()) for g, m in mags.items()}
        alpha_lines = [m for m in said if "angle of attack" in m]
        if valid:
            assert alpha_lines == [] and s["alpha_beyond_range_s"] == 0.0 and s["attached_flow_note"] == ""
        else:
            assert len(alpha_lines) == 1 and "the flight continues" in alpha_lines[0]
            assert s["alpha_beyond_range_s"] > 0.0 and s["attached_flow_note"]
