"""Benchmark: the AP2 replay's cost against the same rigid body without its load pass, in one process.

Entry points: :func:`run` ``() -> dict``; as a script ``python bench/replay_speed.py [--json]``. Writes no files.

(a) baseline: the rigid aircraft of ``models/ampyx_ap2.toml`` built at the measured state of each 1 s window and
    flown 1 s with its loads frozen at their start values (the pre-Newton function removed);
(b) the replay: the same 45 windows with the compiled load pass once per Newton residual (what
    ``kite-exudyn replay`` flies).
Reported: wall time, simulated seconds per wall second, the ratio (b)/(a), residual evaluations and the Python
time per residual (a timer around the pre-Newton function). The machine is shared: compare the ratio, not the
absolute times.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))


def _windows(frozen: bool) -> dict:
    from kite_exudyn.flightdata import ground_signal_lag_s, read_flight_data
    from kite_exudyn.params import builtin_model_path, load_model
    from kite_exudyn.replay.replay import drive_from_data
    from kite_exudyn.replay.rigid_aircraft import RigidAircraftSystem, RigidState
    model, data = load_model(builtin_model_path("ampyx_ap2")), read_flight_data()
    lag, _ = ground_signal_lag_s(data)
    drive, k = drive_from_data(data, lag, model.environment.gravity_m_s2)
    calls, py_s, wall, simulated = 0, 0.0, 0.0, 0.0
    for k0 in range(0, data.samples - 1 - k - 50, 50):
        st = RigidState(data.position_m[k0], data.velocity_m_s[k0], data.dcm_body_to_earth[k0],
                        data.body_rate_rad_s[k0])
        sysm = RigidAircraftSystem(model, drive, st, tension_N=float(data.tether_tension_N[k0 + k]),
                                   start_time_s=float(data.time_s[k0]))
        inner = sysm._residual

        def timed(mbs, t, it, dit, inner=inner):
            nonlocal calls, py_s
            t0 = time.perf_counter()
            inner(mbs, t, it, dit)
            py_s += time.perf_counter() - t0
            calls += 1
            return True

        sysm.mbs.SetPreNewtonResidualUserFunction(0 if frozen else timed)
        t0 = time.perf_counter()
        sysm.solve(float(data.time_s[k0]), float(data.time_s[k0]) + 1.0, output_step_s=0.02)
        wall += time.perf_counter() - t0
        simulated += 1.0
    return {"wall_s": wall, "simulated_s": simulated, "speed": simulated / wall, "residuals": calls,
            "python_us_per_residual": 1e6 * py_s / calls if calls else 0.0}


def run() -> dict:
    _windows(False)                       # numba's cache and Exudyn's first-use costs out of the way
    base, full = _windows(True), _windows(False)
    return {"baseline_frozen_loads": base, "replay": full, "ratio_wall": full["wall_s"] / base["wall_s"]}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    r = run()
    if args.json:
        print(json.dumps(r))
    else:
        b, f = r["baseline_frozen_loads"], r["replay"]
        print(f"baseline (loads frozen): {b['simulated_s']:.0f} s simulated in {b['wall_s']:.2f} s ({b['speed']:.1f}x)")
        print(f"replay: {f['simulated_s']:.0f} s simulated in {f['wall_s']:.2f} s ({f['speed']:.1f}x), "
              f"{f['residuals']} residuals, {f['python_us_per_residual']:.1f} us of Python each")
        print(f"ratio replay / baseline (wall): {r['ratio_wall']:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
