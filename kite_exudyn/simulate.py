"""High-fidelity flight of the kiteplane over a trajectory, sampled into channels (issue 4).

Entry points: :func:`simulate` (model, trajectory, ...) -> :class:`SimulationResult`;
:func:`trim_schedule` (the no-trajectory default).

One Exudyn ``SolveDynamic`` covers the whole run; a post-step user function samples the converged
state every ``simulation.output_step_s`` into the named channels of :mod:`kite_exudyn.channels`,
checks every step for NaN and divergence (stopping with ``status: diverged`` and the offending state
named), honours Ctrl-C (``status: interrupted``), and every ~2 simulated seconds appends the samples
to ``channels.parquet`` and flushes the rerun recording, so a run that fails or is interrupted keeps
its results up to that moment. ``summary.json`` is written on every exit path.

Power (SPEC §6): ``p_tether_W`` = tether tension at the kite x reel-out speed (the paper's |f_T| r theta_dot),
``p_attitude_W`` = -tau_c . omega_f, ``p_net_W`` their sum; energies are trapezoidal integrals of the
sampled powers, so the summary equals the channels' integrals exactly.
"""

from __future__ import annotations

import math
import signal
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from .params import Model
from .schedule import Schedule

__all__ = ["SimulationResult", "simulate", "trim_schedule", "trajectory_schedule"]

FLUSH_EVERY_S = 2.0


def _register_balance_channels() -> None:
    """Channels of the energy balance (issue 4): powers of each load on the kiteplane, its energy."""
    from .channels import register_channel
    register_channel("p_aero_W", "W", "power of all aerodynamic loads on the kiteplane (sum f_k . v_k)", "power")
    register_channel("p_tether_kite_W", "W", "power of the tether force on the kiteplane (f_T . v_com)", "power")
    register_channel("p_control_W", "W", "power of the control torque on the fuselage (tau_c . omega_f)", "power")
    register_channel("e_mech_J", "J", "kiteplane mechanical energy: kinetic + wing strain + gravity potential",
                     "power")


_register_balance_channels()


def trim_schedule(model: Model):
    """(Schedule, FullTrim): constant inputs that hold the full kiteplane still at the initial position
    (:func:`kite_exudyn.trim.trim_full_model`: all surfaces, deflected wings, tether, gravity)."""
    from .trim import trim_full_model
    tr = trim_full_model(model)
    th, T = float(tr.theta_rad), float(tr.tension_N)
    return Schedule.constant(th, T, source=f"full-model trim theta = {math.degrees(th):.3f} deg, T = {T:.2f} N"), tr


def trajectory_schedule(traj) -> Schedule:
    """Piecewise-linear desired attitude and winch force from a trajectory, repeated periodically."""
    return Schedule.from_trajectory(traj, periodic=True)


@dataclass
class SimulationResult:
    """Typed result of a run: the summary fields, the run folder and the channels (arrays by name)."""

    summary: dict
    run_dir: Path
    channels: dict[str, np.ndarray] = field(repr=False)

    @property
    def status(self) -> str:
        return self.summary["status"]

    @property
    def average_net_power_W(self) -> float:
        return self.summary["average_net_power_W"]

    def to_json(self) -> dict:
        return dict(self.summary)


class _Stop(Exception):
    pass


class _Sampler:
    """Gathers channels (and the 3-D scene) at the converged state of a step.

    :meth:`record` keeps what only the live system knows (the flight loads' pass of the step's last Newton
    residual, which is at exactly the converged state; the ODE2 coordinates; Exudyn's kinetic energies);
    :meth:`take` turns a batch of records into channel columns and scene arrays with vectorised numpy.
    """

    def __init__(self, ks, wind, exaggeration: float):
        from .aero import LOAD_POINT_NAMES
        import exudyn as exu
        self.ks, self.wind = ks, wind
        self.fl = ks.flight
        self.names = LOAD_POINT_NAMES
        self._O = exu.OutputVariableType
        self.g = ks.model.environment.gravity_m_s2
        mbs = ks.mbs
        self.iq = {s: mbs.GetNodeODE2Index(wb.node_modal) for s, wb in ks.wings.items()}
        self.tip = {s: wb.tip_shape for s, wb in ks.wings.items()}      # upward deflection at WingBody.tip_node
        self.K = {s: wb.plate.K_e for s, wb in ks.wings.items()}
        self.wing_ref = {s: (mbs.GetNodeODE2Index(wb.node_ref),
                             np.asarray(mbs.GetNodeParameter(wb.node_ref, "referenceCoordinates"), float))
                         for s, wb in ks.wings.items()}
        from .validity import WingValidityMonitor
        self.validity = WingValidityMonitor.of(ks)       # linear-validity monitor (issue 11)
        self.warning = None                              # its stderr line, once, the first time a wing leaves the range
        self._warned = False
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
        from .frames import ep_kinematics, euler_from_dcm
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
        for k, name in enumerate(self.names):
            ch[f"alpha_{name}_rad"] = res.alpha_qc_rad[:, k]
        ratio, slope = self.validity.deflection_and_slope(qe)
        ch.update(wing_deflection_ratio=ratio, wing_slope_rad=slope,
                  wing_load_N=self.validity.wing_load_N(A_w, res.force_N))
        if not self._warned:
            self.warning = self.validity.warning(t, ratio, qe)
            self._warned = self.warning is not None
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


def _trapz_cumulative(t: np.ndarray, p: np.ndarray, e0: float = 0.0, t0=None, p0=None) -> np.ndarray:
    """Running trapezoidal integral, continuing from (t0, p0, e0) of a previous batch."""
    if t0 is not None:
        t = np.concatenate([[t0], t])
        p = np.concatenate([[p0], p])
    inc = np.concatenate([[0.0], np.cumsum(0.5 * (p[1:] + p[:-1]) * np.diff(t))]) + e0
    return inc[1:] if t0 is not None else inc


def simulate(model: Model, *, trajectory=None, cycles: int = 1, duration_s: float | None = None, seed: int = 0,
             gusts: bool = True, logs_dir: str | Path = "logs", record: bool = True, exaggeration: float = 1.0,
             step_s: float | None = None, parent=None, stage: str = "simulate", show_progress: bool = True,
             trajectory_path: str | Path | None = None, interrupt_at_s: float | None = None,
             progress_label: str | None = None) -> SimulationResult:
    """simulate(model, trajectory=None, cycles=1, duration_s=None, seed=0, gusts=True, ...) -> SimulationResult

    Fly the full model (structure, aerodynamics, wind and gusts, tether, DCM-PID control) and write the
    run folder ``<logs_dir>/<run-id>/`` (or ``<parent>/<stage>/``): channels.parquet, summary.json,
    recording.rrd, model.toml and trajectory.json. ``trajectory`` is an :class:`optim.Trajectory` (None:
    start in the full model's trim state and hold its inputs). ``interrupt_at_s`` simulates a Ctrl-C at that simulated time (tests).
    ``progress_label``: instead of a progress bar, one labelled stderr line every 10 s of wall time
    (for flights running side by side in worker processes).
    """
    import exudyn as exu
    from .assembly import BuildOptions, build, exudyn_output_to
    from .channels import ChannelWriter
    from .runs import new_run, provenance
    from .wind import Wind

    full_trim = None
    if trajectory is not None:
        sched = trajectory_schedule(trajectory)
    else:
        sched, full_trim = trim_schedule(model)
    if cycles < 1:
        raise ValueError(f"cycles: expected an integer >= 1, got {cycles!r}")
    if duration_s is None:
        duration_s = (sched.cycle_s or 40.0) * cycles
    if not duration_s > 0:
        raise ValueError(f"duration_s: expected a value > 0, got {duration_s!r}")
    h = step_s or model.simulation.step_s
    run = new_run(logs_dir, kind=stage, parent=parent) if parent is not None else new_run(logs_dir, kind=stage)
    run.copy_model(model)
    if trajectory_path is not None:
        run.copy_input(trajectory_path, "trajectory.json")
    elif trajectory is not None:
        from optim import write_trajectory
        write_trajectory(run.file("trajectory.json"), trajectory.to_dict())

    wall0 = time.perf_counter()
    wind = Wind.from_model(model, seed=seed, duration_s=duration_s + 1.0, gusts=gusts)
    T0 = sched.tension(0.0)
    if full_trim is not None:       # no trajectory: start in the full model's trim state and hold it
        from .trim import build_at_trim
        ks = build_at_trim(model, full_trim, duration_s=duration_s + 1.0, wind=wind, step_s=h)
    else:
        ks = build(model, BuildOptions(aero=True, control=True, wind=wind, schedule=sched,
                                       initial_tether_tension_N=T0, step_s=h))
    sampler = _Sampler(ks, wind, exaggeration)
    writer = ChannelWriter(run.file("channels.parquet"), metadata={"run_id": run.run_id})
    rec = None
    if record:
        from .recording import SimRecorder
        rec = SimRecorder(run.path, run.run_id, exaggeration=exaggeration,
                          wing_triangles={s: wb.grid_triangles for s, wb in ks.wings.items()})
        rec.log_static(model=model)

    out_dt = model.simulation.output_step_s
    stride = max(1, int(round(out_dt / h)))
    n_steps = int(round(duration_s / h))
    state = {"k": 0, "status": "completed", "message": "", "t": 0.0, "e": {"p_net_W": 0.0, "p_tether_W": 0.0,
             "p_attitude_W": 0.0}, "last": None, "next_flush": FLUSH_EVERY_S, "next_print": 0.0, "rows": 0}
    interrupted = {"flag": False}
    energies = {"p_net_W": "e_net_J", "p_tether_W": "e_tether_J", "p_attitude_W": "e_attitude_J"}

    def flush(final: bool = False):
        cols, scene = sampler.take()
        if not cols:
            return
        t = cols["time_s"]
        last = state["last"]
        for p_name, e_name in energies.items():
            if last is None:
                cols[e_name] = _trapz_cumulative(t, cols[p_name])
            else:
                cols[e_name] = _trapz_cumulative(t, cols[p_name], last[e_name], last["time_s"], last[p_name])
        state["last"] = {k: float(v[-1]) for k, v in cols.items()}
        if sampler.warning:                 # the linear-validity warning, once per flight (issue 11)
            sys.stderr.write(("\n" if show_progress else "") + (f"{progress_label}: " if progress_label else "")
                             + sampler.warning + "\n")
            sys.stderr.flush()
            sampler.warning = None
        writer.append(cols)
        state["rows"] += len(t)
        if rec is not None:
            rec.add_samples(cols, scene)
            rec.flush()

    def check(t):
        """Stop on a non-finite or runaway state (at every sample: the solver itself fails on NaN loads)."""
        sd = ks.mbs.systemData
        for name, vec in (("ODE2 coordinates", sd.GetODE2Coordinates()), ("ODE2 velocities", sd.GetODE2Coordinates_t()),
                          ("aerodynamic/controller states", sd.GetODE1Coordinates())):
            if not np.all(np.isfinite(vec)):
                bad = int(np.flatnonzero(~np.isfinite(vec))[0])
                raise _Stop(f"NaN/inf in {name} (index {bad}) at t = {t:.4f} s")
        r, v, w = sampler.fl.last_fuselage()
        if not r[2] > 0:
            raise _Stop(f"kiteplane hit the ground (z = {r[2]:.2f} m) at t = {t:.4f} s")
        if np.linalg.norm(v) > 300.0:
            raise _Stop(f"fuselage speed {np.linalg.norm(v):.1f} m/s > 300 m/s at t = {t:.4f} s")
        if np.max(np.abs(w)) > 200.0:
            raise _Stop(f"fuselage angular rate {np.max(np.abs(w)):.1f} rad/s > 200 rad/s at t = {t:.4f} s")
        q = sd.GetODE2Coordinates()
        for side, wb in ks.wings.items():
            i = ks.mbs.GetNodeODE2Index(wb.node_modal)
            qe = q[i:i + sampler.fl.N]
            if np.max(np.abs(qe)) > 50.0:
                raise _Stop(f"{side} wing elastic coordinate |q_e| = {np.max(np.abs(qe)):.3g} m > 50 m at t = {t:.4f} s")

    def post_step(mbs, t_solver):
        try:
            if state["k"] == 0 and t_solver < 0.5 * h:
                return True              # Exudyn's first call: the initial state, sampled before the solve
            state["k"] += 1
            t = state["k"] * h           # the converged state at the end of step k (t_solver, on the exact grid)
            state["t"] = t
            if state["k"] % stride == 0:
                sampler.record(t)
                check(t)
                if t >= state["next_flush"] - 1e-9:
                    state["next_flush"] += FLUSH_EVERY_S
                    flush()
            if interrupt_at_s is not None and t >= interrupt_at_s:
                interrupted["flag"] = True
            if interrupted["flag"]:
                state["status"], state["message"] = "interrupted", f"interrupted at t = {t:.3f} s"
                return False
            if show_progress or progress_label:
                wall = time.perf_counter() - wall0
                if wall >= state["next_print"]:
                    state["next_print"] = wall + (10.0 if progress_label else 1.0)
                    rtf = t / max(wall, 1e-9)
                    eta = (duration_s - t) / max(rtf, 1e-9)
                    if progress_label:
                        sys.stderr.write(f"{progress_label}: t = {t:6.1f}/{duration_s:.0f} s, {rtf:4.2f}x real time, "
                                         f"ETA {eta:4.0f} s\n")
                        sys.stderr.flush()
                        return True
                    frac = t / duration_s
                    bar = "#" * int(30 * frac) + "-" * (30 - int(30 * frac))
                    sys.stderr.write(f"\r[{bar}] t = {t:6.1f}/{duration_s:.0f} s  {rtf:5.2f}x real time  ETA {eta:5.0f} s")
                    sys.stderr.flush()
            return True
        except _Stop as exc:
            state["status"], state["message"] = "diverged", str(exc)
            return False

    def on_sigint(signum, frame):
        interrupted["flag"] = True

    old = signal.signal(signal.SIGINT, on_sigint) if _main_thread() else None
    ks.flight.apply(0.0)                # loads at the start (the solver's initial accelerations)
    sampler.record(0.0)
    try:
        ks.mbs.SetPostStepUserFunction(post_step)
        s = ks.simulation_settings
        s.timeIntegration.startTime = 0.0
        s.timeIntegration.endTime = n_steps * h
        s.timeIntegration.numberOfSteps = n_steps
        with exudyn_output_to():
            try:
                ok = ks.mbs.SolveDynamic(s, solverType=exu.DynamicSolverType.GeneralizedAlpha)
            except (RuntimeError, ValueError, exu.ExudynException if hasattr(exu, "ExudynException") else RuntimeError):
                ok = False      # Exudyn raises when Newton fails (e.g. NaN loads); diagnosed below
        if not ok and state["status"] == "completed":
            state["status"] = "diverged"
            state["message"] = f"solver failed at t = {state['t'] + h:.4f} s: " + _diagnose(sampler.fl, state["t"] + h)
        if state["status"] == "completed" and interrupted["flag"]:
            state["status"], state["message"] = "interrupted", f"interrupted at t = {state['t']:.3f} s"
    except KeyboardInterrupt:
        state["status"], state["message"] = "interrupted", f"interrupted at t = {state['t']:.3f} s"
    finally:
        if old is not None:
            signal.signal(signal.SIGINT, old)
        try:
            flush(final=True)
        finally:
            writer.close()
            if rec is not None:
                rec.close()
        if show_progress:
            sys.stderr.write("\n")
    wall = time.perf_counter() - wall0
    from .channels import read_channels
    from .validity import validity_summary
    ch = read_channels(run.file("channels.parquet"))
    t = ch["time_s"]
    sim_t = float(t[-1]) if len(t) else 0.0
    e_net = float(ch["e_net_J"][-1]) if len(t) else 0.0
    cyc = sched.cycle_s or duration_s
    per_cycle = []
    if len(t):
        for c in range(int(math.ceil(sim_t / cyc - 1e-9))):
            a, b = c * cyc, min((c + 1) * cyc, sim_t)
            per_cycle.append(float(np.interp(b, t, ch["e_net_J"]) - np.interp(a, t, ch["e_net_J"])))
    summary = {
        "run_id": run.run_id, "run_dir": str(run.path), "status": state["status"], "message": state["message"],
        "duration_s": sim_t, "cycles": cycles, "seed": seed, "gusts": gusts, "schedule": sched.source,
        "average_net_power_W": e_net / sim_t if sim_t > 0 else 0.0, "net_energy_J": e_net,
        "energy_per_cycle_J": per_cycle,
        "average_tether_power_W": float(ch["e_tether_J"][-1]) / sim_t if sim_t > 0 else 0.0,
        "average_attitude_power_W": float(ch["e_attitude_J"][-1]) / sim_t if sim_t > 0 else 0.0,
        "peak_tension_N": float(ch["tension_N"].max()) if len(t) else 0.0,
        "wingtip_deflection_range_m": [float(ch["wingtip_deflection_m"].min()), float(ch["wingtip_deflection_m"].max())] if len(t) else [],
        "alpha_wing_range_rad": [float(min(ch[f"alpha_{n}_rad"].min() for n in ("wing_r1", "wing_r2", "wing_r3"))),
                                 float(max(ch[f"alpha_{n}_rad"].max() for n in ("wing_r1", "wing_r2", "wing_r3")))] if len(t) else [],
        "wing_clamp": model.wing.clamp, **validity_summary(ch, model),
        "samples": int(len(t)), "step_s": h, "wall_s": wall, "real_time_factor": sim_t / wall if wall > 0 else 0.0,
        **{k: v for k, v in provenance(model, seed).items() if k != "seed"},
    }
    run.write_summary(summary)
    return SimulationResult(summary, run.path, ch)


def _diagnose(fl, t: float) -> str:
    """Name the first non-finite state or load at the failing step (for the divergence message)."""
    from .aero import LOAD_POINT_NAMES
    sd = fl.ks.mbs.systemData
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


def _main_thread() -> bool:
    import threading
    return threading.current_thread() is threading.main_thread()
