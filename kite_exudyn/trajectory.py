"""The trajectory file (JSON) written by ``kite-exudyn optimize`` and read by ``simulate --trajectory``.

Entry points: :func:`write_trajectory` (path, dict), :func:`read_trajectory` (path) ->
:class:`Trajectory` (validated; a bad file raises :class:`TrajectoryError` naming the field),
:meth:`Trajectory.theta_at`, :meth:`Trajectory.tension_at` (piecewise-linear nodal controls,
rad and N; ``periodic=True`` repeats the cycle for multi-cycle flights).

Fields: ``t_s``, ``theta_rad``, ``tension_N`` (N+1 nodal controls), ``y_m``, ``z_m``, ``ydot_m_s``,
``zdot_m_s`` (states at the nodes), ``energy_J``, ``average_power_W``, ``method``, ``iterations``,
``wall_s``, ``max_constraint_violation``, ``status``, ``point_mass_model`` (parameters and bounds).

Optional fields (files without them read as planar, with the defaults in brackets), one
value per node unless said otherwise:

- ``pattern``: 'planar' or 'crosswind' ['planar'];
- ``x_m``, ``xdot_m_s``: crosswind position and velocity in F_a (a1, right of the wind) [0];
- ``roll_rad``, ``pitch_rad``, ``yaw_rad``: the planned attitude of the kite body, in the convention of
  kite_exudyn/frames.py: C_fa = C_2(roll) C_1(pitch) C_3(yaw), fuselage axes f1 = right span,
  f2 = nose, f3 = up; at zero attitude the nose points to +y (toward the winch) and the span along
  +x [roll = yaw = 0, pitch = theta_rad: a planar plan flies wings level, nose pitched by theta];
- ``C_fa``: the same attitude as a DCM per node, [N+1][3][3], rows f1, f2, f3 in F_a components
  (v_f = C_fa v_a) [C_1(theta)];
- ``periodic``: true for a periodic plan (x(t1) = x(t0), the first node's state free in the paper's box and
  the flight's start) [false];
- ``bank_rad``: the 3-D planner's bank about the apparent wind; ``alpha_rad``: the angle of attack at the
  nodes (both planners; for a planar plan the point-mass law alpha = atan2(-v_f3, v_f2), SPEC §7).

:meth:`Trajectory.attitude_at` interpolates roll, pitch and (unwrapped) yaw linearly between nodes
and returns C_fa.

Which attitude field counts: the simulator flies ``roll_rad``, ``pitch_rad``, ``yaw_rad``. ``theta_rad`` (the
paper's name of the pitch control) is the same pitch and ``C_fa`` the same attitude; they are redundant, and the
reader refuses a file in which they disagree beyond rounding (:data:`ATTITUDE_TOLERANCE`), naming both fields and
the first node. A file may carry only some of them: ``theta_rad`` is optional when ``pitch_rad`` or ``C_fa`` is
given, and the missing ones are derived (:func:`_attitude`).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicHermiteSpline

from .errors import read_document
from .frames import dcm_from_euler, euler_from_dcm
from .runs import write_json_atomic

__all__ = ["Trajectory", "TrajectoryError", "read_trajectory", "trajectory_from_dict", "write_trajectory", "planned_path"]

_ARRAYS = ("t_s", "theta_rad", "tension_N", "y_m", "z_m", "ydot_m_s", "zdot_m_s")
#: how far the redundant attitude fields may differ (rad; DCM entries): rounding of hand-edited files, no more
ATTITUDE_TOLERANCE = 1e-6
_SCALARS = ("energy_J", "average_power_W", "iterations", "wall_s", "max_constraint_violation")
_OPTIONAL_ARRAYS = ("x_m", "xdot_m_s", "roll_rad", "pitch_rad", "yaw_rad", "bank_rad", "alpha_rad")
#: the examples' trajectory file (the docstrings' ``held``): three nodes over 40 s holding the kite at (-800, 400) m
#: at rest, pitch 0.0113 rad, the winch force 61 -> 120 -> 61 N; every required field, nothing optional
_HELD_CYCLE = dict(t_s=[0.0, 20.0, 40.0], theta_rad=[0.0113] * 3, tension_N=[61.0, 120.0, 61.0],
                   y_m=[-800.0] * 3, z_m=[400.0] * 3, ydot_m_s=[0.0] * 3, zdot_m_s=[0.0] * 3, energy_J=0.0,
                   average_power_W=0.0, method="by hand", iterations=0, wall_s=0.0,
                   max_constraint_violation=0.0, status="optimal", point_mass_model={})


class TrajectoryError(ValueError):
    """A trajectory file is missing a field or holds a bad value (message names the field).

    >>> held = dict(_HELD_CYCLE)          # a hand-made three-node file (below)
    >>> trajectory_from_dict({**held, "tension_N": [61.0, -5.0, 61.0]}, "plan.json")
    Traceback (most recent call last):
    ...
    kite_exudyn.trajectory.TrajectoryError: plan.json: field 'tension_N' must be >= 0 (a tether only pulls)
    >>> trajectory_from_dict({k: v for k, v in held.items() if k != "energy_J"}, "plan.json")
    Traceback (most recent call last):
    ...
    kite_exudyn.trajectory.TrajectoryError: plan.json: field 'energy_J' is missing
    """


@dataclass(frozen=True)
class Trajectory:
    """A planned pumping cycle: nodal times (s), controls (rad, N), node states (m, m/s), figures.

    The controls are linear between nodes, held outside the cycle, or repeated with ``periodic=True``; a planar
    file without attitude fields flies wings level with the nose pitched by ``theta_rad``:

    >>> held = dict(_HELD_CYCLE)          # a hand-made three-node file (below)
    >>> tr = trajectory_from_dict(held)
    >>> tr.duration_s, float(tr.tension_at(10.0)), float(tr.tension_at(50.0))
    (40.0, 90.5, 61.0)
    >>> float(tr.tension_at(50.0, periodic=True))          # 10 s into the second cycle
    90.5
    >>> tr.pattern, tr.pitch_rad.tolist() == tr.theta_rad.tolist(), tr.roll_rad.tolist()
    ('planar', True, [0.0, 0.0, 0.0])
    """

    t_s: np.ndarray
    theta_rad: np.ndarray
    tension_N: np.ndarray
    y_m: np.ndarray
    z_m: np.ndarray
    ydot_m_s: np.ndarray
    zdot_m_s: np.ndarray
    energy_J: float
    average_power_W: float
    method: str
    iterations: int
    wall_s: float
    max_constraint_violation: float
    status: str
    point_mass_model: dict
    pattern: str = "planar"
    x_m: np.ndarray | None = None
    xdot_m_s: np.ndarray | None = None
    roll_rad: np.ndarray | None = None
    pitch_rad: np.ndarray | None = None
    yaw_rad: np.ndarray | None = None
    bank_rad: np.ndarray | None = None
    alpha_rad: np.ndarray | None = None
    C_fa: np.ndarray | None = None
    periodic: bool = False            # planned periodic: x(t1) = x(t0), the first node's state the flight's start

    def __post_init__(self):
        n = len(self.t_s)
        zeros = np.zeros(n)
        for k in ("x_m", "xdot_m_s", "roll_rad", "yaw_rad", "bank_rad"):
            if getattr(self, k) is None:
                object.__setattr__(self, k, zeros.copy())
        if self.pitch_rad is None:
            object.__setattr__(self, "pitch_rad", np.asarray(self.theta_rad, dtype=float).copy())
        if self.C_fa is None:
            object.__setattr__(self, "C_fa", _dcm(self.roll_rad, self.pitch_rad, self.yaw_rad))

    def attitude_at(self, t, periodic: bool = False) -> np.ndarray:
        """attitude_at(t) -> C_fa (3x3, or [..., 3, 3]): roll, pitch, yaw linear between nodes."""
        return _dcm(self._at(self.roll_rad, t, periodic), self._at(self.pitch_rad, t, periodic),
                    self._at(np.unwrap(self.yaw_rad), t, periodic))

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1] - self.t_s[0])

    def _at(self, values, t, periodic):
        t = np.asarray(t, dtype=float)
        if periodic:
            t = self.t_s[0] + np.mod(t - self.t_s[0], self.duration_s)
        return np.interp(t, self.t_s, values)

    def theta_at(self, t, periodic: bool = False):
        """theta_at(t) -> pitch (rad), linear between nodes; clamped outside unless periodic."""
        return self._at(self.theta_rad, t, periodic)

    def tension_at(self, t, periodic: bool = False):
        """tension_at(t) -> tether tension (N), linear between nodes; clamped outside unless periodic."""
        return self._at(self.tension_N, t, periodic)

    def to_dict(self) -> dict:
        d = {k: getattr(self, k) for k in self.__dataclass_fields__}
        for k in _ARRAYS + _OPTIONAL_ARRAYS + ("C_fa",):
            d[k] = np.asarray(d[k]).tolist()
        return d


def _dcm(roll, pitch, yaw) -> np.ndarray:
    """C_fa = C_2(roll) C_1(pitch) C_3(yaw) (kite_exudyn/frames.py convention), vectorised."""
    return dcm_from_euler(roll, pitch, yaw)


def write_trajectory(path, traj: dict) -> Path:
    """write_trajectory(path, dict) -> Path: validate and write the trajectory JSON (atomic rename).

    A trajectory written and read back is the same record (the JSON holds every float exactly):

    >>> import tempfile
    >>> held = dict(_HELD_CYCLE)          # a hand-made three-node file (below)
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     path = write_trajectory(Path(folder) / "trajectory.json", held)
    ...     back = read_trajectory(path)
    >>> back.to_dict() == trajectory_from_dict(held).to_dict()
    True
    >>> write_trajectory("never_written.json", {**held, "t_s": [0.0, 20.0, 20.0]})
    Traceback (most recent call last):
    ...
    kite_exudyn.trajectory.TrajectoryError: never_written.json: field 't_s' must be strictly increasing
    """
    if isinstance(traj, Trajectory):
        traj = traj.to_dict()
    _validate(traj, str(path))                  # every array and number finite: the JSON is exact
    return write_json_atomic(path, traj, indent=1)


def _validate(d: dict, where: str) -> Trajectory:
    if not isinstance(d, dict):
        raise TrajectoryError(f"{where}: expected a JSON object")
    arrays = {}
    for k in _ARRAYS:
        if k == "theta_rad" and k not in d and (d.get("pitch_rad") is not None or d.get("C_fa") is not None):
            continue                             # derived from pitch_rad or C_fa below
        if k not in d:
            raise TrajectoryError(f"{where}: field '{k}' is missing" +
                                  (" (or give pitch_rad or C_fa)" if k == "theta_rad" else ""))
        try:
            a = np.asarray(d[k], dtype=float)
        except (TypeError, ValueError):
            raise TrajectoryError(f"{where}: field '{k}' must be a list of numbers") from None
        if a.ndim != 1 or a.size < 2:
            raise TrajectoryError(f"{where}: field '{k}' must be a list of at least 2 numbers")
        if not np.all(np.isfinite(a)):
            raise TrajectoryError(f"{where}: field '{k}' holds a non-finite value")
        arrays[k] = a
    n = arrays["t_s"].size
    for k, a in arrays.items():
        if a.size != n:
            raise TrajectoryError(f"{where}: field '{k}' has {a.size} values, expected {n} (like t_s)")
    if np.any(np.diff(arrays["t_s"]) <= 0):
        raise TrajectoryError(f"{where}: field 't_s' must be strictly increasing")
    if np.any(arrays["tension_N"] < 0):
        raise TrajectoryError(f"{where}: field 'tension_N' must be >= 0 (a tether only pulls)")
    sc = {}
    for k in _SCALARS:
        if k not in d:
            raise TrajectoryError(f"{where}: field '{k}' is missing")
        v = d[k]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
            raise TrajectoryError(f"{where}: field '{k}' must be a finite number")
        sc[k] = float(v)
    for k in ("method", "status"):
        if not isinstance(d.get(k), str):
            raise TrajectoryError(f"{where}: field '{k}' must be a string")
    if not isinstance(d.get("point_mass_model"), dict):
        raise TrajectoryError(f"{where}: field 'point_mass_model' must be an object")
    opt = {}
    for k in _OPTIONAL_ARRAYS:
        if k in d and d[k] is not None:
            try:
                a = np.asarray(d[k], dtype=float)
            except (TypeError, ValueError):
                raise TrajectoryError(f"{where}: field '{k}' must be a list of numbers") from None
            if a.shape != (n,) or not np.all(np.isfinite(a)):
                raise TrajectoryError(f"{where}: field '{k}' must be {n} finite numbers (like t_s)")
            opt[k] = a
    if d.get("C_fa") is not None:
        try:
            C = np.asarray(d["C_fa"], dtype=float)
        except (TypeError, ValueError):
            raise TrajectoryError(f"{where}: field 'C_fa' must be [N+1][3][3] numbers") from None
        if C.shape != (n, 3, 3) or not np.all(np.isfinite(C)):
            raise TrajectoryError(f"{where}: field 'C_fa' must be {n} 3x3 matrices (like t_s)")
        if np.max(np.abs(C @ np.transpose(C, (0, 2, 1)) - np.eye(3))) > 1e-6:
            raise TrajectoryError(f"{where}: field 'C_fa' must hold rotation matrices (C C^T = 1 to 1e-6)")
        opt["C_fa"] = C
    pattern = d.get("pattern", "planar")
    if pattern not in ("planar", "crosswind"):
        raise TrajectoryError(f"{where}: field 'pattern' must be 'planar' or 'crosswind', got {pattern!r}")
    _attitude(arrays, opt, where)
    periodic = d.get("periodic", False)
    if not isinstance(periodic, bool):
        raise TrajectoryError(f"{where}: field 'periodic' must be true or false, got {periodic!r}")
    opt["periodic"] = periodic
    return Trajectory(**arrays, energy_J=sc["energy_J"], average_power_W=sc["average_power_W"],
                      method=d["method"], iterations=int(sc["iterations"]), wall_s=sc["wall_s"],
                      max_constraint_violation=sc["max_constraint_violation"], status=d["status"],
                      point_mass_model=dict(d["point_mass_model"]), pattern=pattern, **opt)


def _attitude(arrays: dict, opt: dict, where: str) -> None:
    """Complete and cross-check the attitude fields in place: theta_rad, roll/pitch/yaw_rad and C_fa.

    The simulator flies roll_rad, pitch_rad, yaw_rad (linear between nodes); theta_rad (the paper's control name) is
    the same pitch, C_fa the same attitude as a DCM. Missing ones are derived: pitch from theta_rad, or all three
    angles from C_fa when the file gives none of them (roll and yaw default to 0 otherwise); theta_rad from pitch;
    C_fa from the angles. Given ones must agree to :data:`ATTITUDE_TOLERANCE` (angles compared modulo 2 pi, DCMs
    entrywise), else :class:`TrajectoryError` names both fields and the first node where they differ."""
    t = arrays["t_s"]
    if "C_fa" in opt and not any(k in opt for k in ("roll_rad", "pitch_rad", "yaw_rad")):
        roll, pitch, yaw = euler_from_dcm(opt["C_fa"])
        opt.update(roll_rad=roll, pitch_rad=pitch, yaw_rad=np.unwrap(yaw))
    if "theta_rad" not in arrays:
        arrays["theta_rad"] = np.asarray(opt["pitch_rad"], float).copy()
    theta = arrays["theta_rad"]
    pitch = opt.setdefault("pitch_rad", theta.copy())
    gap = np.abs(np.mod(theta - pitch + math.pi, 2 * math.pi) - math.pi)
    if np.any(gap > ATTITUDE_TOLERANCE):
        k = int(np.flatnonzero(gap > ATTITUDE_TOLERANCE)[0])
        raise TrajectoryError(f"{where}: fields 'theta_rad' and 'pitch_rad' disagree from node {k} (t_s = {t[k]:g} s): "
                              f"theta_rad = {float(theta[k])!r}, pitch_rad = {float(pitch[k])!r} (the same pitch; give one and the "
                              "reader derives the other)")
    if "C_fa" in opt:
        zero = np.zeros_like(t)
        roll, yaw = opt.get("roll_rad", zero), opt.get("yaw_rad", zero)
        diff = np.max(np.abs(opt["C_fa"] - _dcm(roll, pitch, yaw)), axis=(1, 2))
        if np.any(diff > ATTITUDE_TOLERANCE):
            k = int(np.flatnonzero(diff > ATTITUDE_TOLERANCE)[0])
            names = "/".join(n for n in ("roll_rad", "pitch_rad", "yaw_rad") if n in opt) or "theta_rad"
            raise TrajectoryError(f"{where}: fields 'C_fa' and '{names}' disagree from node {k} (t_s = {t[k]:g} s): "
                                  f"C_fa differs from C_2(roll) C_1(pitch) C_3(yaw) by {diff[k]:.3g} (the same "
                                  "attitude; give one and the reader derives the other)")


def trajectory_from_dict(d: dict, where: str = "trajectory") -> Trajectory:
    """The :class:`Trajectory` of a trajectory-file dict (validated; :class:`TrajectoryError` names the field).

    >>> held = dict(_HELD_CYCLE)          # a hand-made three-node file (below)
    >>> tr = trajectory_from_dict(held)
    >>> tr.tension_N.tolist(), tr.periodic          # a file without ``periodic`` is the paper's problem
    ([61.0, 120.0, 61.0], False)
    >>> trajectory_from_dict({**held, "y_m": [-800.0] * 2}, "plan.json")
    Traceback (most recent call last):
    ...
    kite_exudyn.trajectory.TrajectoryError: plan.json: field 'y_m' has 2 values, expected 3 (like t_s)
    """
    return _validate(d, where)


def read_trajectory(path) -> Trajectory:
    """read_trajectory(path) -> Trajectory; raises TrajectoryError naming the bad field.

    Reads and validates the JSON a planner wrote (:func:`write_trajectory`) or a hand-edited one; a bad file is
    refused with its path and the field:

    >>> import json, tempfile
    >>> held = dict(_HELD_CYCLE)          # a hand-made three-node file (below)
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     good, bad = Path(folder) / "good.json", Path(folder) / "bad.json"
    ...     _ = good.write_text(json.dumps(held))
    ...     _ = bad.write_text(json.dumps({**held, "status": 1}))
    ...     first = read_trajectory(good)
    ...     try:
    ...         read_trajectory(bad)
    ...     except TrajectoryError as e:
    ...         error = str(e)
    >>> first.status, error.endswith("bad.json: field 'status' must be a string")
    ('optimal', True)
    """
    return _validate(read_document(path, json.loads, "JSON", TrajectoryError), str(Path(path)))


def planned_path(traj, t_s, periodic: bool = True) -> np.ndarray:
    """planned_path(traj, t_s) -> r[n, 3] (m, F_a): the plan's position at times t_s (s).

    Cubic Hermite between the nodes from the node positions and velocities (x, y, z and their rates: the plan's
    own states), so the path is C1 and exact at the nodes; ``periodic`` maps t into the cycle (multi-cycle
    flights repeat the plan).
    """
    t_n = np.asarray(traj.t_s, dtype=float)
    t = np.asarray(t_s, dtype=float)
    if periodic:
        t = t_n[0] + np.mod(t - t_n[0], t_n[-1] - t_n[0])
        t = np.where(np.isclose(t, t_n[0]) & (np.asarray(t_s) > t_n[0]), t_n[-1], t)   # a cycle end is its end
    pos = np.column_stack([traj.x_m, traj.y_m, traj.z_m])
    vel = np.column_stack([traj.xdot_m_s, traj.ydot_m_s, traj.zdot_m_s])
    return CubicHermiteSpline(t_n, pos, vel, axis=0)(np.clip(t, t_n[0], t_n[-1]))
