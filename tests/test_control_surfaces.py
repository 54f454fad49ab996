"""Control surfaces and their allocation: Glauert's flap effectiveness, a deflected surface's load against strip
theory by hand, the DAQP allocation against the weighted pseudo-inverse and against cvxpy, the model's checks."""

import json
import math

import numpy as np
import pytest
from scipy.integrate import quad

from kite_exudyn.allocation import ControlAllocator
from kite_exudyn.control_surfaces import SURFACE_POINTS, SurfaceSet, flap_law, glauert_flap_effectiveness, servo_law
from kite_exudyn.params import ModelError, load_model, model_from_dict, model_to_dict

MODEL = load_model()
SURF = MODEL.replace(control__actuation="surfaces")


def thin_aerofoil_tau(E):
    """Flap effectiveness -d alpha_0L / d delta from thin-aerofoil theory, by quadrature: alpha_0L =
    -(1/pi) int_0^pi dz/dx (cos th - 1) dth with x = c (1 - cos th) / 2; a flap of chord E c deflected by delta has
    dz/dx = -delta aft of the hinge x_h = c (1 - E) (Anderson, Fundamentals of Aerodynamics §4.8)."""
    th_h = math.acos(1.0 - 2.0 * (1.0 - E))                 # x_h / c = (1 - cos th_h) / 2
    delta = 1.0
    a0 = -quad(lambda th: -delta * (math.cos(th) - 1.0), th_h, math.pi)[0] / math.pi
    return -a0 / delta


@pytest.mark.parametrize("E", [0.05, 0.15, 0.25, 0.3, 0.5, 0.75, 0.95])
def test_flap_effectiveness_is_glauerts(E):
    # quad integrates a smooth cosine to ~1e-14; the closed form's arccos/sin round at ~1e-16: 1e-12 is loose
    assert abs(glauert_flap_effectiveness(E) - thin_aerofoil_tau(E)) <= 1e-12
    # the closed form written out: cos th_f = 2E - 1, tau = 1 - (th_f - sin th_f) / pi
    th = math.acos(2 * E - 1)
    assert abs(glauert_flap_effectiveness(E) - (1 - (th - math.sin(th)) / math.pi)) <= 1e-15


def test_flap_effectiveness_limits_and_a_published_value():
    # no flap -> 0, the whole chord a flap -> 1 (the flap is then an incidence change)
    assert glauert_flap_effectiveness(0.0) == pytest.approx(0.0, abs=1e-15)
    assert glauert_flap_effectiveness(1.0) == pytest.approx(1.0, abs=1e-15)
    # Abbott & von Doenhoff fig. 5.? / Anderson: tau(0.25) = 0.609 (thin-aerofoil curve), 3 digits as printed
    assert glauert_flap_effectiveness(0.25) == pytest.approx(0.609, abs=5e-4)


def test_flap_law_adds_lift_slope_times_tau_times_delta_and_polar_drag():
    # a strip in a 20 m/s headwind at zero incidence with C_L = 0.3 before the flap
    U, rho, S, b, CL, dCL = 20.0, 1.225, 0.225, 0.00406, 0.3, 0.12
    r = flap_law((0.0, U, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), CL, dCL, S, b, 0.5 * rho)
    q = 0.5 * rho * U * U
    # lift along e_s x v = +z, drag along -v = -y; by hand from dL = q S dC_L, dD = q S b ((CL+dCL)^2 - CL^2)
    assert r[0:3] == pytest.approx((0.0, 0.0, q * S * dCL), rel=1e-14, abs=1e-12)
    assert r[3:6] == pytest.approx((0.0, -q * S * b * ((CL + dCL) ** 2 - CL ** 2), 0.0), rel=1e-13, abs=1e-15)
    # the gradient in dC_L: q S along lift, -2 q S b (C_L + dC_L) along the flow
    assert r[7:10] == pytest.approx((0.0, -2 * q * S * b * (CL + dCL), q * S), rel=1e-13)


def test_servo_law_keeps_travel_and_rate():
    lo, hi, rmax, T, dt = -0.3, 0.3, 5.0, 0.02, 0.01
    # small command: the exact first-order lag (1 - e^-dt/T)
    assert servo_law(0.0, 0.01, lo, hi, rmax, T, dt) == pytest.approx(0.01 * (1 - math.exp(-0.5)), rel=1e-14)
    # large command: the rate limit r_max dt; beyond the travel: the travel limit
    assert servo_law(0.0, 0.3, lo, hi, rmax, T, dt) == pytest.approx(0.05, rel=1e-14)
    # a command beyond the travel is held at the travel limit: the lag toward hi, never past it
    assert servo_law(0.28, 1.0, lo, hi, rmax, T, dt) == pytest.approx(0.28 + 0.02 * (1 - math.exp(-0.5)), rel=1e-14)
    assert servo_law(hi, 1.0, lo, hi, rmax, T, dt) == hi


# -- the deflected surfaces in the flight loads ----------------------------------------------------------------

@pytest.fixture(scope="module")
def flying():
    """A surfaces-mode kite at its initial state (zero attitude, at rest) in the steady shear wind."""
    from kite_exudyn.flight.assembly import BuildOptions, build
    from kite_exudyn.wind import Wind
    wind = Wind.from_model(SURF, seed=0, duration_s=2.0, gusts=False)
    ks = build(SURF, BuildOptions(aero=True, control=True, wind=wind))
    return ks


def _deflect(fl, delta):
    fl._flaps[3:8] = delta
    fl._flaps[8:13] = delta
    return fl.apply(0.0)


def test_deflected_elevator_and_aileron_moments_are_strip_theory_by_hand(flying):
    fl = flying.flight
    m = SURF
    base = _deflect(fl, np.zeros(5))
    d = 0.1
    tau = glauert_flap_effectiveness(np.array(m.control_surfaces.chord_ratios()))
    rho = m.environment.air_density_kg_m3
    hs, R = m.horizontal_stabiliser, m.fuselage.radius_m
    # elevator_r alone: at rest, zero attitude, horizontal wind, alpha = 0 and C_L = 0 at the tail (Jones states at
    # rest): dL = q S C2 tau delta up, dD = q S b (C2 tau delta)^2 downwind, at the load point (R + s/2, y_h, 0)
    p = _deflect(fl, np.array([d, 0, 0, 0, 0]))
    n = SURFACE_POINTS[0]
    assert abs(base.aero.C_L[n]) < 1e-12
    U = float(np.linalg.norm(base.wind_points[n]))
    q = 0.5 * rho * U * U
    dCL = hs.lift_slope_per_rad * tau[0] * d
    dL, dD = q * hs.area_m2 * dCL, q * hs.area_m2 * hs.drag_b * dCL ** 2
    wind_dir = base.wind_points[n] / U                         # the drag acts along the wind
    dF = np.array([0, 0, dL]) + dD * wind_dir
    arm = np.array([R + hs.span_m / 2, hs.quarter_chord_position_m, 0.0])
    # products of O(10) numbers: rounding ~1e-14 relative
    assert p.point_forces[n] - base.point_forces[n] == pytest.approx(dF, rel=1e-12, abs=1e-12)
    assert p.aero_torque - base.aero_torque == pytest.approx(np.cross(arm, dF), rel=1e-12, abs=1e-12)
    # the applied control torque is zero in surfaces mode: the moment comes from aerodynamic forces only
    assert np.all(p.tau_f == 0.0)
    # aileron_r: the same law at the outer wing strip (S = wing area / 3), lift along the strip's normal (+z at rest)
    p = _deflect(fl, np.array([0, 0, d, 0, 0]))
    n = SURFACE_POINTS[2]
    U = float(np.linalg.norm(base.wind_points[n]))
    CL0 = float(base.aero.C_L[n])
    w = m.wing
    q = 0.5 * rho * U * U
    dCL = w.lift_slope_per_rad * tau[2] * d
    S = w.area_m2 / 3
    dF = np.array([0, 0, q * S * dCL]) + q * S * w.drag_b * ((CL0 + dCL) ** 2 - CL0 ** 2) * base.wind_points[n] / U
    assert p.point_forces[n] - base.point_forces[n] == pytest.approx(dF, rel=1e-12, abs=1e-12)


def test_effectiveness_matrix_is_the_derivative_of_the_moment(flying):
    """B (from the pass) against central differences of the kite's aerodynamic moment about its centre of mass."""
    fl = flying.flight
    base = _deflect(fl, np.zeros(5))
    r_com = base.r_f + base.A_f @ np.asarray(flying.r_com_f)

    def moment(delta):
        p = _deflect(fl, delta)
        M = np.cross(p.points - r_com, p.point_forces).sum(axis=0)
        return p.A_f.T @ M

    h = 1e-4
    B = np.column_stack([(moment(h * e) - moment(-h * e)) / (2 * h) for e in np.eye(5)])
    # the moment is quadratic in delta (polar drag): central differences are exact up to rounding,
    # eps |M| / h ~ 1e-16 x 1e2 / 1e-4 = 1e-10 N m/rad
    assert base.effectiveness == pytest.approx(B, abs=1e-6)
    # signs: elevator trailing edge down -> nose down (about -f1); right aileron down -> roll left (about -f2)
    assert base.effectiveness[0, 0] < 0 and base.effectiveness[1, 2] < 0 and base.effectiveness[1, 3] > 0


# -- allocation -------------------------------------------------------------------------------------------------

def _problem(seed):
    rng = np.random.default_rng(seed)
    B = rng.normal(size=(3, 5)) * np.array([[300.0], [1000.0], [300.0]])
    return B, rng


def _stacked_lstsq(B, tau, W, eps):
    """The unconstrained minimiser as an ordinary least-squares problem [W B; sqrt(eps) I] d = [W tau; 0]."""
    A = np.vstack([np.diag(W) @ B, math.sqrt(eps) * np.eye(B.shape[1])])
    return np.linalg.lstsq(A, np.concatenate([np.asarray(W) * tau, np.zeros(B.shape[1])]), rcond=None)[0]


@pytest.mark.parametrize("fast_path", [True, False])
@pytest.mark.parametrize("seed", range(5))
def test_allocation_inside_the_limits_is_the_weighted_pseudo_inverse(seed, fast_path):
    """Both paths: the compiled Cholesky minimiser returned because it is feasible (the default), and DAQP's
    solution of the same QP (``fast_path=False``)."""
    B, rng = _problem(seed)
    W, eps = np.array([1.0, 2.0, 0.5]), 1.0
    al = ControlAllocator(W, eps, [-0.35] * 5, [0.35] * 5, 5.0, 0.01, fast_path=fast_path)
    ref = _stacked_lstsq(B, np.zeros(3), W, eps)
    d_prev = np.zeros(5)
    for _ in range(3):                                    # cold, then warm-started
        tau = rng.normal(size=3) * 5.0
        ref = _stacked_lstsq(B, tau, W, eps)
        assert np.all(np.abs(ref - d_prev) < 0.05)       # inside the rate box: the problem is unconstrained
        a = al.allocate(B, tau, d_prev)
        # DAQP's KKT solve and the Cholesky solve of the normal equations, both on cond(H) ~ 1e6 (B^2 ~ 1e6
        # against eps = 1): ~1e6 eps_mach relative
        assert a.delta == pytest.approx(ref, rel=1e-8, abs=1e-11)
        assert not a.saturated and not a.fallback and not a.at_limit.any()
        assert a.residual == pytest.approx(B @ a.delta - tau, rel=1e-12, abs=1e-12 * np.abs(B).max())
        d_prev = a.delta
    assert al.qp_solves == (0 if fast_path else 3)       # the fast path never needed the QP here


@pytest.mark.parametrize("seed", range(5))
def test_allocation_at_saturation_is_cvxpys_solution(seed):
    cp = pytest.importorskip("cvxpy")
    B, rng = _problem(seed)
    W, eps, lo, hi, r, dt = np.array([1.0, 1.0, 1.0]), 1.0, -0.35, 0.35, 5.0, 0.01
    al = ControlAllocator(W, eps, [lo] * 5, [hi] * 5, r, dt)
    d_prev = rng.uniform(-0.3, 0.3, 5)
    tau = rng.normal(size=3) * 500.0                       # far beyond what delta_prev +- r dt reaches
    a = al.allocate(B, tau, d_prev)
    assert al.qp_solves == 1                               # infeasible unconstrained minimiser: DAQP solved it
    x = cp.Variable(5)
    lower, upper = np.maximum(lo, d_prev - r * dt), np.minimum(hi, d_prev + r * dt)
    s = 1e3                                               # the moments' scale: Clarabel is given an O(1) problem
    cost = cp.sum_squares((np.diag(W) @ B @ x - W * tau) / s) + eps / s ** 2 * cp.sum_squares(x)
    pr = cp.Problem(cp.Minimize(cost), [x >= lower, x <= upper])
    pr.solve(solver=cp.CLARABEL, tol_gap_rel=1e-10, tol_feas=1e-10, tol_gap_abs=1e-10)
    assert pr.status == "optimal"
    assert a.saturated and a.at_limit.any()
    # Clarabel's interior point stops 1e-10 (gap) from the optimum: on the free components (curvature of the scaled
    # cost ~ |B|^2 / s^2 ~ 0.1-1) that is ~1e-10 rad, the active ones sit on the bound to 1e-10 (measured <= 1.3e-11
    # over these seeds); DAQP's active set is exact to rounding. 1e-8 rad holds both with margin
    assert a.delta == pytest.approx(x.value, abs=1e-8)
    assert np.all(a.delta >= lower - 1e-12) and np.all(a.delta <= upper + 1e-12)
    assert a.residual == pytest.approx(B @ a.delta - tau, abs=1e-9)


def test_allocation_paths_agree_over_a_sequence_in_and_out_of_saturation():
    """A control-step sequence that saturates, recovers and saturates again: the fast path (DAQP only when a bound
    is active, restarted from the empty active set after an unconstrained step) and DAQP on every call
    (warm-started from its own last active set) give the same commands. Both are exact to rounding where no bound is
    active; where bounds are active both are DAQP solutions of the same QP from different starting sets, equal to
    DAQP's rounding (its KKT solve on cond(H) ~ 1e6: ~1e-10 rad): 1e-9 rad."""
    B, rng = _problem(11)
    W, eps = np.ones(3), 1.0
    fast, slow = (ControlAllocator(W, eps, [-0.35] * 5, [0.35] * 5, 5.0, 0.01, fast_path=f) for f in (True, False))
    d_fast = d_slow = np.zeros(5)
    scales = [5.0] * 4 + [800.0] * 4 + [5.0] * 4 + [800.0] * 3 + [5.0] * 3
    for s in scales:
        tau = rng.normal(size=3) * s
        a, b = fast.allocate(B, tau, d_fast), slow.allocate(B, tau, d_slow)
        assert a.delta == pytest.approx(b.delta, abs=1e-9)
        assert a.saturated == b.saturated and np.array_equal(a.at_limit, b.at_limit)
        d_fast, d_slow = a.delta, b.delta
    assert 0 < fast.qp_solves < len(scales) and slow.qp_solves == len(scales)
    assert fast.fallbacks == slow.fallbacks == 0


def test_an_allocator_restored_from_its_state_makes_the_same_calls():
    """The allocator's state between steps (the warm start's active set, the counters) is what a checkpoint saves: a
    fresh allocator given it continues a saturated sequence with the very same commands as the one that never
    stopped (bit for bit: the same QP data and the same starting active set; its DAQP workspace is set up anew, the
    other's updated)."""
    B, rng = _problem(5)
    W, eps = np.ones(3), 1.0
    args = (W, eps, [-0.35] * 5, [0.35] * 5, 5.0, 0.01)
    whole = ControlAllocator(*args)
    d = np.zeros(5)
    taus = [rng.normal(size=3) * 800.0 for _ in range(8)]
    for tau in taus[:4]:
        d = whole.allocate(B, tau, d).delta
    state = json.loads(json.dumps(whole.state()))                 # through JSON, as in the checkpoint
    assert any(state["warm"]) and state["qp_solves"] == 4          # saturated: a warm start to restore
    resumed = ControlAllocator(*args)
    resumed.restore(state)
    d_whole = d_resumed = d
    for tau in taus[4:]:
        a, b = whole.allocate(B, tau, d_whole), resumed.allocate(B, tau, d_resumed)
        assert np.array_equal(a.delta, b.delta) and a.iterations == b.iterations
        d_whole, d_resumed = a.delta, b.delta
    assert resumed.state() == whole.state()


# -- the model's checks -------------------------------------------------------------------------------------------

def _bad(section, key, value):
    data = model_to_dict(SURF)
    if key is None:
        del data[section]
    else:
        data[section][key] = value
    with pytest.raises(ModelError) as err:
        model_from_dict(data)
    return str(err.value)


def test_bad_surface_parameters_are_refused_naming_the_field():
    assert _bad("control_surfaces", None, None).startswith("control_surfaces: missing section")
    assert _bad("control_surfaces", "elevator_min_rad", 0.05).startswith("control_surfaces.elevator_min_rad:")
    assert _bad("control_surfaces", "rudder_max_rad", -0.1).startswith("control_surfaces.rudder_max_rad:")
    assert _bad("control_surfaces", "aileron_chord_ratio", 1.0).startswith("control_surfaces.aileron_chord_ratio:")
    assert _bad("control_surfaces", "elevator_chord_ratio", 0.0).startswith("control_surfaces.elevator_chord_ratio:")
    assert _bad("control", "actuation", "wings").startswith("control.actuation: expected one of")
    assert _bad("control_surfaces", "control_step_s", 0.003).startswith("control_surfaces.control_step_s:")
    for msg in (_bad("control_surfaces", "aileron_chord_ratio", 1.0),):
        assert "\n" not in msg


def test_torque_mode_needs_no_surface_section():
    data = model_to_dict(MODEL)
    del data["control_surfaces"]
    assert model_from_dict(data).control_surfaces is None
    s = SurfaceSet.from_model(SURF)
    assert s.lift_gain_per_rad[0] == pytest.approx(SURF.horizontal_stabiliser.lift_slope_per_rad * s.tau[0])


# -- a flight in surfaces mode -------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def surfaces_flight(tmp_path_factory):
    """1.5 s of gusty surfaces-mode flight under a programme that steps the desired pitch by 25 deg within 0.1 s at
    t = 0.3 s (far beyond the surfaces' rate and authority) and back at 0.9 s, sampled every control step."""
    from kite_exudyn.flight.simulate import simulate
    d = tmp_path_factory.mktemp("surfaces")
    m = SURF.replace(simulation__output_step_s=SURF.control_surfaces.control_step_s)
    return m, simulate(m, trajectory=_pitch_steps(d), duration_s=1.5, seed=2, logs_dir=d / "logs", record=True)


def _pitch_steps(d):
    """A programme that steps the desired pitch by 25 deg within 0.1 s at t = 0.3 s and back at 0.9 s."""
    from kite_exudyn.trajectory import read_trajectory, write_trajectory
    n = np.array([0.0, 0.3, 0.4, 0.9, 1.0, 1.5])
    th = 0.0113 + np.radians([0.0, 0.0, 25.0, 25.0, 0.0, 0.0])
    k = len(n)
    return read_trajectory(write_trajectory(d / "steps.json", {
        "t_s": n.tolist(), "theta_rad": th.tolist(), "tension_N": [61.0] * k, "y_m": [-800.0] * k,
        "z_m": [400.0] * k, "ydot_m_s": [0.0] * k, "zdot_m_s": [0.0] * k, "energy_J": 0.0, "average_power_W": 0.0,
        "method": "test", "iterations": 0, "wall_s": 0.0, "max_constraint_violation": 0.0, "status": "optimal",
        "point_mass_model": {}}))


def test_a_stopped_and_resumed_surfaces_flight_is_the_uninterrupted_flight(tmp_path):
    """Stopped at t = 0.7 s and resumed from its checkpoint at 0.604 s (a chunk of 151 steps: the middle of a control
    step, the deflection ramp half way), the surfaces-mode flight gives the uninterrupted flight's channels bit for
    bit: the checkpoint holds the servos, the command, the pass's deflection table and the allocator's warm start
    (its active set), and each chunk is a fresh solve from the state the last one ended in. The return step at
    0.9 s saturates the allocation after the resume, so the DAQP path and its warm start are exercised there."""
    from kite_exudyn.channels import read_channels
    from kite_exudyn.checkpoint import read_checkpoint
    from kite_exudyn.flight.simulate import FlightCallbacks, simulate
    traj = _pitch_steps(tmp_path)
    kw = dict(trajectory=traj, duration_s=1.2, seed=2, checkpoint_every_s=0.302, record=False)
    whole = simulate(SURF, logs_dir=tmp_path / "whole", **kw)
    stopped = simulate(SURF, logs_dir=tmp_path / "stopped", callbacks=FlightCallbacks(stop=lambda t: t >= 0.7), **kw)
    assert whole.status == "completed" and stopped.status == "interrupted"
    ck = read_checkpoint(stopped.run_dir)
    assert ck.meta["step"] == 302 and ck.meta["step"] % 5 != 0          # inside a control step of 5 steps
    resumed = simulate(SURF, resume=stopped.run_dir, **kw)
    assert resumed.status == "completed"
    got = read_channels(resumed.run_dir / "channels.parquet")
    assert set(got) == set(whole.channels)
    for k in whole.channels:
        assert np.array_equal(got[k], whole.channels[k]), k
    t = whole.channels["time_s"]
    sat = whole.channels["allocation_saturated"]
    assert sat[(t > 0.3) & (t < 0.6)].max() == 1.0 and sat[t > 0.9].max() == 1.0     # before and after the resume
    a, b = resumed.summary.surfaces, whole.summary.surfaces
    for key in ("control_steps", "saturated_fraction", "unmet_fraction_per_axis", "max_residual_N_m", "fallbacks",
                "qp_solves"):
        assert a[key] == b[key], key
    assert a["qp_solves"] > 0


def test_travel_and_rate_limits_are_never_exceeded_in_a_flight(surfaces_flight):
    m, res = surfaces_flight
    assert res.status == "completed"
    ch, cs = res.channels, m.control_surfaces
    lo, hi = (np.array(v) for v in cs.limits())
    dt = np.diff(ch["time_s"])
    from kite_exudyn.params import SURFACE_NAMES
    for j, s in enumerate(SURFACE_NAMES):
        d = ch[f"delta_{s}_rad"]
        # the servo law clips to the travel exactly; the pass interpolates between two values inside it
        assert np.all(d >= lo[j]) and np.all(d <= hi[j])
        assert np.all(ch[f"delta_command_{s}_rad"] >= lo[j]) and np.all(ch[f"delta_command_{s}_rad"] <= hi[j])
        # samples one control step apart: the deflection moved at most r_max dt (the servo's clip), to the rounding
        # of the difference of two O(0.3) values over 0.01 s: 1e-15 / 0.01 = 1e-13 rad/s
        assert np.all(np.abs(np.diff(d)) / dt <= cs.rate_max_rad_s + 1e-12)
        assert np.all(np.abs(ch[f"delta_rate_{s}_rad_s"]) <= cs.rate_max_rad_s + 1e-12)
    # the steps drive the elevators' command onto its rate bound (the allocation's r_max T about the previous
    # command, met to DAQP's rounding) and the lagging servo close to it: the checks above are not vacuous
    cmd_rate = np.abs(np.diff(ch["delta_command_elevator_r_rad"])) / dt
    assert cmd_rate.max() == pytest.approx(cs.rate_max_rad_s, rel=1e-9)
    assert np.abs(np.diff(ch["delta_elevator_r_rad"])).max() / dt[0] > 0.9 * cs.rate_max_rad_s
    assert ch["allocation_saturated"].max() == 1.0
    s = res.summary.surfaces
    assert s["fallbacks"] == 0 and 0 < s["saturated_fraction"] < 1


def test_surfaces_mode_has_no_attitude_power_and_tracks_the_step(surfaces_flight):
    m, res = surfaces_flight
    ch = res.channels
    # no control torque acts on the fuselage: p_attitude is zero by construction, not by cancellation
    assert np.all(ch["p_attitude_W"] == 0.0) and np.all(ch["p_control_W"] == 0.0)
    assert res.summary.actuation == "surfaces"
    # the kite follows the 25 deg step within 0.5 s (pitch pole 5.25 rad/s, the rate-limited surfaces)
    t = ch["time_s"]
    i = np.searchsorted(t, 0.85)
    assert abs(ch["pitch_rad"][i] - ch["pitch_desired_rad"][i]) < np.radians(3.0)


def test_the_viewer_draws_the_deflected_flaps_and_the_figure_plots_them(surfaces_flight):
    import rerun as rr
    from kite_exudyn.flight.figures import render_simulation
    m, res = surfaces_flight
    path = str(res.run_dir / "recording.rrd")
    static, timed = [], []
    for chunk in rr.chunk.RrdReader(path).stream().filter(content="/world/fuselage/surfaces/elevator_r",
                                                           components="Mesh3D:vertex_positions"):
        b = chunk.to_record_batch()
        v = b.column(b.schema.names.index("Mesh3D:vertex_positions")).to_pylist()
        if "sim_time" in b.schema.names:        # the per-sample vertex sets, by time (chunks in any order)
            timed += [(t, x) for t, x in zip(b.column(b.schema.names.index("sim_time")).to_pylist(), v) if x is not None]
        else:
            static += [x for x in v if x is not None]
    rows = [None] + [x for _, x in sorted(timed, key=lambda r: r[0])]
    # one static mesh plus one vertex set per sample
    assert len(static) == 1 and len(rows) == 1 + len(res.channels["time_s"])
    # the elevator's trailing edge sits E c sin(delta) below its hinge line, the drawing at the recorded deflection
    cs, hs = m.control_surfaces, m.horizontal_stabiliser
    Ec = cs.elevator_chord_ratio * hs.chord_m
    drops = np.array([r[0][2] - r[3][2] for r in rows[1:]])
    assert drops == pytest.approx(Ec * np.sin(res.channels["delta_elevator_r_rad"]), abs=1e-6)   # float32 in rerun
    assert np.abs(drops).max() > 0.01
    names = [p.name for p in render_simulation(res.run_dir)]
    assert "fig_control_surfaces.png" in names


# -- the gain design -------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("I, K, D, w", [(0.445, 304.3, -97.5, 5.25), (3.11, -310.0, -70.6, 13.0), (3.11, -310.0, -5.0, 4.0)])
def test_pole_placement_puts_the_closed_loop_poles_where_asked(I, K, D, w):
    from kite_exudyn.control import dcm_pid_for_poles
    zeta, r, k = 0.8, 0.25, 0.05
    kp, kd, ki = dcm_pid_for_poles(I, K, D, w, zeta, r, k)
    # the closed loop of the DCM law for a small error phi (e = -2 phi): K_P = 2 kp + k ki, K_D = kd, K_I = 2 ki
    KP, KD, KI = 2 * kp + k * ki, kd, 2 * ki
    poles = np.roots([I, KD - D, KP - K, KI])
    pair = np.roots([1.0, 2 * zeta * w, w * w])
    # the placed pair is exact up to the roots' conditioning (~1e-12 relative for these separated poles)
    for p in pair:
        assert np.min(np.abs(poles - p)) <= 1e-8 * w
    if kd > 0:
        assert np.min(np.abs(poles + r * w)) <= 1e-8 * w
    else:                    # strongly damped axis: k_d = 0, the third pole where the damping puts it
        assert kd == 0.0 and np.min(np.abs(poles + (-D / I - 2 * zeta * w))) <= 1e-8 * w


def test_loop_margins_of_a_known_loop():
    from kite_exudyn.control import loop_margins
    # L = K / (s (s + 1)) e^(-s tau): crossover w_c with K = w_c sqrt(1 + w_c^2), PM = 90 - atan(w_c) - tau w_c
    K, tau = 4.0, 0.05
    w = np.logspace(-2, 3, 200001)
    s = 1j * w
    m = loop_margins(K / (s * (s + 1)) * np.exp(-s * tau), w)
    wc = math.sqrt((-1 + math.sqrt(1 + 4 * K * K)) / 2)
    pm = 90 - math.degrees(math.atan(wc)) - math.degrees(tau * wc)
    # linear interpolation on a grid of 4e4 points per decade: ~1e-9 relative in w, ~1e-7 deg
    assert m["crossover_rad_s"] == pytest.approx(wc, rel=1e-6)
    assert m["phase_margin_deg"] == pytest.approx(pm, abs=1e-4)
    # phase crossover: 90 + atan(w) + tau w = 180 deg (solved here by bisection), gain margin -20 log |L| there
    lo, hi = 1.0, 100.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if math.atan(mid) + tau * mid < math.pi / 2 else (lo, mid)
    gm = -20 * math.log10(K / (lo * math.sqrt(1 + lo * lo)))
    assert m["phase_crossover_rad_s"] == pytest.approx(lo, rel=1e-6)
    assert m["gain_margin_dB"] == pytest.approx(gm, abs=1e-4)


def test_surfaces_mode_plans_meet_the_pitch_rate_bound_and_close_the_pitch():
    """A surfaces-mode model plans with |theta_k+1 - theta_k| <= r_max dt between nodes and theta(t1) = theta(0).
    Reduced problem (10 segments of 4 s) with a bound of 0.05 rad/s (0.2 rad per node), binding for this cycle."""
    from optim import PointMassModel, plan
    m = SURF.replace(control_surfaces__planner_pitch_rate_max_rad_s=0.05)
    pm = PointMassModel.from_model(m)
    assert pm.pitch_rate_max_rad_s == 0.05 and pm.cyclic_theta_tol_rad == 0.0
    assert PointMassModel.from_model(MODEL).pitch_rate_max_rad_s is None       # torque mode: the paper's problem
    r = plan(m, method="scp", segments=10, verbose=False)
    th = np.asarray(r.theta_rad)
    dt = pm.duration_s / 10
    # a linear constraint of the convex subproblem, met to Clarabel's feasibility tolerance (1e-8 on O(1) scaled
    # controls: ~1e-8 rad)
    assert np.max(np.abs(np.diff(th))) <= 0.05 * dt + 1e-7
    assert np.max(np.abs(np.diff(th))) >= 0.05 * dt * (1 - 1e-6)          # binding
    assert abs(th[-1] - th[0]) <= 1e-7
    assert r.status == "optimal"


def test_a_failed_solve_falls_back_to_the_clipped_pseudo_inverse_and_is_counted():
    B, rng = _problem(7)
    W, eps = np.ones(3), 1.0
    al = ControlAllocator(W, eps, [-0.35] * 5, [0.35] * 5, 5.0, 0.01)

    class Failing:                       # DAQP's workspace reporting an infeasible problem (exit flag -1)
        class Model:
            def setup(self, *args, **kw):
                pass

            def update(self, **kw):
                pass

            def solve(self):
                return np.zeros(5), 0.0, -1, {"lam": np.zeros(5), "iterations": 0}

    al._daqp = Failing
    d_prev = np.zeros(5)
    tau = rng.normal(size=3) * 500.0
    a = al.allocate(B, tau, d_prev)
    lo, hi = al.bounds(d_prev)
    assert a.fallback and al.fallbacks == 1
    # normal equations (cond ~ |B|^2 / eps ~ 1e6) against QR least squares: ~1e6 eps_mach = 2e-10 relative
    assert a.delta == pytest.approx(np.clip(_stacked_lstsq(B, tau, W, eps), lo, hi), abs=1e-9)


def test_the_command_line_refuses_a_bad_surface_parameter_with_exit_2(tmp_path):
    import subprocess
    import sys
    bad = tmp_path / "bad.toml"
    bad.write_text('base = "caverly2018"\n[control]\nactuation = "surfaces"\n[control_surfaces]\n'
                   'elevator_chord_ratio = 1.5\n')
    r = subprocess.run([sys.executable, "-m", "kite_exudyn", "simulate", str(bad), "--duration", "0.1",
                        "--logs", str(tmp_path / "logs")], capture_output=True, text=True, timeout=300)
    assert r.returncode == 2
    lines = [line for line in r.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "control_surfaces.elevator_chord_ratio" in lines[0] and "< 1" in lines[0]
