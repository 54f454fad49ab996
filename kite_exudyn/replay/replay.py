"""Replay of a measured flight on the rigid derivative aircraft: windowed restarts, errors per phase, power.

Entry points: :func:`replay` (model, flight data, window) -> :class:`ReplayResult`; :func:`replay_run` (the
``replay`` command's job: the windows into a run folder); :func:`drive_from_data`
(the measured deflections, wind and winch speed as a :class:`~kite_exudyn.replay.rigid_aircraft.ReplayDrive` on the
aircraft's clock); :func:`synthetic_flight` (our own model's flight in the data's layout, for checks);
:data:`QUANTITIES`.

Each window starts from the measured state (position, velocity, attitude, body rates, and the tether's
stretch from the measured tension) at a response sample and flies ``window_s`` seconds driven by the measured
deflections, the data's wind and the measured winch speed (a speed-controlled winch), all held sample to
sample. The ground station's signals (tension, winch speed) are late against the aircraft's by ``ground_lag_s``
(docs/AP2_DATA.md, "Timing"; estimated by :func:`kite_exudyn.flightdata.ground_signal_lag_s` unless given):
the replay reads them that much later, so it covers the aircraft's clock up to the end minus the lag.

Errors at every sample after a window's start: position and velocity (norm of the difference), attitude (the
angle of C_meas^T C_sim; also its rotation vector's roll, pitch and yaw components in the measured body axes,
mean and rms, under ``attitude_axes_deg``), airspeed, alpha, beta, tension; rms over all windows, per phase (traction,
retraction, transition of :func:`~kite_exudyn.flightdata.flight_phases`, moved to the aircraft's clock) and
over the cycle. The cycle power: the simulated tension times the measured winch speed, averaged over the
covered samples, against the measured tension times speed over the same samples and the file's 4.93 kW.
"""

from __future__ import annotations

import hashlib
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from ..flightdata import PHASES, FlightData, flight_phases, ground_signal_lag_s
from ..params import Model
from ..output.rerun import APPLICATION_ID
from .rigid_aircraft import ReplayDrive, RigidAircraftSystem, RigidState
from ..runs import RunDir, new_run, provenance

__all__ = ["replay", "replay_run", "replay_figure", "record_replay", "ReplayResult", "drive_from_data",
           "synthetic_flight", "QUANTITIES", "ERROR_KEYS", "DEPARTURE"]

#: the compared quantities and their units, in the order of the error table
QUANTITIES = (("position", "m"), ("velocity", "m/s"), ("attitude", "deg"), ("airspeed", "m/s"),
              ("alpha", "deg"), ("beta", "deg"), ("tension", "N"))
#: the error table's key of each quantity: ``position_rms_m`` ...
ERROR_KEYS = {q: f"{q}_rms_{u.replace('/', '_')}" for q, u in QUANTITIES}
#: a whole-cycle replay has departed when its attitude error exceeds this (deg) or its position error (m)
DEPARTURE = {"attitude_deg": 45.0, "position_m": 50.0}


def drive_from_data(data: FlightData, ground_lag_s: float, gravity_m_s2: float) -> tuple[ReplayDrive, int]:
    """The drive on the aircraft's clock and the lag in samples: control sample j (held from
    ``control_time_s[j]``) carries the measured deflections and wind of j and the winch speed measured at
    response sample j - 1 + lag (the ground's clock), clipped to the record."""
    k = int(round(ground_lag_s / data.sample_step_s))
    n = data.samples
    idx = np.clip(np.arange(n) - 1 + k, 0, n - 1)
    drive = ReplayDrive(data.control_time_s, np.c_[data.aileron_rad, data.elevator_rad, data.rudder_rad],
                        data.wind_m_s, data.tether_speed_m_s[idx], np.array([0.0, 0.0, gravity_m_s2]))
    return drive, k


def _attitude_error_deg(C_meas, C_sim) -> float:
    """The rotation angle of C_meas^T C_sim (deg), as atan2(sin, cos): exact to rounding also near zero, where
    acos((tr - 1) / 2) loses half the digits (1e-16 in the cosine is 1e-8 rad)."""
    M = C_meas.T @ C_sim
    s = 0.5 * math.sqrt((M[2, 1] - M[1, 2]) ** 2 + (M[0, 2] - M[2, 0]) ** 2 + (M[1, 0] - M[0, 1]) ** 2)
    return math.degrees(math.atan2(s, (M[0, 0] + M[1, 1] + M[2, 2] - 1.0) / 2.0))


@dataclass
class ReplayResult:
    """What :func:`replay` measured. ``errors[phase][quantity]`` rms (units of :data:`QUANTITIES`; phases of
    :data:`~kite_exudyn.flightdata.PHASES` and ``"cycle"``); per-sample arrays on the covered response samples
    (``index``, ``time_s``, the simulated ``position_m``, ``velocity_m_s``, ``dcm_body_to_earth``,
    ``tension_N``, ``airspeed_m_s``, ``alpha_rad``, ``beta_rad``, and the per-quantity ``error``)."""

    window_s: float
    ground_lag_s: float
    windows: int
    failed_windows: int
    errors: dict
    samples: dict
    power: dict
    departure: dict | None = None
    solver_errors: list = field(default_factory=list)

    def summary(self) -> dict:
        return {"window_s": self.window_s, "ground_lag_s": self.ground_lag_s, "windows": self.windows,
                "failed_windows": self.failed_windows, "errors": self.errors, "power": self.power,
                "departure": self.departure, "covered_samples": int(len(self.samples["index"]))}


def _fly(model: Model, data: FlightData, drive: ReplayDrive, k_lag: int, start: int, steps: int, stop=None):
    """One window from response sample ``start`` for ``steps`` samples: the system's samples and its success."""
    st = RigidState(data.position_m[start], data.velocity_m_s[start], data.dcm_body_to_earth[start],
                    data.body_rate_rad_s[start])
    t0 = float(data.time_s[start])
    sysm = RigidAircraftSystem(model, drive, st, tension_N=float(data.tether_tension_N[start + k_lag]),
                               start_time_s=t0)
    dt = model.simulation.output_step_s
    ok = sysm.solve(t0, t0 + steps * dt, output_step_s=dt, stop=stop)
    return sysm, ok


def _sample_errors(data: FlightData, k_lag: int, i: int, sample) -> dict:
    t, r, A, v, w, aux = sample
    T, V, alpha, beta = aux[0], aux[1], aux[2], aux[3]
    return {"position": float(np.linalg.norm(r - data.position_m[i])),
            "velocity": float(np.linalg.norm(v - data.velocity_m_s[i])),
            "attitude": _attitude_error_deg(data.dcm_body_to_earth[i], A),
            "airspeed": float(V - data.airspeed_m_s[i]),
            "alpha": math.degrees(alpha - data.angle_of_attack_rad[i]),
            "beta": math.degrees(beta - data.sideslip_rad[i]),
            "tension": float(T - data.tether_tension_N[i + k_lag])}


def replay(model: Model, data: FlightData, *, window_s: float = 1.0, ground_lag_s: float | None = None,
           whole_cycle: bool = True, progress=None) -> ReplayResult:
    """replay(model, data, window_s=1.0) -> ReplayResult

    Windowed replays of ``data`` on ``model`` (``wing.model = "rigid"``, ``aerodynamics.model =
    "derivatives"``), restarted from the measured state every ``window_s`` seconds, and (``whole_cycle``) one
    replay from the first sample until it departs (:data:`DEPARTURE`) or the covered span ends.
    ``progress(done, total)`` is called after each window.
    """
    if ground_lag_s is None:
        ground_lag_s, _ = ground_signal_lag_s(data)
    drive, k_lag = drive_from_data(data, ground_lag_s, model.environment.gravity_m_s2)
    dt = model.simulation.output_step_s
    N = max(1, int(round(window_s / dt)))
    last = data.samples - 1 - k_lag                      # the last response sample with a ground signal
    phases_ground = flight_phases(data)
    phase = phases_ground[np.clip(np.arange(data.samples) + k_lag, 0, data.samples - 1)]
    starts = list(range(0, last, N))
    rows, failed, solver_errors = [], 0, []
    for w_i, k0 in enumerate(starts):
        steps = min(N, last - k0)
        sysm, ok = _fly(model, data, drive, k_lag, k0, steps)
        if not ok:
            failed += 1
            solver_errors.append({"start_s": float(data.time_s[k0]), "error": sysm.last_solver_error})
        for j, smp in enumerate(sysm.samples[1:steps + 1], start=1):
            rows.append((k0 + j, smp, _sample_errors(data, k_lag, k0 + j, smp)))
        if progress is not None:
            progress(w_i + 1, len(starts))
    idx = np.array([i for i, _, _ in rows], dtype=int)
    err = {q: np.array([e[q] for _, _, e in rows]) for q, _ in QUANTITIES}
    rms = lambda x: float(np.sqrt(np.mean(np.square(x)))) if len(x) else float("nan")
    errors = {}
    for ph in (*PHASES, "cycle"):
        m = np.ones(len(idx), bool) if ph == "cycle" else phase[idx] == ph
        errors[ph] = {ERROR_KEYS[q]: rms(err[q][m]) for q, _ in QUANTITIES}
        errors[ph]["samples"] = int(m.sum())
    # the attitude error as a rotation vector in the measured body axes (roll, pitch, yaw components, deg)
    C_sim = np.array([s[2] for _, s, _ in rows]).reshape(-1, 3, 3)
    rotvec = np.degrees(Rotation.from_matrix(np.einsum("nji,njk->nik", data.dcm_body_to_earth[idx], C_sim))
                        .as_rotvec()) if len(idx) else np.zeros((0, 3))
    for ph in (*PHASES, "cycle"):
        m = np.ones(len(idx), bool) if ph == "cycle" else phase[idx] == ph
        errors[ph]["attitude_axes_deg"] = {
            "mean_roll_pitch_yaw": rotvec[m].mean(axis=0).tolist() if m.any() else [float("nan")] * 3,
            "rms_roll_pitch_yaw": np.sqrt(np.mean(rotvec[m] ** 2, axis=0)).tolist() if m.any() else [float("nan")] * 3}
    T_sim = np.array([s[5][0] for _, s, _ in rows])
    speed = data.tether_speed_m_s[idx + k_lag]
    T_meas = data.tether_tension_N[idx + k_lag]
    power = {"simulated_tension_x_measured_speed_W": float(np.mean(T_sim * speed)) if len(idx) else float("nan"),
             "measured_same_samples_W": float(np.mean(T_meas * speed)) if len(idx) else float("nan"),
             "measured_cycle_W": float(np.mean(data.mechanical_power_W)),
             "measured_tension_rms_N": rms(T_meas)}
    power["difference_to_cycle"] = power["simulated_tension_x_measured_speed_W"] / power["measured_cycle_W"] - 1.0
    samples = {"index": idx, "time_s": data.time_s[idx], "phase": phase[idx],
               "position_m": np.array([s[1] for _, s, _ in rows]).reshape(-1, 3),
               "velocity_m_s": np.array([s[3] for _, s, _ in rows]).reshape(-1, 3),
               "dcm_body_to_earth": np.array([s[2] for _, s, _ in rows]).reshape(-1, 3, 3),
               "tension_N": T_sim, "airspeed_m_s": np.array([s[5][1] for _, s, _ in rows]),
               "alpha_rad": np.array([s[5][2] for _, s, _ in rows]),
               "beta_rad": np.array([s[5][3] for _, s, _ in rows]), "error": err}
    departure = _whole_cycle(model, data, drive, k_lag, last) if whole_cycle else None
    return ReplayResult(float(window_s), float(ground_lag_s), len(starts), failed, errors, samples, power,
                        departure, solver_errors)


def _whole_cycle(model, data, drive, k_lag, last) -> dict:
    """One replay from the first sample until it departs: the time and the errors at departure."""
    state = {}

    def stop(k, sample):
        e = _sample_errors(data, k_lag, k - 1, sample)
        state["last"] = (k - 1, e)
        return e["attitude"] > DEPARTURE["attitude_deg"] or e["position"] > DEPARTURE["position_m"]

    sysm, ok = _fly(model, data, drive, k_lag, 0, last, stop=stop)
    i, e = state.get("last", (0, _sample_errors(data, k_lag, 0, sysm.samples[0])))
    departed = e["attitude"] > DEPARTURE["attitude_deg"] or e["position"] > DEPARTURE["position_m"]
    return {"departed": bool(departed or not ok), "time_s": float(data.time_s[i]), "errors_at_end": e,
            "criteria": dict(DEPARTURE), "solver_error": sysm.last_solver_error or None}


def synthetic_flight(model: Model, data: FlightData, *, start: int = 0, samples: int = 100) -> FlightData:
    """Our own model's flight in the data's layout: from the measured state at response sample ``start``,
    driven by the data's deflections, wind and (unshifted) winch speed for ``samples`` samples, written as a
    :class:`FlightData` on a uniform time grid (ground signals on the aircraft's clock: no lag)."""
    dt = model.simulation.output_step_s
    n = samples
    t_ctrl = np.arange(n) * dt
    src = np.arange(start + 1, start + 1 + n)               # the control samples the measured flight applied
    drive = ReplayDrive(t_ctrl, np.c_[data.aileron_rad[src], data.elevator_rad[src], data.rudder_rad[src]],
                        data.wind_m_s[src], data.tether_speed_m_s[src],
                        np.array([0.0, 0.0, model.environment.gravity_m_s2]))
    st = RigidState(data.position_m[start], data.velocity_m_s[start], data.dcm_body_to_earth[start],
                    data.body_rate_rad_s[start])
    sysm = RigidAircraftSystem(model, drive, st, tension_N=float(data.tether_tension_N[start]), start_time_s=0.0)
    ok = sysm.solve(0.0, n * dt, output_step_s=dt)
    if not ok or len(sysm.samples) != n + 1:
        raise RuntimeError(f"synthetic flight failed after {len(sysm.samples)} samples: {sysm.last_solver_error}")
    s0, rest = sysm.samples[0], sysm.samples[1:]
    r = np.array([s[1] for s in rest]); A = np.array([s[2] for s in rest]); v = np.array([s[3] for s in rest])
    w = np.array([s[4] for s in rest]); aux = np.array([s[5] for s in rest])
    # stored so that drive_from_data (lag 0: response sample i's speed drives control sample i + 1) gives back the
    # speed this flight was driven with
    speed = np.r_[drive.winch_speed_m_s[1:], drive.winch_speed_m_s[-1]]
    T = aux[:, 0]
    P = T * speed
    rpy = Rotation.from_matrix(A).as_euler("ZYX")[:, ::-1]
    return FlightData(
        source="<synthetic>", unix_time_s=np.arange(n + 1) * dt, sample_index=np.arange(n + 1) * 2,
        initial_position_m=np.array(s0[1]), initial_velocity_m_s=np.array(s0[3]),
        initial_dcm_body_to_earth=np.array(s0[2]), initial_body_rate_rad_s=np.array(s0[4]),
        control_time_s=t_ctrl, aileron_rad=drive.deflections_rad[:, 0].copy(),
        elevator_rad=drive.deflections_rad[:, 1].copy(), rudder_rad=drive.deflections_rad[:, 2].copy(),
        wind_m_s=drive.wind_m_s.copy(), position_m=r, velocity_m_s=v, dcm_body_to_earth=A, body_rate_rad_s=w,
        velocity_body_m_s=np.einsum("nji,nj->ni", A, v), roll_pitch_yaw_rad=rpy, tether_tension_N=T,
        tether_speed_m_s=speed.copy(), angle_of_attack_rad=aux[:, 2], sideslip_rad=aux[:, 3],
        mechanical_power_W=P, average_power_W=np.cumsum(P) / n, airspeed_m_s=aux[:, 1])


def replay_figure(path, data: FlightData, result: ReplayResult) -> Path:
    """One PNG of measured against simulated over the covered samples of ``result``: tension (the measured one
    on the aircraft's clock), airspeed, alpha and beta, and the position and attitude errors; phases shaded."""
    import matplotlib
    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt
    s, idx = result.samples, result.samples["index"]
    k = int(round(result.ground_lag_s / data.sample_step_s))
    t = s["time_s"]
    # the windows' samples joined, broken at each restart (the next window starts from the measurement)
    N = max(1, int(round(result.window_s / data.sample_step_s)))
    window = (idx - 1) // N
    brk = np.r_[False, window[1:] != window[:-1]]

    def broken(y):
        y = np.asarray(y, float).copy()
        y[brk] = np.nan
        return y

    fig, ax = plt.subplots(5, 1, figsize=(10, 11), dpi=100, sharex=True)
    colours = {"traction": "#d8ecd8", "retraction": "#dde6f5", "transition": "#f3e3cf"}
    ph = s["phase"]
    for a in ax:
        start = 0
        for i in range(1, len(ph) + 1):
            if i == len(ph) or ph[i] != ph[start]:
                a.axvspan(t[start], t[i - 1], color=colours.get(str(ph[start]), "white"), lw=0)
                start = i
    ax[0].plot(data.time_s[idx], data.tether_tension_N[idx + k], "k-", lw=1, label="measured (winch, shifted)")
    ax[0].plot(t, broken(s["tension_N"]), "r-", lw=1, label="simulated")
    ax[0].set_ylabel("tension (N)")
    ax[1].plot(data.time_s[idx], data.airspeed_m_s[idx], "k-", lw=1, label="measured")
    ax[1].plot(t, broken(s["airspeed_m_s"]), "r-", lw=1, label="simulated")
    ax[1].set_ylabel("airspeed (m/s)")
    ax[2].plot(data.time_s[idx], np.degrees(data.angle_of_attack_rad[idx]), "k-", lw=1, label="measured")
    ax[2].plot(t, broken(np.degrees(s["alpha_rad"])), "r-", lw=1, label="simulated")
    ax[2].set_ylabel("alpha (deg)")
    ax[3].plot(data.time_s[idx], np.degrees(data.sideslip_rad[idx]), "k-", lw=1, label="measured")
    ax[3].plot(t, broken(np.degrees(s["beta_rad"])), "r-", lw=1, label="simulated")
    ax[3].set_ylabel("beta (deg)")
    ax[4].plot(t, broken(s["error"]["attitude"]), "b-", lw=1, label="attitude error (deg)")
    ax[4].plot(t, broken(s["error"]["position"]), "m-", lw=1, label="position error (m)")
    ax[4].set_ylabel("error")
    ax[4].set_xlabel("time from the cycle start (s, the aircraft's clock)")
    for a in ax:
        a.grid(True, lw=0.3)
        a.legend(loc="upper right", fontsize=7)
    fig.suptitle(f"AP2 replay, restarted from the measurement every {result.window_s:g} s "
                 f"(green traction, blue retraction, orange transition)", fontsize=10)
    fig.tight_layout()
    p = Path(path)
    fig.savefig(p)
    plt.close(fig)
    return p


def record_replay(path, run_id: str, data: FlightData, result: ReplayResult) -> Path:
    """A rerun recording of one window length's replay: both paths and both attitudes, and the compared series.

    ``/world`` is the data's earth frame (z down, declared so the viewer shows it upright); ``/world/measured``
    and ``/world/simulated``: the path (LineStrips3D, static) and the aircraft (Transform3D per sample on the
    ``sim_time`` timeline, translation p and ``mat3x3`` R body to earth, with its body axes as arrows: x forward
    2 m, y right 2.75 m, z down 1 m); the simulated path is broken at each restart. Series under ``/replay``:
    tension, airspeed, alpha, beta (measured and simulated), the position and attitude errors.
    """
    import rerun as rr
    s, idx = result.samples, result.samples["index"]
    k = int(round(result.ground_lag_s / data.sample_step_s))
    t = np.asarray(s["time_s"], float)
    import rerun.blueprint as rrb
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=str(run_id), send_properties=False)
    rec.set_log_time_enabled(False)
    p = Path(path)
    layout = rrb.Blueprint(rrb.Horizontal(
        rrb.Spatial3DView(origin="/world", name="measured (black) and simulated (red)"),
        rrb.Vertical(*(rrb.TimeSeriesView(origin=f"/replay/{name}", name=name) for name in
                       ("tension_N", "airspeed_m_s", "alpha_deg", "beta_deg", "error"))),
        column_shares=[3, 2]), rrb.TimePanel(expanded=False))
    rec.save(str(p), default_blueprint=layout)
    try:
        rec.log("/world", rr.ViewCoordinates.RIGHT_HAND_Z_DOWN, static=True)
        rec.log("/world/winch", rr.Points3D([[0.0, 0.0, 0.0]], radii=2.0, colors=[(80, 80, 80)]), static=True)
        N = max(1, int(round(result.window_s / data.sample_step_s)))
        window = (idx - 1) // N
        strips = [s["position_m"][window == w] for w in np.unique(window)]
        rec.log("/world/simulated/path", rr.LineStrips3D(strips, colors=[(220, 40, 40)], radii=0.3), static=True)
        rec.log("/world/measured/path", rr.LineStrips3D([data.position_m[idx]], colors=[(30, 30, 30)], radii=0.3),
                static=True)
        axes = rr.Arrows3D(vectors=[[2.0, 0, 0], [0, 2.75, 0], [0, 0, 1.0]],
                           colors=[(230, 60, 60), (60, 200, 60), (60, 60, 230)])
        for name, pos, R in (("measured", data.position_m[idx], data.dcm_body_to_earth[idx]),
                             ("simulated", s["position_m"], s["dcm_body_to_earth"])):
            rec.log(f"/world/{name}/aircraft/axes", axes, static=True)
            rec.send_columns(f"/world/{name}/aircraft", indexes=[rr.TimeColumn("sim_time", duration=t)],
                             columns=rr.Transform3D.columns(translation=np.asarray(pos, float),
                                                            mat3x3=np.asarray(R, float).reshape(-1, 9)))
        series = {"tension_N": (data.tether_tension_N[idx + k], s["tension_N"]),
                  "airspeed_m_s": (data.airspeed_m_s[idx], s["airspeed_m_s"]),
                  "alpha_deg": (np.degrees(data.angle_of_attack_rad[idx]), np.degrees(s["alpha_rad"])),
                  "beta_deg": (np.degrees(data.sideslip_rad[idx]), np.degrees(s["beta_rad"]))}
        for name, (meas, sim) in series.items():
            for label, values in (("measured", meas), ("simulated", sim)):
                rec.send_columns(f"/replay/{name}/{label}", indexes=[rr.TimeColumn("sim_time", duration=t)],
                                 columns=rr.Scalars.columns(scalars=np.asarray(values, float)))
        for q, unit in (("position", "m"), ("attitude", "deg")):
            rec.send_columns(f"/replay/error/{q}_{unit}", indexes=[rr.TimeColumn("sim_time", duration=t)],
                             columns=rr.Scalars.columns(scalars=np.asarray(s["error"][q], float)))
        rec.log("/meta/about", rr.TextDocument(
            f"AP2 replay, windows of {result.window_s:g} s restarted from the measurement; winch signals read "
            f"{result.ground_lag_s:.2f} s later. Black: measured, red: simulated. /world is the data's earth "
            f"frame (z down); aircraft axes x forward (red), y right (green), z down (blue)."), static=True)
    finally:
        rec.flush()
        rec.disconnect()
    return p


def replay_run(model: Model, data: FlightData, *, windows_s=(1.0, 3.0), ground_lag_s: float | None = None,
               logs_dir="logs", record: bool = True, progress=None) -> tuple[dict, RunDir]:
    """The ``replay`` command's job: :func:`replay` at each window length into ``logs/<run-id>/``.

    The folder gets ``summary.json`` (per window: the error table per phase, the cycle power; the whole-cycle
    replay's departure; the lag; provenance, the flight data's path and SHA-256), ``model.toml`` and
    ``replay_window_<S>s.png`` (:func:`replay_figure`), ``replay_window_<S>s.rrd`` (:func:`record_replay`,
    unless ``record`` is false) and ``replay_window_<S>s.npz`` (per covered sample: time, phase, the simulated
    and measured states and the errors). Returns (summary, run folder). Interrupted (Ctrl-C), it keeps the
    window lengths it finished and writes the summary with status ``interrupted``.
    """
    run = new_run(logs_dir, kind="replay")
    run.copy_model(model)
    raw = Path(data.source).read_bytes() if Path(data.source).is_file() else b""
    if ground_lag_s is None:
        ground_lag_s, lag_rms = ground_signal_lag_s(data)
    else:
        lag_rms = None
    out = {"status": "completed", "run_dir": str(run.path), "flight_data": data.source,
           "flight_data_sha256": hashlib.sha256(raw).hexdigest() if raw else None,
           "ground_lag_s": float(ground_lag_s), "ground_lag_fit_rms_m_s": lag_rms, "windows": {},
           "provenance": provenance(model)}
    t0 = time.perf_counter()
    try:
        for k, S in enumerate(windows_s):
            res = replay(model, data, window_s=float(S), ground_lag_s=ground_lag_s, whole_cycle=(k == 0),
                         progress=None if progress is None else (lambda i, n, S=S: progress(S, i, n)))
            out["windows"][f"{S:g}"] = {key: v for key, v in res.summary().items() if key != "departure"}
            if res.departure is not None:
                out["whole_cycle"] = res.departure
            s, idx = res.samples, res.samples["index"]
            k_lag = int(round(ground_lag_s / data.sample_step_s))
            np.savez_compressed(run.file(f"replay_window_{S:g}s.npz"), index=idx, time_s=s["time_s"],
                                phase=s["phase"].astype(str), position_m=s["position_m"],
                                velocity_m_s=s["velocity_m_s"], dcm_body_to_earth=s["dcm_body_to_earth"],
                                tension_N=s["tension_N"], airspeed_m_s=s["airspeed_m_s"],
                                alpha_rad=s["alpha_rad"], beta_rad=s["beta_rad"], measured_position_m=data.position_m[idx],
                                measured_dcm_body_to_earth=data.dcm_body_to_earth[idx],
                                measured_tension_N=data.tether_tension_N[idx + k_lag],
                                **{f"error_{q}": s["error"][q] for q, _ in QUANTITIES})
            entry = out["windows"][f"{S:g}"]
            entry["figure"] = str(replay_figure(run.file(f"replay_window_{S:g}s.png"), data, res))
            if record:
                entry["recording"] = str(record_replay(run.file(f"replay_window_{S:g}s.rrd"), f"{run.run_id}-{S:g}s",
                                                       data, res))
            if res.failed_windows:
                out["status"] = "failed"
    except KeyboardInterrupt:           # keep what was replayed: the summary of the finished window lengths
        out["status"] = "interrupted"
    out["wall_s"] = time.perf_counter() - t0
    run.write_summary(out)
    return out, run
