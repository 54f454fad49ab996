"""Accuracy of the integration step: the planned 40 s pumping cycle (gusts, seed 0) flown at several steps
against the finest (the paper's wing, first mode 21.6 Hz, higher modes to 750 Hz).

    python bench/step_check.py [--model FILE] [--steps 0.002 0.001 0.0005] [--trajectory FILE] [--output-step S] [--json]

In one run: the planner's cycle (``optim.plan`` unless a trajectory file is given) flown by
``kite_exudyn.flight.simulate`` at each step, two flights at a time (two processes); reported per step: tether energy,
attitude-control energy and net energy (J), each relative to the finest step's, the largest wing deflection
ratio and the real-time factor. Writes run folders under ``--logs`` (default logs/) and nothing else.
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
    from kite_exudyn import load_model, simulate
    from optim import read_trajectory
    model_path, traj_path, step_s, output_step_s, logs = job
    model = load_model(model_path)
    if output_step_s is not None:
        model = model.replace(simulation__output_step_s=output_step_s)
    res = simulate(model, trajectory=read_trajectory(traj_path), cycles=1, seed=0, logs_dir=logs,
                   record=False, step_s=step_s, trajectory_path=traj_path)
    s = res.summary
    return {"step_s": step_s, "status": s["status"], "e_tether_J": s["average_tether_power_W"] * s["duration_s"],
            "e_attitude_J": s["average_attitude_power_W"] * s["duration_s"], "e_net_J": s["net_energy_J"],
            "max_wing_deflection_ratio": s["max_wing_deflection_ratio"], "real_time_factor": s["real_time_factor"],
            "wall_s": s["wall_s"], "run_dir": s["run_dir"]}


def run(model_path=None, steps=(0.002, 0.001, 0.0005), trajectory=None, logs="logs", output_step_s=None) -> dict:
    """The flights at each step; ``output_step_s`` overrides the model's channel sample spacing (the energies are
    trapezoidal integrals of the sampled powers: the attitude power oscillates with the stiff closed-loop pitch
    mode, which the model's 50 Hz sampling aliases)."""
    from kite_exudyn import load_model
    from optim import plan, write_trajectory
    t0 = time.perf_counter()
    if trajectory is None:
        res = plan(load_model(model_path), method="scp", verbose=False)
        trajectory = str(Path(logs) / "step_check_trajectory.json")
        Path(logs).mkdir(parents=True, exist_ok=True)
        write_trajectory(trajectory, res.to_json())
    import multiprocessing as mp
    with ProcessPoolExecutor(max_workers=2, mp_context=mp.get_context("spawn")) as pool:
        rows = list(pool.map(_fly, [(model_path, trajectory, h, output_step_s, logs) for h in steps]))
    ref = min(rows, key=lambda r: r["step_s"])
    for r in rows:
        for k in ("e_tether_J", "e_attitude_J", "e_net_J"):
            r[f"{k}_vs_finest"] = r[k] / ref[k] - 1.0 if ref[k] else None
    return {"model": str(load_model(model_path).source), "trajectory": trajectory, "output_step_s": output_step_s,
            "rows": rows,
            "wall_s": time.perf_counter() - t0}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--model", default=None, help="model file (default: the built-in model)")
    ap.add_argument("--steps", type=float, nargs="+", default=[0.002, 0.001, 0.0005])
    ap.add_argument("--trajectory", default=None)
    ap.add_argument("--logs", default="logs")
    ap.add_argument("--output-step", type=float, default=None, help="channel sample spacing (s; default: the model's)")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    r = run(a.model, tuple(a.steps), a.trajectory, a.logs, a.output_step)
    if a.json:
        print(json.dumps(r, indent=1))
        return 0
    print(f"model {r['model']}, trajectory {r['trajectory']}, channel spacing "
          f"{r['output_step_s'] or 'from the model'}")
    print(f"{'h (ms)':>7} {'status':>10} {'E_tether (J)':>13} {'vs finest':>10} {'E_att (J)':>10} {'vs finest':>10} "
          f"{'E_net (J)':>10} {'vs finest':>10} {'max w/L':>8} {'RTF':>6}")
    for x in r["rows"]:
        print(f"{1e3 * x['step_s']:7.2f} {x['status']:>10} {x['e_tether_J']:13.1f} {100 * x['e_tether_J_vs_finest']:+9.3f}% "
              f"{x['e_attitude_J']:10.1f} {100 * x['e_attitude_J_vs_finest']:+9.2f}% {x['e_net_J']:10.1f} "
              f"{100 * x['e_net_J_vs_finest']:+9.3f}% {x['max_wing_deflection_ratio']:8.4f} {x['real_time_factor']:6.2f}")
    print(f"wall {r['wall_s']:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
