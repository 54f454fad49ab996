"""Reproduction of the paper's flights: the planner's optimal cycle flown on the high-fidelity
model with gusts, 1 cycle and 3 cycles, for seeds 0-4; average net power and energy per cycle next to
the paper's 447 W (1 cycle) and 490 W (3 cycles), the spread over seeds, wingtip-deflection and
angle-of-attack ranges, and the wing's linear-validity monitor (peak deflection over the
clamp-to-free-edge length, the flag, the peak wing load next to the 10 %-off load).

    python bench/reproduce.py [--model FILE] [--seeds 0 1 2 3 4] [--trajectory FILE] [--logs DIR] [--json]

``--model`` defaults to the built-in model (the paper's clamp); e.g. ``models/caverly2018_root_clamp.toml`` for
the root-clamped variant.

Flights run two at a time on the campaigns' executor (two local dask workers): two campaigns (1 and 3 cycles)
under --logs (default logs/).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))


def run(seeds=(0, 1, 2, 3, 4), trajectory=None, logs="logs", model_path=None) -> dict:
    """The planned cycle flown 1 and 3 cycles for each seed: two campaigns on the one flight executor
    (:func:`kite_exudyn.campaigns.campaign.campaign`), their samples tables and statistics, the wing's validity."""
    from kite_exudyn import clamped_frequencies_hz, load_model, wing_matrices
    from kite_exudyn.campaigns.campaign import campaign
    from kite_exudyn.comparison import PAPER
    from optim import plan, write_trajectory
    t0 = time.perf_counter()
    model = load_model(model_path)
    if trajectory is None:
        res = plan(model, method="scp", verbose=False)
        trajectory = str(Path(logs) / "reproduce_trajectory.json")
        Path(logs).mkdir(parents=True, exist_ok=True)
        write_trajectory(trajectory, res.to_json())
        planned = {"energy_J": res.energy_J, "average_power_W": res.average_power_W}
    else:
        planned = json.loads(Path(trajectory).read_text())
        planned = {"energy_J": planned["energy_J"], "average_power_W": planned["average_power_W"]}
    w = model.wing
    out = {"model": str(model.source), "wing": {"clamp": w.clamp, "youngs_modulus_Pa": w.youngs_modulus_Pa,
                                                "clamp_to_free_edge_m": w.clamp_to_free_edge_m,
                                                "first_frequency_hz": float(clamped_frequencies_hz(wing_matrices(w))[0])},
           "planned": planned, "flights": [], "campaigns": {}, "wall_s": 0.0}
    for c, paper in ((1, PAPER["fly1_power_W"]), (3, PAPER["flyN_power_W"])):
        camp = campaign(model, seeds=seeds, trajectory=trajectory, cycles=c, logs_dir=logs, workers=2)
        out["campaigns"][c] = str(camp.folder)
        for r in sorted(camp.samples.to_pylist(), key=lambda r: r["seed"]):
            sm = json.loads((Path(r["run_dir"]) / "summary.json").read_text())
            out["flights"].append({"seed": r["seed"], "cycles": c, "status": sm["status"],
                                   "average_net_power_W": sm["average_net_power_W"],
                                   "energy_per_cycle_J": sm["energy_per_cycle_J"],
                                   "average_tether_power_W": sm["average_tether_power_W"],
                                   "average_attitude_power_W": sm["average_attitude_power_W"],
                                   "wingtip_deflection_range_m": sm["wingtip_deflection_range_m"],
                                   "alpha_wing_range_deg": [math.degrees(a) for a in sm["alpha_wing_range_rad"]],
                                   **{k: sm.get(k) for k in ("max_wing_deflection_ratio", "max_wing_slope_rad",
                                                             "linear_wing_valid", "linear_error_at_peak",
                                                             "peak_wing_load_N", "linear_limit_load_N")},
                                   "real_time_factor": sm["real_time_factor"], "wall_s": sm["wall_s"],
                                   "run_dir": sm["run_dir"]})
        st = camp.statistics[0]["average_net_power_W"]
        p = [f["average_net_power_W"] for f in out["flights"] if f["cycles"] == c and f["status"] == "completed"]
        if p:
            fl = [f for f in out["flights"] if f["cycles"] == c and f["status"] == "completed"]
            out[f"cycles_{c}"] = {"mean_W": st["mean"], "std_W": st["std"] or 0.0, "ci95_W": st["ci95"],
                                  "min_W": min(p), "max_W": max(p), "paper_W": paper,
                                  "relative_difference": (st["mean"] - paper) / paper,
                                  "max_wing_deflection_ratio": max(f["max_wing_deflection_ratio"] for f in fl),
                                  "linear_wing_valid_all": all(f["linear_wing_valid"] for f in fl),
                                  "peak_wing_load_N": max(f["peak_wing_load_N"] for f in fl),
                                  "tip_range_m": [min(f["wingtip_deflection_range_m"][0] for f in fl),
                                                  max(f["wingtip_deflection_range_m"][1] for f in fl)]}
    out["wall_s"] = time.perf_counter() - t0
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    ap.add_argument("--trajectory", default=None)
    ap.add_argument("--logs", default="logs")
    ap.add_argument("--model", default=None, help="model file (default: the built-in model)")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    r = run(tuple(a.seeds), a.trajectory, a.logs, a.model)
    if a.json:
        print(json.dumps(r, indent=1))
        return 0
    w = r["wing"]
    print(f"model {r['model']}: wing clamp {w['clamp']!r}, E = {w['youngs_modulus_Pa']:.3g} Pa, first clamped mode "
          f"{w['first_frequency_hz']:.4g} Hz, clamp to free edge L = {w['clamp_to_free_edge_m']:g} m")
    print(f"planned: {r['planned']['energy_J'] / 1e3:.2f} kJ ({r['planned']['average_power_W']:.0f} W)")
    print(f"{'seed':>4} {'cycles':>6} {'P_net (W)':>10} {'E/cycle (kJ)':>24} {'tip (m)':>16} {'alpha wing (deg)':>18} "
          f"{'w/L':>6} {'linear':>6} {'load (N)':>9} {'RTF':>5}")
    for f in r["flights"]:
        e = ", ".join(f"{x / 1e3:.2f}" for x in f["energy_per_cycle_J"])
        tip = "{:.3f}..{:.3f}".format(*f["wingtip_deflection_range_m"])
        al = "{:.1f}..{:.1f}".format(*f["alpha_wing_range_deg"])
        print(f"{f['seed']:>4} {f['cycles']:>6} {f['average_net_power_W']:10.1f} {e:>24} {tip:>16} {al:>18} "
              f"{f['max_wing_deflection_ratio']:6.3f} {'yes' if f['linear_wing_valid'] else 'no':>6} "
              f"{f['peak_wing_load_N']:9.1f} {f['real_time_factor']:5.2f}")
    for c in (1, 3):
        s = r.get(f"cycles_{c}")
        if s:
            print(f"{c} cycle(s): {s['mean_W']:.1f} +- {s['std_W']:.1f} W over seeds (paper {s['paper_W']:.0f} W, "
                  f"{100 * s['relative_difference']:+.1f} %); peak w/L {s['max_wing_deflection_ratio']:.3f}, "
                  f"linear in every flight: {'yes' if s['linear_wing_valid_all'] else 'no'}")
    print(f"wall {r['wall_s']:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
