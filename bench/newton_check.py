"""Accuracy and cost of the flight's Newton tolerance (``simulation.newton_relative_tolerance``).

    python bench/newton_check.py TRAJECTORY [--tolerances 1e-9 1e-7 1e-5] [--seeds 3 0] [--duration S] [--json]

In one process, for each gust seed and each tolerance (the first, the tightest, is the reference): the
planned cycle flown by ``kite_exudyn.flight.simulate`` (no recording) and, on a separate build, one solve of the
same flight for the solver's counts. Reported per tolerance: Newton iterations and Jacobian updates per step,
the flight's wall time, the largest distance of the kite's position from the reference flight's over all
samples, and the net and tether energy relative to the reference's. Writes only temporary run folders.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))


def _counts(model, traj, seed: int, duration_s: float) -> dict:
    """Newton iterations and Jacobians per step of one solve of the flight (bench/sim_speed.py's flight)."""
    from bench.sim_speed import _solve
    from kite_exudyn.flight.assembly import BuildOptions, build
    from kite_exudyn.schedule import Schedule
    from kite_exudyn.wind import Wind
    sched = Schedule.from_trajectory(traj)
    wind = Wind.from_model(model, gusts=True, seed=seed, duration_s=duration_s + 1.0)
    ks = build(model, BuildOptions(aero=True, control=True, wind=wind, schedule=sched,
                                   initial_tether_tension_N=sched.tension(0.0)))
    return _solve(ks, duration_s)


def run(trajectory_path: str, tolerances=(1e-9, 1e-7, 1e-5), seeds=(3, 0), duration_s: float = 40.0) -> dict:
    from kite_exudyn import load_model, simulate
    from kite_exudyn.trajectory import read_trajectory
    base, traj = load_model(), read_trajectory(trajectory_path)
    out = {"duration_s": duration_s, "seeds": {}}
    for seed in seeds:
        rows, ref = [], None
        for tol in tolerances:
            m = base.replace(simulation__newton_relative_tolerance=tol)
            with tempfile.TemporaryDirectory() as tmp:
                r = simulate(m, trajectory=traj, duration_s=duration_s, seed=seed, logs_dir=tmp, record=False)
                ch = r.channels
                pos = np.column_stack([ch["r_x_m"], ch["r_y_m"], ch["r_z_m"]])
                e_net, e_tether = float(r.summary["net_energy_J"]), float(ch["e_tether_J"][-1])
                wall = float(r.summary["wall_s"])
            if ref is None:
                ref = (pos, e_net, e_tether)
            c = _counts(m, traj, seed, duration_s)
            rows.append({"tolerance": tol, "newton_per_step": c["newton_per_step"],
                         "jacobians_per_step": c["jacobians_per_step"], "solve_speed": c["speed"], "flight_wall_s": wall,
                         "max_position_difference_m": float(np.abs(pos - ref[0]).max()),
                         "net_energy_relative": abs(e_net - ref[1]) / abs(ref[1]),
                         "tether_energy_relative": abs(e_tether - ref[2]) / abs(ref[2])})
        out["seeds"][str(seed)] = rows
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="bench/newton_check.py", description=__doc__.split("\n")[0])
    ap.add_argument("trajectory")
    ap.add_argument("--tolerances", type=float, nargs="+", default=[1e-9, 1e-7, 1e-5])
    ap.add_argument("--seeds", type=int, nargs="+", default=[3, 0])
    ap.add_argument("--duration", type=float, default=40.0)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    r = run(a.trajectory, a.tolerances, a.seeds, a.duration)
    if a.json:
        print(json.dumps(r))
        return 0
    for seed, rows in r["seeds"].items():
        for x in rows:
            print(f"seed {seed} tolerance {x['tolerance']:g}: {x['newton_per_step']:.2f} Newton it./step, "
                  f"{x['jacobians_per_step']:.4f} Jac./step, solve {x['solve_speed']:.2f}x, flight {x['flight_wall_s']:.2f} s; "
                  f"against {rows[0]['tolerance']:g}: position {x['max_position_difference_m']:.2e} m, net energy "
                  f"{x['net_energy_relative']:.1e}, tether energy {x['tether_energy_relative']:.1e} (relative)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
