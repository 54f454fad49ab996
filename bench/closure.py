"""Closure of repeated cycles: the identified periodic plan flown 10 cycles with gusts, open and closed loop.

    python bench/closure.py [--model FILE] [--identified FILE] [--trajectory FILE] [--pattern planar|crosswind]
                            [--cycles 10]
                            [--seeds 0 1 2 3 4] [--loops lqr none] [--logs DIR] [--figure PNG] [--output JSON]
                            [--json]

Without ``--identified`` the planning model is identified from ``--model`` (:func:`kite_exudyn.plan.identification.identify`);
without ``--trajectory`` the periodic cycle of ``--pattern`` is planned on it (``optim.plan(periodic=True)``; a
crosswind trajectory file, ``kite-exudyn optimize FILE --pattern crosswind --periodic``, gives the crosswind rows). Each seed is flown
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
    """One flight in a worker process: (model path, trajectory path, cycles, seed, tracking, logs) -> (summary,
    per-phase energies of every cycle: reel-out and reel-in split where the plan's reel-out ends)."""
    model_path, traj_path, cycles, seed, tracking, logs = job
    import numpy as np
    from kite_exudyn.params import load_model
    from kite_exudyn.flight.simulate import simulate
    from kite_exudyn.channels import read_channels
    from optim import read_trajectory
    traj = read_trajectory(traj_path)
    res = simulate(load_model(model_path), trajectory=traj, cycles=cycles, seed=seed,
                   logs_dir=logs, record=False, tracking=tracking, trajectory_path=traj_path)
    s = res.summary.to_json()
    ch = read_channels(Path(s["run_dir"]) / "channels.parquet")
    t, e = ch["time_s"], ch["e_net_J"]
    P, split = float(traj.t_s[-1] - traj.t_s[0]), _plan_phases(traj)["split_s"]
    phases = []
    for c in range(len(s["cycle_energy_J"])):
        a, m, b = c * P, c * P + split, min((c + 1) * P, float(t[-1]))
        out = (t >= a + 1.0) & (t <= m - 1.0)         # the reel-out's plateau (T_max) for its mean tension
        phases.append({"reel_out_J": float(np.interp(m, t, e) - np.interp(a, t, e)),
                       "reel_in_J": float(np.interp(b, t, e) - np.interp(m, t, e)),
                       "reel_out_mean_tension_N": float(np.mean(ch["tension_N"][out])),
                       "reel_out_mean_speed_m_s": float(np.mean(ch["reel_out_speed_m_s"][out]))})
    return s, phases


def _plan_phases(traj) -> dict:
    """The plan's reel-out and reel-in: the split where its radial speed turns negative, and each phase's energy
    (T d|r|/dt of the planner's model on the tracker's 20 ms reference)."""
    import numpy as np
    from optim import PointMassModel
    from kite_exudyn.flight.tracking import reference
    pm = PointMassModel(**traj.point_mass_model)
    t, X, U = reference(traj, pm, 0.02)
    npos = X.shape[1] // 2                            # planar (y, z, y', z'); crosswind (x, y, z, x', y', z')
    rdot = np.sum(X[:, :npos] * X[:, npos:], axis=1) / np.linalg.norm(X[:, :npos], axis=1)
    p = U[:, -1] * rdot
    top = int(np.argmax(rdot))                        # inside the reel-out; it ends where d|r|/dt turns negative
    k = top + int(np.argmax(rdot[top:] <= 0.0))
    split = float(t[k] - t[0])
    return {"split_s": split, "reel_out_J": float(np.trapezoid(p[:k + 1], t[:k + 1])),
            "reel_in_J": float(np.trapezoid(p[k:], t[k:])),
            "reel_out_mean_tension_N": float(np.mean(U[(t >= t[0] + 1.0) & (t <= t[0] + split - 1.0), -1]))}


def _metrics(s: dict, plan_J: float, phases=None) -> dict:
    """One flight's row: closure of every cycle end, energy against the plan, the trend, the tracker's cost."""
    dl = [abs(v) for v in s["cycle_end_tether_offset_m"]]
    off = s["cycle_end_offset_m"]
    e = s["cycle_energy_J"]
    r0 = s["closure_cycles"][0]["position_start_m"] if s["closure_cycles"] else [0.0, 0.0, 0.0]
    return {"seed": s["seed"], "tracking": s["tracking"], "status": s["status"], "cycles": len(e),
            "closed_cycles": s["closed_cycles"], "max_end_tether_offset_m": max(dl), "max_end_offset_m": max(off),
            "max_end_tether_offset_after_first_m": max(dl[1:], default=None),
            "max_end_offset_after_first_m": max(off[1:], default=None),
            "mean_energy_per_cycle_J": sum(e) / len(e), "fraction_of_plan": sum(e) / len(e) / plan_J,
            "energy_trend_per_cycle": s["energy_trend_per_cycle"], "cycle_energy_J": e,
            "cycle_end_tether_offset_m": s["cycle_end_tether_offset_m"], "cycle_end_offset_m": off,
            "tracking_wall_fraction": s["tracking_wall_fraction"], "wall_s": s["wall_s"],
            "real_time_factor": s["real_time_factor"], "run_dir": s["run_dir"],
            "cycle_end_displacement_m": [[b - a for a, b in zip(r0, c["position_end_m"])] for c in s["closure_cycles"]],
            "phases": phases or []}


def run(model_path=None, identified=None, trajectory=None, cycles=10, seeds=(0, 1, 2, 3, 4), logs="logs",
        log=print, loops=("lqr", "none"), pattern="planar") -> dict:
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
        log(f"closure: planning the periodic {pattern} cycle on it ...")
        res = plan(load_model(identified), periodic=True, pattern=pattern)
        trajectory = str(Path(logs) / f"closure_periodic_{pattern}.json")
        write_trajectory(trajectory, res.to_json())
    traj = read_trajectory(trajectory)
    plan_J = float(traj.energy_J)
    plan_phases = _plan_phases(traj)
    jobs = [(model_path, trajectory, cycles, s, tr, logs) for s in seeds for tr in loops]
    log(f"closure: {len(jobs)} flights of {cycles} cycles (plan {plan_J / 1e3:.2f} kJ per cycle), two at a time ...")
    flights = []
    with ProcessPoolExecutor(max_workers=2) as pool:
        for s, ph in pool.map(_fly, jobs):
            m = _metrics(s, plan_J, ph)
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
            "pattern": getattr(traj, "pattern", "planar"),
            "plan_energy_J": plan_J, "plan_phases": plan_phases, "periodic": bool(traj.periodic), "cycles": cycles, "seeds": list(seeds),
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


def phase_table(r: dict) -> str:
    """Where the energy goes: per flight, the mean per cycle (cycles 2 on: the first one starts from rest) of the
    reel-out and reel-in energies and the reel-out plateau's mean tension, against the plan's."""
    pp = r["plan_phases"]
    lines = ["| seed | loop | reel-out energy / plan | reel-in energy / plan | reel-out mean tension | reel-out mean speed | "
             "first cycle / plan |", "|---|---|---|---|---|---|---|",
             f"| plan | | {pp['reel_out_J'] / 1e3:.2f} kJ | {pp['reel_in_J'] / 1e3:.2f} kJ | "
             f"{pp['reel_out_mean_tension_N']:.1f} N | | |"]
    for f in sorted(r["flights"], key=lambda f: (f["tracking"] != "lqr", f["seed"])):
        ph = f["phases"][1:] or f["phases"]
        if not ph:
            continue
        mo = sum(p["reel_out_J"] for p in ph) / len(ph)
        mi = sum(p["reel_in_J"] for p in ph) / len(ph)
        lines.append(f"| {f['seed']} | {'closed (LQR)' if f['tracking'] == 'lqr' else 'open'} | "
                     f"{mo / 1e3:.2f} kJ ({100 * mo / pp['reel_out_J']:.1f} %) | {mi / 1e3:.2f} kJ "
                     f"({100 * mi / pp['reel_in_J']:.1f} %) | "
                     f"{sum(p['reel_out_mean_tension_N'] for p in ph) / len(ph):.1f} N | "
                     f"{sum(p['reel_out_mean_speed_m_s'] for p in ph) / len(ph):.2f} m/s | "
                     f"{100 * f['cycle_energy_J'][0] / r['plan_energy_J']:.1f} % |")
    return "\n".join(lines)


def figure(r: dict, path) -> None:
    """The closure figure: per cycle end, the fuselage's distance from its start and its crosswind x, and the
    cycle's energy against the plan; closed loop solid, open loop dashed, one colour per seed."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 3, figsize=(15, 4.2))
    for f in r["flights"]:
        c = f"C{f['seed'] % 10}"
        ls = "-" if f["tracking"] == "lqr" else "--"
        n = range(1, len(f["cycle_end_offset_m"]) + 1)
        lab = f"seed {f['seed']} {'LQR' if f['tracking'] == 'lqr' else 'open'}"
        ax[0].plot(n, f["cycle_end_offset_m"], ls, color=c, marker="o", ms=3, label=lab)
        ax[1].plot(n, [d[0] for d in f["cycle_end_displacement_m"]], ls, color=c, marker="o", ms=3)
        ax[2].plot(n, [100 * e / r["plan_energy_J"] for e in f["cycle_energy_J"]], ls, color=c, marker="o", ms=3)
    ax[0].axhline(10.0, color="k", lw=0.8)
    ax[0].set(xlabel="cycle", ylabel="distance from the start at the cycle end (m)", title="closure: position")
    for y in (-10.0, 10.0):
        ax[1].axhline(y, color="k", lw=0.8)
    ax[1].set(xlabel="cycle", ylabel="crosswind x at the cycle end (m)", title="the lateral drift")
    ax[2].axhline(95.0, color="k", lw=0.8)
    ax[2].set(xlabel="cycle", ylabel="cycle energy / plan (%)", title=f"energy (plan {r['plan_energy_J'] / 1e3:.2f} kJ)")
    ax[0].legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--model", default=None)
    ap.add_argument("--identified", default=None, help="identified model file (kite-exudyn identify -o)")
    ap.add_argument("--trajectory", default=None, help="periodic trajectory (kite-exudyn optimize FILE --periodic)")
    ap.add_argument("--pattern", choices=["planar", "crosswind"], default="planar",
                    help="the cycle planned when no --trajectory is given (default planar)")
    ap.add_argument("--cycles", type=int, default=10)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    ap.add_argument("--logs", default="logs")
    ap.add_argument("--loops", nargs="+", choices=["lqr", "none"], default=["lqr", "none"],
                    help="closed (lqr) and/or open (none) loop (default both)")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--figure", default=None, help="write the closure figure (PNG)")
    ap.add_argument("--output", default=None, help="write the result as JSON to this file")
    a = ap.parse_args(argv)
    r = run(a.model, a.identified, a.trajectory, a.cycles, tuple(a.seeds), a.logs,
            log=(lambda m: print(m, file=sys.stderr)) if a.json else print, loops=tuple(a.loops), pattern=a.pattern)
    if a.output:
        Path(a.output).write_text(json.dumps(r, indent=1))
    if a.figure:
        figure(r, a.figure)
    if a.json:
        print(json.dumps(r, indent=1))
        return 0
    print(f"pattern {r['pattern']}, plan {r['plan_energy_J'] / 1e3:.2f} kJ per cycle, {r['cycles']} cycles")
    print(table(r))
    print()
    print(phase_table(r))
    for k, v in r["targets"].items():
        print(f"{'met   ' if v else 'missed'}  {k}")
    print(f"wall {r['wall_s']:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
