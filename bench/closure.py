"""Closure of repeated cycles: the identified periodic plan flown 10 cycles with gusts, open and closed loop.

    python bench/closure.py [--model FILE] [--identified FILE] [--trajectory FILE] [--cycles 10]
                            [--seeds 0 1 2 3 4] [--loops lqr none] [--logs DIR] [--json]

Without ``--identified`` the planning model is identified from ``--model`` (:func:`kite_exudyn.plan.identification.identify`);
without ``--trajectory`` the periodic cycle is planned on it (``optim.plan(periodic=True)``). Each seed is flown
twice on the full kite with gusts: open loop (the plan's pitch and winch force played back: the paper's protocol)
and closed loop (``tracking="lqr"``, :mod:`kite_exudyn.flight.tracking`), two flights at a time (two processes). Per
flight: the closure of every cycle end (:mod:`kite_exudyn.closure`: tether length against the initial, fuselage
distance from its start), the per-cycle energy's linear trend as a fraction of its mean, the mean energy per cycle
against the plan, and the tracker's share of the wall time; then the issue's targets, met or missed:

- closed loop: every cycle end within 5 m of the initial tether length and 10 m of the initial position;
- closed loop: per-cycle energy slope within +-1 % of the mean per cycle;
- closed loop: mean energy per cycle >= 95 % of the plan;
- tracking <= 10 % of the flight's wall time.

The first cycle starts from the model's undeformed wings and rest aerodynamics at the plan's initial state, so its
transient is part of the record (reported separately as ``first cycle``).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))


def _fly(job):
    """One flight in a worker process: (model path, trajectory path, cycles, seed, tracking, logs) -> summary."""
    model_path, traj_path, cycles, seed, tracking, logs = job
    from kite_exudyn.params import load_model
    from kite_exudyn.flight.simulate import simulate
    from optim import read_trajectory
    res = simulate(load_model(model_path), trajectory=read_trajectory(traj_path), cycles=cycles, seed=seed,
                   logs_dir=logs, record=False, tracking=tracking, trajectory_path=traj_path)
    return res.summary.to_json()


def _metrics(s: dict, plan_J: float) -> dict:
    dl = [abs(v) for v in s["cycle_end_tether_offset_m"]]
    off = s["cycle_end_offset_m"]
    e = s["cycle_energy_J"]
    return {"seed": s["seed"], "tracking": s["tracking"], "status": s["status"], "cycles": len(e),
            "closed_cycles": s["closed_cycles"], "max_end_tether_offset_m": max(dl), "max_end_offset_m": max(off),
            "max_end_tether_offset_after_first_m": max(dl[1:], default=None),
            "max_end_offset_after_first_m": max(off[1:], default=None),
            "mean_energy_per_cycle_J": sum(e) / len(e), "fraction_of_plan": sum(e) / len(e) / plan_J,
            "energy_trend_per_cycle": s["energy_trend_per_cycle"], "cycle_energy_J": e,
            "cycle_end_tether_offset_m": s["cycle_end_tether_offset_m"], "cycle_end_offset_m": off,
            "tracking_wall_fraction": s["tracking_wall_fraction"], "wall_s": s["wall_s"],
            "real_time_factor": s["real_time_factor"], "run_dir": s["run_dir"]}


def run(model_path=None, identified=None, trajectory=None, cycles=10, seeds=(0, 1, 2, 3, 4), logs="logs",
        log=print, loops=("lqr", "none")) -> dict:
    from kite_exudyn.plan.identification import identify, write_identified_model
    from kite_exudyn.params import load_model
    from optim import plan, read_trajectory, write_trajectory
    t0 = time.perf_counter()
    Path(logs).mkdir(parents=True, exist_ok=True)
    model = load_model(model_path)
    if identified is None:
        log("closure: identifying the planning model ...")
        ident = identify(model, check_steady_states=False)
        identified = str(Path(logs) / "closure_identified.toml")
        write_identified_model(ident, identified, model.source, model.sha256)
    if trajectory is None:
        log("closure: planning the periodic cycle on it ...")
        res = plan(load_model(identified), periodic=True)
        trajectory = str(Path(logs) / "closure_periodic.json")
        write_trajectory(trajectory, res.to_json())
    traj = read_trajectory(trajectory)
    plan_J = float(traj.energy_J)
    jobs = [(model_path, trajectory, cycles, s, tr, logs) for s in seeds for tr in loops]
    log(f"closure: {len(jobs)} flights of {cycles} cycles (plan {plan_J / 1e3:.2f} kJ per cycle), two at a time ...")
    flights = []
    with ProcessPoolExecutor(max_workers=2) as pool:
        for s in pool.map(_fly, jobs):
            m = _metrics(s, plan_J)
            flights.append(m)
            log(f"closure: seed {m['seed']} {m['tracking']:>4}: {m['status']}, closed {m['closed_cycles']}/{m['cycles']}, "
                f"max |dL| {m['max_end_tether_offset_m']:.1f} m, max offset {m['max_end_offset_m']:.1f} m, "
                f"{100 * m['fraction_of_plan']:.1f} % of plan, trend {100 * (m['energy_trend_per_cycle'] or 0):+.2f} %, "
                f"{m['wall_s']:.0f} s wall")
    closed = [f for f in flights if f["tracking"] == "lqr" and f["status"] == "completed"]
    targets = {}
    if closed:
        targets = {
            "closed loop: every cycle end within 5 m of the initial tether length":
                all(f["max_end_tether_offset_m"] <= 5.0 for f in closed),
            "closed loop: every cycle end within 10 m of the initial position":
                all(f["max_end_offset_m"] <= 10.0 for f in closed),
            "closed loop: per-cycle energy slope within +-1 % of the mean":
                all(abs(f["energy_trend_per_cycle"] or 0.0) <= 0.01 for f in closed),
            "closed loop: mean energy per cycle >= 95 % of the plan": all(f["fraction_of_plan"] >= 0.95 for f in closed),
            "tracking <= 10 % of the wall time": all(f["tracking_wall_fraction"] <= 0.10 for f in closed),
        }
    return {"model": model_path or "built-in", "identified": identified, "trajectory": trajectory,
            "plan_energy_J": plan_J, "periodic": bool(traj.periodic), "cycles": cycles, "seeds": list(seeds),
            "flights": flights, "targets": targets, "wall_s": time.perf_counter() - t0}


def table(r: dict) -> str:
    """The Markdown table of the flights (the README's)."""
    head = ("seed", "loop", "closed cycles", "max abs tether offset at a cycle end (after the 1st)",
            "max position offset at a cycle end (after the 1st)", "mean energy per cycle / plan", "energy trend per cycle",
            "tracking share of wall", "wall")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for f in sorted(r["flights"], key=lambda f: (f["tracking"] != "lqr", f["seed"])):
        lines.append(f"| {f['seed']} | {'closed (LQR)' if f['tracking'] == 'lqr' else 'open'} | "
                     f"{f['closed_cycles']}/{f['cycles']} | {f['max_end_tether_offset_m']:.1f} m "
                     f"({f['max_end_tether_offset_after_first_m']:.1f} m) | {f['max_end_offset_m']:.1f} m "
                     f"({f['max_end_offset_after_first_m']:.1f} m) | {100 * f['fraction_of_plan']:.1f} % | "
                     f"{100 * (f['energy_trend_per_cycle'] or 0):+.2f} % | {100 * f['tracking_wall_fraction']:.1f} % | "
                     f"{f['wall_s']:.0f} s |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--model", default=None)
    ap.add_argument("--identified", default=None, help="identified model file (kite-exudyn identify -o)")
    ap.add_argument("--trajectory", default=None, help="periodic trajectory (kite-exudyn optimize FILE --periodic)")
    ap.add_argument("--cycles", type=int, default=10)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    ap.add_argument("--logs", default="logs")
    ap.add_argument("--loops", nargs="+", choices=["lqr", "none"], default=["lqr", "none"],
                    help="closed (lqr) and/or open (none) loop (default both)")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    r = run(a.model, a.identified, a.trajectory, a.cycles, tuple(a.seeds), a.logs,
            log=(lambda m: print(m, file=sys.stderr)) if a.json else print, loops=tuple(a.loops))
    if a.json:
        print(json.dumps(r, indent=1))
        return 0
    print(table(r))
    for k, v in r["targets"].items():
        print(f"{'met   ' if v else 'missed'}  {k}")
    print(f"wall {r['wall_s']:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
