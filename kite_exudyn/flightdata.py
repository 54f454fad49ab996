"""Measured flight data: the Ampyx AP2 pumping cycle (``data/ap2/``) as a typed record.

Entry points: :func:`read_flight_data` (path or ``None`` for the built-in AP2 cycle) -> :class:`FlightData`,
:func:`builtin_flight_data_path`, :data:`FIELDS` (the file's structure, which the reader checks),
:func:`flight_phases` (traction / retraction / transition per sample), :func:`ground_signal_lag_s` (how late the
winch's signals are against the aircraft's), :func:`write_flight_data` (the same layout, for synthetic flights).

The file is MATLAB 5 (struct ``validationData``, see ``data/ap2/NOTICE.md``), laid out for one-step-ahead
validation: an initial state at ``times[0]``, control samples ``k`` at ``times[k]`` and response samples ``k``
one step later, at ``times[k + 1]`` (the response's first position is the initial one advanced by one step of
the measured velocity). :class:`FlightData` keeps the file's names in its docstring and gives each quantity its
unit in its name; vectors are time-major ``(n, 3)``, attitudes ``(n, 3, 3)``.

The frames and sign conventions (``docs/AP2_DATA.md``, each checked in ``tests/test_flightdata.py``): an earth
frame with z down (height = -z); ``dcm_body_to_earth`` (the file's ``R``) maps body components to earth ones,
``v = R v_body``, and is R_z(yaw) R_y(pitch) R_x(roll) of ``roll_pitch_yaw_rad``; the body frame is x forward,
y right, z down; ``wind_m_s`` is the velocity of the air (where it blows to); a positive tether speed reels
out; ``mechanical_power_W`` is tension x tether speed. The tether's ground signals (tension, speed) lag the
aircraft's by about 4 s (docs/AP2_DATA.md, "Timing").

A file that cannot be read, is not this structure, or lacks a field raises :class:`FlightDataError` with one
line naming the file and the field (exit status 2 at the command line).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
import scipy.io

from .errors import FlightDataError

__all__ = ["FlightData", "FlightDataError", "read_flight_data", "builtin_flight_data_path", "FIELDS",
           "flight_phases", "PHASES", "ground_signal_lag_s", "write_flight_data"]

#: the built-in data set, relative to the data folder (``data/`` in a checkout, ``kite_exudyn._data`` installed)
BUILTIN = ("ap2", "validationDataFC114_1_v2_pc.mat")

#: attribute -> (path in the file, layout). Layouts: ``"n"`` a 1 x n row, ``"3n"`` 3 x n, ``"33n"`` 3 x 3 x n,
#: ``"3"`` a 3-vector, ``"33"`` a 3 x 3 matrix, ``"n+1"`` the time base (one more sample than the response).
FIELDS: dict[str, tuple[str, str]] = {
    "unix_time_s": ("validationData.times", "n+1"),
    "sample_index": ("validationData.indizes", "n+1"),
    "initial_position_m": ("validationData.initialState.p", "3"),
    "initial_velocity_m_s": ("validationData.initialState.v", "3"),
    "initial_dcm_body_to_earth": ("validationData.initialState.R", "33"),
    "initial_body_rate_rad_s": ("validationData.initialState.w", "3"),
    "control_time_s": ("validationData.controls.times", "n"),
    "aileron_rad": ("validationData.controls.aileron", "n"),
    "elevator_rad": ("validationData.controls.elevator", "n"),
    "rudder_rad": ("validationData.controls.rudder", "n"),
    "wind_m_s": ("validationData.controls.wind", "3n"),
    "position_m": ("validationData.response.p", "3n"),
    "velocity_m_s": ("validationData.response.v", "3n"),
    "dcm_body_to_earth": ("validationData.response.R", "33n"),
    "body_rate_rad_s": ("validationData.response.w", "3n"),
    "velocity_body_m_s": ("validationData.response.velocityBody", "3n"),
    "roll_pitch_yaw_rad": ("validationData.response.rollPitchYaw", "3n"),
    "tether_tension_N": ("validationData.response.tetherTension", "n"),
    "tether_speed_m_s": ("validationData.response.tetherSpeed", "n"),
    "angle_of_attack_rad": ("validationData.response.angleOfAttack", "n"),
    "sideslip_rad": ("validationData.response.sideSlip", "n"),
    "mechanical_power_W": ("validationData.response.mechanicalWork", "n"),
    "average_power_W": ("validationData.response.averagePower", "n"),
    "airspeed_m_s": ("validationData.response.airspeed", "n"),
}


@dataclass(frozen=True)
class FlightData:
    """One measured flight, n control/response samples (the file's names in brackets).

    Times: ``unix_time_s`` [times] (n + 1: the initial state's and then one per response sample),
    ``sample_index`` [indizes] (the logger's), ``control_time_s`` [controls.times] (s from the cycle start, the
    instant each control sample applies), ``time_s`` (s from the cycle start of each response sample:
    ``unix_time_s[1:] - unix_time_s[0]``).
    Controls (n): ``aileron_rad``, ``elevator_rad``, ``rudder_rad``, ``wind_m_s`` (n, 3) [wind].
    Initial state: ``initial_position_m`` [p], ``initial_velocity_m_s`` [v], ``initial_dcm_body_to_earth`` [R],
    ``initial_body_rate_rad_s`` [w].
    Response (n): ``position_m`` [p], ``velocity_m_s`` [v] (earth frame), ``dcm_body_to_earth`` [R] (n, 3, 3),
    ``body_rate_rad_s`` [w] (body frame), ``velocity_body_m_s`` [velocityBody] (= R^T v, the ground velocity in
    the body frame), ``roll_pitch_yaw_rad`` [rollPitchYaw], ``tether_tension_N``, ``tether_speed_m_s``,
    ``angle_of_attack_rad``, ``sideslip_rad`` [sideSlip], ``mechanical_power_W`` [mechanicalWork: tension x
    tether speed, an instantaneous power despite its name], ``average_power_W`` [averagePower], ``airspeed_m_s``.
    """

    source: str
    unix_time_s: np.ndarray
    sample_index: np.ndarray
    initial_position_m: np.ndarray
    initial_velocity_m_s: np.ndarray
    initial_dcm_body_to_earth: np.ndarray
    initial_body_rate_rad_s: np.ndarray
    control_time_s: np.ndarray
    aileron_rad: np.ndarray
    elevator_rad: np.ndarray
    rudder_rad: np.ndarray
    wind_m_s: np.ndarray
    position_m: np.ndarray
    velocity_m_s: np.ndarray
    dcm_body_to_earth: np.ndarray
    body_rate_rad_s: np.ndarray
    velocity_body_m_s: np.ndarray
    roll_pitch_yaw_rad: np.ndarray
    tether_tension_N: np.ndarray
    tether_speed_m_s: np.ndarray
    angle_of_attack_rad: np.ndarray
    sideslip_rad: np.ndarray
    mechanical_power_W: np.ndarray
    average_power_W: np.ndarray
    airspeed_m_s: np.ndarray

    @property
    def samples(self) -> int:
        """n, the number of control (and response) samples."""
        return len(self.control_time_s)

    @property
    def time_s(self) -> np.ndarray:
        """Time of each response sample from the cycle start (s): one step after its control sample."""
        return self.unix_time_s[1:] - self.unix_time_s[0]

    @property
    def duration_s(self) -> float:
        return float(self.unix_time_s[-1] - self.unix_time_s[0])

    @property
    def sample_step_s(self) -> float:
        """Mean sample spacing (s); the spacing itself jitters by +-0.13 ms about it."""
        return self.duration_s / self.samples

    @property
    def tether_distance_m(self) -> np.ndarray:
        """|p|, the aircraft's distance from the earth frame's origin (the ground station), m."""
        return np.linalg.norm(self.position_m, axis=1)

    @property
    def radial_speed_m_s(self) -> np.ndarray:
        """p . v / |p|, the rate of the distance from the ground station (m/s, positive away from it)."""
        return np.einsum("ni,ni->n", self.position_m, self.velocity_m_s) / self.tether_distance_m


def ground_signal_lag_s(data: FlightData, max_lag_s: float = 8.0) -> tuple[float, float]:
    """ground_signal_lag_s(data) -> (lag_s, rms_m_s): how late the ground station's signals are.

    The tether speed measured at the winch against the aircraft's radial speed p . v / |p| (equal for a taut
    tether of constant stretch and sag): the shift, in whole samples from 0 to ``max_lag_s``, that minimises the
    rms of ``tether_speed(t + lag) - radial_speed(t)``, and that rms. On the AP2 cycle: 4.36 s (docs/AP2_DATA.md).
    """
    r, s = data.radial_speed_m_s, data.tether_speed_m_s
    best = (np.inf, 0)
    for k in range(0, min(int(round(max_lag_s / data.sample_step_s)), data.samples // 2) + 1):
        e = float(np.sqrt(np.mean((s[k:] - r[:data.samples - k]) ** 2)))
        best = min(best, (e, k))
    return best[1] * data.sample_step_s, best[0]


def builtin_flight_data_path() -> Path:
    """Path of the built-in AP2 cycle ``data/ap2/validationDataFC114_1_v2_pc.mat`` (checkout or installed wheel)."""
    source_tree = Path(__file__).resolve().parents[1] / "data" / Path(*BUILTIN)
    if source_tree.is_file():          # a checkout or an editable install
        return source_tree
    from importlib import resources    # installed from a wheel: data/ ships as kite_exudyn._data
    return Path(str(resources.files("kite_exudyn._data").joinpath(*BUILTIN)))


def _load_mat(p: Path) -> dict:
    """The MATLAB file's variables; any reading failure as one FlightDataError line."""
    if not p.is_file():
        raise FlightDataError(f"flight data {str(p)!r}: no such file")
    try:
        return scipy.io.loadmat(str(p))
    except Exception as exc:   # scipy raises ValueError, TypeError, MatReadError ... on a non-MATLAB file
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise FlightDataError(f"flight data {str(p)!r}: not a MATLAB 5 file ({reason})") from None


def _get(mat: dict, path: str, where: str):
    """The element at ``a.b.c`` of a loadmat result (structs are 1 x 1 object arrays with named fields)."""
    head, *rest = path.split(".")
    if head not in mat:
        raise FlightDataError(f"{where}: missing variable {head!r} (expected the struct of data/ap2/NOTICE.md)")
    node, done = mat[head], head
    for name in rest:
        names = getattr(getattr(node, "dtype", None), "names", None)
        if not names or node.size != 1:
            raise FlightDataError(f"{where}: {done} is not a struct (expected a struct with field {name!r})")
        if name not in names:
            raise FlightDataError(f"{where}: missing field {done}.{name}")
        node, done = node.reshape(-1)[0][name], f"{done}.{name}"
    return node


def _shaped(value, layout: str, n: int | None, where: str) -> np.ndarray:
    """The array in the time-major layout, or a FlightDataError naming the expected shape."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        got = getattr(value, "dtype", type(value).__name__)
        raise FlightDataError(f"{where}: expected numbers, got {got}") from None
    want = {"n": (1, n), "n+1": None, "3n": (3, n), "33n": (3, 3, n), "3": (3, 1), "33": (3, 3)}[layout]
    if layout == "n+1":
        ok = a.ndim == 2 and 1 in a.shape and (n is None or a.size == n + 1)
        text = f"a vector of n + 1 = {n + 1} samples" if n is not None else "a vector"
    else:
        ok = a.shape == want or (layout == "n" and a.ndim == 2 and a.shape == (n, 1)) or \
            (layout == "3" and a.shape == (1, 3))
        text = "x".join(str(k) for k in want)
    if not ok:
        raise FlightDataError(f"{where}: expected shape {text}, got {'x'.join(map(str, a.shape)) or 'a scalar'}")
    if not np.all(np.isfinite(a)):
        k = int(np.flatnonzero(~np.isfinite(a.reshape(-1)))[0])
        raise FlightDataError(f"{where}: expected finite numbers, got {float(a.reshape(-1)[k])!r} at element {k}")
    if layout in ("n", "n+1", "3"):
        return a.reshape(-1)
    if layout == "3n":
        return np.ascontiguousarray(a.T)
    if layout == "33n":
        return np.ascontiguousarray(np.moveaxis(a, 2, 0))
    return a


def read_flight_data(path: str | Path | None = None) -> FlightData:
    """read_flight_data(path=None) -> FlightData

    Read a flight-data file of the AP2 validation layout (``data/ap2/NOTICE.md``); ``None`` reads the built-in
    cycle. Every field of :data:`FIELDS` must be present with its shape (n from ``controls.times``), finite, and
    the time base strictly increasing; anything else raises :class:`FlightDataError` (one line: file, field,
    expected, given).
    """
    p = builtin_flight_data_path() if path is None else Path(path)
    mat = _load_mat(p)
    name = f"flight data {str(p)!r}"
    n_path = FIELDS["control_time_s"][0]
    times = _get(mat, n_path, name)
    shape = np.shape(times)
    if len(shape) != 2 or shape[0] != 1 or shape[1] < 2:
        raise FlightDataError(f"{name}: {n_path}: expected a 1 x n row of n >= 2 times, got shape "
                              f"{'x'.join(map(str, shape)) or 'a scalar'}")
    n = shape[1]
    values = {}
    for attr, (fpath, layout) in FIELDS.items():
        values[attr] = _shaped(_get(mat, fpath, name), layout, n, f"{name}: {fpath}")
    values["sample_index"] = values["sample_index"].astype(np.int64)
    for attr in ("unix_time_s", "control_time_s"):
        if not np.all(np.diff(values[attr]) > 0):
            k = int(np.flatnonzero(np.diff(values[attr]) <= 0)[0])
            raise FlightDataError(f"{name}: {FIELDS[attr][0]}: expected strictly increasing times, got "
                                  f"{float(values[attr][k + 1])!r} after {float(values[attr][k])!r} (sample {k + 1})")
    return FlightData(source=str(p), **values)


#: the phases of a pumping cycle, as :func:`flight_phases` labels them
PHASES = ("traction", "retraction", "transition")


def flight_phases(data: FlightData, *, tension_split_N: float | None = None, speed_split_m_s: float = 1.0,
                  min_duration_s: float = 1.0) -> np.ndarray:
    """flight_phases(data) -> one label of :data:`PHASES` per response sample.

    Traction: reeling out (tether speed > ``speed_split_m_s``) under a tension above ``tension_split_N``;
    retraction: reeling in (speed < -``speed_split_m_s``) below it; transition: everything else (the turns from
    one to the other), and any traction or retraction stretch shorter than ``min_duration_s`` (the chatter of
    the signals about the thresholds). ``tension_split_N`` defaults to the mean measured tension. Both signals
    are the ground station's, so the phases are on its clock (docs/AP2_DATA.md, "Timing").
    """
    split = float(np.mean(data.tether_tension_N)) if tension_split_N is None else float(tension_split_N)
    s, T = data.tether_speed_m_s, data.tether_tension_N
    code = np.full(data.samples, 2)
    code[(s > speed_split_m_s) & (T > split)] = 0
    code[(s < -speed_split_m_s) & (T < split)] = 1
    starts = np.flatnonzero(np.r_[True, code[1:] != code[:-1]])
    ends = np.r_[starts[1:], data.samples]
    t = np.r_[data.time_s, data.time_s[-1] + data.sample_step_s]
    for a, b in zip(starts, ends):
        if code[a] != 2 and t[b] - t[a] < min_duration_s:
            code[a:b] = 2
    return np.asarray(PHASES)[code]


def write_flight_data(path: str | Path, data: FlightData) -> Path:
    """Write ``data`` as a MATLAB 5 file in the layout :func:`read_flight_data` reads (struct ``validationData``,
    fields as in :data:`FIELDS`, 3 x n and 3 x 3 x n as the AP2 file stores them). For synthetic flights and
    tests; the result reads back to the same arrays."""
    tree: dict = {}
    for attr, (fpath, layout) in FIELDS.items():
        a = np.asarray(getattr(data, attr))
        if layout in ("n", "n+1"):
            a = a.reshape(1, -1) if attr != "sample_index" else a.reshape(-1, 1).astype(np.int32)
        elif layout == "3n":
            a = a.T
        elif layout == "33n":
            a = np.moveaxis(a, 0, 2)
        elif layout == "3":
            a = a.reshape(3, 1)
        node = tree
        parts = fpath.split(".")[1:]
        for name in parts[:-1]:
            node = node.setdefault(name, {})
        node[parts[-1]] = np.ascontiguousarray(a)
    p = Path(path)
    scipy.io.savemat(str(p), {"validationData": tree}, oned_as="row")
    return p
