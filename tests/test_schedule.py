"""The commanded inputs over time (kite_exudyn.schedule) against numpy's own linear interpolation.

np.interp is an independent implementation of the same piecewise-linear rule; both compute one product and
two sums per value, so they agree to a few ulps of the values (asserted 1e-12 relative).
"""

from types import SimpleNamespace

import numpy as np
import pytest

from kite_exudyn.frames import dcm_from_euler
from kite_exudyn.schedule import Schedule

TABLE = np.array([[0.0, 0.00, 0.0113, 0.0, 61.0],
                  [4.0, 0.10, 0.3000, -0.05, 400.0],
                  [8.0, 0.00, -0.2000, 0.0, 50.0],
                  [10.0, 0.02, 0.0113, 0.01, 61.0]])


@pytest.mark.parametrize("periodic", [False, True])
def test_table_interpolation_equals_numpy(periodic):
    s = Schedule(TABLE, periodic=periodic)
    times = np.linspace(-3.0, 27.0, 301)
    tt = times % 10.0 if periodic else times
    for t, tw in zip(times, tt):
        got = s.at(t)
        for k in range(4):
            want = np.interp(tw, TABLE[:, 0], TABLE[:, k + 1])
            assert got[k] == pytest.approx(want, rel=1e-12, abs=1e-15)
    assert s.cycle_s == (10.0 if periodic else None)


def test_constant_schedule_and_desired_dcm():
    s = Schedule.constant(0.05, 80.0, roll_rad=0.2, yaw_rad=-0.3)
    assert s.at(123.0) == (0.2, 0.05, -0.3, 80.0)
    # three elementary rotations multiplied in either code: entries <= 1 to a few ulps (4.5 eps)
    assert np.allclose(s.desired_dcm(7.0), dcm_from_euler(0.2, 0.05, -0.3), rtol=0, atol=1e-15)


def test_from_trajectory_unwraps_the_yaw_and_uses_the_planned_attitude():
    t = np.array([0.0, 1.0, 2.0])
    yaw = np.array([3.0, -3.0, -2.5])                      # crosses +-pi: the short way is +0.283 rad
    traj = SimpleNamespace(t_s=t, theta_rad=np.array([0.1, 0.2, 0.3]), tension_N=np.array([10.0, -1.0, 30.0]),
                           roll_rad=np.zeros(3), pitch_rad=np.array([0.1, 0.2, 0.3]), yaw_rad=yaw, pattern="crosswind")
    s = Schedule.from_trajectory(traj)
    r, p, y, T = s.at(0.5)
    # the unwrapped node -3 + 2 pi and one interpolation step: a few ulps of ~3 rad (as the module docstring)
    assert y == pytest.approx(3.0 + 0.5 * (2 * np.pi - 6.0), rel=1e-12)
    assert p == pytest.approx(0.15, rel=1e-12) and T == pytest.approx(5.0, rel=1e-12)   # tensions clipped at 0
    assert s.periodic and "crosswind" in s.source
    planar = Schedule.from_trajectory(SimpleNamespace(t_s=t, theta_rad=np.array([0.1, 0.2, 0.3]),
                                                      tension_N=np.array([1.0, 2.0, 3.0])))
    assert planar.at(1.5)[1] == pytest.approx(0.25, rel=1e-12) and planar.at(1.5)[0] == 0.0
    assert planar.source == "trajectory"


@pytest.mark.parametrize("table, match", [
    (np.zeros((2, 4)), "rows"), (np.array([[0, 0, 0, 0, 1.0], [0, 0, 0, 0, 1.0]]), "increasing"),
    (np.array([[0, 0, 0, 0, -1.0]]), "tensions"), (np.array([[0, 0, np.nan, 0, 1.0]]), "finite")])
def test_bad_tables_are_refused(table, match):
    with pytest.raises(ValueError, match=match):
        Schedule(table)
