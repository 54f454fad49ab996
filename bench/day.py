"""Benchmark: a day of operation (the paper's 24 h extrapolation, "approximately 10.7 kW hr"), or any number of
hours, as one long flight of the planned cycle with gusts, checkpointed at every cycle end.

Entry points: :func:`run` ``(hours=24.0, trajectory=None, ...) -> dict``; as a script
``python bench/day.py [--hours H] [--trajectory FILE] [--seed N] [--tracking MODE] [--resume RUN_DIR] [--json]``.

The flight is one :func:`kite_exudyn.flight.simulate.simulate` of ``ceil(hours x 3600 / period)`` cycles of the
trajectory (the planned cycle, ``optim.plan``, when none is given), solved in chunks of one cycle with a checkpoint
at each end: a bench stopped (Ctrl-C) or killed goes on with ``--resume RUN_DIR`` from its last cycle end. It
reports, against the paper's 10.7 kWh a day (0.446 kWh an hour):

- the net energy of every hour (e_net_J at the hour boundaries, from channels.parquet) and over the run;
- the drift: tether length and kite position at the end of each hour against the first cycle's start;
- the wall time and the real-time factor, the peak RSS of the process (``resource.getrusage``), the recording's
  size (all ``recording*.rrd``) and the channels' size.

``tracking``: passed to the flight as ``simulate(..., tracking=...)`` when given (the closed-loop tracking of
the planned cycle is another feature; on a code base without it the bench says so and stops). Without it the
planned cycle is flown open loop, and drifts (the 15-cycle flight drifts from 894 to 1831 m of tether).
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

#: the paper's day (kWh): its cycle's energy extrapolated to 24 h
PAPER_DAY_KWH = 10.7
J_PER_KWH = 3.6e6


def _trajectory(model, path):
    from optim import plan, read_trajectory
    if path is not None:
        return read_trajectory(path), str(path)
    res = plan(model)
    return res.trajectory, "optim.plan(model) (planned here)"


def _hourly(run_dir: Path, hours: float) -> list[dict]:
    """Net energy and drift per hour from the channels (five columns read, lazily)."""
    import numpy as np
    from kite_exudyn.channels import read_channels
    c = read_channels(run_dir / "channels.parquet", ["time_s", "e_net_J", "tether_length_m", "r_y_m", "r_z_m"])
    t = c["time_s"]
    out = []
    for h in range(int(math.ceil(t[-1] / 3600.0 - 1e-9))):
        a, b = 3600.0 * h, min(3600.0 * (h + 1), t[-1])
        e = float(np.interp(b, t, c["e_net_J"]) - np.interp(a, t, c["e_net_J"]))
        k = int(np.searchsorted(t, b - 1e-9))
        out.append({"hour": h + 1, "span_s": b - a, "net_energy_kWh": e / J_PER_KWH,
                    "tether_length_end_m": float(c["tether_length_m"][min(k, len(t) - 1)]),
                    "y_end_m": float(c["r_y_m"][min(k, len(t) - 1)]), "z_end_m": float(c["r_z_m"][min(k, len(t) - 1)])})
    return out


def run(hours: float = 24.0, trajectory=None, seed: int = 0, tracking: str | None = None, logs: str = "logs",
        resume: str | None = None, record: bool = True) -> dict:
    """Fly ``hours`` of the planned cycle with gusts (see the module docstring); returns the report dict."""
    from kite_exudyn import load_model
    from kite_exudyn.reporting import ProgressBar
    from kite_exudyn.flight.simulate import FlightCallbacks, simulate
    model = load_model()
    traj, source = _trajectory(model, trajectory)
    period = float(traj.t_s[-1] - traj.t_s[0])
    cycles = int(math.ceil(hours * 3600.0 / period - 1e-9))
    kw = {} if tracking is None else {"tracking": tracking}
    bar = ProgressBar()
    wall0 = time.perf_counter()
    try:
        res = simulate(model, trajectory=traj, cycles=cycles, seed=seed, logs_dir=logs, record=record,
                       trajectory_path=trajectory, resume=resume, callbacks=FlightCallbacks(progress=bar), **kw)
    except TypeError as exc:
        if tracking is not None and "tracking" in str(exc):
            raise SystemExit(f"--tracking {tracking!r}: this code base has no closed-loop tracking "
                             "(simulate(tracking=...)); fly without --tracking (open loop)") from None
        raise
    finally:
        bar.close()
    wall = time.perf_counter() - wall0
    s = res.summary
    run_dir = Path(res.run_dir)
    per_hour = _hourly(run_dir, hours) if s["samples"] else []
    first = per_hour[0] if per_hour else {}
    day_kwh = s["net_energy_J"] / J_PER_KWH
    rec_mb = sum(p.stat().st_size for p in run_dir.glob("recording*.rrd")) / 1e6
    from kite_exudyn.channels import read_channels
    start = read_channels(run_dir / "channels.parquet", ["tether_length_m"])["tether_length_m"][0]
    return {"hours": hours, "cycles": cycles, "period_s": period, "trajectory": source, "seed": seed,
            "tracking": tracking or "open loop (planned cycle, no tracking)", "status": s["status"],
            "message": s["message"], "simulated_s": s["duration_s"], "net_energy_kWh": day_kwh,
            "net_energy_per_24h_kWh": day_kwh * 86400.0 / s["duration_s"] if s["duration_s"] else None,
            "paper_day_kWh": PAPER_DAY_KWH, "per_hour": per_hour, "tether_length_start_m": float(start),
            "tether_length_end_m": per_hour[-1]["tether_length_end_m"] if per_hour else None,
            "wall_s": wall, "real_time_factor": s["duration_s"] / wall if wall > 0 else None,
            "peak_rss_MB": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
            "recording_MB": rec_mb, "channels_MB": (run_dir / "channels.parquet").stat().st_size / 1e6,
            "run_dir": str(run_dir), "first_hour": first}


def _table(r: dict) -> str:
    lines = [f"{r['hours']:g} h = {r['cycles']} cycles of {r['period_s']:.2f} s ({r['tracking']}), seed {r['seed']}: "
             f"{r['status']} {r['message']}",
             "| hour | net energy (kWh) | paper (kWh) | tether at the end (m) | y, z at the end (m) |",
             "|---|---|---|---|---|"]
    for h in r["per_hour"]:
        lines.append(f"| {h['hour']} | {h['net_energy_kWh']:.3f} | {PAPER_DAY_KWH / 24 * h['span_s'] / 3600:.3f} | "
                     f"{h['tether_length_end_m']:.0f} | {h['y_end_m']:.0f}, {h['z_end_m']:.0f} |")
    lines.append(f"total {r['net_energy_kWh']:.3f} kWh over {r['simulated_s'] / 3600:.3g} h "
                 f"({r['net_energy_per_24h_kWh']:.2f} kWh per 24 h; paper {PAPER_DAY_KWH} kWh); tether "
                 f"{r['tether_length_start_m']:.0f} -> {r['tether_length_end_m']:.0f} m; wall {r['wall_s']:.0f} s "
                 f"({r['real_time_factor']:.2f}x real time); peak RSS {r['peak_rss_MB']:.0f} MB; recording "
                 f"{r['recording_MB']:.1f} MB; channels {r['channels_MB']:.1f} MB")
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--hours", type=float, default=24.0)
    p.add_argument("--trajectory", default=None, help="trajectory file (default: plan the cycle here)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--tracking", default=None, help="closed-loop tracking mode passed to the flight (e.g. lqr)")
    p.add_argument("--logs", default="logs")
    p.add_argument("--resume", default=None, metavar="RUN_DIR", help="go on from the run folder's last checkpoint")
    p.add_argument("--no-rerun", action="store_true")
    p.add_argument("--json", action="store_true")
    a = p.parse_args(argv)
    r = run(a.hours, a.trajectory, a.seed, a.tracking, a.logs, a.resume, not a.no_rerun)
    print(json.dumps(r, indent=1) if a.json else _table(r))
    return 0 if r["status"] == "completed" else 1


if __name__ == "__main__":
    sys.exit(main())
