"""Exudyn assembly vs the paper's analytic model.

References: the closed-form energies of SPEC §3 (kite_exudyn.energy, written without Exudyn), energy
conservation of the free, undamped system, scipy eigh(K_e, M_e), and an independent numpy null-space
linearisation of the jointed kiteplane (SPEC §4).
"""

import json
import subprocess
import sys

import numpy as np
import pytest

from kite_exudyn import ModelError, default_model_path, load_model
from kite_exudyn.params import builtin_model_path
from kite_exudyn.flight.assembly import BuildOptions, BuildState, build, wing_geometry
from kite_exudyn.flight.system_state import get_state, state_coordinates
from kite_exudyn.validation import checks as V
from kite_exudyn.wind import Wind
from support.exact_ritz import frequencies_hz as exact_frequencies_hz


ROOT_MODEL = default_model_path().parent / "caverly2018_root_clamp.toml"
READINGS = {"paper": None, "root": ROOT_MODEL}      # the default model reads the paper literally
EPS = np.finfo(float).eps


@pytest.fixture(scope="module")
def model():
    return load_model()


@pytest.fixture(scope="module", params=sorted(READINGS))
def any_model(request):
    """The model under each wing-clamp reading (SPEC "Wing clamp: two readings")."""
    m = load_model(READINGS[request.param])
    assert m.wing.clamp == request.param
    return m


def test_default_model_reads_the_paper_literally(model):
    assert model.wing.clamp == "paper"


def test_geometry_matches_the_paper(any_model):
    model = any_model
    ks = build(model)
    w, R = model.wing, model.fuselage.radius_m
    # wings meet the fuselage surface, span 6.5 m tip to tip; each wing frame at its paper corner (SPEC §2). Positions
    # are sums and products of the model's lengths (<= 3.25 m, ulp 4.4e-16): 1e-15 / 1e-14 allow a few to ~20 ulps;
    # rotation entries are 0 and +-1 (exact)
    C_r, r_r = wing_geometry(model, "right")
    C_l, r_l = wing_geometry(model, "left")
    np.testing.assert_allclose(r_r, [R, w.leading_edge_position_m - w.chord_m, 0.0], atol=1e-15)   # root/TE corner
    np.testing.assert_allclose(r_l, [-R, w.leading_edge_position_m, 0.0], atol=1e-15)             # root/LE corner
    span_r, span_l = (np.linalg.norm(C @ ks.wings[s].span_axis) for s, C in (("right", C_r), ("left", C_l)))
    tip_r = r_r + C_r @ np.r_[ks.wings["right"].mesh_xy[ks.wings["right"].tip_node], 0.0]
    tip_l = r_l + C_l @ np.r_[ks.wings["left"].mesh_xy[ks.wings["left"].tip_node], 0.0]
    assert span_r == span_l == pytest.approx(1.0, rel=4 * EPS, abs=0)      # the norm of a unit axis
    assert tip_r[0] - tip_l[0] == pytest.approx(6.5, abs=1e-14)
    # the deflection tips: the right wing's leading-edge tip; the left wing's leading-edge tip, or its
    # trailing-edge tip when its leading edge is the clamped edge (paper's reading)
    assert tip_r[1] == pytest.approx(w.leading_edge_position_m, abs=1e-15)
    assert tip_l[1] == pytest.approx(w.leading_edge_position_m - (w.chord_m if w.clamp == "paper" else 0.0), abs=1e-15)
    # the left wing frame is the right one turned half a turn about the plate normal; both are rotations
    np.testing.assert_allclose(C_l, C_r @ np.diag([-1.0, -1.0, 1.0]), atol=1e-15)
    for C in (C_l, C_r):
        assert np.linalg.det(C) == pytest.approx(1, rel=8 * EPS, abs=0)       # entries 0, +-1: a few roundings
    # the plate normal (wing z): up for the root clamp; x = chord, y = span -> z = x cross y = down (paper)
    assert C_r[2, 2] == (1.0 if w.clamp == "root" else -1.0)
    # the mesh's load points are on the quarter-chord line at the span thirds (SPEC §5), in F_f
    for side, sgn in (("right", 1.0), ("left", -1.0)):
        wb = ks.wings[side]
        P = wb.r_fw_f + np.column_stack([wb.mesh_xy[wb.load_nodes], np.zeros(3)]) @ wb.C_fw.T
        np.testing.assert_allclose(P, np.column_stack([sgn * (R + w.span_m * np.array([1, 3, 5]) / 6),
                                                       np.full(3, w.leading_edge_position_m - w.chord_m / 4),
                                                       np.zeros(3)]), atol=1e-14)
    # whole-kite mass equals the paper's 1 kg (fuselage body + two Exudyn wing bodies)
    m = ks.mbs.GetObjectParameter(ks.body_fuselage, "mass")
    m += sum(ks.mbs.GetObjectParameter(wb.obj, "mass") for wb in ks.wings.values())
    assert m == pytest.approx(1.0, rel=1e-12)                  # a sum of three masses: 2 eps


def test_energies_equal_paper_closed_forms_at_random_states(any_model):
    c = V.check_energies(any_model, n_states=100, seed=3)
    assert c.passed, c
    # relative difference of Exudyn's energies and the closed forms: the wing's mass matrix has cond ~2e6 (scaled
    # basis, EXUDYN_NOTES), so eps x cond = 4e-10 bounds the rounding of either side (measured 3e-15); 1e-9
    assert c.value < 1e-9


def test_free_fall_is_exact(model):
    """1 s of free fall of the undeformed kite: z drops g t^2 / 2, the wings stay undeformed."""
    ks = build(model, BuildOptions(tether=False))
    ks.solve(1.0)
    st = get_state(ks)
    # generalized-alpha integrates a constant acceleration exactly: only rounding is left, 500 steps x eps x 400 m
    # = 4e-11 m (measured 1e-11); the wings' coordinates see the rounding of the FFRF inertia terms (measured 1e-11)
    assert st.r_f[2] == pytest.approx(400 - 0.5 * model.environment.gravity_m_s2, abs=1e-9)
    assert np.abs(st.wings["right"].q).max() < 1e-9


def test_clamped_and_free_free_frequencies(any_model):
    c, f = V.check_clamped_frequencies(any_model)
    assert c.passed, c
    c, f_ff = V.check_free_free(any_model)
    assert c.passed, c
    assert len(f_ff) == 18     # 9 elastic coordinates per wing, Table I


def test_paper_clamp_first_frequency_matches_an_independent_cfff_plate(model):
    """Issue 11: the default wing's first clamped frequency (Exudyn's eigensolver, checked against eigh above)
    within 1 % of an independent Rayleigh-Ritz solve (Legendre basis, converged 14 x 12) of a 0.75 m x 3 m C-F-F-F
    plate clamped along its long edge; the 3 x 3 basis is a Ritz upper bound."""
    _, f = V.check_clamped_frequencies(model)
    w = model.wing
    ref = V.cfff_plate_frequencies_hz(0.75, 3.0, w.flexural_rigidity_N_m, w.poisson_ratio, w.mass_kg / 2.25)[0]
    assert 0.0 <= f[0] / ref - 1.0 < 0.01                  # Ritz upper bound; measured +0.30 %
    # the same 3 x 3 Ritz problem in exact rational arithmetic (tests/support/exact_ritz.py); the float eigh of
    # the rounded matrices: <= n eps cond(scaled mass) = 9 x 2.2e-16 x 3.0e6 = 6e-9 on lambda, 3e-9 on f
    a, b = w.plate_extents_m
    exact = exact_frequencies_hz(a, b, w.thickness_m, w.youngs_modulus_Pa, w.poisson_ratio, w.mass_kg,
                                 w.basis_x, w.basis_y, 1, guesses=f)
    assert f[0] == pytest.approx(exact[0], rel=3e-9)


def test_conservation_step_resolves_the_excited_wing_modes(any_model):
    """omega h of the third clamped mode at the conservation step is at most CONSERVATION_OMEGA_H, and the step
    is the model's divided by an integer (the same time grid)."""
    h = V.conservation_step_s(any_model)
    f3 = V.clamped_frequencies_hz(V.wing_matrices(any_model.wing))[2]
    assert 2 * np.pi * f3 * h <= V.CONSERVATION_OMEGA_H * (1 + 1e-12)      # slack for the rounding of the product
    k = any_model.simulation.step_s / h
    assert k == pytest.approx(round(k), abs=1e-12) and k >= 1            # a quotient of h = step / k: a few eps of k


def test_build_creates_the_items_at_the_given_state(model):
    """build(..., state=BuildState) starts the system in that state with nothing written after assembly: Exudyn's
    own outputs give back the pose, rates, wing deflections, tether and first-order states asked for."""
    from kite_exudyn.frames import dcm_from_euler
    rng = np.random.default_rng(3)
    q = {"right": 0.01 * rng.standard_normal(9), "left": 0.01 * rng.standard_normal(9)}
    aero = rng.standard_normal((10, 3))
    st = BuildState(position_m=(1.0, -20.0, 300.0), roll_rad=0.1, pitch_rad=0.2, yaw_rad=-0.3,
                    velocity_m_s=(0.5, 10.0, -2.0), angular_velocity_rad_s=(0.05, -0.1, 0.2), wing_q=q,
                    tether_tension_N=70.0, aero_state=aero, integral=(0.1, -0.2, 0.3))
    ks = build(model, BuildOptions(aero=True, control=True, wind=Wind.from_model(model, gusts=False)), st)
    r, C_af, v, w = ks.fuselage_state()
    # Exudyn's outputs of coordinates set at creation: position and velocity exact, the rotation through Euler
    # parameters (a few eps of a unit matrix), the angular velocity through ep_t (rates of ~0.2: 1e-15)
    assert np.array_equal(r, st.position_m) and np.array_equal(v, st.velocity_m_s)
    assert np.abs(C_af - dcm_from_euler(0.1, 0.2, -0.3).T).max() < 10 * EPS
    assert np.abs(w - st.angular_velocity_rad_s).max() < 1e-14
    for side in ("right", "left"):
        assert np.array_equal(ks.wing_state(side)[4], q[side])
    # the tether at rest stretched by T/k_t (SPEC §5): |r_com| - s = T/k_t, to the rounding of ~300 m (1e-13 m)
    r_com, v_com = ks.kite_com_state()
    s, s_t = ks.drum_state()
    assert np.linalg.norm(r_com) - s == pytest.approx(70.0 / model.tether.stiffness_N_m, abs=1e-12)
    assert s_t == pytest.approx(r_com @ v_com / np.linalg.norm(r_com), abs=1e-13)    # rate of |r_com|: no stretch rate
    x = np.array(ks.mbs.systemData.GetODE1Coordinates())
    assert np.array_equal(x[:30], aero.ravel()) and np.array_equal(x[30:], [0.1, -0.2, 0.3])
    # and the state read back maps onto Exudyn's own coordinate vectors (what the trim evaluates without writing):
    # Euler parameters from a rotation matrix round to a few eps
    qv, qtv = state_coordinates(ks, get_state(ks))
    sd = ks.mbs.systemData
    assert np.abs(qv - np.array(sd.GetODE2Coordinates())).max() < 1e-13
    assert np.abs(qtv - np.array(sd.GetODE2Coordinates_t())).max() < 1e-13


def test_flight_loads_without_a_system_are_the_built_systems(model):
    """The flight coordinates alone (FlightCoordinates.local, what the trim evaluates on) against a system built at
    a general state: the same reference coordinates to the bit (Exudyn's own helper makes the wings' Euler
    parameters inside the FFRF interface; node_reference calls the same function), the same state vectors at the
    flight coordinates, and the same compiled pass on them: every load and rate bit-identical (one kernel, the
    same numbers in its buffers; only the coordinate indices differ)."""
    from kite_exudyn.flight.coordinates import FlightCoordinates
    from kite_exudyn.flight.geometry import KiteGeometry
    from kite_exudyn.flight.loads import FlightLoads
    rng = np.random.default_rng(5)
    q = {"right": 0.01 * rng.standard_normal(9), "left": 0.01 * rng.standard_normal(9)}
    st = BuildState(position_m=(2.0, -300.0, 250.0), roll_rad=-0.2, pitch_rad=0.15, yaw_rad=0.4,
                    velocity_m_s=(1.0, 15.0, -3.0), angular_velocity_rad_s=(0.1, 0.05, -0.2), wing_q=q,
                    tether_tension_N=60.0, aero_state=rng.standard_normal((10, 3)), integral=(0.2, 0.1, -0.1))
    wind = Wind.from_model(model, gusts=False)
    ks = build(model, BuildOptions(aero=True, control=True, wind=wind), st)
    kite = KiteGeometry.of(model)
    local = FlightCoordinates.local(kite, st.position_m, st.C_af, tether=True)
    system = FlightCoordinates.of_system(ks)
    assert np.array_equal(local.refs, system.refs)
    assert np.array_equal(kite.r_com_f, ks.r_com_f)
    loc = system.indices
    assert len(loc) == local.n_ode2 == 7 + 2 * (7 + 9) + 1
    state = get_state(ks)
    qv, qtv = state_coordinates(ks, state)
    ql, qtl = local.state_vectors(state)
    assert np.array_equal(ql, qv[loc]) and np.array_equal(qtl, qtv[loc])
    fl = FlightLoads(kite, wind=wind, schedule=ks.flight.schedule, aero=True, control=True, tether=True,
                     coordinates=local)
    x = np.array(ks.mbs.systemData.GetODE1Coordinates())
    a, b = ks.flight.evaluate(0.3, qv, qtv, x), fl.evaluate(0.3, ql, qtl, x)
    for name in ("generalised_forces", "rates", "point_forces", "points", "torque", "tether_force", "tau_f"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert a.tension == b.tension and np.abs(a.generalised_forces).max() > 1.0
    with pytest.raises(RuntimeError, match="not bound to an Exudyn system"):
        fl.apply(0.0)


def test_tether_pulls_but_never_pushes(model):
    """A drum paid out beyond the kite's distance gives no force; a stretched tether pulls toward the winch.

    The tension is k_t e with e = |r| - s; |r| ~ 894 m carries a rounding error ~ 2.2e-16 x 894 = 2e-13 m, so
    for e = 0.1 m the relative error of k_t e is ~2e-12: asserted to 1e-9. The direction comes from Exudyn's own
    marker output (independent of the flight-load pass) and agrees to rounding (1e-12).
    """
    ks = build(model, BuildOptions(initial_tether_tension_N=0.0))
    sd = ks.mbs.systemData
    q, qt = np.array(sd.GetODE2Coordinates()), np.array(sd.GetODE2Coordinates_t())
    i = ks.mbs.GetNodeODE2Index(ks.node_drum)
    s0 = q[i]
    q[i] = s0 + 0.5                                             # drum paid out 0.5 m: slack
    slack = ks.flight.evaluate(0.0, q, qt, [])
    assert slack.tension == 0.0 and np.all(slack.tether_force == 0.0)
    q[i] = s0 - 0.1                                             # 0.1 m stretch
    taut = ks.flight.evaluate(0.0, q, qt, [])
    assert taut.tension == pytest.approx(model.tether.stiffness_N_m * 0.1, rel=1e-9)
    r, _ = ks.kite_com_state()
    assert np.allclose(taut.tether_force, -taut.tension * r / np.linalg.norm(r), rtol=0, atol=1e-12 * taut.tension)


@pytest.mark.parametrize("reading", sorted(READINGS))
def test_validate_cli_json(tmp_path, reading):
    """``kite-exudyn validate --json`` passes under both clamp readings (energies, conservation, Exudyn's clamped
    and free-free frequencies, plate checks) and reports the reading, the frequencies and the linear range."""
    path = [] if READINGS[reading] is None else [str(READINGS[reading])]
    r = subprocess.run([sys.executable, "-m", "kite_exudyn", "validate", *path, "--json", "--logs", str(tmp_path),
                        "--no-rerun"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["passed"] is True, [c for c in d["checks"] if not c["passed"]]
    assert d["wing_clamp"] == reading and d["linear_range"]["wing_clamp"] == reading
    assert d["linear_range"]["linear_limit_load_N"] == d["wing_readings"][reading]["linear_limit_load_N"]
    # the same eigenvalue solve reported twice (through JSON's 17 significant digits): equal to rounding
    assert d["wing_frequencies_hz"] == pytest.approx(d["wing_readings"][reading]["frequencies_hz"], rel=1e-12)
    drifts = d["conservation_drift_J"]
    assert drifts[0] > drifts[1] > drifts[2]
    assert {"name", "passed", "value", "tolerance", "unit"} <= set(d["checks"][0])
    assert set(d["wing"]) == {"span_m", "chord_m", "thickness_m", "youngs_modulus_Pa", "poisson_ratio",
                              "mass_kg", "basis"}
    assert d["wing"]["basis"] == [3, 3]
    f = d["wing_frequencies_hz"]
    assert f == sorted(f) and len(f) == 9
    assert (tmp_path / d["run_id"] / "summary.json").is_file()


def test_the_flexible_build_refuses_a_rigid_derivative_model():
    """models/ampyx_ap2.toml (wing.model = "rigid", aerodynamics.model = "derivatives") is not the kiteplane this
    build assembles: one line naming both choices, never a flexible kite built from the file's unused plates."""
    with pytest.raises(ModelError, match=r"^wing\.model = 'rigid', aerodynamics\.model = 'derivatives': this build "
                                         r"assembles the flexible kiteplane with strips only"):
        build(load_model(builtin_model_path("ampyx_ap2")))
