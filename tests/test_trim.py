"""Trim of the full kiteplane: the steady state at rest at (y, z) = (-800, 400), checked by
Exudyn's own residual and by flying from it; compared with the paper's simplified-model trim (0.65 deg, 61 N).

Why the full model needs more tension than the point mass (measured, printed below):
- tension: the tether's horizontal pull balances the drag of *every* surface. Wings 4.5 m^2 (the point mass
  uses S = 4.25 m^2 tuned to the paper's 61 N), plus horizontal tail 0.45, fin 0.225 and fuselage 0.196 m^2,
  all with C_D >= a = 0.1. That is ~26 % more drag area -> T = 77.1 N (drag of the tail, fin and fuselage
  alone ~11 N -> ~13 N of tension; 4.5 vs 4.25 m^2 wing ~3.4 N of drag -> ~4 N of tension).
- pitch: more lift is needed (weight + the larger tension's vertical component, 44.3 N vs 37.1 N), but the
  lifting area grows too (tail and fuselage lift, slope x area 30.9 m^2 vs 25.5 m^2): a rigid-wing full model
  trims at 0.639 deg. The paper's clamp (default) bends each wing chordwise by a few millimetres
  (right leading-edge tip 6.3 mm up): the span axis stays straight, so the flexible trim is the rigid one
  (0.639 deg). The root clamp at the paper's E (models/caverly2018_root_clamp.toml) bends each wing spanwise
  (tip ~0.97 m up on a 3 m span) and tilts the outer strips (dihedral): their angle of attack is
  alpha ~ theta cos(Gamma) and their lift leans inboard, so those wings lift 10 % less per radian -> 0.70 deg
  (T unchanged: 77.08 -> 77.10 N).
- pitching moment: the controller holds what the loads leave (the integral state, K_i xi = tau): -5.3 N m
  about f1 with the paper's clamp; -26.3 N m with the root clamp, whose deflected wings' drag acts 0.05-0.75 m
  above the fuselage centre (+22 N m nose-up).
- symmetry: the root clamp's wings are mirror images, so side force, rolling and yawing moments vanish to
  round-off. The paper's clamp is asymmetric (right wing clamped along its trailing edge, left along its
  leading edge): the wings deflect differently, which leaves rolling and yawing moments of ~1e-4 N m for the
  controller (see test_trim_residuals_vanish_and_symmetry).
"""

import dataclasses

import numpy as np
import pytest

from kite_exudyn import default_model_path, load_model
from kite_exudyn.engine import exudyn_quiet
from kite_exudyn.flight.trim import build_at_trim, trim_full_model, trim_load_breakdown

PAPER_THETA_DEG, PAPER_T_N = 0.65, 61.0


ROOT_MODEL = default_model_path().parent / "caverly2018_root_clamp.toml"


@pytest.fixture(scope="module")
def model():
    return load_model()


@pytest.fixture(scope="module")
def trim(model):
    return trim_full_model(model)


@pytest.fixture(scope="module")
def root_model():
    return load_model(ROOT_MODEL)


@pytest.fixture(scope="module")
def root_trim(root_model):
    return trim_full_model(root_model)


def _residual(ks):
    from kite_exudyn.flight.system_state import ode2_residual
    return ode2_residual(ks)


def _common_trim_checks(trim):
    assert trim.success
    # Levenberg-Marquardt at machine-level tolerances on the 20 steady-state equations: what is left is the rounding
    # of force sums of ~80 N that cancel (~1e-13 N) and LM's last step (measured 1.7e-11 N): 1e-9 N
    assert np.abs(trim.residual).max() < 1e-9
    assert 0.0 < trim.theta_rad < np.radians(2.0) and 50.0 < trim.tension_N < 120.0
    np.testing.assert_allclose(trim.position_m, [0.0, -800.0, 400.0], rtol=0, atol=0)           # held, not solved


def test_trim_residuals_vanish_and_symmetry(model, trim):
    """Paper's clamp (default). Side force: each wing's deflection is symmetric about its mid-span (plate,
    loads and the 1, y, y^2 basis are all symmetric under y -> l - y), so the span-axis tilts at its outer and inner
    points are equal and opposite and their lift's f1 components cancel: round-off (1e-9 N). Rolling and yawing
    moments do not vanish: the right wing's quarter-chord points (0.75 c from its clamp) rise ~4 mm, the left's
    (0.25 c from its clamp) ~0.2 mm, so (a) in the sheared wind (d ln U^2 / dz = 2 / (7 z)) the right wing's
    lift and drag are larger by 2/7 x 4e-3 / 400 = 3e-6 of ~20 N and ~29 N, at arms ~1.75 m: ~1e-4 N m; (b) the
    span axes tilt differently (slopes ~1e-3), changing lift by (1 - cos) ~ 1e-6 relative: ~1e-5 N m. Asserted
    below 1e-3 N m (a factor 5 on the estimate), and: without shear only (b) remains."""
    _common_trim_checks(trim)
    assert np.abs(trim.residual_all["force_N"]).max() < 1e-9                 # x too, by the mid-span symmetry
    moments = np.abs(trim.residual_all["rolling_yawing_moment_N_m"])
    assert 1e-7 < moments.max() < 1e-3
    # lift bends both wings up; the right wing's load line is 0.75 c from its clamp, the left's only 0.25 c
    assert 0.0 < trim.left_tip_deflection_m < trim.tip_deflection_m < 0.1 * model.wing.chord_m
    U = model.wind.reference_speed_m_s * (400.0 / model.wind.reference_height_m) ** model.wind.exponent
    flat = trim_full_model(model.replace(wind__exponent=0.0, wind__reference_speed_m_s=U))
    assert np.abs(flat.residual_all["rolling_yawing_moment_N_m"]).max() < 0.3 * moments.max()


def test_root_clamp_trim_is_mirror_symmetric(root_trim):
    """The root clamp's wings are mirror images: side force, rolling and yawing moments vanish to round-off."""
    _common_trim_checks(root_trim)
    # mirror images cancel to the rounding of ~20-80 N forces at arms of a few m (~1e-13 N m; measured 7e-15 N and
    # 5e-13 N m) and the trim's 1e-11 N residual: 1e-9
    assert np.abs(root_trim.residual_all["force_N"]).max() < 1e-9
    assert np.abs(root_trim.residual_all["rolling_yawing_moment_N_m"]).max() < 1e-9
    assert root_trim.tip_deflection_m == pytest.approx(root_trim.left_tip_deflection_m, abs=1e-9)   # mirror image
    assert root_trim.tip_deflection_m > 0.3                                  # lift bends the wings up


def test_trim_is_an_equilibrium_of_the_exudyn_model(model, trim):
    """Exudyn's own residual at the trim state: elastic rows, net force on the three bodies, drum."""
    ks = build_at_trim(model, trim, duration_s=3.0)
    R = _residual(ks)
    mbs = ks.mbs
    # Exudyn's residual at the trim: the trim's own 1e-11 N plus Exudyn's rounding of its force sums (elastic forces
    # K_e q of ~20 N, joint reactions of ~80 N that cancel between the bodies): ~1e-13 N; measured 7e-12 (wings),
    # 2.5e-11 (net force), 1.9e-11 N (drum). 1e-9 / 1e-8 N
    for wb in ks.wings.values():
        i = mbs.GetNodeODE2Index(wb.node_modal)
        assert np.abs(R[i:i + 9]).max() < 1e-9
    nodes = [ks.node_fuselage] + [wb.node_ref for wb in ks.wings.values()]
    net = sum(R[mbs.GetNodeODE2Index(n):mbs.GetNodeODE2Index(n) + 3] for n in nodes)   # joint forces cancel
    assert np.abs(net).max() < 1e-8
    assert abs(R[mbs.GetNodeODE2Index(ks.node_drum)]) < 1e-8                 # tether tension = winch force


def test_flight_from_trim_stays_put(model, trim):
    """2 s of the full model from the trim: drift below 1e-6 m.

    Bound: the trim residuals are ~1e-11 N on a 1 kg kite, i.e. 1/2 (dF/m) t^2 ~ 2e-11 m over 2 s; 1e-6 m
    leaves a factor 1e4 for amplification by any unstable mode and for Newton's 1e-10 tolerance, and is
    far below the drift of a state that is not trimmed (the point-mass trim, checked below: > 1 mm).
    """
    ks = build_at_trim(model, trim, duration_s=3.0)
    rec = []

    def post(mbs, t):
        r, C_af, v, w = ks.fuselage_state()
        rec.append((t, r.copy(), v.copy(), ks.flight.last_pass().tension, ks.drum_state()[0], C_af.copy(), w.copy()))
        return True

    ks.mbs.SetPostStepUserFunction(post)
    with exudyn_quiet():
        assert ks.solve(2.0)
    drift = max(np.linalg.norm(r[1] - trim.position_m) for r in rec)
    speed = max(np.linalg.norm(r[2]) for r in rec)
    tension = np.array([r[3] for r in rec])
    stretch = np.linalg.norm(ks.kite_com_state()[0]) - rec[-1][4]
    print(f"\nflight from the trim, 2 s: max drift {drift:.1e} m, max speed {speed:.1e} m/s, "
          f"tension {tension.min():.6f}..{tension.max():.6f} N, tether stretch {stretch:.6f} m "
          f"(T/k = {trim.tension_N / model.tether.stiffness_N_m:.6f} m)")
    assert drift < 1e-6 and speed < 1e-6                       # measured 7e-10 m
    # the tension follows the stretch: k_t x (drift) + c_t x (speed) <= 350 x 1e-6 + 37 x 1e-6 = 4e-4 N would be
    # the bound the drift allows; measured 2.3e-8 N. 1e-6 N keeps the test sharp (a 3e-9 m stretch change)
    assert np.abs(tension - trim.tension_N).max() < 1e-6
    # the stretch |r_com| - s: 894 m minus 894 m - 0.22 m, cancellation eps x 894 = 2e-13 m, plus the drift: 1e-9 m
    assert stretch == pytest.approx(trim.tension_N / model.tether.stiffness_N_m, abs=1e-9)
    # the attitude holds too: the controller's integral state K_i xi supplies the pitching moment the loads leave
    # (-5.3 N m). Measured: attitude entries move by 4e-14, |omega| <= 2e-10 rad/s; with xi 1 % off (0.05 N m) they
    # move by 7e-7 and 1.4e-4 rad/s. 1e-9 and 1e-7 rad/s sit between, with margins of ~1e4 and ~700
    attitude = max(np.abs(r[5] - rec[0][5]).max() for r in rec)
    rate = max(np.abs(r[6]).max() for r in rec)
    assert attitude < 1e-9 and rate < 1e-7

    # contrast: the simplified model's trim (its theta and T, undeformed wings) is not a steady state here
    from kite_exudyn.aero import AeroSurfaces
    from optim import PointMassModel
    from optim import trim as pm_trim
    pm = pm_trim(PointMassModel.from_model(model))
    other = dataclasses.replace(trim, theta_rad=pm.theta_rad, tension_N=pm.tension_N,
                                q_right=np.zeros(9), q_left=np.zeros(9), integral_state=np.zeros(3),
                                aero_state=AeroSurfaces.from_model(model).initial_state(pm.theta_rad))
    ks2 = build_at_trim(model, other, duration_s=2.0)
    with exudyn_quiet():
        assert ks2.solve(0.5)
    drift2 = np.linalg.norm(ks2.fuselage_state()[0] - trim.position_m)
    print(f"   from the point-mass trim ({np.degrees(pm.theta_rad):.3f} deg, {pm.tension_N:.2f} N): drift "
          f"{drift2:.3f} m in 0.5 s")
    assert drift2 > 1e-3


def test_report_against_the_paper(model, trim, root_trim):
    """Full-model trim next to the paper's simplified model, and what makes the difference."""
    from optim import PointMassModel
    from optim import trim as pm_trim
    pm = pm_trim(PointMassModel.from_model(model))
    pm45 = pm_trim(PointMassModel.from_model(model.replace(pointmass__area_m2=2 * model.wing.area_m2)))
    rigid = trim_full_model(model, rigid_wings=True)
    b = trim_load_breakdown(model, trim)
    drag_wing = -b["wings_drag_N"][1]
    drag_rest = -(b["htail_drag_N"][1] + b["fin_drag_N"][1] + b["fuselage_drag_N"][1])
    cos_y = b["tether_N"][1] / trim.tension_N     # tether direction (to the c.o.m.): T cos = total drag
    lines = [
        "",
        f"{'':38s} {'theta (deg)':>11s} {'T (N)':>8s}",
        f"{'paper, simplified model':38s} {PAPER_THETA_DEG:11.3f} {PAPER_T_N:8.2f}",
        f"{'point mass, S = 4.25 m^2 (model file)':38s} {np.degrees(pm.theta_rad):11.3f} {pm.tension_N:8.2f}",
        f"{'point mass, S = 4.5 m^2 (wing area)':38s} {np.degrees(pm45.theta_rad):11.3f} {pm45.tension_N:8.2f}",
        f"{'full model, rigid (undeformed) wings':38s} {rigid.theta_deg:11.3f} {rigid.tension_N:8.2f}",
        f"{'full model, flexible wings (trim)':38s} {trim.theta_deg:11.3f} {trim.tension_N:8.2f}",
        f"{'  the same, root clamp (paper E)':38s} {root_trim.theta_deg:11.3f} {root_trim.tension_N:8.2f}",
        f"drag (N): wings {drag_wing:.2f}, tail+fin+fuselage {drag_rest:.2f} (-> {drag_rest / cos_y:.2f} N of T)",
        f"lift (N): wings {b['wings_lift_N'][2]:.2f}, tail {b['htail_lift_N'][2]:.2f}, fuselage "
        f"{b['fuselage_lift_N'][2]:.2f}; weight 9.81 + tether {-b['tether_N'][2]:.2f}",
        f"wing tip deflection {trim.tip_deflection_m:.4f} m (root clamp {root_trim.tip_deflection_m:.3f} m); wing alpha (deg) "
        f"{np.round(np.degrees(trim.alpha_rad[:3]), 3)} vs theta {trim.theta_deg:.3f}",
        f"steady control torque {trim.control_torque_f_N_m[0]:.2f} N m about f1 (integral xi = "
        f"{trim.integral_state[0]:.3e} rad s)",
    ]
    print("\n".join(lines))
    assert pm.tension_N == pytest.approx(PAPER_T_N, abs=0.5)                     # the paper's values, rounded
    assert np.degrees(pm.theta_rad) == pytest.approx(PAPER_THETA_DEG, abs=0.01)
    # the tension difference is the drag of the extra surfaces and the larger wing: the horizontal force balance of
    # the trim, to its residual (1e-11 N of ~70 N) and the rounding of the breakdown's sums: 1e-9 relative
    assert trim.tension_N * cos_y == pytest.approx(drag_wing + drag_rest, rel=1e-9)
    assert drag_rest / cos_y > 10.0
    # rigid wings trim at the point-mass pitch; the paper's clamp bends the wings chordwise by millimetres and keeps
    # the span axis straight: its trim is the rigid one (1e-3 deg). The root clamp's spanwise bending (dihedral)
    # costs lift per radian: +0.06 deg
    assert abs(rigid.theta_deg - PAPER_THETA_DEG) < 0.03
    assert abs(trim.theta_deg - rigid.theta_deg) < 1e-3
    assert root_trim.theta_deg - rigid.theta_deg > 0.03
    for tr in (trim, root_trim):
        assert abs(tr.tension_N - rigid.tension_N) < 1.0


def test_a_trim_flight_builds_one_exudyn_system(model, monkeypatch):
    """A flight without a trajectory trims (no Exudyn system: the load pass on the geometry and the coordinates
    alone) and is built once, at the trim: Exudyn's SystemContainer is created exactly once, by that build."""
    from kite_exudyn.engine import load_exudyn
    from kite_exudyn.flight import flight as flight_module
    exu = load_exudyn()
    made, builds = [], []
    real_container, real_build = exu.SystemContainer, flight_module.build

    def container(*args, **kwargs):
        made.append(1)
        return real_container(*args, **kwargs)

    def build(*args, **kwargs):
        builds.append(1)
        return real_build(*args, **kwargs)

    monkeypatch.setattr(exu, "SystemContainer", container)
    monkeypatch.setattr(flight_module, "build", build)
    flight = flight_module.Flight(model, duration_s=0.1, gusts=False)
    assert len(made) == 1 and len(builds) == 1
    assert flight.full_trim is not None and flight.ks.state.pitch_rad == flight.full_trim.theta_rad


def test_the_trim_loads_exudyns_fast_build(monkeypatch):
    """The trim uses Exudyn's helpers (Euler parameters) without a system: they must come through the engine, which
    chooses the fast build; imported directly first, they would load the other build, and the flight built after
    the trim would run on it (same equations, different rounding, slower). In a fresh process."""
    import subprocess
    import sys
    from pathlib import Path
    monkeypatch.delenv("EXUDYN_MODULE", raising=False)
    code = ("import sys; from kite_exudyn import load_model; from kite_exudyn.flight.trim import trim_full_model; "
            "trim_full_model(load_model()); print(sorted(k for k in sys.modules if k.startswith('exudyn.exudynCPP'))[0])")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                       cwd=Path(__file__).resolve().parents[1])
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["exudyn.exudynCPPfast"]
