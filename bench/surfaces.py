"""Benchmark: the planned cycle flown in torque mode (the paper's) and in surfaces mode (control allocation).

As a script: ``python bench/surfaces.py --torque-plan T0 --surfaces-plan T1 [--cycles 1 3] [--seeds 0 1 2 3 4]
[--json]``: T0 a trajectory planned on the default model (``kite-exudyn optimize``), T1 one planned on
``models/caverly2018_surfaces.toml`` (the pitch-rate bound and the closed pitch). Writes no files except the run
folders under a temporary directory. In ONE process, for each seed and cycle count, flies:

- torque mode on T0 (the paper's setup), torque mode on T1 (what the bound alone changes), surfaces mode on T1;

each with gusts, no recording. ``--timing N``: instead, N interleaved repeats of a 10 s flight in both modes
(:func:`timing`), the surfaces/torque ratios of CPU time, wall time and Newton residuals. Per flight: attitude error rms over the whole flight and outside the phase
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
    from kite_exudyn.flight.simulate import simulate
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
            "attitude_W": s.average_attitude_power_W, "wall_s": s.wall_s, "cpu_s": cpu, "duration_s": s.duration_s}


def timing(torque, surfaces, traj, repeats: int, duration_s: float = 10.0) -> dict:
    """Interleaved repeats of the same flight (``duration_s`` of the rate-bounded plan, seed 0) in both modes, in
    this process: process CPU time and wall time of ``Flight.fly`` (no build), Newton residuals and Jacobians;
    medians and the surfaces/torque ratios."""
    import time
    from kite_exudyn.flight.flight import Flight
    rows = {"torque": [], "surfaces": []}
    with tempfile.TemporaryDirectory() as d:
        for _ in range(repeats):
            for label, model in (("torque", torque), ("surfaces", surfaces)):
                f = Flight(model, trajectory=traj, duration_s=duration_s, seed=0)
                c0, w0 = time.process_time(), time.perf_counter()
                out = f.fly(d, "timing", record=False)
                rows[label].append((time.process_time() - c0, time.perf_counter() - w0,
                                    f.ks.flight.counters["residuals"], f.ks.flight.counters["jacobians"],
                                    (out.surfaces or {}).get("allocation_median_us", float("nan"))))
        # the same allocation in a tight loop (warm caches): the demand and B of the last flight's final pass,
        # the demand perturbed each call
        from kite_exudyn.allocation import ControlAllocator
        tau0, B = f.ks.flight.control_demand()
        al = ControlAllocator.from_model(surfaces)
        rng = np.random.default_rng(0)
        d, loop = np.zeros(5), []
        for _ in range(4000):
            tau = tau0 + rng.normal(size=3) * np.array([30.0, 30.0, 10.0])
            w0 = time.perf_counter()
            d = al.allocate(B, tau, d).delta
            loop.append(time.perf_counter() - w0)
    med = {k: np.median(np.array(v), axis=0) for k, v in rows.items()}
    return {"repeats": repeats, "duration_s": duration_s,
            **{f"{k}_{n}": float(med[k][i]) for k in med
               for i, n in enumerate(("cpu_s", "wall_s", "residuals", "jacobians", "allocation_median_us"))},
            "cpu_ratio": float(med["surfaces"][0] / med["torque"][0]),
            "wall_ratio": float(med["surfaces"][1] / med["torque"][1]),
            "residual_ratio": float(med["surfaces"][2] / med["torque"][2]),
            "allocation_loop_median_us": float(np.median(loop) * 1e6)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--torque-plan", required=True)
    ap.add_argument("--surfaces-plan", required=True)
    ap.add_argument("--cycles", type=int, nargs="+", default=[1])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--timing", type=int, default=0, metavar="N",
                    help="instead: N interleaved repeats of a 10 s flight in both modes, the cost ratio")
    a = ap.parse_args(argv)
    from kite_exudyn.params import load_model
    from kite_exudyn.trajectory import read_trajectory
    torque = load_model()
    surfaces = load_model(REPO / "models" / "caverly2018_surfaces.toml")
    t0, t1 = read_trajectory(a.torque_plan), read_trajectory(a.surfaces_plan)
    if a.timing:
        print(json.dumps(timing(torque, surfaces, t1, a.timing), indent=1))
        return 0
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
          "net (W) | tether (W) | attitude (W) | wall (s) | CPU (s) | alloc. median (us) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        sat = "-" if r["saturated_fraction"] is None else f"{100 * r['saturated_fraction']:.2f} %"
        al = "-" if r["allocation_median_us"] is None else f"{r['allocation_median_us']:.1f}"
        print(f"| {r['mode']} | {r['cycles']} | {r['seed']} | {r['attitude_rms_deg']:.2f} | "
              f"{r['attitude_rms_outside_switches_deg']:.2f} | {r['attitude_max_outside_switches_deg']:.2f} | {sat} | "
              f"{r['net_W']:.1f} | {r['tether_W']:.1f} | {r['attitude_W']:.1f} | {r['wall_s']:.1f} | {r['cpu_s']:.1f} | {al} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
