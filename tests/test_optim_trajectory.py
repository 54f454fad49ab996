"""kite_exudyn.trajectory: the trajectory file read by ``simulate --trajectory``."""

import json

import numpy as np
import pytest

from kite_exudyn.trajectory import TrajectoryError, read_trajectory, write_trajectory


def _traj(n=5):
    t = np.linspace(0, 40, n)
    return {"t_s": t.tolist(), "theta_rad": np.linspace(0, 0.4, n).tolist(), "tension_N": [61.0] * n,
            "y_m": [-800.0] * n, "z_m": [400.0] * n, "ydot_m_s": [0.0] * n, "zdot_m_s": [0.0] * n,
            "energy_J": 0.0, "average_power_W": 0.0, "method": "scp", "iterations": 3, "wall_s": 0.1,
            "max_constraint_violation": 0.0, "status": "optimal", "point_mass_model": {"mass_kg": 1.0}}


def test_roundtrip_and_interpolation(tmp_path):
    p = write_trajectory(tmp_path / "t.json", _traj())
    tr = read_trajectory(p)
    # one linear interpolation step between nodes of linspace: a few ulps (1e-12 relative)
    assert tr.theta_at(5.0) == pytest.approx(0.05, rel=1e-12)
    assert tr.tension_at(12.3) == pytest.approx(61.0, rel=1e-12)
    assert tr.theta_at(45.0) == pytest.approx(0.4, rel=1e-12)                 # clamped
    assert tr.theta_at(45.0, periodic=True) == pytest.approx(0.05, rel=1e-12)  # next cycle
    assert tr.duration_s == 40.0 and tr.method == "scp"


@pytest.mark.parametrize("field,value,needle", [
    ("tension_N", [61.0] * 4, "tension_N"),
    ("t_s", [0, 1, 1, 2, 3], "t_s"),
    ("energy_J", "lots", "energy_J"),
    ("theta_rad", None, "theta_rad"),
])
def test_bad_files_name_the_field(tmp_path, field, value, needle):
    d = _traj()
    if value is None:
        del d[field]
    else:
        d[field] = value
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(d))
    with pytest.raises(TrajectoryError, match=needle):
        read_trajectory(p)


def test_not_json(tmp_path):
    p = tmp_path / "x.json"
    p.write_text("{nope")
    with pytest.raises(TrajectoryError, match="not valid JSON"):
        read_trajectory(p)


def _planar_attitude(d):
    """The planar plan's attitude fields as the planner writes them: pitch = theta, wings level, C_fa = C_1(theta),
    the DCM written out here (rows f1, f2, f3 in F_a; kite_exudyn/frames.py convention)."""
    th = np.asarray(d["theta_rad"])
    c, s = np.cos(th), np.sin(th)
    C = np.zeros((len(th), 3, 3))
    C[:, 0, 0] = 1.0
    C[:, 1, 1], C[:, 1, 2], C[:, 2, 1], C[:, 2, 2] = c, s, -s, c
    z = [0.0] * len(th)
    return {**d, "pitch_rad": th.tolist(), "roll_rad": z, "yaw_rad": z, "C_fa": C.tolist()}


def test_a_file_whose_pitch_fields_disagree_is_refused_naming_both_and_the_node(tmp_path):
    d = _planar_attitude(_traj())
    d["pitch_rad"] = [0.0, 0.1, 1.5, 0.3, 0.4]         # pitch edited at node 2 only (and C_fa left as it was)
    d["pitch_rad"][1] = d["theta_rad"][1] + 1e-9       # rounding: below the tolerance, not a disagreement
    p = tmp_path / "t.json"
    p.write_text(json.dumps(d))
    with pytest.raises(TrajectoryError, match=r"'theta_rad' and 'pitch_rad' disagree from node 2 \(t_s = 20 s\)"):
        read_trajectory(p)


def test_a_file_whose_dcm_disagrees_with_its_angles_is_refused(tmp_path):
    d = _planar_attitude(_traj())
    d["theta_rad"][3] = d["pitch_rad"][3] = 1.5        # both angles edited, the DCM not
    p = tmp_path / "t.json"
    p.write_text(json.dumps(d))
    with pytest.raises(TrajectoryError, match=r"'C_fa' and 'roll_rad/pitch_rad/yaw_rad' disagree from node 3"):
        read_trajectory(p)


@pytest.mark.parametrize("keep", [("theta_rad",), ("pitch_rad",), ("C_fa",), ("theta_rad", "C_fa")])
def test_a_file_may_carry_one_attitude_field_and_the_reader_derives_the_others(tmp_path, keep):
    full = _planar_attitude(_traj())
    d = {k: v for k, v in full.items() if k not in ("theta_rad", "pitch_rad", "roll_rad", "yaw_rad", "C_fa")}
    d.update({k: full[k] for k in keep})
    p = tmp_path / "t.json"
    p.write_text(json.dumps(d))
    tr = read_trajectory(p)
    # derived through sin/cos and arcsin/arctan2 at most: a few ulps of angles <= 0.4 rad
    np.testing.assert_allclose(tr.theta_rad, full["theta_rad"], atol=1e-15)
    np.testing.assert_allclose(tr.pitch_rad, full["theta_rad"], atol=1e-15)
    np.testing.assert_allclose(tr.C_fa, full["C_fa"], atol=1e-15)
    np.testing.assert_allclose(tr.roll_rad, 0.0, atol=1e-15)


def test_simulate_refuses_the_disagreeing_file_with_one_line_and_exit_2(tmp_path, capsys):
    from kite_exudyn.commands import main
    d = _planar_attitude(_traj())
    d["pitch_rad"] = [1.5] * 5                         # the trial of setting only pitch_rad to 86 deg
    p = tmp_path / "t.json"
    p.write_text(json.dumps(d))
    code = main(["simulate", "--trajectory", str(p), "--duration", "1", "--logs", str(tmp_path / "logs"), "--no-rerun"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert "'theta_rad' and 'pitch_rad' disagree from node 0" in err[0]
