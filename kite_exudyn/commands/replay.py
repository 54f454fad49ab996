"""``kite-exudyn replay``: replay a measured flight on the rigid derivative aircraft (windowed restarts).

Exit status 0 when every window flew, 1 when a window's solver failed (what was flown is kept), 2 for bad input
(a model that is not a rigid derivative aircraft, a flight-data file that is not the expected structure).
"""

from __future__ import annotations

from ..flightdata import read_flight_data
from ..params import load_model
from ..replay.replay import ERROR_KEYS, QUANTITIES, replay_run
from ..runs import check_logs_writable
from .common import UsageError, add_model, emit, exit_status, positive_float, progress


def add_parser(sub) -> None:
    p = sub.add_parser("replay", help="replay a measured flight (the AP2 cycle) on the rigid derivative aircraft")
    add_model(p)
    p.add_argument("--flight-data", default=None, metavar="FILE",
                   help="flight-data file (MATLAB, the AP2 validation layout); default: data/ap2's cycle")
    p.add_argument("--window", type=float, nargs="+", default=[1.0, 3.0], metavar="S",
                   help="restart from the measured state every S seconds (one or more; default 1 3)")
    p.add_argument("--ground-lag", type=float, default=None, metavar="S",
                   help="delay of the winch's signals behind the aircraft's (default: estimated from the data)")
    p.add_argument("--logs", default="logs", help="folder that receives the run folder <run-id>/ (default: logs)")
    p.add_argument("--no-rerun", action="store_true", help="do not write the rerun recordings")


def summary_text(s: dict) -> str:
    lines = [f"status: {s['status']}", f"flight data: {s['flight_data']}",
             f"winch signals {s['ground_lag_s']:.2f} s late (read that much later)"]
    units = dict(QUANTITIES)
    for S, w in s["windows"].items():
        lines.append(f"\nwindows of {S} s ({w['windows']} windows, {w['covered_samples']} samples; "
                     f"{w['failed_windows']} failed): rms errors")
        head = ["phase".ljust(11)] + [f"{q} ({units[q]})".rjust(15) for q, _ in QUANTITIES] + ["samples".rjust(8)]
        lines.append(" ".join(head))
        for ph, e in w["errors"].items():
            vals = [f"{e[ERROR_KEYS[q]]:15.2f}" for q, _ in QUANTITIES]
            lines.append(" ".join([ph.ljust(11)] + vals + [f"{e['samples']:8d}"]))
        lines.append("attitude error in the measured body axes, mean / rms (roll, pitch, yaw; deg):")
        for ph, e in w["errors"].items():
            a = e["attitude_axes_deg"]
            lines.append(f"  {ph.ljust(11)} " + " ".join(f"{m:+6.2f}/{r:5.2f}" for m, r in
                                                         zip(a["mean_roll_pitch_yaw"], a["rms_roll_pitch_yaw"])))
        p = w["power"]
        lines.append(f"cycle power: simulated tension x measured speed "
                     f"{p['simulated_tension_x_measured_speed_W']:.0f} W; measured "
                     f"{p['measured_same_samples_W']:.0f} W over the same samples, {p['measured_cycle_W']:.0f} W "
                     f"over the cycle ({100 * p['difference_to_cycle']:+.1f} %); tension rms "
                     f"{p['measured_tension_rms_N']:.0f} N")
    wc = s.get("whole_cycle")
    if wc:
        lines.append(f"\nwhole cycle: {'departed' if wc['departed'] else 'flew'} at t = {wc['time_s']:.2f} s "
                     f"(attitude error {wc['errors_at_end']['attitude']:.1f} deg, position error "
                     f"{wc['errors_at_end']['position']:.1f} m)")
    lines.append(f"\nrun folder: {s['run_dir']}")
    return "\n".join(lines)


def cli_main(args) -> int:
    model = load_model(args.model)
    for S in args.window:
        positive_float("--window", S, "a time")
    if args.ground_lag is not None and not args.ground_lag >= 0:
        raise UsageError(f"--ground-lag: expected a time >= 0, got {args.ground_lag}")
    if model.wing.model != "rigid" or model.aerodynamics.model != "derivatives":
        raise UsageError(f"{model.source}: wing.model = {model.wing.model!r}, aerodynamics.model = "
                         f"{model.aerodynamics.model!r}: replay needs a rigid derivative aircraft (wing.model = "
                         f"'rigid', aerodynamics.model = 'derivatives', e.g. models/ampyx_ap2.toml)")
    data = read_flight_data(args.flight_data)
    check_logs_writable(args.logs)
    progress(f"replay: {data.samples} samples, windows {', '.join(f'{S:g}' for S in args.window)} s ...")
    def report(S, i, n):
        if i == n:
            progress(f"replay: {S:g} s windows {i}/{n}")

    summary, _ = replay_run(model, data, windows_s=args.window, ground_lag_s=args.ground_lag, logs_dir=args.logs,
                            record=not args.no_rerun, progress=report)
    emit(args, summary, summary_text(summary))
    return exit_status(summary["status"])
