"""The flight back end: one high-fidelity flight of the kiteplane, sampled into channels as it runs.

Entry points: :class:`Flight` (build or trim, then :meth:`Flight.fly` into a run folder) ->
:class:`FlightOutcome`; :class:`FlightCallbacks` (how the caller follows and stops a flight);
:class:`FlightSampler` (the converged state of a step -> channel columns and scene arrays).

A :class:`Flight` owns everything a flight needs: the schedule (trajectory or full-model trim), the wind, the
built Exudyn system (:mod:`kite_exudyn.assembly`, flight loads from :mod:`kite_exudyn.loads`), the sampler, the
channel writer (``channels.parquet``) and the rerun recorder (``recording.rrd``). :meth:`Flight.fly` runs one
:meth:`KiteSystem.solve` over the whole flight; its post-step function samples the converged state every
``simulation.output_step_s``, checks it for NaN and runaway states (the flight stops ``diverged`` with the
offending state named), polls ``callbacks.stop`` (``interrupted``), and every :data:`FLUSH_EVERY_S` simulated
seconds appends the samples to the Parquet file and flushes the recording, so a flight that fails or is
interrupted keeps its results up to that moment. It never prints: progress and warnings go to the callbacks.

Power (paper eq. 36 and the attitude power of Section V): ``p_tether_W`` = tether tension at the kite x
reel-out speed (the paper's |f_T| r theta_dot), ``p_attitude_W`` = -tau_c . omega_f, ``p_net_W`` their sum;
the ``e_*_J`` energies are running trapezoidal integrals of the sampled powers.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from optim.trajectory import planned_path

from .aero import LOAD_POINT_NAMES
from .assembly import BuildOptions, KiteSystem, build
from .attached_flow import alpha_warning
from .channels import ChannelWriter
from .frames import ep_kinematics, euler_from_dcm
from .params import Model
from .recording import SimRecorder
from .schedule import Schedule
from .tracking import TRACKING_MODES, LQRTracker, TrackingError, TrackingOptions
from .trim import build_at_trim, trim_full_model
from .validity import WingValidityMonitor
from .wind import Wind

__all__ = ["FLUSH_EVERY_S", "FlightCallbacks", "FlightOutcome", "Flight", "FlightSampler", "trim_schedule",
           "trajectory_schedule"]

#: simulated seconds between two appends to channels.parquet / flushes of the recording
FLUSH_EVERY_S = 2.0

# runaway limits of the divergence check (far outside any flight of the model: the planned cycle stays below
# 60 m/s and 3 rad/s, the wing's elastic coordinates below 1 m)
MAX_SPEED_M_S = 300.0
MAX_RATE_RAD_S = 200.0
MAX_ELASTIC_M = 50.0


def trim_schedule(model: Model):
    """(Schedule, FullTrim): constant inputs that hold the full kiteplane still at the initial position
    (:func:`kite_exudyn.trim.trim_full_model`: all surfaces, deflected wings, tether, gravity)."""
    tr = trim_full_model(model)
    th, T = float(tr.theta_rad), float(tr.tension_N)
    return Schedule.constant(th, T, source=f"full-model trim theta = {math.degrees(th):.3f} deg, T = {T:.2f} N"), tr


def trajectory_schedule(traj) -> Schedule:
    """Piecewise-linear desired attitude and winch force from a trajectory, repeated periodically."""
    return Schedule.from_trajectory(traj, periodic=True)


@dataclass(frozen=True)
class FlightCallbacks:
    """How the caller follows and stops a running flight (all optional; the flight itself never prints).

    - ``progress(t_s, duration_s, wall_s)``: after every sample (50 per simulated second); throttle inside.
    - ``warning(message)``: a one-line warning, e.g. the linear-validity or the angle-of-attack monitor's, each
      once per flight.
    - ``stop(t_s) -> bool``: polled after every sample; True ends the flight with status ``interrupted``
      (the command layer's Ctrl-C flag, :class:`kite_exudyn.reporting.StopOnSigint`; tests stop at a time).
    """

    progress: Callable[[float, float, float], None] | None = None
    warning: Callable[[str], None] | None = None
    stop: Callable[[float], bool] | None = None


@dataclass
class FlightOutcome:
    """What a flight produced: ``status`` (completed | diverged | interrupted), a one-line ``message``,
    every channel as an array (the same columns as ``channels.parquet``), and the wall time (s)."""

    status: str
    message: str
    channels: dict[str, np.ndarray] = field(repr=False)
    wall_s: float

    @property
    def sim_time_s(self) -> float:
        t = self.channels.get("time_s")
        return float(t[-1]) if t is not None and len(t) else 0.0


class _Stop(Exception):
    """A sample failed the divergence check (message names the state)."""


def _trapz_cumulative(t: np.ndarray, p: np.ndarray, e0: float = 0.0, t0=None, p0=None) -> np.ndarray:
    """Running trapezoidal integral, continuing from (t0, p0, e0) of a previous batch."""
    if t0 is not None:
        t = np.concatenate([[t0], t])
        p = np.concatenate([[p0], p])
    inc = np.concatenate([[0.0], np.cumsum(0.5 * (p[1:] + p[:-1]) * np.diff(t))]) + e0
    return inc[1:] if t0 is not None else inc


#: power channel -> its running energy channel
ENERGIES = {"p_net_W": "e_net_J", "p_tether_W": "e_tether_J", "p_attitude_W": "e_attitude_J"}


class FlightSampler:
    """Gathers channels (and the 3-D scene) at the converged state of a step.

    :meth:`record` keeps what only the live system knows (the flight loads' pass of the step's last Newton
    residual, which is at exactly the converged state; the ODE2 coordinates; Exudyn's kinetic energies);
    :meth:`take` turns a batch of records into channel columns and scene arrays with vectorised numpy.
    """

    def __init__(self, ks: KiteSystem, wind: Wind):
        import exudyn as exu
        self.ks, self.wind = ks, wind
        self.fl = ks.flight
        self._O = exu.OutputVariableType
        self.g = ks.model.environment.gravity_m_s2
        mbs = ks.mbs
        self.iq = {s: mbs.GetNodeODE2Index(wb.node_modal) for s, wb in ks.wings.items()}
        self.tip = {s: wb.tip_shape for s, wb in ks.wings.items()}      # upward deflection at WingBody.tip_node
        self.K = {s: wb.plate.K_e for s, wb in ks.wings.items()}
        self.wing_ref = {s: (mbs.GetNodeODE2Index(wb.node_ref),
                             np.asarray(mbs.GetNodeParameter(wb.node_ref, "referenceCoordinates"), float))
                         for s, wb in ks.wings.items()}
        self.validity = WingValidityMonitor.of(ks)       # linear-validity monitor (kite_exudyn.validity)
        self.warning: str | None = None                  # its warning line, set once: the first sample out of range
        aero = ks.model.aerodynamics                     # the angle-of-attack monitor (kite_exudyn.attached_flow)
        self.alpha_limit_rad, self.stall = float(aero.alpha_attached_max_rad), aero.stall
        self.alpha_warning: str | None = None            # its warning line, set once
        self.grid = {}
        for side, wb in ks.wings.items():
            xy = wb.mesh_xy[wb.grid_nodes.ravel()]
            self.grid[side] = (np.column_stack([xy, np.zeros(len(xy))]), wb.plate.basis.values(xy[:, 0], xy[:, 1]))
        self._t, self._ws, self._q, self._kin = [], [], [], []

    def record(self, t: float) -> None:
        """Keep the sample of the converged state at time t (a few microseconds)."""
        fl, mbs, O = self.fl, self.ks.mbs, self._O
        self._t.append(t)
        self._ws.append(fl.snapshot())
        self._q.append(mbs.systemData.GetODE2Coordinates())
        kin = mbs.GetObjectOutputBody(self.ks.body_fuselage, O.KineticEnergy, localPosition=[0.0, 0.0, 0.0])
        pot = 0.0
        for wb in self.ks.wings.values():
            kin += mbs.GetObjectOutputBody(wb.obj, O.KineticEnergy, localPosition=[0.0, 0.0, 0.0])
            pot += wb.plate.mass_kg * mbs.GetMarkerOutput(wb.marker_com, O.Position)[2]
        self._kin.append((kin, pot))

    def take(self):
        """Pop the recorded samples: (channels {name: array}, scene dict of arrays), or ({}, None)."""
        if not self._t:
            return {}, None
        t = np.array(self._t)
        lp = self.fl.passes(np.array(self._ws))
        Q = np.array(self._q)
        kin = np.array(self._kin)
        self._t, self._ws, self._q, self._kin = [], [], [], []
        N, g = self.fl.N, self.g
        qe = {s: Q[:, i:i + N] for s, i in self.iq.items()}
        A_w, r_w = {}, {}                                # wing frames (F_a) and origins at each sample
        for side in ("right", "left"):
            j, refw = self.wing_ref[side]
            A_w[side] = np.array([ep_kinematics(*(refw[3:] + q[j + 3:j + 7]), 0.0, 0.0, 0.0, 0.0)[0]
                                  for q in Q]).reshape(-1, 3, 3)
            r_w[side] = refw[:3] + Q[:, j:j + 3]
        roll, pitch, yaw = euler_from_dcm(lp.A_f.swapaxes(-1, -2))
        ch = {"time_s": t, "r_x_m": lp.r_f[:, 0], "r_y_m": lp.r_f[:, 1], "r_z_m": lp.r_f[:, 2],
              "v_x_m_s": lp.v_f[:, 0], "v_y_m_s": lp.v_f[:, 1], "v_z_m_s": lp.v_f[:, 2],
              "roll_rad": roll, "pitch_rad": pitch, "yaw_rad": yaw, "pitch_desired_rad": lp.theta_d,
              "wingtip_deflection_m": qe["right"] @ self.tip["right"],
              "left_wingtip_deflection_m": qe["left"] @ self.tip["left"]}
        res = lp.aero
        for k, name in enumerate(LOAD_POINT_NAMES):
            ch[f"alpha_{name}_rad"] = res.alpha_qc_rad[:, k]
        ratio, slope = self.validity.deflection_and_slope(qe)
        ch.update(wing_deflection_ratio=ratio, wing_slope_rad=slope,
                  wing_load_N=self.validity.wing_load_N(A_w, res.force_N))
        if self.warning is None:
            self.warning = self.validity.warning(t, ratio, qe)
        if self.alpha_warning is None:
            self.alpha_warning = alpha_warning(t, ch, self.alpha_limit_rad, self.stall)
        wind = np.array([self.wind.velocity(tk, r[None, :])[0] for tk, r in zip(t, lp.r_com)])
        p_t = lp.tension * lp.s_t
        p_c = np.einsum("ij,ij->i", lp.tau_f, lp.omega_f)
        ch.update(wind_x_m_s=wind[:, 0], wind_y_m_s=wind[:, 1], wind_z_m_s=wind[:, 2],
                  airspeed_m_s=np.linalg.norm(lp.v_com - wind, axis=1),
                  tension_N=lp.tension, winch_force_N=lp.winch_force, reel_out_speed_m_s=lp.s_t,
                  tether_length_m=lp.s, p_tether_W=p_t, p_attitude_W=-p_c, p_net_W=p_t - p_c,
                  # energy balance: power of every load on the kite, and its mechanical energy (kinetic from
                  # Exudyn, wing strain 1/2 q^T K_e q, gravity m g z of the fuselage and the deformed wings)
                  p_aero_W=np.einsum("nij,nij->n", res.force_N, lp.point_velocities),
                  p_tether_kite_W=np.einsum("ij,ij->i", lp.tether_force, lp.v_com), p_control_W=p_c,
                  e_mech_J=kin[:, 0] + g * (kin[:, 1] + self.ks.model.fuselage_mass_kg * lp.r_f[:, 2])
                  + sum(0.5 * np.einsum("ni,ij,nj->n", qe[s], self.K[s], qe[s]) for s in qe))
        cols = {k: np.asarray(v, dtype=float) for k, v in ch.items()}
        scene = {"fuselage_position": lp.r_f, "C_af": lp.A_f, "load_points": lp.points, "lift_N": res.lift_N,
                 "drag_N": res.drag_N, "wind_at_kite_m_s": wind, "tether_end": lp.r_com,
                 "wing_vertices": {}, "wing_vertices_undeformed": {}}
        for side in ("right", "left"):
            X0, Phi = self.grid[side]
            U = np.broadcast_to(X0, (len(t),) + X0.shape).copy()
            U[:, :, 2] = qe[side] @ Phi.T
            scene["wing_vertices"][side] = r_w[side][:, None, :] + np.einsum("nij,nvj->nvi", A_w[side], U)
            scene["wing_vertices_undeformed"][side] = r_w[side][:, None, :] + np.einsum("nij,vj->nvi", A_w[side], X0)
        return cols, scene

    def check(self, t: float) -> None:
        """Raise :class:`_Stop` on a non-finite or runaway state (every sample; the solver itself fails on
        NaN loads)."""
        ks = self.ks
        sd = ks.mbs.systemData
        for name, vec in (("ODE2 coordinates", sd.GetODE2Coordinates()), ("ODE2 velocities", sd.GetODE2Coordinates_t()),
                          ("aerodynamic/controller states", sd.GetODE1Coordinates())):
            if not np.all(np.isfinite(vec)):
                bad = int(np.flatnonzero(~np.isfinite(vec))[0])
                raise _Stop(f"NaN/inf in {name} (index {bad}) at t = {t:.4f} s")
        r, v, w = self.fl.last_fuselage()
        if not r[2] > 0:
            raise _Stop(f"kiteplane hit the ground (z = {r[2]:.2f} m) at t = {t:.4f} s")
        if np.linalg.norm(v) > MAX_SPEED_M_S:
            raise _Stop(f"fuselage speed {np.linalg.norm(v):.1f} m/s > {MAX_SPEED_M_S:g} m/s at t = {t:.4f} s")
        if np.max(np.abs(w)) > MAX_RATE_RAD_S:
            raise _Stop(f"fuselage angular rate {np.max(np.abs(w)):.1f} rad/s > {MAX_RATE_RAD_S:g} rad/s "
                        f"at t = {t:.4f} s")
        q = sd.GetODE2Coordinates()
        for side, i in self.iq.items():
            qe = np.max(np.abs(q[i:i + self.fl.N]))
            if qe > MAX_ELASTIC_M:
                raise _Stop(f"{side} wing elastic coordinate |q_e| = {qe:.3g} m > {MAX_ELASTIC_M:g} m at t = {t:.4f} s")

    def diagnose(self, t: float) -> str:
        """Name the first non-finite state or load at the failing step (for the divergence message)."""
        fl = self.fl
        sd = self.ks.mbs.systemData
        q, qt, x = (np.asarray(v) for v in (sd.GetODE2Coordinates(), sd.GetODE2Coordinates_t(), sd.GetODE1Coordinates()))
        for name, vec in (("ODE2 coordinates", q), ("ODE2 velocities", qt), ("aerodynamic/controller states", x)):
            if not np.all(np.isfinite(vec)):
                return f"NaN/inf in {name} (index {int(np.flatnonzero(~np.isfinite(vec))[0])})"
        try:
            out = fl.evaluate(t, q, qt, x)
        except Exception as exc:   # a law raised (e.g. the wind outside its range)
            return f"load evaluation raised {type(exc).__name__}: {exc}"
        if out.point_forces is not None:
            bad = ~np.all(np.isfinite(out.point_forces), axis=1)
            if bad.any():
                return f"NaN/inf aerodynamic force at load point {LOAD_POINT_NAMES[int(np.flatnonzero(bad)[0])]}"
        for key in ("torque", "tether_force"):
            val = getattr(out, key)
            if val is not None and not np.all(np.isfinite(val)):
                return f"NaN/inf {key.replace('_', ' ')}"
        return "Newton iteration did not converge (no NaN found in states or loads)"


class Flight:
    """One high-fidelity flight: the schedule, the wind, the built system and its sampler, ready to fly.

    ``Flight(model, trajectory=None, cycles=1, duration_s=None, seed=0, gusts=True, step_s=None, tracking=None)``:
    with a trajectory (an :class:`optim.Trajectory`) the attitude and winch-force schedule repeats it ``cycles``
    times (``duration_s`` defaults to cycles x its period); without one the kiteplane starts in the full model's
    trim and holds its inputs (40 s per cycle by default). ``seed`` draws the gusts (:class:`kite_exudyn.wind.Wind`).
    A periodic plan (``trajectory.periodic``) is flown from its own initial state (position, velocity, pitch at
    t = 0), which it returns to every cycle. ``tracking``: 'none' (the paper's protocol: the schedule played
    back, the default) or 'lqr' (:class:`kite_exudyn.tracking.LQRTracker` corrects the commanded pitch and winch
    force at ``tracking_options.rate_hz`` from the post-step function; an :class:`LQRTracker` may be passed).
    Raises :class:`ValueError` naming ``cycles`` or ``duration_s`` when they are out of range,
    :class:`~kite_exudyn.tracking.TrackingError` when tracking has nothing to track.
    """

    def __init__(self, model: Model, *, trajectory=None, cycles: int = 1, duration_s: float | None = None,
                 seed: int = 0, gusts: bool = True, step_s: float | None = None, tracking=None,
                 tracking_options: TrackingOptions | None = None):
        wall0 = time.perf_counter()
        if cycles < 1:
            raise ValueError(f"cycles: expected an integer >= 1, got {cycles!r}")
        self.tracker = None
        if isinstance(tracking, LQRTracker):
            self.tracker = tracking
        elif tracking not in (None, "none"):
            if tracking != "lqr":
                raise TrackingError(f"tracking: expected one of {', '.join(TRACKING_MODES)}, got {tracking!r}")
            self.tracker = LQRTracker.from_trajectory(trajectory, tracking_options)
        v0, flown = (0.0, 0.0, 0.0), model          # flown: the model with the start the flight is built at
        if trajectory is not None and getattr(trajectory, "periodic", False):
            flown = model.replace(initial__position_m=[0.0, float(trajectory.y_m[0]), float(trajectory.z_m[0])],
                                  initial__pitch_rad=float(trajectory.theta_rad[0]))
            v0 = (0.0, float(trajectory.ydot_m_s[0]), float(trajectory.zdot_m_s[0]))
        self.full_trim = None
        if trajectory is not None:
            self.schedule = trajectory_schedule(trajectory)
        else:
            self.schedule, self.full_trim = trim_schedule(model)
        if duration_s is None:
            duration_s = (self.schedule.cycle_s or 40.0) * cycles
        if not duration_s > 0:
            raise ValueError(f"duration_s: expected a value > 0, got {duration_s!r}")
        self.model, self.trajectory, self.cycles, self.seed, self.gusts = model, trajectory, cycles, seed, gusts
        self.duration_s = float(duration_s)
        self.step_s = float(step_s or model.simulation.step_s)
        self.wind = Wind.from_model(model, seed=seed, duration_s=self.duration_s + 1.0, gusts=gusts)
        if self.full_trim is not None:       # no trajectory: start in the full model's trim state and hold it
            self.ks = build_at_trim(model, self.full_trim, duration_s=self.duration_s + 1.0, wind=self.wind,
                                    step_s=self.step_s)
        else:
            self.ks = build(flown, BuildOptions(aero=True, control=True, wind=self.wind, schedule=self.schedule,
                                                initial_tether_tension_N=self.schedule.tension(0.0),
                                                step_s=self.step_s, initial_velocity_m_s=v0))
        self.sampler = FlightSampler(self.ks, self.wind)
        self.build_s = time.perf_counter() - wall0     # wall time of the wind, trim and build (s)

    @property
    def cycle_s(self) -> float:
        """The period of one cycle (s): the trajectory's, or the whole flight for a trim hold."""
        return self.schedule.cycle_s or self.duration_s

    def fly(self, run_dir: str | Path, run_id: str, *, record: bool = True, exaggeration: float = 1.0,
            callbacks: FlightCallbacks | None = None) -> FlightOutcome:
        """Fly once into ``run_dir``: ``channels.parquet`` (and ``recording.rrd`` when ``record``), written as
        the flight goes and closed on every exit path, Ctrl-C included. Returns the :class:`FlightOutcome`."""
        cb = callbacks or FlightCallbacks()
        run_dir = Path(run_dir)
        ks, sampler, h = self.ks, self.sampler, self.step_s
        wall0 = time.perf_counter()
        writer = ChannelWriter(run_dir / "channels.parquet", metadata={"run_id": run_id})
        rec = None
        if record:
            rec = SimRecorder(run_dir, run_id, exaggeration=exaggeration,
                              wing_triangles={s: wb.grid_triangles for s, wb in ks.wings.items()})
            rec.log_static(model=self.model)
            if self.trajectory is not None:          # the plan beside the flown trail
                tt = np.linspace(self.trajectory.t_s[0], self.trajectory.t_s[-1], 401)
                rec.log_planned_path(planned_path(self.trajectory, tt, periodic=False))
        stride = max(1, int(round(self.model.simulation.output_step_s / h)))
        n_steps = int(round(self.duration_s / h))
        tracker = self.tracker
        t_stride = max(1, int(round(tracker.dt / h))) if tracker is not None else 0
        if tracker is not None and abs(t_stride * h - tracker.dt) > 1e-9 * tracker.dt:
            raise TrackingError(f"tracking rate {1 / tracker.dt:g} Hz: its period must be a whole number of steps "
                                f"of {h:g} s")
        fl = ks.flight

        def track(t):
            r, v, _ = fl.last_fuselage()
            tracker.update(t, tracker.measure(r, v))
            droll, dpitch, dT = tracker.corrections()
            fl.set_corrections(dpitch, dT, tracker.bounds, roll_rad=droll)
        st = {"k": 0, "t": 0.0, "status": "completed", "message": "", "next_flush": FLUSH_EVERY_S, "last": None,
              "warned": set()}
        batches: list[dict[str, np.ndarray]] = []

        def flush():
            cols, scene = sampler.take()
            if not cols:
                return
            t, last = cols["time_s"], st["last"]
            for p_name, e_name in ENERGIES.items():
                cols[e_name] = (_trapz_cumulative(t, cols[p_name]) if last is None else
                                _trapz_cumulative(t, cols[p_name], last[e_name], last["time_s"], last[p_name]))
            st["last"] = {k: float(v[-1]) for k, v in cols.items()}
            # the linear-validity and the angle-of-attack monitors' warnings, each once per flight
            for key, line in (("wing", sampler.warning), ("alpha", sampler.alpha_warning)):
                if line is not None and key not in st["warned"]:
                    st["warned"].add(key)
                    if cb.warning is not None:
                        cb.warning(line)
            writer.append(cols)
            batches.append(cols)
            if rec is not None:
                rec.add_samples(cols, scene)
                rec.flush()

        def post_step(mbs, t_solver):
            if st["k"] == 0 and t_solver < 0.5 * h:
                return True                  # Exudyn's first call: the initial state, sampled before the solve
            st["k"] += 1
            t = st["t"] = st["k"] * h        # the converged state at the end of step k, on the exact grid
            if t_stride and st["k"] % t_stride == 0:
                track(t)                     # the outer loop: corrections held until its next update
            if st["k"] % stride:
                return True
            sampler.record(t)
            try:
                sampler.check(t)
            except _Stop as exc:
                st["status"], st["message"] = "diverged", str(exc)
                return False
            if t >= st["next_flush"] - 1e-9:
                st["next_flush"] += FLUSH_EVERY_S
                flush()
            if cb.progress is not None:
                cb.progress(t, self.duration_s, time.perf_counter() - wall0)
            if cb.stop is not None and cb.stop(t):
                st["status"], st["message"] = "interrupted", f"interrupted at t = {t:.3f} s"
                return False
            return True

        ks.flight.apply(0.0)                 # loads at the start (the solver's initial accelerations)
        if tracker is not None:
            track(0.0)
            ks.flight.apply(0.0)
        sampler.record(0.0)
        try:
            ok = ks.solve(n_steps * h, step_s=h, post_step=post_step)
            if not ok and st["status"] == "completed":
                t_fail = st["t"] + h
                st["status"] = "diverged"
                st["message"] = f"solver failed at t = {t_fail:.4f} s: " + sampler.diagnose(t_fail)
        except KeyboardInterrupt:
            st["status"], st["message"] = "interrupted", f"interrupted at t = {st['t']:.3f} s"
        finally:
            try:
                flush()
            finally:
                writer.close()
                if rec is not None:
                    rec.close()
        channels = ({k: np.concatenate([b[k] for b in batches]) for k in batches[0]} if batches else {})
        return FlightOutcome(st["status"], st["message"], channels, time.perf_counter() - wall0)
