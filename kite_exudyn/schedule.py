"""The commanded inputs of a flight over time: desired attitude of the fuselage and winch force.

Entry points: :class:`Schedule` (``Schedule.constant(pitch_rad, tension_N)``, ``Schedule.from_trajectory(traj)``,
``schedule.at(t) -> (roll, pitch, yaw, tension)``, ``schedule.desired_dcm(t)``), :func:`schedule_law`;
:func:`flight_chunks` (the flight's steps cut into chunks, a checkpoint at each end: one cycle of the programme).

A schedule is a table of nodes (t, roll, pitch, yaw, T), linear between nodes, held constant beyond the
last node or repeated with the table's period (``periodic``, for multi-cycle flights). The desired frame
F_d of the DCM PID (paper §IV-A, eq. 15) is C_da = C_2(roll) C_1(pitch) C_3(yaw)
(:func:`kite_exudyn.frames.euler_dcm`); the winch force T >= 0 acts on the drum (SPEC §5). The planar
pumping cycle commands pitch and tension only (roll = yaw = 0); 3-D trajectories add roll and yaw.
The table is what the compiled flight-load kernel interpolates (:func:`schedule_law`): the inputs cost no
Python per residual.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .compiled import jit
from .frames import euler_dcm

__all__ = ["Schedule", "schedule_law", "flight_chunks"]


@jit
def schedule_law(t, table, periodic):
    """schedule_law(t, table (n, 5), periodic) -> (roll, pitch, yaw, tension) at time t (s).

    Piecewise-linear in the rows (t_s, roll_rad, pitch_rad, yaw_rad, tension_N) of ``table``; before the first
    and after the last node the end values are held, unless ``periodic``: then t is taken modulo the table's
    duration (the first node's time is the cycle start). A one-row table is a constant.
    """
    n = table.shape[0]
    if n == 1:
        return table[0, 1], table[0, 2], table[0, 3], table[0, 4]
    t0, t1 = table[0, 0], table[n - 1, 0]
    if periodic:
        t = t0 + (t - t0) % (t1 - t0)
    if t <= t0:
        return table[0, 1], table[0, 2], table[0, 3], table[0, 4]
    if t >= t1:
        return table[n - 1, 1], table[n - 1, 2], table[n - 1, 3], table[n - 1, 4]
    lo, hi = 0, n - 1
    while hi - lo > 1:                      # bisection: the interval [t_lo, t_hi] that holds t
        mid = (lo + hi) // 2
        if table[mid, 0] <= t:
            lo = mid
        else:
            hi = mid
    w = (t - table[lo, 0]) / (table[hi, 0] - table[lo, 0])
    a, b = table[lo], table[hi]
    return (a[1] + w * (b[1] - a[1]), a[2] + w * (b[2] - a[2]), a[3] + w * (b[3] - a[3]),
            a[4] + w * (b[4] - a[4]))


@dataclass(frozen=True)
class Schedule:
    """Commanded attitude and winch force: ``table`` (n, 5) rows (t_s, roll_rad, pitch_rad, yaw_rad, tension_N).

    ``periodic``: repeat the table (its duration is one cycle); ``source``: a one-line description for the
    run summary.
    """

    table: np.ndarray
    periodic: bool = False
    source: str = ""

    def __post_init__(self):
        tab = np.ascontiguousarray(np.atleast_2d(np.asarray(self.table, dtype=float)))
        if tab.ndim != 2 or tab.shape[1] != 5 or tab.shape[0] < 1:
            raise ValueError(f"Schedule.table: expected rows (t_s, roll_rad, pitch_rad, yaw_rad, tension_N), "
                             f"got shape {tab.shape}")
        if not np.all(np.isfinite(tab)):
            raise ValueError("Schedule.table: expected finite values")
        if tab.shape[0] > 1 and np.any(np.diff(tab[:, 0]) <= 0):
            raise ValueError("Schedule.table: expected strictly increasing times t_s")
        if np.any(tab[:, 4] < 0):
            raise ValueError("Schedule.table: expected tensions >= 0 N (a tether only pulls)")
        if self.periodic and tab.shape[0] < 2:
            raise ValueError("Schedule: a periodic schedule needs at least two nodes")
        tab.setflags(write=False)
        object.__setattr__(self, "table", tab)

    @classmethod
    def constant(cls, pitch_rad: float, tension_N: float, roll_rad: float = 0.0, yaw_rad: float = 0.0,
                 source: str = "") -> "Schedule":
        """Schedule.constant(pitch_rad, tension_N, roll_rad=0, yaw_rad=0) -> a schedule that holds these inputs."""
        return cls(np.array([[0.0, roll_rad, pitch_rad, yaw_rad, tension_N]]), False,
                   source or f"constant pitch {math.degrees(pitch_rad):.3f} deg, tension {tension_N:.2f} N")

    @classmethod
    def from_trajectory(cls, traj, periodic: bool = True) -> "Schedule":
        """Schedule.from_trajectory(traj) -> the planned nodal pitch, tension (and roll, yaw if the trajectory
        carries them), repeated with the trajectory's duration (an :class:`optim.Trajectory`)."""
        t = np.asarray(traj.t_s, dtype=float)

        def nodal(name, default):
            v = getattr(traj, name, None)
            return np.asarray(default if v is None else v, dtype=float)

        zero = np.zeros_like(t)
        # angles unwrapped, so that linear interpolation between nodes takes the short way round
        roll = np.unwrap(nodal("roll_rad", zero))
        pitch = np.unwrap(nodal("pitch_rad", traj.theta_rad))
        yaw = np.unwrap(nodal("yaw_rad", zero))
        tension = np.maximum(0.0, np.asarray(traj.tension_N, dtype=float))
        pattern = getattr(traj, "pattern", "planar")
        return cls(np.column_stack([t, roll, pitch, yaw, tension]), periodic,
                   "trajectory" if pattern == "planar" else f"trajectory ({pattern})")

    @property
    def cycle_s(self) -> float | None:
        """The period (s) of a periodic schedule, else None."""
        return float(self.table[-1, 0] - self.table[0, 0]) if self.periodic else None

    def at(self, t: float) -> tuple[float, float, float, float]:
        """at(t) -> (roll_rad, pitch_rad, yaw_rad, tension_N) commanded at time t (s)."""
        return schedule_law(float(t), self.table, self.periodic)

    def pitch(self, t: float) -> float:
        """Commanded pitch (rad) at t."""
        return self.at(t)[1]

    def tension(self, t: float) -> float:
        """Commanded winch force (N) at t."""
        return self.at(t)[3]

    def desired_dcm(self, t: float) -> np.ndarray:
        """C_da (3, 3) of the desired frame at t: C_2(roll) C_1(pitch) C_3(yaw)."""
        r, p, y, _ = self.at(t)
        return np.array(euler_dcm(r, p, y)).reshape(3, 3)


def flight_chunks(n_steps: int, step_s: float, every_s: float) -> list[tuple[int, int]]:
    """(first step, end step) of each chunk of a flight of ``n_steps`` steps of ``step_s``, cut every
    ``every_s`` (rounded to whole steps; a flight solves chunk by chunk and checkpoints at each chunk's end, one cycle
    of the programme for a trajectory flight): every step in exactly one chunk, the
    last ending at ``n_steps``.

    >>> flight_chunks(10, 0.002, 0.008)
    [(0, 4), (4, 8), (8, 10)]
    """
    per = max(1, int(round(every_s / step_s)))
    return [(a, min(a + per, n_steps)) for a in range(0, n_steps, per)]
