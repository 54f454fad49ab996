"""The flight back end: one high-fidelity flight of the kiteplane, sampled into channels as it runs.

Entry points: :class:`Flight` (its start: the trim or the plan's; one build at that state; then :meth:`Flight.fly`
into a run folder) -> :class:`FlightOutcome`; :class:`FlightCallbacks` (how the caller follows and stops a flight);
:class:`kite_exudyn.flight.sampler.FlightSampler` (the converged state of a step -> channel columns and scene arrays).

A :class:`Flight` owns everything a flight needs: the schedule (trajectory or full-model trim), the wind, the
built Exudyn system (:mod:`kite_exudyn.flight.assembly`, flight loads from :mod:`kite_exudyn.flight.loads`), the sampler, the
channel writer (``channels.parquet``) and the rerun recorder (``recording.rrd``). :meth:`Flight.fly` runs one
:meth:`KiteSystem.solve` per chunk; its post-step function samples the converged state every
``simulation.output_step_s``, checks it for NaN and runaway states (the flight stops ``diverged`` with the
offending state named), polls ``callbacks.stop`` (``interrupted``), and every :data:`FLUSH_EVERY_S` simulated
seconds appends the samples to the chunk's Parquet part (``channels.parts/``, joined into ``channels.parquet`` when
the flight ends, whatever way) and hands them to the recording (:class:`kite_exudyn.flight.blueprint.RecordingPlan`
chooses which; sent every :data:`RECORD_FLUSH_SAMPLES`), so a flight that fails or is interrupted keeps its
results up to that moment. It never prints: progress and warnings go to the callbacks.

Length: the flight ends after exactly ``round(duration / h)`` steps (:func:`kite_exudyn.flight.assembly.solve_steps`),
solved in chunks (:meth:`Flight.chunks`: every cycle, or :data:`CHECKPOINT_HOLD_S` for a trim hold), each a fresh
solve from the state the last one ended in, with ``checkpoint.npz`` (:mod:`kite_exudyn.checkpoint`) written at
every chunk boundary; ``Flight.fly(resume=...)`` goes on from one, doing the same arithmetic as a flight never
stopped. Memory: the flight keeps its running totals (:class:`kite_exudyn.totals.FlightTotals`) and at most one
chunk's Parquet metadata, not its channels.

Power (paper eq. 36 and the attitude power of Section V): ``p_tether_W`` = tether tension at the kite x
reel-out speed (the paper's |f_T| r theta_dot), ``p_attitude_W`` = -tau_c . omega_f, ``p_net_W`` their sum;
the ``e_*_J`` energies are running trapezoidal integrals of the sampled powers.
"""

from __future__ import annotations


import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable, Mapping

import numpy as np

from ..trajectory import planned_path

from ..actuation import SurfaceActuation
from .assembly import BuildOptions, BuildState, build
from ..channels import ChannelWriter, ChannelsOnDisk, merge_channel_files
from ..checkpoint import Checkpoint, CheckpointError, check_identity, read_checkpoint, write_checkpoint
from ..params import Model
from .blueprint import RecordingPlan
from .recorder_process import RecorderClient
from .recording import SimRecorder
from ..schedule import Schedule, flight_chunks
from ..totals import FlightTotals
from .tracking import TRACKING_MODES, LQRTracker, TrackingError, TrackingOptions
from .trim import trim_full_model
from ..wind import Wind
from ..energy import running_trapezoid
from .sampler import ENERGIES, Diverged, FlightSampler
from .extension import attach_probe, extend_system
from ..engine import load_exudyn

__all__ = ['FLUSH_EVERY_S', 'RECORD_FLUSH_SAMPLES', 'CHECKPOINT_HOLD_S', 'PARTS_DIR', 'flight_identity', 'flight_chunks', 'FlightCallbacks', 'FlightOutcome', 'Flight', 'trim_schedule', 'trajectory_schedule',
           'trajectory_start']

#: simulated seconds between two appends to channels.parquet / flushes of the recording
FLUSH_EVERY_S = 2.0
#: the recording is sent to its file when this many samples are buffered (10 s at the full 50 Hz): every send adds
#: an index entry per entity that rerun keeps in memory until the file is closed (~0.1 MB a send, measured), so a
#: long flight sends seldom; a killed flight's recording ends up to this many samples before its channels
RECORD_FLUSH_SAMPLES = 500
#: simulated seconds between two checkpoints of a trim hold (a trajectory's flight checkpoints at every cycle end)
CHECKPOINT_HOLD_S = 40.0
#: the folder (in the run folder) of the flight's channel files, one per chunk, joined into channels.parquet at the end
PARTS_DIR = "channels.parts"


def trim_schedule(model: Model):
    """(Schedule, FullTrim): constant inputs that hold the full kiteplane still at the initial position
    (:func:`kite_exudyn.flight.trim.trim_full_model`: all surfaces, deflected wings, tether, gravity)."""
    tr = trim_full_model(model)
    th, T = float(tr.theta_rad), float(tr.tension_N)
    return Schedule.constant(th, T, source=f"full-model trim theta = {math.degrees(th):.3f} deg, T = {T:.2f} N"), tr


def trajectory_schedule(traj) -> Schedule:
    """Piecewise-linear desired attitude and winch force from a trajectory, repeated periodically."""
    return Schedule.from_trajectory(traj, periodic=True)


def trajectory_start(model: Model, traj, schedule: Schedule) -> BuildState:
    """The state a trajectory's flight is built at: a periodic plan's own initial state (position, velocity and
    attitude at t = 0, which it returns to every cycle; a planar plan's x, roll and yaw are 0), else the model's
    initial pose at rest; the tether at the schedule's winch force at t = 0."""
    start = BuildState.of(model)
    if getattr(traj, "periodic", False):
        start = replace(start, position_m=(float(traj.x_m[0]), float(traj.y_m[0]), float(traj.z_m[0])),
                        roll_rad=float(traj.roll_rad[0]), pitch_rad=float(traj.pitch_rad[0]),
                        yaw_rad=float(traj.yaw_rad[0]),
                        velocity_m_s=(float(traj.xdot_m_s[0]), float(traj.ydot_m_s[0]), float(traj.zdot_m_s[0])))
    return replace(start, tether_tension_N=schedule.tension(0.0))


@dataclass(frozen=True)
class FlightCallbacks:
    """How the caller follows and stops a running flight (all optional; the flight itself never prints).

    - ``progress(t_s, duration_s, wall_s)``: after every sample (50 per simulated second); throttle inside.
    - ``warning(message)``: a one-line warning, e.g. the linear-validity or the angle-of-attack monitor's, each
      once per flight.
    - ``stop(t_s) -> bool``: polled after every sample; True ends the flight with status ``interrupted``
      (the command layer's Ctrl-C flag, :class:`kite_exudyn.reporting.StopOnSigint`; tests stop at a time).

    >>> cb = FlightCallbacks(stop=lambda t_s: t_s >= 1.0)     # end the flight at t = 1 s
    >>> cb.stop(0.5), cb.stop(1.0)
    (False, True)
    """

    progress: Callable[[float, float, float], None] | None = None
    warning: Callable[[str], None] | None = None
    stop: Callable[[float], bool] | None = None


@dataclass
class FlightOutcome:
    """What a flight produced: ``status`` (completed | diverged | interrupted), a one-line ``message``,
    the channels (``channels.parquet``, read lazily: :class:`kite_exudyn.channels.ChannelsOnDisk`), the running
    totals its summary is made of (:class:`kite_exudyn.totals.FlightTotals`) and the wall time (s; with a resume,
    the flight's wall time before it too)."""

    status: str
    message: str
    channels: Mapping[str, np.ndarray] = field(repr=False)
    wall_s: float
    totals: FlightTotals = field(repr=False, default=None)
    #: surfaces mode: the allocation's figures (:meth:`kite_exudyn.actuation.SurfaceActuation.summary`), else None
    surfaces: dict | None = None
    #: this process's CPU time of this flying (s; without a resumed flight's part before, and without the
    #: recording process's)
    cpu_s: float = 0.0

    @property
    def sim_time_s(self) -> float:
        return self.totals.t_s if self.totals is not None else 0.0


class Flight:
    """One high-fidelity flight: the schedule, the wind, the built system and its sampler, ready to fly.

    ``Flight(model, trajectory=None, cycles=1, duration_s=None, seed=0, gusts=True, step_s=None,
    checkpoint_every_s=None)``: with a trajectory (an :class:`optim.Trajectory`) the attitude and winch-force
    schedule repeats it ``cycles`` times (``duration_s`` defaults to cycles x its period); without one the kiteplane
    starts in the full model's trim and holds its inputs (40 s per cycle by default). ``seed`` draws the gusts
    (:class:`kite_exudyn.wind.Wind`). A periodic plan (``trajectory.periodic``) is flown from its own initial state
    (position, velocity, pitch at t = 0), which it returns to every cycle. ``tracking``: 'none' (the paper's
    protocol: the schedule played back, the default) or 'lqr' (:class:`kite_exudyn.flight.tracking.LQRTracker` corrects
    the commanded pitch, roll and winch force at ``tracking_options.rate_hz`` from the post-step function; an
    :class:`LQRTracker` may be passed; its state rides in the checkpoints). The flight is solved in chunks of ``checkpoint_every_s`` (default: the
    trajectory's period, :data:`CHECKPOINT_HOLD_S` for a trim hold), each a fresh solve from the state the previous
    one ended in, with a checkpoint at every chunk boundary (:meth:`fly`). Raises :class:`ValueError` naming
    ``cycles``, ``duration_s`` or ``checkpoint_every_s`` when they are out of range,
    :class:`~kite_exudyn.flight.tracking.TrackingError` when tracking has nothing to track.

    ``extra_states`` ({name: (save() -> JSON-able, load(obj))}) is where features with states of their own outside
    Exudyn's coordinates (a tracking loop, servos) hook into the checkpoints.

    ``extend``: ``extend(ks) -> probe | None``, your own items in the built system (:mod:`kite_exudyn.flight.extension`:
    called after the build, before the first solve; the probe's values become channels of every sample).
    """

    def __init__(self, model: Model, *, trajectory=None, cycles: int = 1, duration_s: float | None = None,
                 seed: int = 0, gusts: bool = True, step_s: float | None = None,
                 checkpoint_every_s: float | None = None, tracking=None,
                 tracking_options: TrackingOptions | None = None, extend=None):
        wall0, cpu0 = time.perf_counter(), time.process_time()
        if cycles < 1:
            raise ValueError(f"cycles: expected an integer >= 1, got {cycles!r}")
        self.tracker = None
        if isinstance(tracking, LQRTracker):
            self.tracker = tracking
        elif tracking not in (None, "none"):
            if tracking != "lqr":
                raise TrackingError(f"tracking: expected one of {', '.join(TRACKING_MODES)}, got {tracking!r}")
            self.tracker = LQRTracker.from_trajectory(trajectory, tracking_options)
        self.full_trim = None
        if trajectory is not None:
            self.schedule = trajectory_schedule(trajectory)
            start = trajectory_start(model, trajectory, self.schedule)
        else:
            self.schedule, self.full_trim = trim_schedule(model)
            start = self.full_trim.state()
        if duration_s is None:
            duration_s = (self.schedule.cycle_s or 40.0) * cycles
        if not duration_s > 0:
            raise ValueError(f"duration_s: expected a value > 0, got {duration_s!r}")
        self.model, self.trajectory, self.cycles, self.seed, self.gusts = model, trajectory, cycles, seed, gusts
        self.duration_s = float(duration_s)
        self.step_s = float(step_s or model.simulation.step_s)
        every = checkpoint_every_s if checkpoint_every_s is not None else (self.schedule.cycle_s or CHECKPOINT_HOLD_S)
        if not every >= self.step_s:
            raise ValueError(f"checkpoint_every_s: expected a time >= the step {self.step_s:g} s, got {every!r}")
        self.checkpoint_every_s = float(every)
        self.extra_states: dict[str, tuple[Callable[[], object], Callable[[object], None]]] = {}
        if self.tracker is not None:
            self.extra_states["tracking"] = (self.tracker.state, self.tracker.restore)
        self._chunks = flight_chunks(self.n_steps, self.step_s, self.checkpoint_every_s)
        a, b = self._chunks[0]               # the first chunk's steps
        self.wind = Wind.from_model(model, seed=seed, duration_s=self.duration_s + 1.0, gusts=gusts)
        if self.wind.gusts:                  # the gusts are tabled per chunk (fly): the first chunk's for the build
            self.wind.window(a * self.step_s, b * self.step_s)
        # the one system of the flight, its items created at the start state
        # a tracker that corrects the yaw writes the load pass's schedule table in place (the compiled pass binds the
        # table once, :meth:`FlightLoads._pre_newton_closure`): the load pass gets its own copy of the table
        load_schedule = self.schedule
        if self.tracker is not None and self.tracker.corrects_yaw:
            load_schedule = replace(self.schedule, table=np.array(self.schedule.table, dtype=float))
            load_schedule.table.setflags(write=True)        # its own array (a Schedule's table is read-only)
        self.ks = build(model, BuildOptions(aero=True, control=True, wind=self.wind, schedule=load_schedule,
                                            step_s=self.step_s), start)
        probe = extend_system(self.ks, extend) if extend is not None else None     # the caller's own items
        #: surfaces mode (control.actuation = "surfaces"): the control-step function of allocation and servos
        self.actuation = (SurfaceActuation(self.ks.flight, model, self.step_s)
                          if model.control.actuation == "surfaces" else None)
        self.sampler = FlightSampler(self.ks, self.wind, self.actuation)
        if probe is not None:                # its channels checked at the built state, then sampled with the rest
            attach_probe(self.sampler, probe)
        if self.actuation is not None:       # its servos and command go into the checkpoints
            self.extra_states["surfaces"] = (self.actuation.save, self.actuation.load)
        self.build_s = time.perf_counter() - wall0     # wall time of the wind, trim and build (s)
        self.build_cpu_s = time.process_time() - cpu0  # and this process's CPU time for them (s)

    @property
    def cycle_s(self) -> float:
        """The period of one cycle (s): the trajectory's, or the whole flight for a trim hold."""
        return self.schedule.cycle_s or self.duration_s

    @property
    def n_steps(self) -> int:
        """The flight's number of steps: it ends after exactly this many (never by comparing times)."""
        return max(1, int(round(self.duration_s / self.step_s)))

    def chunks(self) -> list[tuple[int, int]]:
        """The flight's chunks as (first step, end step) pairs: boundaries at multiples of the checkpoint
        interval in steps, the last chunk ending at :attr:`n_steps` (:func:`kite_exudyn.schedule.flight_chunks`,
        fixed when the flight is made)."""
        return list(self._chunks)

    def identity(self) -> dict:
        """What this flight is, as a checkpoint records it (a resume must match every field)."""
        return flight_identity(self.model, self.trajectory, cycles=self.cycles, duration_s=self.duration_s,
                               seed=self.seed, gusts=self.gusts, step_s=self.step_s,
                               checkpoint_every_s=self.checkpoint_every_s)

    # -- checkpoints ---------------------------------------------------------------------------------------------
    def _checkpoint(self, k: int, chunk: int, totals: FlightTotals, flow: dict, wall_s: float) -> Checkpoint:
        exu = load_exudyn()
        identity = self.identity()
        state = self.ks.mbs.systemData.GetSystemState(exu.ConfigurationType.Current)
        t = k * self.step_s
        wind = {"seed": self.wind.seed, "gusts": self.wind.gusts, "gust_s": None, "gust_m_s": None}
        if self.wind.gusts:                  # where the flight is in its gust sequence (and the value there)
            wind.update(gust_s=int((t - self.wind.t_min_s) // self.wind._h), gust_m_s=self.wind.gust(t).tolist())
        meta = {"identity": identity, "step": k, "time_s": t, "chunk": chunk, "totals": totals.state(),
                "flow": flow, "validity_warning": self.sampler.warning, "alpha_warning": self.sampler.alpha_warning,
                "wind": wind, "wall_s": wall_s,
                "extra": {name: save() for name, (save, _) in self.extra_states.items()}}
        return Checkpoint(meta, {f"state{i}": np.asarray(a, float) for i, a in enumerate(state)})

    def _restore(self, ck: Checkpoint) -> None:
        """Put the checkpoint's state into the built system (Exudyn's initial and current configurations).

        The one place a flight writes a state vector after assembly, on purpose: the checkpoint is Exudyn's whole
        system state (ODE2 coordinates and velocities, the ODE1 states, the joints' Lagrange multipliers, data),
        the vector an uninterrupted flight carries from one chunk into the next (:meth:`KiteSystem.solve` copies
        it from the current into the initial configuration). Items take no Lagrange multipliers at creation, and
        the loads read coordinates relative to the nodes' reference values of the flight's start, so restoring
        this vector into the system built at the start is what makes a resume bit-identical."""
        exu = load_exudyn()
        sd = self.ks.mbs.systemData
        ref = sd.GetSystemState(exu.ConfigurationType.Current)
        state = [ck.arrays.get(f"state{i}") for i in range(len(ref))]
        for i, (a, b) in enumerate(zip(state, ref)):
            if a is None or a.shape != np.asarray(b).shape:
                raise CheckpointError(f"checkpoint: system state {i} has shape {None if a is None else a.shape}, "
                                      f"the built system {np.asarray(b).shape}")
        for cfg in (exu.ConfigurationType.Initial, exu.ConfigurationType.Current):
            sd.SetSystemState([a.copy() for a in state], cfg)
        self.sampler.warning = ck.meta.get("validity_warning")
        self.sampler.alpha_warning = ck.meta.get("alpha_warning")
        for name, (_, load) in self.extra_states.items():
            load(ck.meta["extra"].get(name))

    def check_resume(self, run_dir: str | Path) -> Checkpoint:
        """The run folder's checkpoint, checked against this flight (identity, wind); :class:`CheckpointError`
        (one line naming what does not match) otherwise. Reads only: nothing in the folder changes."""
        ck = read_checkpoint(run_dir)
        check_identity(ck, self.identity(), str(run_dir))
        k = ck.meta.get("step")
        if not isinstance(k, int) or not 0 <= k < self.n_steps or k not in {a for a, _ in self.chunks()}:
            raise CheckpointError(f"{run_dir}: checkpoint step {k!r} is not a chunk boundary of this flight")
        w = ck.meta.get("wind", {})
        if self.wind.gusts and w.get("gust_m_s") != self.wind.gust(k * self.step_s).tolist():
            raise CheckpointError(f"{run_dir}: the gusts at t = {k * self.step_s:g} s differ from the checkpoint's "
                                  "(a different wind model)")
        parts = Path(run_dir) / PARTS_DIR
        if not (Path(run_dir) / "channels.parquet").is_file() and not parts.is_dir():
            raise CheckpointError(f"{run_dir}: no channels (channels.parquet or {PARTS_DIR}/) to continue")
        return ck

    def _channels_before(self, run_dir: Path, ck: Checkpoint) -> int:
        """Make the channel parts hold exactly the rows up to the checkpoint; returns the next part number."""
        parts_dir = run_dir / PARTS_DIR
        t_ck = ck.meta["time_s"]
        done = ck.meta["flow"]["parts"]
        if parts_dir.is_dir():               # killed: the parts of the chunks before the checkpoint are whole
            for p in sorted(parts_dir.glob("*.parquet")):
                if int(p.stem) >= done:
                    p.unlink()
            return done
        parts_dir.mkdir()                    # stopped and joined: the rows up to the checkpoint become part 0
        merge_channel_files([run_dir / "channels.parquet"], parts_dir / f"{0:05d}.parquet", until_s=t_ck)
        return 1

    # -- the flight ----------------------------------------------------------------------------------------------
    def fly(self, run_dir: str | Path, run_id: str, *, record: bool = True, exaggeration: float = 1.0,
            callbacks: FlightCallbacks | None = None, record_rate_hz: float | None = None,
            resume: Checkpoint | None = None, recording_process: bool = True) -> FlightOutcome:
        """Fly once into ``run_dir``: ``channels.parquet`` (and ``recording.rrd`` when ``record``), written as
        the flight goes and closed on every exit path, Ctrl-C included, and ``checkpoint.npz`` at every chunk
        boundary. ``record_rate_hz``: the recording's rate after its full-rate start
        (:class:`kite_exudyn.flight.blueprint.RecordingPlan`). ``resume``: a checkpoint of this run folder
        (:meth:`check_resume`): the flight goes on from it, into the same files. Returns the :class:`FlightOutcome`.

        Each chunk is one solve of exactly its number of steps from the state the last one ended in, so a flight
        resumed from a checkpoint does the same arithmetic as one that was never stopped."""
        cb = callbacks or FlightCallbacks()
        run_dir = Path(run_dir)
        ks, sampler, h = self.ks, self.sampler, self.step_s
        wall0, cpu0 = time.perf_counter(), time.process_time()
        stride = max(1, int(round(self.model.simulation.output_step_s / h)))
        plan = RecordingPlan.for_flight(self.duration_s, stride * h, record_rate_hz)
        chunks = self.chunks()
        parts_dir = run_dir / PARTS_DIR
        if resume is None:
            totals, c0 = FlightTotals(self.cycle_s, alpha_limit_rad=sampler.alpha_limit_rad), 0
            flow = {"next_flush": FLUSH_EVERY_S, "warned": [], "parts": 0, "resumes": 0}
            wall_before = 0.0
            parts_dir.mkdir(parents=True, exist_ok=True)
        else:
            totals = FlightTotals.from_state(resume.meta["totals"])
            flow = dict(resume.meta["flow"], resumes=resume.meta["flow"]["resumes"] + 1)
            wall_before = float(resume.meta["wall_s"])
            c0 = [a for a, _ in chunks].index(resume.meta["step"])
            self._restore(resume)
            flow["parts"] = self._channels_before(run_dir, resume)
        rec = None
        if record:
            name = None if resume is None else f"recording.from-{resume.meta['time_s']:.0f}s.rrd"
            recorder = RecorderClient if recording_process else SimRecorder
            rec = recorder(run_dir, run_id, exaggeration=exaggeration, file_name=name, plan=plan,
                           wing_triangles={s: wb.grid_triangles for s, wb in ks.wings.items()})
            rec.log_static(model=self.model)
            if self.trajectory is not None:          # the plan beside the flown trail
                tt = np.linspace(self.trajectory.t_s[0], self.trajectory.t_s[-1], 401)
                rec.log_planned_path(planned_path(self.trajectory, tt, periodic=False))
        tracker = self.tracker
        t_stride = max(1, int(round(tracker.dt / h))) if tracker is not None else 0
        if tracker is not None and abs(t_stride * h - tracker.dt) > 1e-9 * tracker.dt:
            raise TrackingError(f"tracking rate {1 / tracker.dt:g} Hz: its period must be a whole number of steps "
                                f"of {h:g} s")
        fl = ks.flight

        def hold():
            """The tracker's held correction into the load pass (after an update, a restore or a rebind)."""
            droll, dpitch, dT = tracker.corrections()
            fl.set_corrections(dpitch, dT, tracker.load_bounds, roll_rad=droll)
            if tracker.corrects_yaw:         # the yaw correction rides in the load pass's schedule table, in place
                fl.schedule.table[:, 3] = self.schedule.table[:, 3] + tracker.yaw_correction()

        def track(t):
            r, v, _ = fl.last_fuselage()
            tracker.update(t, tracker.measure(r, v))
            hold()
        st = {"k": chunks[c0][0], "status": "completed", "message": ""}
        writer: list[ChannelWriter] = []     # the current part's writer only (a closed one is dropped: memory)

        def open_part():
            writer[:] = [ChannelWriter(parts_dir / f"{flow['parts']:05d}.parquet", metadata={"run_id": run_id})]
            flow["parts"] += 1

        def flush():
            cols, scene = sampler.take()
            if not cols:
                return
            t, last = cols["time_s"], totals.last
            for p_name, e_name in ENERGIES.items():
                cols[e_name] = (running_trapezoid(t, cols[p_name]) if last is None else
                                running_trapezoid(t, cols[p_name], last[e_name], last["time_s"], last[p_name]))
            totals.add(cols)
            # the linear-validity and the angle-of-attack monitors' warnings, each once per flight
            for key, line in (("wing", sampler.warning), ("alpha", sampler.alpha_warning)):
                if line is not None and key not in flow["warned"]:
                    flow["warned"].append(key)
                    if cb.warning is not None:
                        cb.warning(line)
            writer[-1].append(cols)
            if rec is not None:
                keep = plan.keep(t, h * stride)
                if keep.any():
                    rec.add_samples(*_select(cols, scene, keep))
                if rec.pending >= RECORD_FLUSH_SAMPLES:
                    rec.flush()

        def post_step(mbs, t_solver):
            st["k"] += 1
            t = st["k"] * h                  # the converged state at the end of step k, on the exact grid
            if t_stride and st["k"] % t_stride == 0:
                track(t)                     # the outer loop: corrections held until its next update
            if st["k"] % stride:
                if act is not None:
                    act.step(st["k"], t)
                return True
            sampler.record(t)
            if act is not None:              # after the sample: it records the command in force up to t
                act.step(st["k"], t)
            try:
                sampler.check(t)
            except Diverged as exc:
                st["status"], st["message"] = "diverged", str(exc)
                return False
            if t >= flow["next_flush"] - 1e-9:
                flow["next_flush"] += FLUSH_EVERY_S
                flush()
            if cb.progress is not None:
                cb.progress(t, self.duration_s, time.perf_counter() - wall0)
            if cb.stop is not None and cb.stop(t):
                st["status"], st["message"] = "interrupted", f"interrupted at t = {t:.3f} s"
                return False
            return True

        act = self.actuation

        def checkpoint(c):
            write_checkpoint(run_dir, self._checkpoint(st["k"], c, totals, flow,
                                                       wall_before + time.perf_counter() - wall0))

        try:
            open_part()
            if resume is None:
                ks.flight.apply(0.0)         # loads at the start (the solver's initial accelerations)
                if tracker is not None:
                    track(0.0)
                    ks.flight.apply(0.0)
                sampler.record(0.0)
                if act is not None:          # the first control step's allocation, from the initial state
                    act.step(0, 0.0)
                checkpoint(0)
            for c in range(c0, len(chunks)):
                a, b = chunks[c]
                if self.wind.gusts:          # this chunk's gust table (the whole flight's bits)
                    ks.flight.set_wind_table(*self.wind.window(a * h, b * h))
                if tracker is not None:
                    hold()                   # a resumed or re-assembled system gets the held correction back
                ok = ks.solve(b * h, start_time_s=a * h, step_s=h, post_step=post_step)
                if st["status"] != "completed":
                    break
                if not ok:
                    t_fail = (st["k"] + 1) * h
                    st["status"] = "diverged"
                    st["message"] = f"solver failed at t = {t_fail:.4f} s: " + sampler.diagnose(t_fail)
                    break
                if c + 1 < len(chunks):      # a chunk boundary: its channels closed in their part, then the state
                    flush()
                    writer[-1].close()
                    open_part()
                    checkpoint(c + 1)
        except KeyboardInterrupt:
            st["status"], st["message"] = "interrupted", f"interrupted at t = {st['k'] * h:.3f} s"
        finally:
            try:
                flush()
            finally:
                writer[-1].close()
                if rec is not None:
                    rec.close()
                parts = sorted(parts_dir.glob("*.parquet"))
                if parts:                    # the parts joined into channels.parquet (one part: renamed)
                    merge_channel_files(parts, run_dir / "channels.parquet")
                for p in parts:
                    p.unlink(missing_ok=True)
                parts_dir.rmdir()
        return FlightOutcome(st["status"], st["message"], ChannelsOnDisk(run_dir / "channels.parquet"),
                             wall_before + time.perf_counter() - wall0, totals,
                             act.summary() if act is not None else None, time.process_time() - cpu0)


def flight_identity(model: Model, trajectory=None, *, cycles: int = 1, duration_s: float | None = None, seed: int = 0,
                    gusts: bool = True, step_s: float | None = None, checkpoint_every_s: float | None = None) -> dict:
    """The identity of the :class:`Flight` these arguments make (its defaults applied), without building it:
    model and trajectory hashes, seed, gusts, duration, step, cycles, checkpoint interval."""
    import hashlib
    import json
    cycle = None
    traj = None
    if trajectory is not None:
        cycle = trajectory_schedule(trajectory).cycle_s
        traj = hashlib.sha256(json.dumps(trajectory.to_dict(), sort_keys=True, default=float).encode()).hexdigest()
    duration = float(duration_s if duration_s is not None else (cycle or 40.0) * cycles)
    every = checkpoint_every_s if checkpoint_every_s is not None else (cycle or CHECKPOINT_HOLD_S)
    return {"model_sha256": getattr(model, "sha256", None), "trajectory_sha256": traj, "seed": seed,
            "gusts": bool(gusts), "duration_s": duration, "step_s": float(step_s or model.simulation.step_s),
            "cycles": cycles, "checkpoint_every_s": float(every)}


def _select(cols: dict, scene: dict | None, keep: np.ndarray):
    """The samples ``keep`` (a boolean mask) of a batch of channel columns and its scene arrays."""
    out = {k: v[keep] for k, v in cols.items()}
    if scene is None:
        return out, None
    sub = {}
    for key, v in scene.items():
        sub[key] = {s: a[keep] for s, a in v.items()} if isinstance(v, dict) else v[keep]
    return out, sub
