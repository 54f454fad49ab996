"""The flying kiteplane in Exudyn: symmetry, energy balance, failure handling (issues 3, 4).

References: mirror symmetry, the work-energy theorem with the paper's closed-form energies, and the project's
own failure contract. The load mapping (virtual work) and the loads' Jacobian are checked in test_loads.py.
"""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from kite_exudyn import load_model
from kite_exudyn.flight.assembly import BuildOptions, build
from kite_exudyn.flight.system_state import get_state, set_state
from kite_exudyn.channels import read_channels
from kite_exudyn.schedule import Schedule
from kite_exudyn.errors import FlightDiverged, Interrupted
from kite_exudyn.flight.simulate import FlightCallbacks, simulate
from kite_exudyn.wind import Wind

EPS = np.finfo(float).eps


@pytest.fixture(scope="module")
def model():
    return load_model()


def _flying(model, **kw):
    wind = Wind.from_model(model, gusts=False, duration_s=5.0)
    opts = dict(aero=True, control=True, wind=wind, schedule=Schedule.constant(0.0113, 61.0),
                initial_tether_tension_N=61.0)
    opts.update(kw)
    return build(model, BuildOptions(**opts))


def _mirror_deflection(ks, q_right):
    """The left wing's modal coordinates whose deflection field is the mirror image (x_f -> -x_f) of the right
    wing's q_right, by least squares on a grid of plate points mapped through the layouts (exact when the mirror
    image lies in the left basis' span). Returns (q_left, largest residual of the fit relative to the largest w)."""
    wr, wl = ks.wings["right"], ks.wings["left"]
    lay_r, lay_l = wr.layout, wl.layout
    a, b = lay_r.extents_m
    xs, ys = np.meshgrid(np.linspace(0.0, a, 7), np.linspace(0.0, b, 7), indexing="ij")
    xy_r = np.column_stack([xs.ravel(), ys.ravel()])
    P_f = lay_r.to_fuselage(xy_r) * np.array([-1.0, 1.0, 1.0])           # the mirror points on the left wing
    xy_l = ((P_f - lay_l.r_fw_f) @ lay_l.C_fw)[:, :2]
    # the same physical (upward) deflection: w_up = normal_up * w on both wings
    target = lay_r.normal_up * (wr.plate.basis.values(xy_r[:, 0], xy_r[:, 1]) @ q_right) * lay_l.normal_up
    A = wl.plate.basis.values(xy_l[:, 0], xy_l[:, 1])
    q_left = np.linalg.lstsq(A, target, rcond=None)[0]
    return q_left, float(np.abs(A @ q_left - target).max() / max(np.abs(target).max(), 1e-300))


@pytest.mark.parametrize("reading", ["paper", "root"])
def test_symmetric_flight_has_no_side_force_or_rolling_moment(model, reading):
    """A mirror-symmetric state (fuselage velocity in the symmetry plane, mirror-image wing deflections and rates)
    gives no side force and no rolling or yawing moment, to round-off.

    Root clamp: every right deflection has a mirror image in the left basis. Paper's clamp: the right wing is
    clamped along its trailing edge, the left along its leading edge, so only deflections that vanish with their
    slope on both chord edges have mirror images: x^2 (c - x)^2 = c^2 x^2 - 2 c x^3 + x^4 times 1, y, y^2 (in
    the span of the paper's basis x^2, x^3, x^4): the random state is drawn from that subspace."""
    m = model.replace(wing__clamp=reading)
    ks = _flying(m)
    st = get_state(ks)
    rng = np.random.default_rng(2)
    N = ks.wings["right"].plate.basis.size
    if reading == "root":
        qe, qe_t = rng.normal(size=N) * 0.05, rng.normal(size=N) * 0.2
    else:                       # coefficients of (x/c)^2, (x/c)^3, (x/c)^4 in (x/c)^2 (1 - x/c)^2 = [1, -2, 1]
        S = np.kron(np.array([1.0, -2.0, 1.0])[:, None], np.eye(3))      # (9, 3): x-major ordering k = i m + j
        qe, qe_t = S @ (rng.normal(size=3) * 0.05), S @ (rng.normal(size=3) * 0.2)
    ql, fit = _mirror_deflection(ks, qe)
    qlt, fit_t = _mirror_deflection(ks, qe_t)
    # the mirror image is in the left wing's basis: the fit's relative residual is rounding, ~cond(A) eps with
    # cond(A) < 1e4 for this 49 x 9 monomial table (2e-12); a deflection outside the span leaves O(0.1-1)
    assert fit < 1e-9 and fit_t < 1e-9
    st.wings["right"].q, st.wings["right"].q_t = qe, qe_t
    st.wings["left"].q, st.wings["left"].q_t = ql, qlt
    st.v_f = np.array([0.0, 4.0, -2.0])
    set_state(ks, st)
    sd = ks.mbs.systemData
    out = ks.flight.evaluate(0.3, np.array(sd.GetODE2Coordinates()), np.array(sd.GetODE2Coordinates_t()),
                             np.array(sd.GetODE1Coordinates()))
    F = out.point_forces
    P = out.points - out.r_f
    # mirror-image loads cancel to the rounding of ten forces of mixed sign (10 eps of the largest) plus what the
    # least-squares mirror deflection leaves (its relative residual, asserted < 1e-9 above and measured ~1e-14,
    # carried into the forces through slopes of O(1) sensitivity): measured 7e-19 (force) and 4e-16 (moments, arms
    # of ~3 m) of max|F|; 1e-9 is the fit's own bound
    assert abs(F[:, 0].sum()) < 1e-9 * np.abs(F).max()
    roll = np.cross(P, F).sum(axis=0) @ out.A_f[:, 1]           # moment about the nose axis f2
    yaw = np.cross(P, F).sum(axis=0) @ out.A_f[:, 2]
    assert abs(roll) < 1e-9 * np.abs(F).max() and abs(yaw) < 1e-9 * np.abs(F).max()


@pytest.fixture(scope="module")
def short_run(model, tmp_path_factory):
    logs = tmp_path_factory.mktemp("logs")
    return simulate(model, duration_s=2.0, seed=3, logs_dir=logs)


@pytest.fixture(scope="module")
def balance_run(model, tmp_path_factory):
    """2 s of gusty flight under a smooth pitch and winch-force programme (0.0113 + 0.05 sin(pi t) rad, 61 + 40 sin(pi t)
    N, 41 nodes), sampled at every integration step (output step = step), so that the trapezoidal sums below are on
    the integrator's own grid. The controller, the winch and the aerodynamics all do work of a few joules."""
    from kite_exudyn.trajectory import read_trajectory, write_trajectory
    d = tmp_path_factory.mktemp("balance")
    n = np.linspace(0.0, 2.0, 41)
    k = len(n)
    traj = read_trajectory(write_trajectory(d / "programme.json", {
        "t_s": n.tolist(), "theta_rad": (0.0113 + 0.05 * np.sin(np.pi * n)).tolist(),
        "tension_N": (61.0 + 40.0 * np.sin(np.pi * n)).tolist(), "y_m": [-800.0] * k, "z_m": [400.0] * k,
        "ydot_m_s": [0.0] * k, "zdot_m_s": [0.0] * k, "energy_J": 0.0, "average_power_W": 0.0, "method": "test",
        "iterations": 0, "wall_s": 0.0, "max_constraint_violation": 0.0, "status": "optimal", "point_mass_model": {}}))
    dense = model.replace(simulation__output_step_s=model.simulation.step_s)
    res = simulate(dense, trajectory=traj, duration_s=2.0, seed=3, logs_dir=d, record=False)
    assert res.status == "completed"
    return res


# The kite starts at rest, untrimmed: the first 0.1 s excite the 47 Hz closed-loop pitch mode and the wings' modes,
# whose energy the generalized-alpha integrator (spectral radius 0.8) damps numerically. Over the whole flight that
# leaves a balance residual of 0.99 / 0.25 / 0.063 J at h = 2 / 1 / 0.5 ms (second order, measured); from T0_S on
# the motion is smooth and the residual is 5e-5 J at h = 2 ms (1.3e-5 J at 1 ms, second order again; windows
# starting 0.2-1 s). BALANCE_TOL_J is 20x that. Rounding is far below: E_mech ~ 3.9e3 J (gravity) carries
# eps x 3.9e3 = 1e-12 J, and the sums over ~1e3 samples of powers <= 2e2 W x 2 ms: 1e3 x eps x 0.4 J ~ 1e-13 J.
T0_S = 0.2
BALANCE_TOL_J = 1e-3


def _window(c, t0_s=T0_S):
    i = int(np.searchsorted(c["time_s"], t0_s - 1e-9))
    return {k: v[i:] for k, v in c.items()}


def test_energy_balance_over_a_run(balance_run):
    """Change of the kite's mechanical energy (Exudyn's kinetic energies + 1/2 q^T K_e q + gravity) = work of the
    aerodynamic loads + the tether + the control torque, each power from its own force and velocity."""
    c = _window(balance_run.channels)
    t = c["time_s"]
    work = {k: np.trapezoid(c[k], t) for k in ("p_aero_W", "p_tether_kite_W", "p_control_W")}
    dE = c["e_mech_J"][-1] - c["e_mech_J"][0]
    assert abs(dE - sum(work.values())) <= BALANCE_TOL_J, (dE, work)
    # every term is large against the tolerance, so a wrong sign, frame or factor in any of them fails
    assert min(abs(w) for w in work.values()) > 1e3 * BALANCE_TOL_J, work


def _drum_work(c, model):
    """Work the winch takes (integral of T_w ds/dt) plus the drum's kinetic energy change, from the winch force and
    the drum's own speed: by the drum's equation m_t s'' = f - T_w this is the work of the tension f on the drum."""
    t, sdot = c["time_s"], c["reel_out_speed_m_s"]
    return np.trapezoid(c["winch_force_N"] * sdot, t) + 0.5 * model.tether.mass_kg * (sdot[-1] ** 2 - sdot[0] ** 2)


def test_tether_power_is_the_work_of_the_tension_on_the_drum(model, balance_run):
    """p_tether_W (tension at the kite x reel-out speed) integrates to the winch's work plus the drum's kinetic energy,
    which Exudyn integrated from the drum's equation of motion.

    Residual measured 4.1e-5 J at h = 2 ms, 1.0e-5 J at 1 ms (second order: the trapezoidal sum against the
    integrator's update of the drum speed); the terms are ~3-7 J. Tolerance BALANCE_TOL_J (25x)."""
    c = balance_run.channels
    p_tether = np.trapezoid(c["p_tether_W"], c["time_s"])
    drum = _drum_work(c, model)
    assert abs(p_tether - drum) <= BALANCE_TOL_J, (p_tether, drum)
    assert abs(drum) > 1e3 * BALANCE_TOL_J


def test_attitude_and_net_energy_close_the_energy_balance(model, balance_run):
    """The energies the summary adds up, against what the energy balance leaves for them: the attitude-control
    energy (e_attitude_J, from -tau_c . omega_f) is minus the work the kite's energy balance assigns to the control
    (change of E_mech - aerodynamic work - tether work), and the net energy (e_net_J) is the drum's work (previous
    test) plus that. Over the smooth part of the flight (T0_S on); tolerance: the two balances' (2 BALANCE_TOL_J)."""
    c = _window(balance_run.channels)
    t = c["time_s"]
    control_by_balance = (c["e_mech_J"][-1] - c["e_mech_J"][0] - np.trapezoid(c["p_aero_W"], t)
                          - np.trapezoid(c["p_tether_kite_W"], t))
    e_attitude = c["e_attitude_J"][-1] - c["e_attitude_J"][0]
    e_net = c["e_net_J"][-1] - c["e_net_J"][0]
    assert abs(e_attitude + control_by_balance) <= BALANCE_TOL_J, (e_attitude, control_by_balance)
    assert abs(e_net - (_drum_work(c, model) - control_by_balance)) <= 2 * BALANCE_TOL_J
    assert abs(control_by_balance) > 1e3 * BALANCE_TOL_J


def test_power_channels_and_summary_agree(short_run):
    c, s = short_run.channels, short_run.summary
    t = c["time_s"]
    # the summary's energy is the running trapezoidal integral the sampler carries across its flushes; numpy's
    # trapezoid over the whole record is an independent sum of the same ~1e2 terms: they differ by the rounding of
    # the sums, ~N eps x the integral of |p| (N = samples): 8 N eps bounds it
    scale = np.trapezoid(np.abs(c["p_net_W"]), t)
    assert s["net_energy_J"] == pytest.approx(np.trapezoid(c["p_net_W"], t), rel=0, abs=8 * len(t) * EPS * scale)
    assert s["average_net_power_W"] == pytest.approx(s["net_energy_J"] / s["duration_s"], rel=2 * EPS, abs=0)   # 1 division
    # the end time is Exudyn's sum of 1000 steps of 2 ms: rounding <= 1000 eps x 2 s
    assert s["status"] == "completed" and s["duration_s"] == pytest.approx(2.0, rel=1e3 * EPS, abs=0)
    assert np.all(c["tension_N"] >= 0)                      # a tether only pulls
    for key in ("run_id", "run_dir", "status", "message", "duration_s", "cycles", "seed", "average_net_power_W",
                "net_energy_J", "energy_per_cycle_J", "average_tether_power_W", "average_attitude_power_W",
                "wall_s", "real_time_factor", "model_sha256", "package_versions", "git_revision"):
        assert key in s, key
    on_disk = json.loads((short_run.run_dir / "summary.json").read_text())
    assert on_disk["net_energy_J"] == s["net_energy_J"]


def test_same_seed_same_channels_other_seed_other_gusts(model, short_run, tmp_path):
    again = simulate(model, duration_s=2.0, seed=3, logs_dir=tmp_path, record=False)
    for k, v in short_run.channels.items():
        assert np.array_equal(v, again.channels[k]), k
    other = simulate(model, duration_s=0.5, seed=4, logs_dir=tmp_path, record=False)
    assert not np.allclose(other.channels["wind_x_m_s"], short_run.channels["wind_x_m_s"][:len(other.channels["wind_x_m_s"])])


def test_interrupt_keeps_readable_partial_results(model, tmp_path):
    res = simulate(model, duration_s=3.0, seed=0, logs_dir=tmp_path, callbacks=FlightCallbacks(stop=lambda t: t >= 0.7))
    assert res.status == "interrupted"
    with pytest.raises(Interrupted) as err:
        res.raise_for_status()
    assert err.value.result is res
    c = read_channels(res.run_dir / "channels.parquet")
    assert 0.6 <= c["time_s"][-1] <= 0.8
    s = json.loads((res.run_dir / "summary.json").read_text())
    assert s["status"] == "interrupted" and s["duration_s"] == pytest.approx(c["time_s"][-1], rel=1e-15)   # one number
    import rerun as rr
    paths = set(str(p) for p in rr.chunk.RrdReader(str(res.run_dir / "recording.rrd")).store().schema().entity_paths())
    assert any("p_net_W" in p for p in paths)


def test_divergence_is_reported_with_partial_results(model, tmp_path):
    """A wind that turns into NaN after 0.3 s: the run stops as diverged, naming time and state."""
    def bad_wind(t, P):
        v = np.zeros_like(P)
        v[:, 1] = -14.0
        if t > 0.3:
            v[:] = np.nan
        return v
    from kite_exudyn import wind as W
    real = W.Wind.from_model
    W.Wind.from_model = classmethod(lambda cls, *a, **k: W.Wind.from_function(bad_wind))
    try:
        res = simulate(model, duration_s=2.0, logs_dir=tmp_path, record=False)
    finally:
        W.Wind.from_model = real
    assert res.status == "diverged"
    assert "t = 0.3" in res.summary["message"] and "NaN" in res.summary["message"]
    with pytest.raises(FlightDiverged, match="NaN"):
        res.raise_for_status()
    c = read_channels(res.run_dir / "channels.parquet")
    assert 0.25 <= c["time_s"][-1] <= 0.31


def test_unwritable_logs_folder_is_refused_before_the_run(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    r = subprocess.run([sys.executable, "-m", "kite_exudyn", "simulate", "--duration", "100", "--logs", str(blocker / "logs")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "--logs" in r.stderr and "cannot be written" in r.stderr
    assert r.stderr.strip().count("\n") == 0


def test_simulate_cli_bad_input_exit_2(tmp_path):
    for args in (["--cycles", "0"], ["--trajectory", str(tmp_path / "missing.json")], ["--duration", "-1"]):
        r = subprocess.run([sys.executable, "-m", "kite_exudyn", "simulate", *args, "--logs", str(tmp_path)],
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 2, (args, r.stderr)
        assert r.stderr.strip().count("\n") == 0 and "Traceback" not in r.stderr


def test_without_a_trajectory_the_kite_holds_the_full_model_trim(model, tmp_path):
    """No trajectory, no gusts: the run starts in the full-model trim state and stays there."""
    res = simulate(model, duration_s=2.0, gusts=False, logs_dir=tmp_path, record=False)
    c = res.channels
    drift = np.hypot(c["r_y_m"] - c["r_y_m"][0], c["r_z_m"] - c["r_z_m"][0]).max()
    # as tests/test_trim.py: the trim's 1e-11 N residual on 1 kg moves the kite by ~1e-11 m in 2 s, Newton's tolerance
    # by ~1e-9 m (measured 7e-10 m there); 1e-6 m
    assert res.status == "completed" and drift < 1e-6
    # the first sample is the trim position itself, set through Exudyn's coordinates (reference + 0): exact to 1 ulp
    assert c["r_y_m"][0] == pytest.approx(-800.0, rel=2 * EPS, abs=0)
    assert c["r_z_m"][0] == pytest.approx(400.0, rel=2 * EPS, abs=0)
    # the tension follows the stretch: k_t x 1e-6 m + c_t x 1e-6 m/s = 4e-4 N is what the drift bound allows;
    # measured 3e-8 N. 1e-5 N keeps the test sharp
    assert np.ptp(c["tension_N"]) < 1e-5 and c["tension_N"][0] > 61.0     # more drag than the point mass
    assert "full-model trim" in res.summary["schedule"]


def test_ctrl_c_at_the_command_line_stops_the_flight_with_its_results_and_exit_130(tmp_path):
    """SIGINT to `kite-exudyn simulate`: the flight ends at its next sample (the command's StopOnSigint), the
    files are closed and readable, stdout holds the one JSON summary, and the exit status is 130."""
    import signal
    import time
    proc = subprocess.Popen([sys.executable, "-m", "kite_exudyn", "simulate", "--duration", "60", "--json",
                             "--logs", str(tmp_path)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 240
    # while it flies, the channels go to channels.parts/ (one file per chunk, joined into channels.parquet at the end)
    while not list(tmp_path.glob("*/channels.parts/*.parquet")) and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.2)
    assert proc.poll() is None, proc.stderr.read()
    time.sleep(1.0)                                   # a first batch is on disk (after 2 simulated seconds)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err[-500:]
    s = json.loads(out)
    assert s["status"] == "interrupted" and 0 < s["duration_s"] < 60
    c = read_channels(Path(s["run_dir"]) / "channels.parquet")
    assert c["time_s"][-1] == pytest.approx(s["duration_s"], rel=1e-15)       # one number, written twice
    assert (Path(s["run_dir"]) / "recording.rrd").stat().st_size > 0
