"""High-fidelity flight of the kiteplane over a trajectory: the front end, one run folder per flight.

Entry points: :func:`simulate` (model, trajectory, ...) -> :class:`SimulationResult` (``summary`` a
:class:`FlightSummary`, ``channels`` arrays by name); :func:`flight_summary` (the summary of a flight's
channels); :func:`trim_schedule` and :func:`trajectory_schedule` (from :mod:`kite_exudyn.flight`).

:func:`simulate` makes the run folder ``<logs_dir>/<run-id>/`` (or ``<parent>/<stage>/``), copies its inputs
(model, trajectory), flies one :class:`kite_exudyn.flight.flight.Flight` into it and writes ``summary.json``, built from
the flight's running totals (:class:`kite_exudyn.totals.FlightTotals`), on every exit path; ``resume=RUN_DIR``
continues a stopped flight from its last checkpoint into its folder. It never prints, never installs signal handlers and never decides
exit codes: progress, warnings and the stop request come in as :class:`FlightCallbacks`; a flight that did not
complete is a result with ``status`` ``diverged`` or ``interrupted`` (``raise_for_status()`` turns it into
:class:`~kite_exudyn.errors.FlightDiverged` / :class:`~kite_exudyn.errors.Interrupted`).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from ..channels import read_channel_metadata
from ..checkpoint import CheckpointError, check_identity, read_checkpoint
from ..closure import cycle_closure
from ..errors import FlightDiverged
from .flight import (PARTS_DIR, Flight, flight_identity, FlightCallbacks, FlightOutcome, trajectory_schedule, trim_schedule)
from ..params import Model
from ..runs import RunDir, RunResult, new_run, provenance, write_json_atomic

__all__ = ["FlightSummary", "SimulationResult", "simulate", "resume_folder", "check_resume", "flight_summary", "FlightCallbacks",
           "trim_schedule", "trajectory_schedule"]


@dataclass(frozen=True)
class FlightSummary(Mapping):
    """The summary of one flight (``summary.json``; its keys are these fields, in this order).

    Energies are trapezoidal integrals of the sampled powers (J), so they equal the channels' integrals;
    ``energy_per_cycle_J`` splits ``e_net_J`` at multiples of the cycle period. The ``*wing*`` and ``linear_*``
    fields are the linear-validity monitor's (:func:`kite_exudyn.validity.validity_summary`), the ``*alpha*``,
    ``attached_flow_*`` and ``stall`` fields the angle-of-attack monitor's
    (:func:`kite_exudyn.attached_flow.attached_flow_summary`); the last five the
    reproducibility record (:func:`kite_exudyn.runs.provenance`). Reads like the JSON dict too
    (``summary["status"]``, ``dict(summary)``).
    """

    run_id: str
    run_dir: str
    status: str                      # completed | diverged | interrupted
    message: str
    duration_s: float                # simulated time reached
    cycles: int
    seed: int
    gusts: bool
    schedule: str                    # where the attitude/winch schedule came from
    tracking: str                    # none (the schedule played back) | lqr (kite_exudyn.flight.tracking)
    tracking_rate_hz: float | None
    tracking_wall_s: float           # wall time spent in the tracker's updates (s), and its share of the flight's
    tracking_wall_fraction: float
    average_net_power_W: float
    net_energy_J: float
    energy_per_cycle_J: list
    cycle_energy_J: list             # closure (kite_exudyn.closure.cycle_closure): per cycle
    cycle_tether_change_m: list
    cycle_end_offset_m: list
    cycle_end_tether_offset_m: list
    closed_cycles: int
    closure_tolerance: dict
    energy_trend_per_cycle: float | None
    closure_cycles: list
    average_tether_power_W: float
    average_attitude_power_W: float
    peak_tension_N: float
    wingtip_deflection_range_m: list
    alpha_wing_range_rad: list
    wing_clamp: str
    max_wing_deflection_ratio: float | None
    max_wing_slope_rad: float | None
    linear_wing_valid: bool | None
    linear_wing_threshold_ratio: float
    linear_wing_note: str
    linear_error_at_peak: float | None
    wing_clamp_to_free_edge_m: float
    peak_wing_load_N: float | None
    linear_limit_load_N: float
    max_alpha_rad: dict | None
    alpha_beyond_range_s: float | None
    alpha_beyond_range_by_group_s: dict | None
    attached_flow_valid: bool | None
    alpha_attached_max_rad: float
    attached_flow_note: str
    stall: str
    samples: int
    step_s: float
    wall_s: float
    real_time_factor: float
    actuation: str                   # control.actuation: torque | surfaces
    attitude_error_rms_rad: float    # rms of the attitude_error_rad channel
    surfaces: dict | None            # surfaces mode: the allocation's figures (kite_exudyn.actuation), else None
    model_file: str | None
    model_sha256: str | None
    model_bases: list
    package_versions: dict
    git_revision: str | None
    #: this process's CPU time of the build and the flight (s; on a shared machine steadier than ``wall_s``;
    #: a recording process's own CPU time is not in it, nor a resumed flight's before the resume)
    cpu_s: float = 0.0

    def to_json(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def __getitem__(self, key: str):
        if key not in self.__dataclass_fields__:
            raise KeyError(key)
        return getattr(self, key)

    def __iter__(self):
        return iter(self.__dataclass_fields__)

    def __len__(self) -> int:
        return len(self.__dataclass_fields__)


def flight_summary(flight: Flight, outcome: FlightOutcome, run_id: str, run_dir: str | Path) -> FlightSummary:
    """The :class:`FlightSummary` of a flown :class:`Flight` from its running totals (the channels stay on disk)."""
    tot, model = outcome.totals, flight.model
    n = tot.samples
    sim_t = outcome.sim_time_s
    last = tot.last or {}
    e_net = float(last.get("e_net_J", 0.0))
    # closure from the running totals' cycle-boundary values; from the channels on disk only after a resume from a
    # checkpoint without them (six whole columns: ~200 MB for a day)
    clo = tot.closure()
    ch = outcome.channels
    if clo is not None:
        pass
    elif n >= 2 and all(k in ch for k in ("time_s", "tether_length_m", "r_x_m", "r_y_m", "r_z_m", "e_net_J")):
        clo = cycle_closure(ch["time_s"], ch["tether_length_m"],
                            np.column_stack([ch["r_x_m"], ch["r_y_m"], ch["r_z_m"]]), ch["e_net_J"], flight.cycle_s)
    else:
        clo = cycle_closure(np.zeros(0), [], np.zeros((0, 3)), [], flight.cycle_s)
    closure = {k: clo[k] for k in ("cycle_energy_J", "cycle_tether_change_m", "cycle_end_offset_m",
                                   "cycle_end_tether_offset_m", "closed_cycles", "closure_tolerance",
                                   "energy_trend_per_cycle")}

    def per_s(name):
        return float(last[name]) / sim_t if sim_t > 0 else 0.0

    prov = provenance(model, flight.seed)
    trk = flight.tracker
    wall = flight.build_s + outcome.wall_s
    trk_wall = (trk.wall_s + trk.design_s) if trk is not None else 0.0
    return FlightSummary(
        run_id=run_id, run_dir=str(run_dir), status=outcome.status, message=outcome.message, duration_s=sim_t,
        cycles=flight.cycles, seed=flight.seed, gusts=flight.gusts, schedule=flight.schedule.source,
        tracking="lqr" if trk is not None else "none", tracking_rate_hz=trk.options.rate_hz if trk is not None else None,
        tracking_wall_s=trk_wall, tracking_wall_fraction=trk_wall / wall if wall > 0 else 0.0,
        average_net_power_W=e_net / sim_t if sim_t > 0 else 0.0, net_energy_J=e_net, energy_per_cycle_J=tot.per_cycle_J(),
        **closure, closure_cycles=clo["cycles"],
        average_tether_power_W=per_s("e_tether_J"), average_attitude_power_W=per_s("e_attitude_J"),
        peak_tension_N=tot.peak_tension_N if n else 0.0,
        wingtip_deflection_range_m=list(tot.tip_range_m) if n else [],
        alpha_wing_range_rad=list(tot.alpha_range_rad) if n else [],
        wing_clamp=model.wing.clamp, **tot.validity.summary(model), **tot.attached_flow.summary(model),
        samples=int(n), step_s=flight.step_s, wall_s=flight.build_s + outcome.wall_s,
        real_time_factor=sim_t / (flight.build_s + outcome.wall_s),
        actuation=model.control.actuation,
        attitude_error_rms_rad=tot.attitude_error_rms_rad,
        surfaces=outcome.surfaces,
        **{k: v for k, v in prov.items() if k != "seed"}, cpu_s=flight.build_cpu_s + outcome.cpu_s)


@dataclass
class SimulationResult(RunResult):
    """Typed result of a flight: its :class:`FlightSummary`, run folder and channels (arrays by name, read from
    ``channels.parquet`` when first asked for: :class:`kite_exudyn.channels.ChannelsOnDisk`)."""

    FAILURE = FlightDiverged

    summary: FlightSummary
    run_dir: Path
    channels: Mapping[str, np.ndarray] = field(repr=False)

    @property
    def average_net_power_W(self) -> float:
        return self.summary.average_net_power_W



def simulate(model: Model, *, trajectory=None, cycles: int = 1, duration_s: float | None = None, seed: int = 0,
             gusts: bool = True, step_s: float | None = None, logs_dir: str | Path = "logs", parent=None,
             stage: str = "simulate", record: bool = True, exaggeration: float = 1.0,
             trajectory_path: str | Path | None = None, callbacks: FlightCallbacks | None = None,
             record_rate_hz: float | None = None, checkpoint_every_s: float | None = None,
             resume: str | Path | None = None, tracking=None, tracking_options=None,
             recording_process: bool = True, extend=None) -> SimulationResult:
    """simulate(model, trajectory=None, cycles=1, duration_s=None, seed=0, gusts=True, ...) -> SimulationResult

    Fly the full model (structure, aerodynamics, wind and gusts, tether, DCM-PID control; see
    :class:`kite_exudyn.flight.flight.Flight` for ``trajectory``, ``cycles``, ``duration_s``, ``seed``, ``gusts``,
    ``step_s``, ``checkpoint_every_s``, ``tracking``: 'none' the paper's open loop, 'lqr' the plan tracked) and write the run folder ``<logs_dir>/<run-id>/`` (or ``<parent>/<stage>/``
    under a :class:`~kite_exudyn.runs.RunDir` ``parent``): channels.parquet, summary.json, checkpoint.npz,
    recording.rrd (``record``; ``exaggeration`` scales the drawn wing deflection; ``record_rate_hz`` its rate after
    the full-rate start, :class:`kite_exudyn.flight.blueprint.RecordingPlan`), model.toml and trajectory.json (the file
    ``trajectory_path`` itself when given). ``callbacks`` follow and stop the flight. ``recording_process``: the
    recording is written by a process of its own (:mod:`kite_exudyn.flight.recorder_process`: off the solver's
    core; the default), or in this process (less CPU in all, for flights that already fill every core).
    ``extend``: your own items in the system the flight builds, and their channels (``extend(ks) -> probe |
    None``, :mod:`kite_exudyn.flight.extension`; a resume needs the same one).

    ``resume``: an existing run folder of the same flight (model, trajectory, seed, gusts, duration, step, cycles)
    whose flight stopped (interrupted, or the process killed): it goes on from the folder's last checkpoint into
    the same folder. A folder without a checkpoint, a different flight or a corrupt checkpoint raises
    :class:`kite_exudyn.checkpoint.CheckpointError` (one line) before anything in the folder is changed.
    """
    flight = Flight(model, trajectory=trajectory, cycles=cycles, duration_s=duration_s, seed=seed, gusts=gusts,
                    step_s=step_s, checkpoint_every_s=checkpoint_every_s, tracking=tracking,
                    tracking_options=tracking_options, extend=extend)
    if resume is not None:
        run, ck = resume_folder(flight, resume)
    else:
        ck = None
        run = new_run(logs_dir, kind=stage, parent=parent) if parent is not None else new_run(logs_dir, kind=stage)
        run.copy_model(model)
        if trajectory_path is not None:
            run.copy_input(trajectory_path, "trajectory.json")
        elif trajectory is not None:
            write_json_atomic(run.file("trajectory.json"), trajectory.to_dict(), indent=1)   # validated on creation
    outcome = flight.fly(run.path, run.run_id, record=record, exaggeration=exaggeration, callbacks=callbacks,
                         record_rate_hz=record_rate_hz, resume=ck, recording_process=recording_process)
    summary = flight_summary(flight, outcome, run.run_id, run.path)
    run.write_summary(summary.to_json())
    return SimulationResult(summary, run.path, outcome.channels)


def resume_folder(flight: Flight, run_dir: str | Path):
    """(RunDir, Checkpoint) of a stopped flight's folder to resume ``flight`` in; :class:`CheckpointError` (one
    line) for a folder that is missing, holds a completed flight, or whose checkpoint does not match."""
    path, run_id = _stopped_folder(run_dir)
    ck = flight.check_resume(path)
    return RunDir(run_id=run_id, path=path), ck


def check_resume(run_dir: str | Path, model: Model, **flight_kw) -> None:
    """The checks of a resume that need no built flight (folder, completed, checkpoint readable, the identity of
    the flight ``model`` and ``flight_kw`` make, :func:`kite_exudyn.flight.flight.flight_identity`): the command line
    runs them before it builds anything. :class:`CheckpointError` (one line)."""
    path, _ = _stopped_folder(run_dir)
    check_identity(read_checkpoint(path), flight_identity(model, **flight_kw), str(run_dir))


def _stopped_folder(run_dir) -> tuple[Path, str]:
    path = Path(run_dir)
    if not path.is_dir():
        raise CheckpointError(f"{run_dir}: no such run folder")
    summary = path / "summary.json"
    run_id = None
    if summary.is_file():
        try:
            s = json.loads(summary.read_text())
        except ValueError:
            s = {}
        if s.get("status") == "completed":
            raise CheckpointError(f"{run_dir}: the flight completed (summary.json); nothing to resume")
        run_id = s.get("run_id")
    return path, run_id or _parquet_run_id(path) or path.name


def _parquet_run_id(path: Path) -> str | None:
    for p in [path / "channels.parquet", *sorted((path / PARTS_DIR).glob("*.parquet"))]:
        try:
            return read_channel_metadata(p)["file"].get("run_id")
        except Exception:            # a part cut off by a kill has no footer; the next one is tried
            continue
    return None
