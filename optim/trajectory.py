"""The trajectory file (JSON) written by ``kite-exudyn optimize`` and read by ``simulate --trajectory``.

Entry points: :func:`write_trajectory` (path, dict), :func:`read_trajectory` (path) ->
:class:`Trajectory` (validated; a bad file raises :class:`TrajectoryError` naming the field),
:meth:`Trajectory.theta_at`, :meth:`Trajectory.tension_at` (piecewise-linear nodal controls,
rad and N; ``periodic=True`` repeats the cycle for multi-cycle flights).

Fields: ``t_s``, ``theta_rad``, ``tension_N`` (N+1 nodal controls), ``y_m``, ``z_m``, ``ydot_m_s``,
``zdot_m_s`` (states at the nodes), ``energy_J``, ``average_power_W``, ``method``, ``iterations``,
``wall_s``, ``max_constraint_violation``, ``status``, ``point_mass_model`` (parameters and bounds).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["Trajectory", "TrajectoryError", "read_trajectory", "write_trajectory"]

_ARRAYS = ("t_s", "theta_rad", "tension_N", "y_m", "z_m", "ydot_m_s", "zdot_m_s")
_SCALARS = ("energy_J", "average_power_W", "iterations", "wall_s", "max_constraint_violation")


class TrajectoryError(ValueError):
    """A trajectory file is missing a field or holds a bad value (message names the field)."""


@dataclass(frozen=True)
class Trajectory:
    """A planned pumping cycle: nodal times (s), controls (rad, N), node states (m, m/s), figures."""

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
        for k in _ARRAYS:
            d[k] = np.asarray(d[k]).tolist()
        return d


def write_trajectory(path, traj: dict) -> Path:
    """write_trajectory(path, dict) -> Path: validate and write the trajectory JSON (atomic rename)."""
    if isinstance(traj, Trajectory):
        traj = traj.to_dict()
    _validate(traj, str(path))
    path = Path(path)
    tmp = path.with_suffix(path.suffix + ".tmp")

    def default(o):
        if isinstance(o, np.generic):
            return o.item()
        if isinstance(o, np.ndarray):
            return o.tolist()
        raise TypeError(type(o).__name__)

    tmp.write_text(json.dumps(traj, indent=1, default=default, allow_nan=False) + "\n")
    tmp.replace(path)
    return path


def _validate(d: dict, where: str) -> Trajectory:
    if not isinstance(d, dict):
        raise TrajectoryError(f"{where}: expected a JSON object")
    arrays = {}
    for k in _ARRAYS:
        if k not in d:
            raise TrajectoryError(f"{where}: field '{k}' is missing")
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
    return Trajectory(**arrays, energy_J=sc["energy_J"], average_power_W=sc["average_power_W"],
                      method=d["method"], iterations=int(sc["iterations"]), wall_s=sc["wall_s"],
                      max_constraint_violation=sc["max_constraint_violation"], status=d["status"],
                      point_mass_model=dict(d["point_mass_model"]))


def read_trajectory(path) -> Trajectory:
    """read_trajectory(path) -> Trajectory; raises TrajectoryError naming the bad field."""
    p = Path(path)
    try:
        d = json.loads(p.read_text())
    except OSError as exc:
        raise TrajectoryError(f"{p}: cannot be read ({exc.strerror or exc})") from None
    except json.JSONDecodeError as exc:
        raise TrajectoryError(f"{p}: not valid JSON ({exc})") from None
    return _validate(d, str(p))
