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
from kite_exudyn.replay.replay import ERROR_KEYS, QUANTITIES, replay, synthetic_flight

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
    assert set(ERROR_KEYS.values()) | {"samples", "attitude_axes_deg"} == set(w["errors"]["cycle"])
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
