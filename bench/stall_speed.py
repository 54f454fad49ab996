"""Benchmark: flight speed with the Kirchhoff stall law against the paper's linear polar, and the cost of the
angle-of-attack monitor.

Entry points: :func:`run` ``(trajectory, duration_s=20.0, repeats=3) -> dict``; as a script
``python bench/stall_speed.py --trajectory FILE [--duration S] [--repeats N] [--json]``. Writes only into a
temporary folder.

In ONE process, interleaved (none, kirchhoff, none, kirchhoff, ...) so that the shared machine's drift falls on
both alike: the planned cycle flown ``duration_s`` with gusts (seed 0) by :meth:`kite_exudyn.flight.flight.Flight.fly`
(no recording), once on the default model (``aerodynamics.stall = "none"``) and once with ``stall = "kirchhoff"``.
Reported: each flight's wall and process-CPU time and CPU per load-pass residual, the best of each mode and their
ratios (kirchhoff / none; the CPU figures are the steadier ones on a shared machine), and the wall time of
the monitor's post-processing (:func:`kite_exudyn.attached_flow.attached_flow_summary` and the warning scan over
the flight's channels) as a fraction of the flight: the monitor's share of a flight against today's.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))


def run(trajectory, duration_s: float = 20.0, repeats: int = 3) -> dict:
    from kite_exudyn.attached_flow import alpha_warning, attached_flow_summary
    from kite_exudyn.flight.flight import Flight
    from kite_exudyn.params import load_model
    from kite_exudyn.trajectory import read_trajectory
    traj = read_trajectory(trajectory)
    base = load_model()
    models = {"none": base, "kirchhoff": base.replace(aerodynamics__stall="kirchhoff")}
    for m in models.values():                     # compile / load the kernels outside the timing
        Flight(m, trajectory=traj, duration_s=0.1).fly(tempfile.mkdtemp(), "warm", record=False)
    walls, cpus, per_residual = ({k: [] for k in models} for _ in range(3))
    monitor_s, channels = [], None
    for _ in range(repeats):
        for name, m in models.items():
            fl = Flight(m, trajectory=traj, duration_s=duration_s)
            c0 = time.process_time()
            out = fl.fly(tempfile.mkdtemp(), "bench", record=False)
            cpu = time.process_time() - c0
            walls[name].append(out.wall_s)
            cpus[name].append(cpu)
            per_residual[name].append(1e6 * cpu / max(1, fl.ks.flight.counters["residuals"]))
            channels = out.channels
    for _ in range(repeats):
        t0 = time.perf_counter()
        attached_flow_summary(channels, models["kirchhoff"])
        alpha_warning(channels["time_s"], channels, base.aerodynamics.alpha_attached_max_rad)
        monitor_s.append(time.perf_counter() - t0)
    best = {k: min(v) for k, v in walls.items()}
    best_cpu = {k: min(v) for k, v in cpus.items()}
    return {"duration_s": duration_s, "repeats": repeats, "walls_s": walls, "best_s": best, "cpu_s": cpus,
            "best_cpu_s": best_cpu, "cpu_us_per_residual": per_residual,
            "ratio_kirchhoff_to_none": best["kirchhoff"] / best["none"],
            "cpu_ratio_kirchhoff_to_none": best_cpu["kirchhoff"] / best_cpu["none"],
            "per_residual_ratio": min(per_residual["kirchhoff"]) / min(per_residual["none"]),
            "monitor_s": min(monitor_s), "monitor_fraction_of_flight": min(monitor_s) / best["none"]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="bench/stall_speed.py", description=__doc__.split("\n")[0])
    ap.add_argument("--trajectory", required=True, help="trajectory file (e.g. a main job's plan/trajectory.json)")
    ap.add_argument("--duration", type=float, default=20.0, help="simulated seconds per flight (default 20)")
    ap.add_argument("--repeats", type=int, default=3, help="flights per mode, interleaved (default 3)")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    r = run(a.trajectory, a.duration, a.repeats)
    if a.json:
        print(json.dumps(r))
    else:
        for k, v in r["walls_s"].items():
            print(f"stall {k:9s}: " + ", ".join(f"{w:.2f} s" for w in v) + f"  (best {r['best_s'][k]:.2f} s for "
                  f"{r['duration_s']:g} s simulated)")
        for k, v in r["cpu_s"].items():
            print(f"stall {k:9s}: process CPU " + ", ".join(f"{c:.2f} s" for c in v) + ", per residual "
                  + ", ".join(f"{u:.0f} us" for u in r["cpu_us_per_residual"][k]))
        print(f"ratio kirchhoff / none (best of each): wall {r['ratio_kirchhoff_to_none']:.3f}, process CPU "
              f"{r['cpu_ratio_kirchhoff_to_none']:.3f}, CPU per residual {r['per_residual_ratio']:.3f}")
        print(f"monitor post-processing: {1e3 * r['monitor_s']:.2f} ms = {100 * r['monitor_fraction_of_flight']:.3f} % "
              "of a flight")
    return 0


if __name__ == "__main__":
    sys.exit(main())
