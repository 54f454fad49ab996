"""optim.trajectory: the trajectory file read by ``simulate --trajectory``."""

import json

import numpy as np
import pytest

from optim.trajectory import TrajectoryError, read_trajectory, write_trajectory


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
