"""``kite-exudyn simulate``: fly the high-fidelity model (over a trajectory, or holding the full-model trim).

Exit status 0 when the flight completed, 1 when it diverged, 130 when interrupted, 2 for bad input.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from optim import TrajectoryError, read_trajectory

from ..jobs.crosswind import flight_model
from ..checkpoint import read_checkpoint
from ..params import load_model
from ..flight.blueprint import RecordingPlan
from ..reporting import ProgressBar, StopOnSigint
from ..runs import check_logs_writable
from ..flight.simulate import FlightCallbacks, check_resume, simulate
from ..flight.tracking import check_trackable
from .common import UsageError, add_model, add_run_folder, emit, exit_status, positive_float, positive_int, progress


def add_parser(sub) -> None:
    p = sub.add_parser("simulate", help="fly the high-fidelity model")
    add_model(p)
    p.add_argument("--trajectory", default=None, metavar="FILE", help="trajectory file (JSON) from optimize")
    p.add_argument("--cycles", type=int, default=None, help="repeat the trajectory N times (default 1)")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="simulated time in s (default: cycles x trajectory duration; 40 s without one)")
    p.add_argument("--seed", type=int, default=None, help="gust seed (default 0)")
    p.add_argument("--no-gusts", action="store_true", help="shear wind only")
    p.add_argument("--tracking", choices=["none", "lqr"], default="none",
                   help="none: the plan's pitch and winch force played back (the paper's protocol, default); "
                        "lqr: a time-varying LQR on the planner's linearisation corrects them (needs --trajectory)")
    add_run_folder(p)
    p.add_argument("--exaggeration", type=float, default=1.0, help="wing deflection scale in the 3-D view")
    p.add_argument("--record-rate", type=float, default=None, metavar="HZ",
                   help=f"the recording's rate after its first {RecordingPlan.FULL_RATE_S:g} s at every sample "
                        f"(default {RecordingPlan.DEFAULT_RATE_HZ:g} Hz, lower for flights over "
                        f"{RecordingPlan.LONG_S:g} s; 50 = every sample); channels.parquet keeps every sample")
    p.add_argument("--checkpoint-every", type=float, default=None, metavar="S",
                   help="simulated seconds between checkpoints (default: every cycle of the trajectory; 40 s without)")
    p.add_argument("--resume", default=None, metavar="RUN_DIR",
                   help="continue the stopped (interrupted or killed) flight of RUN_DIR from its last checkpoint, "
                        "into RUN_DIR; the flight's duration, cycles, seed, gusts and checkpoint interval come from the checkpoint, "
                        "MODEL and --trajectory (default: RUN_DIR/trajectory.json) must be the same")


def summary_text(s: dict) -> str:
    return (f"status: {s['status']} {s['message']}\n"
            f"simulated {s['duration_s']:.2f} s in {s['wall_s']:.1f} s wall ({s['real_time_factor']:.2f}x real time)\n"
            f"average net power {s['average_net_power_W']:.1f} W (tether {s['average_tether_power_W']:.1f} W, "
            f"attitude {s['average_attitude_power_W']:.1f} W); net energy {s['net_energy_J']:.0f} J\n"
            f"energy per cycle (J): {', '.join(f'{e:.0f}' for e in s['energy_per_cycle_J'])}\n"
            f"closure per cycle: tether change (m) {', '.join(f'{e:+.1f}' for e in s['cycle_tether_change_m'])}; "
            f"end offset from the start (m) {', '.join(f'{e:.1f}' for e in s['cycle_end_offset_m'])}; "
            f"{s['closed_cycles']} of {len(s['cycle_end_offset_m'])} closed (tether within "
            f"{s['closure_tolerance'].get('tether_length_m', 0):g} m, position within "
            f"{s['closure_tolerance'].get('position_m', 0):g} m)\n"
            f"tracking: {s['tracking']}"
            + (f" at {s['tracking_rate_hz']:g} Hz, {100 * s['tracking_wall_fraction']:.1f} % of the wall time"
               if s['tracking'] != 'none' else "") + "\n"
            f"run folder: {s['run_dir']}\nopen the recording: rerun {Path(s['run_dir']) / 'recording.rrd'}")


def _from_checkpoint(args) -> None:
    """--resume: the flight's duration, cycles, seed and gusts from RUN_DIR's checkpoint (a value given on the
    command line stays, and must match), its trajectory file RUN_DIR/trajectory.json unless --trajectory is given."""
    ident = read_checkpoint(args.resume).meta.get("identity", {})
    for attr, key in (("duration", "duration_s"), ("cycles", "cycles"), ("seed", "seed"),
                      ("checkpoint_every", "checkpoint_every_s")):
        if getattr(args, attr) is None:
            setattr(args, attr, ident.get(key))
    if not args.no_gusts and ident.get("gusts") is False:
        args.no_gusts = True
    if args.trajectory is None and ident.get("trajectory_sha256") is not None:
        args.trajectory = str(Path(args.resume) / "trajectory.json")


def cli_main(args) -> int:
    model = load_model(args.model)
    if args.resume is not None:
        _from_checkpoint(args)
    args.cycles = 1 if args.cycles is None else args.cycles
    args.seed = 0 if args.seed is None else args.seed
    positive_int("--cycles", args.cycles, allow_none=False)
    positive_float("--duration", args.duration, "a time")
    positive_float("--exaggeration", args.exaggeration, "a factor", allow_none=False)
    positive_float("--record-rate", args.record_rate, "a rate")
    positive_float("--checkpoint-every", args.checkpoint_every, "a time")
    traj = None
    if args.trajectory is not None:
        try:
            traj = read_trajectory(args.trajectory)
        except (TrajectoryError, OSError, ValueError) as exc:
            raise UsageError(f"--trajectory {args.trajectory!r}: {exc}") from None
        if traj.pattern == "crosswind":
            # a crosswind plan starts in its own banked attitude; from the model's level one the PID's first
            # torque is one Newton cannot follow (kite_exudyn.jobs.crosswind.flight_model): fly it as the main job does
            model = flight_model(model, traj)
            progress(f"simulate: crosswind trajectory, starting in its initial attitude (roll "
                     f"{np.degrees(traj.roll_rad[0]):.1f}, pitch {np.degrees(traj.pitch_rad[0]):.1f}, yaw "
                     f"{np.degrees(traj.yaw_rad[0]):.1f} deg)")
    if args.tracking == "lqr":
        check_trackable(traj)                  # one line, exit 2, before anything is built
    if args.resume is None:
        check_logs_writable(args.logs)
    else:                            # bad resumes are refused before anything is built (one line, exit 2)
        check_resume(args.resume, model, trajectory=traj, cycles=args.cycles, duration_s=args.duration,
                     seed=args.seed, gusts=not args.no_gusts, checkpoint_every_s=args.checkpoint_every)
    progress("simulate: building the model ...")
    bar = ProgressBar()
    with StopOnSigint() as stop:     # Ctrl-C: the flight stops at its next sample, files closed, exit 130
        try:
            res = simulate(model, trajectory=traj, cycles=args.cycles, duration_s=args.duration, seed=args.seed,
                           gusts=not args.no_gusts, logs_dir=args.logs, record=not args.no_rerun,
                           exaggeration=args.exaggeration, record_rate_hz=args.record_rate,
                           checkpoint_every_s=args.checkpoint_every,
                           trajectory_path=None if args.resume else args.trajectory, resume=args.resume,
                           tracking=args.tracking,
                           callbacks=FlightCallbacks(progress=bar, warning=bar.warning, stop=stop))
        finally:
            bar.close()
    emit(args, res.summary, summary_text(res.summary))
    return exit_status(res.summary["status"])
