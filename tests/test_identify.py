"""The identified planning model: a point-mass plant is recovered, the full kite's polar against the surfaces'
closed form, bad sweep points named, the model file it writes plans and loads."""

import math

import numpy as np
import pytest

from kite_exudyn.commands import main
from kite_exudyn.plan.identification import IdentificationError, identify
from kite_exudyn.params import load_model
from optim import PointMassModel, trim


@pytest.fixture(scope="module")
def model():
    return load_model()


def _plant(model, **pm):
    """A point mass with known parameters and its wind-tunnel sampler: at rest in a horizontal wind V at pitch
    theta, alpha = theta, so its aerodynamic force is q V^2 (C_L, -C_D) in (z, y) (SPEC §7 at rest)."""
    m = model.replace(**{f"pointmass__{k}": v for k, v in pm.items()})
    plant = PointMassModel.from_model(m)

    def sample(theta, V):
        cl = plant.lift_coefficient(theta)
        return plant.q_m2_kg_m3 * V * V * cl, plant.q_m2_kg_m3 * V * V * plant.drag_coefficient(cl), {}
    return plant, sample


def test_point_mass_plant_is_recovered_paper_form(model):
    plant, sample = _plant(model, lift_slope_per_rad=7.1, drag_a=0.13, drag_b=0.0035, lift_offset=0.05)
    ident = identify(model, sampler=sample, mass_kg=plant.mass_kg, check_steady_states=False)
    # exact data of the fitted form: least squares returns it to the conditioning of the normal equations
    # (cond ~1e2 on alpha in [-0.1, 0.28] rad and C_L^2 in [0, 4]) times eps: 1e-12 relative is ample
    assert ident.form == "paper"
    assert ident.lift_slope_per_rad == pytest.approx(7.1, rel=1e-12)
    assert ident.lift_offset == pytest.approx(0.05, rel=1e-10)
    assert ident.drag_a == pytest.approx(0.13, rel=1e-12) and ident.drag_b == pytest.approx(0.0035, rel=1e-11)
    assert ident.lift_residual_rms < 1e-13 and ident.drag_residual_rms < 1e-13


def test_point_mass_plant_with_a_richer_polar_gets_the_richer_form(model):
    plant, sample = _plant(model, drag_a=0.1, drag_b=0.004, drag_linear=-0.02)
    ident = identify(model, sampler=sample, mass_kg=plant.mass_kg, check_steady_states=False)
    # the paper's form misses the linear term: C_L spans 0..2.3, so -0.02 C_L is a few % of C_D -> above 0.5 %
    assert ident.paper_form_residuals["drag"] > 5e-3
    assert ident.form == "quadratic polar"
    assert (ident.drag_a, ident.drag_linear, ident.drag_b) == pytest.approx((0.1, -0.02, 0.004), rel=1e-10)


def test_steady_states_of_the_plant_match_its_own_trim(model):
    """The check compares the trim of 'the full kite' (here the plant's own closed-form trim) with the identified
    point mass's: identical laws, so identical trims to the root finder's tolerance."""
    plant, sample = _plant(model, lift_slope_per_rad=7.0, drag_a=0.12)

    def plant_trim(m, y, z):
        pm = PointMassModel.from_model(m.replace(pointmass__lift_slope_per_rad=7.0, pointmass__drag_a=0.12))
        tr = trim(pm, y, z)
        return tr.theta_rad, tr.tension_N
    ident = identify(model, sampler=sample, mass_kg=plant.mass_kg, full_trim=plant_trim)
    assert len(ident.steady_states) >= 5
    assert len({round(r["full_theta_deg"], 3) for r in ident.steady_states}) >= 5     # >= 5 pitch angles
    # Brent's root to 1e-15 rad; the fitted coefficients to ~1e-12 relative -> tension to ~1e-11
    assert ident.max_tension_error < 1e-9 and ident.max_theta_error_deg < 1e-8


def test_a_point_that_cannot_trim_is_named_and_skipped(model):
    plant, sample = _plant(model)
    warnings = []

    def flaky(theta, V):
        if abs(math.degrees(theta) - 16.0) < 1e-9 and V == 32.0:
            raise ArithmeticError("the wings' static deflection did not converge")
        return sample(theta, V)
    ident = identify(model, sampler=flaky, mass_kg=1.0, check_steady_states=False, on_warning=warnings.append)
    assert ident.skipped == [(16.0, 32.0, "the wings' static deflection did not converge")]
    assert len(warnings) == 1 and "pitch 16 deg, airspeed 32 m/s" in warnings[0]
    assert ident.lift_slope_per_rad == pytest.approx(plant.lift_slope_per_rad, rel=1e-12)


def test_too_few_points_left_is_an_input_error(model):
    def broken(theta, V):
        if V > 8.0:
            raise ArithmeticError("no static deflection")
        return 1.0 + theta, 0.1, {}
    with pytest.raises(IdentificationError, match="only 0 sweep points trimmed|only [0-7] sweep points"):
        identify(model, sampler=broken, mass_kg=1.0, alphas_deg=(0.0, 2.0, 4.0), check_steady_states=False)


def test_full_kite_polar_against_the_surfaces_closed_form(model):
    """At rest every surface sees alpha = theta (the fin zero), so the whole kite's lift per radian is
    sum C2_i S_i and its drag a = sum a_i S_i / S, b = sum b_i C2_i^2 S_i S / (sum C2_i S_i)^2 (SPEC §5 summed).
    The wings' static deflection tilts their outer lift (slope <= 0.02 rad at these loads: cos - 1 ~ 2e-4) and
    the shear varies by +-0.1 % across the span (p Delta z / z, cancelling to second order): 0.3 % bounds both."""
    w, h, f = model.wing, model.horizontal_stabiliser, model.fuselage
    S = model.pointmass.area_m2
    surf = [(2 * w.area_m2, w.lift_slope_per_rad, w.drag_a, w.drag_b),
            (2 * h.area_m2, h.lift_slope_per_rad, h.drag_a, h.drag_b),
            (f.reference_area_m2, f.lift_slope_per_rad, f.drag_a, f.drag_b)]
    fin = model.vertical_stabiliser
    lift = sum(a * c2 for a, c2, _, _ in surf)
    a_cl = (sum(a * da for a, _, da, _ in surf) + fin.area_m2 * fin.drag_a) / S
    b_cl = sum(a * db * c2 ** 2 for a, c2, _, db in surf) * S / lift ** 2
    ident = identify(model, alphas_deg=(-3.0, 2.0, 6.0, 10.0), airspeeds_m_s=(10.0, 25.0), check_steady_states=False)
    assert ident.form == "paper" and not ident.skipped
    assert ident.lift_slope_per_rad == pytest.approx(lift / S, rel=3e-3)
    assert ident.drag_a == pytest.approx(a_cl, rel=3e-3) and ident.drag_b == pytest.approx(b_cl, rel=1e-2)
    assert abs(ident.lift_offset) < 1e-3
    assert ident.mass_kg == pytest.approx(model.kiteplane.total_mass_kg, rel=1e-12)


def test_identified_model_file_loads_and_inherits(model, tmp_path):
    plant, sample = _plant(model, lift_slope_per_rad=7.2, drag_a=0.125, drag_b=0.0034)
    ident = identify(model, sampler=sample, mass_kg=1.0, check_steady_states=False)
    p = tmp_path / "ident.toml"
    p.write_text(ident.model_toml("caverly2018", model.sha256))
    m = load_model(p)
    assert m.pointmass.source == "identified" and m.pointmass.lift_slope_per_rad == pytest.approx(7.2, rel=1e-12)
    assert m.wing == model.wing and m.tether == model.tether             # the same full kite
    assert m.identified["form"] == "paper" and m.identified["base_model"] == "caverly2018"
    pm = PointMassModel.from_model(m)
    assert pm.source == "identified"


def test_cli_bad_output_folder_exits_2(tmp_path, capsys):
    code = main(["identify", "-o", str(tmp_path / "missing" / "x.toml"), "--logs", str(tmp_path)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "-o" in err[0]
