"""The replay: a synthetic flight of our own model, written in the data's layout, comes back at the solver's
level; the command's output, run folder and one-line errors."""

import dataclasses
import json
import subprocess
import sys

import numpy as np
import pytest
import rerun as rr

from kite_exudyn.flightdata import FIELDS, read_flight_data, write_flight_data
from kite_exudyn.params import builtin_model_path, load_model
from kite_exudyn.derivatives import air_angles
from kite_exudyn.replay.causes import air_data_wind, persistence_errors, variants
from kite_exudyn.replay.replay import ERROR_KEYS, QUANTITIES, replay, synthetic_flight, tension_below

AP2 = builtin_model_path("ampyx_ap2")


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    """2 s of our rigid AP2 from the measured state at 2.02 s (traction, 1.9 kN), driven by the measured
    deflections, wind and winch speed, written to a MATLAB file and read back.

    Spectral radius 1 (trapezoidal generalized-alpha): its accelerations are the true ones, so a flight
    restarted at a sample (accelerations computed afresh) continues the recorded one; with 0.8 the restart
    differs from the continuous flight's algorithmic accelerations by O(h) and the replay by 2e-5 m."""
    model = load_model(AP2).replace(simulation__spectral_radius=1.0)
    data = read_flight_data()
    syn = synthetic_flight(model, data, start=100, samples=100)
    path = write_flight_data(tmp_path_factory.mktemp("syn") / "synthetic.mat", syn)
    return model, syn, read_flight_data(path)


def test_the_synthetic_file_reads_back_exactly(synthetic):
    _, syn, back = synthetic
    for attr in FIELDS:
        assert np.array_equal(getattr(back, attr), getattr(syn, attr)), attr


def test_a_synthetic_flight_replays_at_the_solvers_level(synthetic):
    """Windows of 0.5 s restarted from the synthetic flight's own samples reproduce it.

    What remains is the restart: the state passes through the recorded rotation matrix and body rates, which
    carry the Euler-parameter norm constraint's Newton residual (~1e-10 relative; the first sample after a
    restart is off by 7e-13 m and 8e-11 m/s), and the open-loop aircraft amplifies that over the window
    (measured maxima: 2.0e-7 m, 8.8e-7 m/s, 2.9e-6 deg attitude, 6.1e-8 m/s airspeed, 3.4e-7 deg alpha,
    1.4e-6 deg beta, 3.4e-5 N). Bounds at about 10x those: still 1e-5 of the data's own noise (0.3 m position
    jitter, 0.8 m/s airspeed, 2-3 deg in alpha and beta), so an error of frames, signs, timing or restart logic
    (of the data's order: metres, degrees, hundreds of newtons) fails them.
    """
    model, _, back = synthetic
    res = replay(model, back, window_s=0.5, ground_lag_s=0.0, whole_cycle=True)
    assert res.failed_windows == 0 and res.windows == 4 and len(res.samples["index"]) == 99
    worst = {q: float(np.abs(res.samples["error"][q]).max()) for q, _ in QUANTITIES}
    bounds = {"position": 2e-6, "velocity": 1e-5, "attitude": 3e-5, "airspeed": 1e-6, "alpha": 5e-6,
              "beta": 2e-5, "tension": 5e-4}
    assert all(worst[q] < bounds[q] for q in bounds), worst
    # the cycle power from the simulated tension equals the recorded one to the tension's level
    p = res.power
    assert p["simulated_tension_x_measured_speed_W"] == pytest.approx(p["measured_same_samples_W"], rel=1e-8)
    assert not res.departure["departed"] and res.departure["time_s"] == pytest.approx(back.time_s[-1], abs=1e-9)


def test_a_flight_with_the_wrong_wind_sign_does_not_come_back(synthetic):
    """The same synthetic flight with its wind stored with the other sign: the replay flies a different air
    and its errors are of the data's order, so the bounds above do tell a convention error."""
    model, syn, _ = synthetic
    wrong = dataclasses.replace(syn, wind_m_s=-syn.wind_m_s)
    res = replay(model, wrong, window_s=0.5, ground_lag_s=0.0, whole_cycle=False)
    assert res.errors["cycle"][ERROR_KEYS["airspeed"]] > 1.0 and res.errors["cycle"][ERROR_KEYS["attitude"]] > 1.0


def _variant(model, data, name):
    return next(v for v in variants(model, data, 0.0) if v.name == name)


def test_the_measured_loads_substitute_for_the_models_at_the_right_sample(synthetic):
    """The diagnosis' substitution: the aerodynamic force and moment taken out of the model (the derivative
    table zeroed, no line drag) and replaced by those the synthetic flight's own samples imply, held over each
    sample, fly the flight again. Held loads are the sample's mean, not its course within the sample, so the
    flight comes back to O(h): measured 0.28 deg and 0.023 m at most over 0.5 s at h = 5 ms, 0.14 deg at
    2.5 ms (first order). Without the moment the attitude is off by 6.4 deg; with the loads one sample early
    or late (a wrong hold convention) by 2.5 deg: the bound of 1 deg tells those apart."""
    model, _, back = synthetic
    v = _variant(model, back, "measured force and moment")
    res = replay(v.model, v.data, window_s=0.5, ground_lag_s=0.0, whole_cycle=False, drive=v.drive, table=v.table)
    worst = {q: float(np.abs(res.samples["error"][q]).max()) for q in ("attitude", "position")}
    assert worst["attitude"] < 1.0 and worst["position"] < 0.05, worst
    late = dataclasses.replace(v.drive, moment_extra_N_m=np.roll(v.drive.moment_extra_N_m, 1, axis=0))
    res = replay(v.model, v.data, window_s=0.5, ground_lag_s=0.0, whole_cycle=False, drive=late, table=v.table)
    assert float(np.abs(res.samples["error"]["attitude"]).max()) > 1.5
    none = _variant(model, back, "no aerodynamic moment")
    res = replay(none.model, none.data, window_s=0.5, ground_lag_s=0.0, whole_cycle=False, table=none.table)
    assert float(np.abs(res.samples["error"]["attitude"]).max()) > 3.0


def test_the_no_model_baseline_holds_each_windows_start_value(synthetic):
    """persistence_errors: with the airspeed and tension rising at constant rates a and b and the aircraft
    turning at a constant rate w about one axis, holding the start value misses by (a, b, w) x j dt at the j-th
    sample after it; over windows of N samples the rms is rate x dt x sqrt((N + 1)(2N + 1) / 6). The 100 samples
    are 4 full windows of N = 25 minus the last sample (the replay covers samples 1 .. n - 1): the sum is written
    out the same way. Exact to rounding: 1e-12 relative; the attitude's angle comes through arccos near 1, which
    loses digits as eps / angle (2e-14 at the smallest, 4 mrad): 1e-9."""
    _, syn, _ = synthetic
    n, dt = syn.samples, syn.sample_step_s
    t = np.arange(n) * dt
    a, b, w = 0.7, 150.0, 0.2
    c, s_ = np.cos(w * t), np.sin(w * t)
    R = np.zeros((n, 3, 3))
    R[:, 0, 0], R[:, 0, 1], R[:, 1, 0], R[:, 1, 1], R[:, 2, 2] = c, -s_, s_, c, 1.0
    flight = dataclasses.replace(syn, airspeed_m_s=20.0 + a * t, tether_tension_N=1000.0 + b * t,
                                 dcm_body_to_earth=R)
    got = persistence_errors(flight, 0.0, window_s=25 * dt)
    j = np.r_[np.tile(np.arange(1, 26), 3), np.arange(1, 25)] * dt      # windows from 0, 25, 50, 75 to n - 1
    rms = float(np.sqrt(np.mean(j ** 2)))
    assert got["airspeed_rms_m_s"] == pytest.approx(a * rms, rel=1e-12)
    assert got["tension_rms_N"] == pytest.approx(b * rms, rel=1e-12)
    assert got["attitude_rms_deg"] == pytest.approx(np.degrees(w) * rms, rel=1e-9)


def test_the_air_data_wind_gives_back_the_measured_air_data():
    """The wind the aircraft's air data imply, v - R u(V, alpha, beta), put back through the derivative model's
    own air angles (atan2, asin of R^T (v - wind)) returns the measured airspeed, alpha and beta: the inverse
    is exact to rounding (a few ulp of 30 m/s and of 1 rad after two rotations: 1e-12 is ample)."""
    data = read_flight_data()
    wind = air_data_wind(data)
    u = np.einsum("nji,nj->ni", data.dcm_body_to_earth, data.velocity_m_s - wind)
    got = np.array([air_angles(*map(float, x)) for x in u[::25]])
    want = np.c_[data.airspeed_m_s, data.angle_of_attack_rad, data.sideslip_rad][::25]
    assert np.abs(got - want).max() < 1e-12


def test_the_tension_below_2_hz_keeps_the_slow_signal_and_drops_the_oscillation():
    """tension_below (4th-order Butterworth at 2 Hz, run forward and backward: gain |H|^2): a 0.2 Hz swing passes
    with 1 / (1 + 0.1^8) (1e-8 off), the 3.8 Hz oscillation of the measured signal is cut to 1 / (1 + 1.9^8) =
    0.6 % (1.7 N of 300 N), and the filter adds no lag (a lag of one sample would leave 0.2 Hz x 2 pi x 400 N x
    0.02 s = 10 N). Away from the ends (2 s: the padding at each end leaves a start-up transient of a few % of
    the oscillation within the first second) the result is the slow part to 1 % of the oscillation's
    amplitude."""
    data = read_flight_data()
    t = data.time_s
    slow, fast = 1000.0 + 400.0 * np.sin(2 * np.pi * 0.2 * t), 300.0 * np.sin(2 * np.pi * 3.8 * t)
    got = tension_below(dataclasses.replace(data, tether_tension_N=slow + fast))
    inner = (t > 2.0) & (t < t[-1] - 2.0)
    assert np.abs(got - slow)[inner].max() < 0.01 * 300.0


def _cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "kite_exudyn", "replay", *map(str, args)], capture_output=True,
                          text=True, cwd=cwd, timeout=600)


def test_the_command_prints_the_table_as_json_and_keeps_its_run_folder(tmp_path):
    r = _cli(AP2, "--window", "3", "--json", "--logs", tmp_path)
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    w = s["windows"]["3"]
    assert w["windows"] == 15 and w["failed_windows"] == 0
    assert set(w["errors"]) == {"traction", "retraction", "transition", "cycle"}
    assert set(ERROR_KEYS.values()) | {"samples", "attitude_axes_deg", "tension_below_2Hz_rms_N",
                                       "measured_tension_above_2Hz_rms_N"} == set(w["errors"]["cycle"])
    assert 3.5 < s["ground_lag_s"] < 5.0 and s["whole_cycle"]["time_s"] > 0
    run = tmp_path / s["run_dir"].split("/")[-1]
    assert json.loads((run / "summary.json").read_text())["windows"]["3"] == w
    npz = np.load(run / "replay_window_3s.npz")
    assert len(npz["time_s"]) == w["covered_samples"] and npz["position_m"].shape == (w["covered_samples"], 3)
    assert (run / "replay_window_3s.png").is_file()
    paths = {str(p) for p in rr.chunk.RrdReader(str(run / "replay_window_3s.rrd")).store().schema().entity_paths()}
    assert {"/world/measured/aircraft", "/world/simulated/aircraft", "/world/measured/path",
            "/world/simulated/path", "/replay/tension_N/measured", "/replay/tension_N/simulated"} <= paths


def test_bad_input_is_one_line_and_exit_2(tmp_path):
    r = _cli("--json")                     # the default model is the flexible kiteplane with strips
    assert r.returncode == 2 and r.stdout == "" and r.stderr.count("\n") == 1
    assert "replay needs a rigid derivative aircraft" in r.stderr
    bad = tmp_path / "bad.mat"
    bad.write_text("not a MATLAB file")
    r = _cli(AP2, "--flight-data", bad)
    assert r.returncode == 2 and r.stderr.startswith("error: flight data ") and "not a MATLAB 5 file" in r.stderr
    assert r.stderr.count("\n") == 1
    r = _cli(AP2, "--window", "0")
    assert r.returncode == 2 and "--window: expected a time > 0" in r.stderr
