"""Flying crosswind plans (kite_exudyn.jobs.crosswind): the measurements against closed forms, and one short flight."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from kite_exudyn.jobs.crosswind import (attitude_error_rad, comparison_rows, flight_metrics, flight_model, flown_bank_alpha, format_rows, planned_path)
from kite_exudyn.params import load_model
from optim import PointMassModel, read_trajectory, write_trajectory
from optim.pointmass3d import PointMass3D, dcm_from_euler

EPS = np.finfo(float).eps


def _rotation(axis, angle):
    """Rodrigues: the frame rotation of ``angle`` about the unit ``axis`` (a DCM, C v_a = v_b)."""
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) - math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def test_attitude_error_is_the_rotation_angle_between_the_frames():
    rng = np.random.default_rng(0)
    C_da = dcm_from_euler(*rng.uniform(-1, 1, 3))
    for angle in (1e-7, 1e-3, 0.05, 0.0999, 0.1001, 0.7, 2.0, 3.1):
        axis = rng.normal(size=3)
        C_fa = _rotation(axis, angle) @ C_da
        # the product of a few 3x3 rotations rounds to ~10 eps per entry; asin of the vee near 0 and acos of the
        # trace above 0.1 rad lose nothing more than that, so 64 eps absolute (acos near pi amplifies: 3.1 rad
        # leaves 1/sin(3.1) ~ 24x: 64 eps x 24)
        tol = 64 * EPS * (24 if angle > 3 else 1)
        assert attitude_error_rad(C_fa, C_da) == pytest.approx(angle, abs=tol)


def test_flown_bank_and_alpha_recover_the_planners_from_its_body_attitude():
    # the point mass's body attitude (optim.pointmass3d.body_dcm) built from (alpha, bank) and the apparent
    # wind; flown_bank_alpha is an independent inversion (Gram-Schmidt of the body up axis against v)
    pm = PointMassModel.from_model(load_model())
    m3 = PointMass3D(pm)
    rng = np.random.default_rng(1)
    n = 200
    X = np.column_stack([rng.uniform(-200, 200, n), rng.uniform(-1000, -600, n), rng.uniform(200, 600, n),
                         rng.uniform(-20, 20, n), rng.uniform(-20, 5, n), rng.uniform(-10, 10, n)])
    U = np.column_stack([rng.uniform(-0.6, 0.6, n), rng.uniform(-1.4, 1.4, n), np.full(n, 300.0)])
    v = X[:, 3:].copy()
    v[:, 1] += pm.wind_speed(X[:, 2])
    keep = np.abs(m3.alpha(X, U)) < 1.2                 # the inversion needs the nose ahead of the wind
    bank, alpha = flown_bank_alpha(m3.body_dcm(X, U)[keep], v[keep])
    # a handful of normalisations and cross products: 64 eps absolute in the angles
    assert np.max(np.abs(bank - U[keep, 1])) <= 64 * EPS
    assert np.max(np.abs(alpha - m3.alpha(X, U)[keep])) <= 64 * EPS


def _fake_traj(t, pos, vel, **extra):
    d = {"t_s": t.tolist(), "theta_rad": np.zeros_like(t).tolist(), "tension_N": np.full_like(t, 300.0).tolist(),
         "x_m": pos[:, 0].tolist(), "y_m": pos[:, 1].tolist(), "z_m": pos[:, 2].tolist(),
         "xdot_m_s": vel[:, 0].tolist(), "ydot_m_s": vel[:, 1].tolist(), "zdot_m_s": vel[:, 2].tolist(),
         "energy_J": 40_000.0, "average_power_W": 1000.0, "method": "scp", "iterations": 1, "wall_s": 1.0,
         "max_constraint_violation": 0.0, "status": "optimal", "point_mass_model": {"tension_max_N": 500.0},
         "pattern": "crosswind", "bank_rad": np.zeros_like(t).tolist()}
    d.update(extra)
    if "pitch_rad" in extra:
        del d["theta_rad"]        # the same pitch: a file may carry one of them, the reader derives the other
    return d


def test_planned_path_is_exact_for_a_cubic_and_periodic(tmp_path):
    # cubic Hermite between the nodes reproduces a cubic polynomial path exactly (positions and rates at the
    # nodes are the polynomial's own)
    t = np.linspace(0.0, 40.0, 11)
    c = np.array([[3.0, -800.0, 400.0], [2.0, 0.5, -1.0], [-0.1, 0.02, 0.03], [1e-3, -2e-4, -5e-4]])
    P = lambda s: c[0] + np.outer(s, c[1]) + np.outer(s ** 2, c[2]) + np.outer(s ** 3, c[3])
    V = lambda s: c[1] + np.outer(2 * s, c[2]) + np.outer(3 * s ** 2, c[3])
    tr = read_trajectory(write_trajectory(tmp_path / "t.json", _fake_traj(t, P(t), V(t))))
    s = np.linspace(0.0, 40.0, 97)
    # the cubic's values reach ~900 m: the spline's few operations round to ~16 eps of that
    assert np.max(np.abs(planned_path(tr, s, periodic=False) - P(s))) <= 16 * EPS * 1e3
    # periodic: t + 40 is the same point of the next cycle, and a cycle's end (t = 40, 80) is its end
    assert np.max(np.abs(planned_path(tr, s[1:] + 40.0) - P(s[1:]))) <= 16 * EPS * 1e3
    assert np.allclose(planned_path(tr, [80.0]), P(np.array([40.0])), rtol=0, atol=16 * EPS * 1e3)


def test_flight_metrics_against_closed_forms(tmp_path):
    # a synthetic flight: the kite on the planned path shifted by a constant offset, flying the commanded attitude
    # exactly, the drum moving as s(t) = s0 + A sin(w t) with the tension f = T_w + m_t s'' (the drum law)
    model = load_model()
    t_n = np.linspace(0.0, 40.0, 41)
    pos = np.column_stack([50 * np.sin(2 * np.pi * t_n / 40), -800 + 20 * np.sin(2 * np.pi * t_n / 20),
                           400 + 10 * np.cos(2 * np.pi * t_n / 40)])
    vel = np.column_stack([50 * 2 * np.pi / 40 * np.cos(2 * np.pi * t_n / 40),
                           20 * 2 * np.pi / 20 * np.cos(2 * np.pi * t_n / 20),
                           -10 * 2 * np.pi / 40 * np.sin(2 * np.pi * t_n / 40)])
    roll, pitch, yaw = 0.6 * np.sin(t_n / 7), 0.3 * np.cos(t_n / 5), 1.2 * np.sin(t_n / 9)
    tr = read_trajectory(write_trajectory(tmp_path / "t.json", _fake_traj(t_n, pos, vel, roll_rad=roll.tolist(),
                                                                          pitch_rad=pitch.tolist(), yaw_rad=yaw.tolist())))
    t = np.arange(0.0, 80.0 + 1e-9, 0.02)
    from kite_exudyn.schedule import Schedule
    sched = Schedule.from_trajectory(tr, periodic=True)
    rpy = np.array([sched.at(tk)[:3] for tk in t])
    offset = np.array([3.0, -4.0, 12.0])                          # |offset| = 13 m
    r = planned_path(tr, t) + offset
    A, w, m_t = 2.0, 3.0, model.tether.mass_kg
    Tw = 300.0 + 100.0 * np.sin(t / 3)
    ch = {"time_s": t, "r_x_m": r[:, 0], "r_y_m": r[:, 1], "r_z_m": r[:, 2], "roll_rad": rpy[:, 0],
          "pitch_rad": rpy[:, 1], "yaw_rad": rpy[:, 2], "v_x_m_s": np.full_like(t, 10.0), "v_y_m_s": np.full_like(t, 3.0),
          "v_z_m_s": np.zeros_like(t), "wind_x_m_s": np.zeros_like(t), "wind_y_m_s": np.full_like(t, -14.0),
          "wind_z_m_s": np.zeros_like(t), "p_net_W": np.full_like(t, 1500.0), "winch_force_N": Tw,
          "tension_N": Tw - m_t * A * w ** 2 * np.sin(w * t), "reel_out_speed_m_s": A * w * np.cos(w * t),
          "tether_length_m": 900.0 + A * np.sin(w * t)}
    m = flight_metrics(ch, tr, model)
    assert m["cycles"] == 2 and m["fraction_of_plan"] == pytest.approx(1.5, rel=1e-12)
    # constant power 1500 W: 60 kJ per 40 s cycle (the trapezoid is exact for a constant)
    assert m["energy_per_cycle_J"] == pytest.approx([60_000.0, 60_000.0], rel=1e-12)
    # the commanded attitude flown exactly: only the rounding of rebuilding the DCMs from Euler angles
    assert m["attitude_error_rad"]["max"] <= 64 * EPS
    # a constant offset from the plan: the distance is |offset| everywhere; it is a difference of coordinates of
    # ~900 m (the same spline evaluated twice), so it rounds to a few eps of 1e3 m: 64 eps x 1e3
    for p in m["path_error_m"]:
        assert p["max"] == pytest.approx(13.0, abs=64 * EPS * 1e3)
        assert p["rms"] == pytest.approx(13.0, abs=64 * EPS * 1e3)
    # the cycle ends (40 s, 80 s) are sample times: the lengths there are the samples themselves (~900 m)
    ends = [900.0, 900 + A * math.sin(40 * w), 900 + A * math.sin(80 * w)]
    assert m["tether_length_at_cycle_end_m"] == pytest.approx(ends, abs=16 * EPS * 1e3)
    # drum law: numpy's central differences of the reel-out speed A w cos(w t) are off by h^2/6 |s''''| at most
    # (h = 0.02 s; s'''' = A w^4 sin), so the residual m_t |f - T_w - m_t s''| stays below m_t h^2 A w^4 / 6
    assert m["drum_law_residual_N"]["max"] <= m_t * 0.02 ** 2 * A * w ** 4 / 6 * 1.01
    assert m["drum_law_residual_N"]["max"] > 0.5 * m_t * 0.02 ** 2 * A * w ** 4 / 6    # and that is what it measures
    k = int(np.argmax(ch["tension_N"]))
    assert m["peak_tension_N"] == ch["tension_N"][k] and m["winch_force_at_peak_N"] == Tw[k]
    assert m["tension_overshoot_N"] == max(0.0, ch["tension_N"][k] - 500.0)
    rows = comparison_rows({"energy_J": 78e3, "average_power_W": 1950.0, "wall_s": 30.0}, {2: m},
                           {"energy_J": 32e3, "average_power_W": 800.0, "wall_s": 11.0})
    text = format_rows(rows)
    assert "2.44" in text and "2 cycles: average net power" in text and "150.0 %" in text


def test_flight_model_starts_in_the_planned_attitude(tmp_path):
    t = np.linspace(0.0, 40.0, 5)
    z = np.zeros((5, 3))
    tr = read_trajectory(write_trajectory(tmp_path / "t.json", _fake_traj(t, z + [0, -800, 400], z, roll_rad=[-0.4] * 5,
                                                                          pitch_rad=[-0.3] * 5, yaw_rad=[0.2] * 5)))
    m = flight_model(load_model(), tr)
    assert (m.initial.roll_rad, m.initial.pitch_rad, m.initial.yaw_rad) == (-0.4, -0.3, 0.2)


@pytest.fixture(scope="module")
def short_plan(tmp_path_factory):
    """A crosswind plan on 10 segments (8 SCP iterations from the figure eight: not optimal, a flyable 3-D
    trajectory with banked crosswind arcs), as a trajectory file."""
    from optim.crosswind import plan_crosswind
    cw = plan_crosswind(load_model(), segments=10, max_iterations=8, planar_start=False, levels=())
    p = tmp_path_factory.mktemp("plan") / "trajectory.json"
    write_trajectory(p, cw.to_json())
    return read_trajectory(p)


def test_a_short_crosswind_flight_tracks_the_planned_attitude(short_plan, tmp_path):
    import matplotlib.image as mpimg
    from kite_exudyn.jobs.crosswind import fly_crosswind
    from kite_exudyn.flight.figures import CROSSWIND_FIGURES
    from kite_exudyn.plan.figures import CROSSWIND_PLAN_FIGURES
    from kite_exudyn.output.plots import DPI, FIGSIZE_IN
    model = load_model()
    res = fly_crosswind(model, short_plan, cycles=1, duration_s=10.0, workers=1, logs_dir=tmp_path, record=True)
    s = res.summary
    assert s["status"] == "completed", s["flights"]
    m = res.metrics[1]
    assert m["duration_s"] == pytest.approx(10.0)
    # the bank swings by up to ~60 deg within the 10 s; the PID's stiffness (k_p = 40 kN m/rad) against the
    # aerodynamic moments (order 100 N m) leaves milliradians: 0.02 rad (1.1 deg) rms is a margin of ~10 that a
    # wrong yaw wrap, bank sign or Euler convention (errors of tens of degrees) cannot meet
    assert m["attitude_error_rad"]["rms"] < 0.02 and m["bank_error_rad"]["rms"] < 0.02
    # the flight started at rest in the plan's attitude (flight_model): the first sample is the plan's node 0
    from kite_exudyn.channels import read_channels
    ch = read_channels(Path(m["run_dir"]) / "channels.parquet")
    C0 = dcm_from_euler(ch["roll_rad"][0], ch["pitch_rad"][0], ch["yaw_rad"][0])
    assert attitude_error_rad(C0, short_plan.C_fa[0]) < 1e-6          # Exudyn's Euler parameters, normalised
    # the energy per cycle is the channels' own integral (the summary's trapezoid)
    assert sum(m["energy_per_cycle_J"]) == pytest.approx(float(ch["e_net_J"][-1]), rel=1e-12)
    # figures of the crosswind set at their pixel sizes; the summary names them and the comparison rows
    names = {Path(f).stem: Path(f) for f in s["figures"]}
    for n in CROSSWIND_FIGURES + CROSSWIND_PLAN_FIGURES:
        img = mpimg.imread(names[n])
        w, h = FIGSIZE_IN[n]
        assert img.shape[:2] == (round(h * DPI), round(w * DPI)) and img[..., :3].std() > 0.01
    on_disk = json.loads((res.run_dir / "summary.json").read_text())
    assert on_disk["comparison"] == json.loads(json.dumps(res.rows))
    # the recording of a crosswind flight is readable and holds the kite's path and the scene
    import rerun as rr
    paths = {str(p) for p in rr.chunk.RrdReader(s["recordings"]["fly_1cycle"]).store().schema().entity_paths()}
    assert {"/world/fuselage", "/world/tether", "/kite/r_x_m", "/tether/tension_N"} <= paths
    assert any(p.startswith("/world/trail") for p in paths)


def test_simulate_cli_flies_a_crosswind_file_from_its_initial_attitude(short_plan, tmp_path):
    """``kite-exudyn simulate --trajectory crosswind.json`` starts the kite in the plan's attitude at t = 0
    (as fly_crosswind does), not level: the first sample is the plan's node-0 attitude."""
    import subprocess
    import sys
    from kite_exudyn.channels import read_channels
    path = write_trajectory(tmp_path / "cw.json", short_plan.to_dict())
    r = subprocess.run([sys.executable, "-m", "kite_exudyn", "simulate", "--trajectory", str(path), "--duration", "0.5",
                        "--no-rerun", "--json", "--logs", str(tmp_path / "logs")], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "starting in its initial attitude" in r.stderr
    s = json.loads(r.stdout)
    ch = read_channels(Path(s["run_dir"]) / "channels.parquet")
    C0 = dcm_from_euler(ch["roll_rad"][0], ch["pitch_rad"][0], ch["yaw_rad"][0])
    # the plan's node 0 is tens of degrees from level; Exudyn's normalised Euler parameters hold it to ~1e-15
    assert attitude_error_rad(C0, short_plan.C_fa[0]) < 1e-6
    assert attitude_error_rad(np.eye(3), short_plan.C_fa[0]) > 0.1
