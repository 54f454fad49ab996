"""Why the AP2 replay misses: one part of the model replaced at a time, the 1 s window errors re-measured.

Entry points: :func:`load_case` (the model file and the measured cycle, with the winch lag: what the replay
and the bench scripts start from), :func:`variants` (the list of :class:`Variant`), :func:`diagnose` (each
variant's windowed replay: rms errors per phase and the error's growth with the time since the restart),
:func:`causes_figure`.

Each variant changes one thing against the published model (:mod:`kite_exudyn.derivatives`, the Malz 2019
numbers of ``models/ampyx_ap2.toml``) and is replayed exactly as ``kite-exudyn replay`` replays it. Two kinds:

- *substitutions* put a measured quantity where the model computes one, so the remaining error is what the
  rest of the chain makes: ``measured moment`` (the aerodynamic moment replaced by the measured J dw/dt +
  w x J w, held per sample: what is left is the data's own consistency of w with R and the integration),
  ``measured force`` (the aerodynamic force and the line's drag replaced by m dv/dt - m g minus the measured
  tension along the line: what is left is the line and the winch), and both;
- *alternatives* of one convention or value each, to see how much it moves the errors (not adopted unless a
  mistake): no aerodynamic moment at all (is the model better than none?), the inertia doubled and quadrupled, the wind
  recomputed from the aircraft's own air data (v - R u of the measured airspeed, alpha and beta), the
  deflections 0.1 s earlier / later (servo lag), the tether attached 0.1 m below the centre of mass, the
  winch signals not shifted or shifted by the tension's lag (3.6 s) instead of the winch speed's, the line's
  initial stretch from the smoothed tension, a line stiff enough for the measured tension's 3.8 Hz oscillation.

The measured loads use the exact sample differences, so that, held over a sample, they give back the
measured change of v and w over it: (v[k] - v[k-1]) / dt and (w[k] - w[k-1]) / dt at control sample k (held
from response sample k - 1 to k; the initial state is sample -1).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.ndimage import uniform_filter1d

from ..derivatives import DerivativeLoads, coefficient_table
from ..flightdata import PHASES, FlightData, ground_signal_lag_s, read_flight_data
from ..params import Model, builtin_model_path, load_model
from .replay import drive_from_data, replay
from .rigid_aircraft import ReplayDrive

__all__ = ["load_case", "Variant", "variants", "diagnose", "causes_figure", "measured_loads", "air_data_wind",
           "model_force_residual", "table_text", "persistence_errors", "MEASURED_ERRORS", "FIGURE_VARIANTS"]

#: the frequency of the measured tension's oscillation (Hz; docs/AP2_DATA.md), coherent with the aircraft's radial speed
TENSION_MODE_HZ = 3.8
#: the errors whose growth :func:`diagnose` reports (the issue's three targets)
MEASURED_ERRORS = ("attitude", "airspeed", "tension")
#: the variants :func:`causes_figure` draws by default (the unshifted winch signals, 1000 N of tension error, would
#: flatten the rest; the table has them all)
FIGURE_VARIANTS = ("published model", "measured moment", "measured pitch moment", "measured roll moment",
                   "measured force", "measured force and moment", "no aerodynamic moment", "inertia x 2",
                   "air-data wind", "deflections 0.1 s later", "attachment 0.1 m below",
                   "measured moment + drag residual", "measured moment + lift residual")


def load_case(model_path=None, data_path=None, ground_lag_s: float | None = None):
    """(model, data, lag_s, lag_samples): the AP2 model (default ``models/ampyx_ap2.toml``), its measured cycle
    (default ``data/ap2``) and how late the winch's signals are (estimated unless given)."""
    model = load_model(model_path or builtin_model_path("ampyx_ap2"))
    data = read_flight_data(data_path)
    lag = ground_signal_lag_s(data)[0] if ground_lag_s is None else float(ground_lag_s)
    return model, data, lag, int(round(lag / data.sample_step_s))


def _previous(a: np.ndarray, first: np.ndarray) -> np.ndarray:
    """a shifted one sample later, ``first`` in front (the value at response sample k - 1 for control k)."""
    return np.r_[np.asarray(first, float)[None], a[:-1]]


def measured_loads(model: Model, data: FlightData, k_lag: int) -> tuple[np.ndarray, np.ndarray]:
    """(force N (n, 3) earth, moment N m (n, 3) body) at each control sample k, from the measured motion over the
    sample it is held: the aerodynamic force m (v[k] - v[k-1]) / dt - m g - f_line (f_line = -T e, T the
    measured tension on the aircraft's clock, e the unit vector from the winch at the sample's mid position),
    and the moment J (w[k] - w[k-1]) / dt + w x J w (w the mid value). The tether's own moment is not taken
    out: it is zero with the model's attachment at the centre of mass."""
    n = data.samples
    dt = np.diff(np.r_[data.unix_time_s])                   # response k - 1 -> k spans times[k] -> times[k + 1]
    m, g = model.kiteplane.total_mass_kg, np.array([0.0, 0.0, model.environment.gravity_m_s2])
    v0 = _previous(data.velocity_m_s, data.initial_velocity_m_s)
    w0 = _previous(data.body_rate_rad_s, data.initial_body_rate_rad_s)
    p0 = _previous(data.position_m, data.initial_position_m)
    pm = 0.5 * (p0 + data.position_m)
    e = pm / np.linalg.norm(pm, axis=1)[:, None]
    T = data.tether_tension_N[np.clip(np.arange(n) - 1 + k_lag, 0, n - 1)]
    force = m * (data.velocity_m_s - v0) / dt[:, None] - m * g + T[:, None] * e
    J = model.rigid_aircraft.inertia_matrix_kg_m2
    wm = 0.5 * (w0 + data.body_rate_rad_s)
    moment = (data.body_rate_rad_s - w0) / dt[:, None] @ J.T + np.cross(wm, wm @ J.T)
    return force, moment


def air_data_wind(data: FlightData) -> np.ndarray:
    """The wind the aircraft's own air data imply (n, 3, earth): v - R u with u = V (cos a cos b, sin b,
    sin a cos b) of the measured airspeed V, angle of attack a and sideslip b (the inverse of alpha =
    atan2(u_z, u_x), beta = asin(u_y / V))."""
    V, a, b = data.airspeed_m_s, data.angle_of_attack_rad, data.sideslip_rad
    u = V[:, None] * np.c_[np.cos(a) * np.cos(b), np.sin(b), np.sin(a) * np.cos(b)]
    return data.velocity_m_s - np.einsum("nij,nj->ni", data.dcm_body_to_earth, u)


def model_force_residual(model: Model, data: FlightData, k_lag: int) -> np.ndarray:
    """The measured aerodynamic force (:func:`measured_loads`) minus the model's at the measured state (the
    derivative force at R^T (v - wind), the body rates and the deflections of each control sample, plus the
    line's lumped drag rho c_d d l V^2 / 8 along the air velocity), in body axes (n, 3; N). The state is the mean
    of the sample's two ends, like the measured force's."""
    force, _ = measured_loads(model, data, k_lag)
    mid = lambda a, a0: 0.5 * (_previous(a, a0) + a)
    v = mid(data.velocity_m_s, data.initial_velocity_m_s)
    w = mid(data.body_rate_rad_s, data.initial_body_rate_rad_s)
    p = mid(data.position_m, data.initial_position_m)
    R = data.dcm_body_to_earth                         # the sample's end (the mean of two rotations is none)
    air = v - data.wind_m_s
    u = np.einsum("nji,nj->ni", R, air)
    rho = model.environment.air_density_kg_m3
    Fb, _, V, _, _ = DerivativeLoads.from_section(model.derivatives).body(
        u, w, np.c_[data.aileron_rad, data.elevator_rad, data.rudder_rad], rho)
    t = model.tether
    drag = -(0.125 * rho * t.drag_coefficient * t.diameter_m * np.linalg.norm(p, axis=1) * V)[:, None] * air
    return np.einsum("nji,nj->ni", R, force - drag) - Fb


@dataclass(frozen=True)
class Variant:
    """One replay variant: its name, what it isolates or changes, and the replay's inputs."""

    name: str
    change: str
    model: Model
    data: FlightData
    ground_lag_s: float
    drive: ReplayDrive | None = None
    table: np.ndarray | None = None
    initial_tension_N: np.ndarray | None = None


def _shifted(a: np.ndarray, k: int) -> np.ndarray:
    """a[i + k] at i (clipped at the ends): k > 0 reads later samples (the signal applied earlier)."""
    return a[np.clip(np.arange(len(a)) + k, 0, len(a) - 1)]


def variants(model: Model, data: FlightData, lag_s: float) -> list[Variant]:
    """The published model and the one-at-a-time variants of the module docstring."""
    k_lag = int(round(lag_s / data.sample_step_s))
    g = model.environment.gravity_m_s2
    base_drive, _ = drive_from_data(data, lag_s, g)
    table = coefficient_table(model.derivatives)
    no_moment, no_force = table.copy(), table.copy()
    no_moment[3:] = 0.0
    no_force[:3] = 0.0
    force, moment = measured_loads(model, data, k_lag)
    no_drag = model.replace(tether__drag_coefficient=0.0)

    def drive(**extra):
        return dataclasses.replace(base_drive, **extra)

    J = list(model.rigid_aircraft.inertia_kg_m2)
    k_mode = (2.0 * math.pi * TENSION_MODE_HZ) ** 2 * (model.kiteplane.total_mass_kg + model.tether.mass_kg / 3.0)
    k5 = int(round(0.1 / data.sample_step_s))
    resid = model_force_residual(model, data, k_lag)
    R = data.dcm_body_to_earth

    def along(*axes):
        """The force residual's components on the given body axes, in the earth frame of the measured attitude."""
        r = np.zeros_like(resid)
        r[:, list(axes)] = resid[:, list(axes)]
        return np.einsum("nij,nj->ni", R, r)

    def one_axis(i):
        t, m = table.copy(), np.zeros_like(moment)
        t[3 + i] = 0.0
        m[:, i] = moment[:, i]
        return t, m

    axis_variants = []
    for i, axis in enumerate(("roll", "pitch", "yaw")):
        t, m = one_axis(i)
        axis_variants.append(Variant(f"measured {axis} moment", f"{axis} moment only := measured", model, data,
                                     lag_s, drive(moment_extra_N_m=m), t))
    out = [
        Variant("published model", f"Malz 2019 as published, the data's wind, winch signals {lag_s:.2f} s later", model,
                data, lag_s),
        Variant("measured moment", "aerodynamic moment := measured J dw/dt + w x J w", model, data, lag_s,
                drive(moment_extra_N_m=moment), no_moment),
        Variant("measured force", "aerodynamic force + line drag := m dv/dt - m g - f_line(measured T)", no_drag,
                data, lag_s, drive(force_extra_N=force), no_force),
        Variant("measured force and moment", "both of the above", no_drag, data, lag_s,
                drive(force_extra_N=force, moment_extra_N_m=moment), np.zeros_like(table)),
        *axis_variants,
        Variant("measured moment + drag residual", "measured moment; the model's force plus the measured "
                "residual along body x (drag)", model, data, lag_s,
                drive(moment_extra_N_m=moment, force_extra_N=along(0)), no_moment),
        Variant("measured moment + lift residual", "measured moment; the model's force plus the measured "
                "residual along body z (lift)", model, data, lag_s,
                drive(moment_extra_N_m=moment, force_extra_N=along(2)), no_moment),
        Variant("no aerodynamic moment", "aerodynamic moment := 0 (rates change by w x J w only)", model, data,
                lag_s, None, no_moment),
        Variant("inertia x 2", "J := 2 J (Malz 2019: 25, 32, 56 kg m^2)", model.replace(
            rigid_aircraft__inertia_kg_m2=[2 * x for x in J]), data, lag_s),
        Variant("inertia x 4", "J := 4 J", model.replace(rigid_aircraft__inertia_kg_m2=[4 * x for x in J]), data,
                lag_s),
        Variant("air-data wind", "wind := v - R u(measured airspeed, alpha, beta)", model,
                dataclasses.replace(data, wind_m_s=air_data_wind(data)), lag_s),
        Variant("deflections 0.1 s later", "deflection at t := measured at t - 0.1 s (servo lag)", model,
                dataclasses.replace(data, aileron_rad=_shifted(data.aileron_rad, -k5),
                                    elevator_rad=_shifted(data.elevator_rad, -k5),
                                    rudder_rad=_shifted(data.rudder_rad, -k5)), lag_s),
        Variant("deflections 0.1 s earlier", "deflection at t := measured at t + 0.1 s", model,
                dataclasses.replace(data, aileron_rad=_shifted(data.aileron_rad, k5),
                                    elevator_rad=_shifted(data.elevator_rad, k5),
                                    rudder_rad=_shifted(data.rudder_rad, k5)), lag_s),
        Variant("attachment 0.1 m below", "tether attached at (0, 0, 0.1) m body (z down) instead of the CM",
                model.replace(rigid_aircraft__tether_attachment_m=[0.0, 0.0, 0.1]), data, lag_s),
        Variant("line starts at the smoothed tension", "initial stretch from the measured tension's centred "
                "0.26 s mean (13 samples: one period of its 3.8 Hz oscillation)", model, data, lag_s,
                initial_tension_N=uniform_filter1d(data.tether_tension_N, 13, mode="nearest")),
        Variant("line with a 3.8 Hz mode", f"tether stiffness := {k_mode:.0f} N/m, (2 pi 3.8 Hz)^2 (m + m_t / 3), "
                f"the measured tension's oscillation as the line's spring-mass mode; damping 2 sqrt(k m_t) as the "
                f"model file's", model.replace(tether__stiffness_N_m=k_mode,
                                               tether__damping_N_s_m=2.0 * math.sqrt(k_mode * model.tether.mass_kg)),
                data, lag_s),
        Variant("winch signals not shifted", "ground lag := 0", model, data, 0.0),
        Variant("winch signals 3.6 s later", "ground lag := 3.6 s (the tension's best lag against the model's "
                "force balance, docs/AP2_DATA.md)", model, data, 3.6),
    ]
    return out


def _growth(result, window_s: float, dt: float) -> dict:
    """rms over the windows of each error at each time since the restart (one value per sample)."""
    idx = result.samples["index"]
    N = max(1, int(round(window_s / dt)))
    j = (idx - 1) % N                             # 0 = one sample after the restart
    out = {"time_since_restart_s": ((np.arange(N) + 1) * dt).tolist()}
    for q in MEASURED_ERRORS:
        e = np.asarray(result.samples["error"][q], float)
        out[q] = [float(np.sqrt(np.mean(e[j == i] ** 2))) if np.any(j == i) else float("nan") for i in range(N)]
    return out


def diagnose(model: Model, data: FlightData, lag_s: float, *, window_s: float = 1.0, names=None,
             progress=None) -> dict:
    """Each variant (all, or those named) replayed in windows of ``window_s``: {name: {"change", "errors"
    (phase -> rms of every quantity, as :func:`~kite_exudyn.replay.replay.replay`), "power_W", "growth"}}."""
    out = {}
    for v in variants(model, data, lag_s):
        if names is not None and v.name not in names:
            continue
        res = replay(v.model, v.data, window_s=window_s, ground_lag_s=v.ground_lag_s, whole_cycle=False,
                     drive=v.drive, table=v.table, initial_tension_N=v.initial_tension_N)
        out[v.name] = {"change": v.change, "errors": res.errors, "failed_windows": res.failed_windows,
                       "power_W": res.power["simulated_tension_x_measured_speed_W"],
                       "measured_tension_rms_N": res.power["measured_tension_rms_N"],
                       "growth": _growth(res, window_s, data.sample_step_s)}
        if progress is not None:
            progress(v.name, out[v.name])
    return out


def persistence_errors(data: FlightData, lag_s: float, window_s: float = 1.0) -> dict:
    """The errors of no model at all: each window's measured start value held (the attitude R(t0), the airspeed,
    the tension), against the measurement over the window, rms over the windows' samples as the replay takes
    them (the same windows and samples). A model worth its name beats this."""
    k_lag = int(round(lag_s / data.sample_step_s))
    N = max(1, int(round(window_s / data.sample_step_s)))
    last = data.samples - 1 - k_lag
    att, air, ten = [], [], []
    for k0 in range(0, last, N):
        i = np.arange(k0 + 1, min(k0 + N, last) + 1)
        M = np.einsum("ji,njk->nik", data.dcm_body_to_earth[k0], data.dcm_body_to_earth[i])
        att.append(np.degrees(np.arccos(np.clip((np.trace(M, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0))))
        air.append(data.airspeed_m_s[i] - data.airspeed_m_s[k0])
        ten.append(data.tether_tension_N[i + k_lag] - data.tether_tension_N[k0 + k_lag])
    rms = lambda x: float(np.sqrt(np.mean(np.square(np.concatenate(x)))))
    return {"attitude_rms_deg": rms(att), "airspeed_rms_m_s": rms(air), "tension_rms_N": rms(ten)}


def causes_figure(path, diagnosis: dict, *, names=FIGURE_VARIANTS) -> Path:
    """The rms attitude, airspeed and tension errors against the time since the restart, one line per variant
    (those of ``names``; None: all)."""
    import matplotlib
    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 3, figsize=(14, 4.8), dpi=100)
    units = {"attitude": "deg", "airspeed": "m/s", "tension": "N"}
    shown = [name for name in diagnosis if names is None or name in names]
    colours = plt.cm.tab20(np.linspace(0.0, 1.0, 20))
    for i, name in enumerate(shown):
        g = diagnosis[name]["growth"]
        style = {"lw": 2.4, "color": "k"} if name == "published model" else \
            {"lw": 1.3, "color": colours[(2 * i) % 20 if i < 10 else (2 * i + 1) % 20],
             "ls": "--" if "residual" in name or "roll" in name else "-"}
        for a, q in zip(ax, MEASURED_ERRORS):
            a.plot(g["time_since_restart_s"], g[q], label=name, **style)
    for a, q in zip(ax, MEASURED_ERRORS):
        a.set_xlabel("time since the restart from the measurement (s)")
        a.set_ylabel(f"rms {q} error over the windows ({units[q]})")
        a.grid(True, lw=0.3)
    ax[0].legend(fontsize=7, loc="upper left")
    fig.suptitle("AP2 replay, 1 s windows: one part of the model replaced at a time", fontsize=10)
    fig.tight_layout()
    p = Path(path)
    fig.savefig(p)
    plt.close(fig)
    return p


def table_text(diagnosis: dict) -> str:
    """The diagnosis as a text table: the three targets' rms per phase, and the cycle power."""
    phases = (*PHASES, "cycle")
    head = f"{'variant':36s} " + " ".join(f"{q[:4]}/{ph[:5]:5s}" for q in MEASURED_ERRORS for ph in phases) + \
        "  power W"
    lines = [head]
    keys = {"attitude": "attitude_rms_deg", "airspeed": "airspeed_rms_m_s", "tension": "tension_rms_N"}
    for name, d in diagnosis.items():
        vals = " ".join(f"{d['errors'][ph][keys[q]]:10.2f}" for q in MEASURED_ERRORS for ph in phases)
        lines.append(f"{name:36s} {vals}  {d['power_W']:7.0f}")
    return "\n".join(lines)
