"""The linear-validity monitor of the flexible wings (kite_exudyn.validity).

References: closed forms of single Ritz functions (w = q (x/a)^2: |w| = q at the free edge, slope 2 q / a), the
trim's force breakdown projected on the plate normal by hand, the exact elastica's limit loads
(kite_exudyn.elastica), and the flights' own tip-deflection channels (the probe's grid contains the tips).
"""

import numpy as np
import pytest

from kite_exudyn import default_model_path, load_model
from kite_exudyn.flight.assembly import BuildOptions, build
from kite_exudyn.elastica import linear_limit_load_N
from kite_exudyn.flight.simulate import FlightCallbacks, simulate
from kite_exudyn.validity import LINEAR_DEFLECTION_RATIO, WingValidityMonitor, validity_summary

ROOT_MODEL = default_model_path().parent / "caverly2018_root_clamp.toml"


@pytest.fixture(scope="module", params=["paper", "root"])
def ks(request):
    return build(load_model().replace(wing__clamp=request.param), BuildOptions(tether=False))


def test_deflection_and_slope_of_single_ritz_functions(ks):
    """w = q0 (x/a)^2 on the right wing and 2 q0 (x/a)^2 on the left at the second sample: the larger wing wins.
    Exact arithmetic on monomials at grid points: 1e-14 relative."""
    mon = WingValidityMonitor.of(ks)
    a = ks.wings["right"].plate.basis.length_x_m
    assert a == mon.lengths_m["right"] == mon.lengths_m["left"] == ks.model.wing.clamp_to_free_edge_m
    N = ks.wings["right"].plate.basis.size
    qr, ql = np.zeros((2, N)), np.zeros((2, N))
    qr[:, 0] = 0.03                          # k = 0: (x/a)^2 (y/b)^0
    ql[1, 0] = 0.06
    ratio, slope = mon.deflection_and_slope({"right": qr, "left": ql})
    np.testing.assert_allclose(ratio, [0.03 / a, 0.06 / a], rtol=1e-14)
    np.testing.assert_allclose(slope, np.arctan([0.06 / a, 0.12 / a]), rtol=1e-14)


def test_wing_load_is_the_normal_load_of_the_larger_wing(ks):
    """At zero attitude the plate normal pointing up is +f3 = +a3 on both wings whatever the reading (the paper's
    wing z is -f3: normal_up = -1). Forces with up, down and in-plane parts: only the z parts count."""
    mon = WingValidityMonitor.of(ks)
    C_aw = {s: np.broadcast_to(wb.C_fw, (2, 3, 3)) for s, wb in ks.wings.items()}
    F = np.zeros((2, 10, 3))
    F[:, :3, :] = [1.0, 5.0, 2.0]            # right: 3 x 2 N up, in-plane parts ignored
    F[:, 3:6, 2] = -1.0                      # left: 3 N down
    F[1, 3:6, 2] = -3.0                      # ... 9 N down at the second sample: the larger |load|
    F[:, 6:, 2] = 100.0                      # tail, fin, fuselage: not a wing load
    np.testing.assert_allclose(mon.wing_load_N(C_aw, F), [6.0, -9.0], rtol=1e-15)


def test_warning_names_the_wing_the_time_and_the_range(ks):
    mon = WingValidityMonitor.of(ks)
    N = ks.wings["right"].plate.basis.size
    a = mon.lengths_m["right"]
    q = np.zeros((3, N))
    q[:, 0] = [0.05 * a, 0.2 * a, 0.3 * a]                 # ratio 0.05, 0.2, 0.3: leaves the range at sample 1
    t = np.array([1.0, 1.02, 1.04])
    assert mon.first_exceedance(t, q[:, 0] / a) == 1
    msg = mon.warning(t, q[:, 0] / a, {"right": q, "left": 0.5 * q})
    assert msg.startswith("warning: the right wing's elastic deflection reached 0.2 of its") and "t = 1.02 s" in msg
    assert "the flight continues" in msg and "\n" not in msg
    assert mon.warning(t[:1], q[:1, 0] / a, {"right": q[:1], "left": q[:1]}) is None


def test_summary_threshold_and_limit_load():
    """The flag is max ratio <= 0.1 (inclusive); the limit load is the smaller of the two wings' 10 %-off loads."""
    model = load_model()
    t = np.linspace(0.0, 1.0, 5)
    base = {"time_s": t, "wing_slope_rad": np.full(5, 0.01), "wing_load_N": np.array([1.0, -30.0, 2.0, 3.0, 4.0])}
    ok = validity_summary({**base, "wing_deflection_ratio": np.array([0.0, 0.05, LINEAR_DEFLECTION_RATIO, 0.0, 0.0])},
                          model)
    assert ok["linear_wing_valid"] is True and ok["linear_wing_note"] == ""
    assert ok["peak_wing_load_N"] == 30.0 and ok["max_wing_slope_rad"] == 0.01
    assert ok["linear_limit_load_N"] == min(linear_limit_load_N(model, s) for s in ("right", "left"))
    bad = validity_summary({**base, "wing_deflection_ratio": np.array([0.0, 0.05, 0.2, 0.3, 0.0])}, model)
    assert bad["linear_wing_valid"] is False and bad["max_wing_deflection_ratio"] == 0.3
    assert "t = 0.50 s" in bad["linear_wing_note"] and "t = 0.75 s" in bad["linear_wing_note"]
    assert "40 % of the samples" in bad["linear_wing_note"] and 0.01 < bad["linear_error_at_peak"] < 0.10


def test_linear_error_at_a_deflection_ratio():
    """At the linear deflection of 0.1 L the linear answer is ~1 % high (the threshold's reason); at the deflection
    the weaker wing's strip reaches at its 10 %-off load (elastica.linear_limit_load_N) it is 10 % high (brentq's
    1e-10 on alpha: 1e-6 here); it grows with the ratio."""
    from kite_exudyn.elastica import wing_strip
    from kite_exudyn.validity import linear_error_at
    model = load_model()
    assert 0.005 < linear_error_at(model, LINEAR_DEFLECTION_RATIO) < 0.0105
    strip = wing_strip(model, "right")            # the paper's right wing: load line 0.75 c from its clamp
    ratio = strip.rr_deflection_m_per_N * linear_limit_load_N(model, "right") / strip.length_m
    assert linear_error_at(model, ratio) == pytest.approx(0.10, abs=1e-6)
    e = [linear_error_at(model, r) for r in (0.05, 0.1, 0.2, 0.3)]
    assert e == sorted(e) and linear_error_at(model, 0.0) == 0.0


def test_flights_carry_the_monitor_and_the_root_clamp_says_it_left_the_range(tmp_path, capsys):
    """0.3 s from the trim (no gusts): the paper's wing stays in the linear range, the root-clamped paper-E wing
    starts at 0.32 of its span (trim tip 0.97 m on 3 m) and says so once on stderr and in the summary. The probe's
    grid holds both tips, so the ratio is at least each tip channel over the length; at the trim the wing load is
    the trim's wing forces projected on the pitched plate normal (0, -sin theta, cos theta), half per wing."""
    from kite_exudyn.flight.trim import trim_full_model, trim_load_breakdown
    for path in (None, ROOT_MODEL):
        model = load_model(path)
        said = []
        res = simulate(model, duration_s=0.3, gusts=False, logs_dir=tmp_path, record=False,
                       callbacks=FlightCallbacks(warning=said.append))
        err = "\n".join(said)
        s, c = res.summary, res.channels
        for key in ("max_wing_deflection_ratio", "max_wing_slope_rad", "linear_wing_valid", "peak_wing_load_N",
                    "linear_limit_load_N", "linear_wing_threshold_ratio", "linear_wing_note", "wing_clamp",
                    "linear_error_at_peak"):
            assert key in s, key
        assert s["wing_clamp"] == model.wing.clamp and s["status"] == "completed"
        a = model.wing.clamp_to_free_edge_m
        tips = np.maximum(np.abs(c["wingtip_deflection_m"]), np.abs(c["left_wingtip_deflection_m"])) / a
        assert np.all(c["wing_deflection_ratio"] >= tips * (1 - 1e-12))
        assert s["max_wing_deflection_ratio"] == c["wing_deflection_ratio"].max()
        tr = trim_full_model(model)
        b = trim_load_breakdown(model, tr)
        th = tr.theta_rad
        per_wing = 0.5 * (b["wings_lift_N"] + b["wings_drag_N"]) @ np.array([0.0, -np.sin(th), np.cos(th)])
        # the same pass at the same state, projected two ways. The channel is the larger wing, the breakdown the
        # mean of both: equal to rounding (1e-12) for the mirror-symmetric root clamp; the paper's asymmetric clamp
        # makes the right wing's lift larger by ~3e-6 (shear over its ~4 mm higher points) + ~1e-6 (span-axis
        # tilt), see tests/test_trim.py: within 1e-5 above the mean
        assert per_wing * (1 - 1e-12) <= c["wing_load_N"][0] <= per_wing * (1 + (1e-5 if model.wing.clamp == "paper"
                                                                                else 1e-12))
        if model.wing.clamp == "paper":
            assert s["linear_wing_valid"] is True and s["max_wing_deflection_ratio"] < 0.02
            assert s["linear_wing_note"] == "" and "warning" not in err
            assert s["peak_wing_load_N"] < s["linear_limit_load_N"]
        else:
            assert s["linear_wing_valid"] is False and s["max_wing_deflection_ratio"] > 0.3
            assert err.count("warning: the ") == 1 and "beyond the linear plate's range" in err
            assert "outside linear plate theory" in s["linear_wing_note"]
            assert s["peak_wing_load_N"] > s["linear_limit_load_N"]
