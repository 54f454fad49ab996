"""Benchmark: the planned cycle flown in torque mode (the paper's) and in surfaces mode (control allocation).

As a script: ``python bench/surfaces.py --torque-plan T0 --surfaces-plan T1 [--cycles 1 3] [--seeds 0 1 2 3 4]
[--json]``: T0 a trajectory planned on the default model (``kite-exudyn optimize``), T1 one planned on
``models/caverly2018_surfaces.toml`` (the pitch-rate bound and the closed pitch). Writes no files except the run
folders under a temporary directory. In ONE process, for each seed and cycle count, flies:

- torque mode on T0 (the paper's setup), torque mode on T1 (what the bound alone changes), surfaces mode on T1;

each with gusts, no recording. Per flight: attitude error rms over the whole flight and outside the phase
switches (samples whose desired pitch changed by less than 1 deg over the preceding 2 s, after the first 2 s:
the transients of the plan's pitch steps excluded), the saturated fraction of the control steps, the net, tether
and attitude power, the flight's wall time (ratios within this process: the machine is shared), and the
allocation's median time per call inside the flight.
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

SWITCH_WINDOW_S, SWITCH_DEG = 2.0, 1.0


def outside_switches(ch) -> np.ndarray:
    """Mask of the samples outside the phase switches (module docstring)."""
    t, th = ch["time_s"], ch["pitch_desired_rad"]
    before = np.interp(t - SWITCH_WINDOW_S, t, th)
    window = np.array([np.ptp(th[(t >= tk - SWITCH_WINDOW_S) & (t <= tk)]) for tk in t])
    return (t >= SWITCH_WINDOW_S) & (np.degrees(np.maximum(window, np.abs(th - before))) < SWITCH_DEG)


def fly(model, traj, cycles, seed, logs):
    import time
    from kite_exudyn.simulation import simulate
    c0 = time.process_time()
    res = simulate(model, trajectory=traj, cycles=cycles, seed=seed, logs_dir=logs, record=False)
    cpu = time.process_time() - c0
    ch, s = res.channels, res.summary
    m = outside_switches(ch)
    err = ch["attitude_error_rad"]
    sf = s.surfaces or {}
    return {"status": s.status, "attitude_rms_deg": float(np.degrees(np.sqrt(np.mean(err ** 2)))),
            "attitude_rms_outside_switches_deg": float(np.degrees(np.sqrt(np.mean(err[m] ** 2)))),
            "attitude_max_outside_switches_deg": float(np.degrees(err[m].max())),
            "outside_fraction": float(m.mean()),
            "saturated_fraction": sf.get("saturated_fraction"), "allocation_median_us": sf.get("allocation_median_us"),
            "fallbacks": sf.get("fallbacks"), "net_W": s.average_net_power_W, "tether_W": s.average_tether_power_W,
            "attitude_W": s.average_attitude_power_W, "wall_s": s.wall_s, "cpu_s": cpu, "duration_s": s.duration_s,
            "allocation_cpu_median_us": sf.get("allocation_cpu_median_us")}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--torque-plan", required=True)
    ap.add_argument("--surfaces-plan", required=True)
    ap.add_argument("--cycles", type=int, nargs="+", default=[1])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    from kite_exudyn.params import load_model
    from optim.trajectory import read_trajectory
    torque = load_model()
    surfaces = load_model(REPO / "models" / "caverly2018_surfaces.toml")
    t0, t1 = read_trajectory(a.torque_plan), read_trajectory(a.surfaces_plan)
    rows = []
    with tempfile.TemporaryDirectory() as logs:
        for cycles in a.cycles:
            for seed in a.seeds:
                for label, model, traj in (("torque/plan", torque, t0), ("torque/rate-bounded plan", torque, t1),
                                           ("surfaces/rate-bounded plan", surfaces, t1)):
                    r = fly(model, traj, cycles, seed, logs)
                    r.update(mode=label, cycles=cycles, seed=seed)
                    rows.append(r)
                    print(json.dumps(r), file=sys.stderr, flush=True)
    if a.json:
        print(json.dumps(rows))
        return 0
    print("| mode / plan | cycles | seed | att. rms (deg) | outside switches (deg) | max outside (deg) | saturated | "
          "net (W) | tether (W) | attitude (W) | wall (s) | CPU (s) | alloc. median wall / CPU (us) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        sat = "-" if r["saturated_fraction"] is None else f"{100 * r['saturated_fraction']:.2f} %"
        al = ("-" if r["allocation_median_us"] is None else
              f"{r['allocation_median_us']:.1f} / {r['allocation_cpu_median_us']:.1f}")
        print(f"| {r['mode']} | {r['cycles']} | {r['seed']} | {r['attitude_rms_deg']:.2f} | "
              f"{r['attitude_rms_outside_switches_deg']:.2f} | {r['attitude_max_outside_switches_deg']:.2f} | {sat} | "
              f"{r['net_W']:.1f} | {r['tether_W']:.1f} | {r['attitude_W']:.1f} | {r['wall_s']:.1f} | {r['cpu_s']:.1f} | {al} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
