"""Benchmark: simulated seconds per wall second of the flying kiteplane against the structure alone.

Entry points: :func:`run` ``(duration_s=40.0, trajectory=None) -> dict``; as a script
``python bench/sim_speed.py [--duration S] [--trajectory FILE] [--json]``. Writes no files.

In ONE process, at the model's default solver settings and step (``simulation.step_s``), one core:

(a) the structure alone: fuselage + two flexible wings + clamps + gravity, no tether, flying free from
    v = (0, 12, 4) m/s (the baseline of the ratio);
(b) the pumping flight: the planned cycle (planned here with ``optim.plan`` unless a trajectory file is
    given) flown with gusts (seed 0) on the full model, by the fast load path (``ks.flight``: one compiled pass
    per Newton residual, the loads' Jacobian from the kernel);
(c) the same flight, first ``reference_s`` seconds, by the reference path (``tests/support/reference_loads.py``:
    the same loads through per-item Python user functions and Exudyn's system-wide numerical Jacobian: the
    mechanism of the previous implementation), for the before/after figures.

Each is one ``ks.solve`` (the flight's post-processing is not timed here; ``bench/run.py`` times whole runs).
Reported: wall and process-CPU speeds, the ratio full/structure, Newton iterations and Jacobian updates per
step, residual evaluations, and the Python time per residual (a timer around the pre-Newton function, or
around the reference path's user functions).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from tests.support.reference_loads import install_reference  # noqa: E402  (the repository on the path first)


def _solve(ks, duration_s: float) -> dict:
    from kite_exudyn.flight.assembly import exudyn_quiet
    with exudyn_quiet():            # Exudyn's console output off: the report is all we print
        c0, w0 = time.process_time(), time.perf_counter()
        ok = ks.solve(duration_s)
        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    it = ks.mbs.sys["dynamicSolver"].it
    steps = max(1, it.numberOfSteps)
    sd = ks.mbs.systemData
    finite = bool(np.all(np.isfinite(sd.GetODE2Coordinates())) and np.all(np.isfinite(sd.GetODE2Coordinates_t())))
    return {"ok": bool(ok) and finite, "duration_s": duration_s, "wall_s": wall, "cpu_s": cpu,
            "speed": duration_s / wall, "speed_cpu": duration_s / cpu, "steps": int(steps),
            "newton_per_step": it.newtonStepsCount / steps, "jacobians": int(it.newtonJacobiCount),
            "jacobians_per_step": it.newtonJacobiCount / steps}


def _timed_python(ks, functions=None) -> dict:
    """Wrap the flight loads' Python entry points with timers: the fast path's two registered functions, or the
    reference path's user ``functions`` (tests/support/reference_loads.py); returns the accumulator."""
    acc = {"residual_s": 0.0, "residuals": 0, "jacobian_s": 0.0, "jacobian_calls": 0}
    fl, mbs = ks.flight, ks.mbs
    if functions is None:
        pre, jac = fl.pre_newton_function, fl.jacobian_function

        def timed_pre(mbs_, t, i, j):
            c0 = time.perf_counter()
            pre(mbs_, t, i, j)
            acc["residual_s"] += time.perf_counter() - c0
            acc["residuals"] += 1

        def timed_jac(mbs_, t, a, b, c):
            c0 = time.perf_counter()
            r = jac(mbs_, t, a, b, c)
            acc["jacobian_s"] += time.perf_counter() - c0
            acc["jacobian_calls"] += 1
            return r

        mbs.SetPreNewtonResidualUserFunction(timed_pre)
        mbs.SetSystemJacobianUserFunction(timed_jac)
    else:
        # the reference path calls its two user functions (loads, ODE1 rates) once per residual and once per
        # perturbed coordinate of every Jacobian column: count all calls
        for obj, (key, f) in functions.items():

            def timed(*a, f=f):
                c0 = time.perf_counter()
                r = f(*a)
                acc["residual_s"] += time.perf_counter() - c0
                acc["residuals"] += 1
                return r

            mbs.SetObjectParameter(obj, key, timed)
        mbs.Assemble()
        fl.bind()
    return acc


def plan_trajectory(model):
    """The planned pumping cycle of the model (optim.plan, SCP), through the trajectory file format."""
    import tempfile
    from optim import plan, read_trajectory, write_trajectory
    res = plan(model, method="scp", verbose=False)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "trajectory.json"
        write_trajectory(path, res.to_json())
        return read_trajectory(path)


def run(duration_s: float = 40.0, trajectory=None, reference_s: float = 10.0) -> dict:
    """Speeds of the structure alone, the fast pumping flight and the reference path (module docstring)."""
    from kite_exudyn import load_model
    from kite_exudyn.flight.assembly import BuildOptions, build
    from kite_exudyn.schedule import Schedule
    from kite_exudyn.wind import Wind

    m = load_model()
    t0 = time.perf_counter()
    traj = trajectory if trajectory is not None else plan_trajectory(m)
    plan_s = time.perf_counter() - t0 if trajectory is None else 0.0
    sched = Schedule.from_trajectory(traj)

    structure = _solve(build(m, BuildOptions(tether=False, initial_velocity_m_s=(0.0, 12.0, 4.0))), duration_s)

    def flying(dur):
        wind = Wind.from_model(m, gusts=True, seed=0, duration_s=dur + 1.0)
        return build(m, BuildOptions(aero=True, control=True, wind=wind, schedule=sched,
                                     initial_tether_tension_N=sched.tension(0.0)))

    c0 = time.perf_counter()
    ks = flying(duration_s)                  # first build loads the compiled laws (numba cache) ...
    sd = ks.mbs.systemData                   # ... and the Jacobian's (kept out of the timed solves)
    ks.flight.jacobian_triplets(0.0, sd.GetODE2Coordinates(), sd.GetODE2Coordinates_t(), sd.GetODE1Coordinates(),
                                -1.0, -1.0, -1.0)
    setup_s = time.perf_counter() - c0
    full = _solve(ks, duration_s)
    timed = flying(duration_s)
    acc = _timed_python(timed)
    full_timed = _solve(timed, duration_s)
    full["python_us_per_residual"] = 1e6 * acc["residual_s"] / max(1, acc["residuals"])
    full["residuals"] = acc["residuals"]
    full["residuals_per_step"] = acc["residuals"] / full_timed["steps"]
    full["python_ms_per_jacobian"] = 1e3 * acc["jacobian_s"] / max(1, acc["jacobian_calls"])
    full["python_share"] = (acc["residual_s"] + acc["jacobian_s"]) / full_timed["wall_s"]

    ref = flying(reference_s)               # the same first seconds, for comparison with full["first"]
    racc = _timed_python(ref, install_reference(ref))
    reference = _solve(ref, reference_s)
    reference["python_calls"] = racc["residuals"]
    reference["python_calls_per_step"] = racc["residuals"] / reference["steps"]
    reference["python_us_per_call"] = 1e6 * racc["residual_s"] / max(1, racc["residuals"])
    reference["python_share"] = racc["residual_s"] / reference["wall_s"]
    return {"duration_s": duration_s, "step_s": m.simulation.step_s, "plan_s": plan_s, "flight_setup_s": setup_s,
            "structure": structure, "full": full, "reference": reference,
            "ratio": full["speed"] / structure["speed"], "ratio_cpu": full["speed_cpu"] / structure["speed_cpu"],
            "speedup_over_reference": full["speed_cpu"] / reference["speed_cpu"]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="bench/sim_speed.py", description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=40.0, help="simulated seconds (default 40: one cycle)")
    ap.add_argument("--trajectory", default=None, help="trajectory file (default: plan one here)")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    traj = None
    if a.trajectory:
        from optim import read_trajectory
        traj = read_trajectory(a.trajectory)
    r = run(a.duration, traj)
    if a.json:
        print(json.dumps(r))
        return 0
    s, f, ref = r["structure"], r["full"], r["reference"]
    print(f"simulated {r['duration_s']:g} s at h = {r['step_s']:g} s (flight set-up {r['flight_setup_s']:.2f} s, not timed)")
    print(f"structure alone      : {s['speed']:6.2f} x real time (cpu {s['speed_cpu']:.2f} x), "
          f"{s['newton_per_step']:.2f} Newton it./step, {s['jacobians_per_step']:.4f} Jacobians/step")
    print(f"pumping flight, fast : {f['speed']:6.2f} x real time (cpu {f['speed_cpu']:.2f} x), "
          f"{f['newton_per_step']:.2f} Newton it./step, {f['jacobians_per_step']:.4f} Jacobians/step, "
          f"{f['python_us_per_residual']:.1f} us Python per residual, {f['python_ms_per_jacobian']:.2f} ms per Jacobian")
    print(f"pumping flight, ref. : {ref['speed']:6.2f} x real time (cpu {ref['speed_cpu']:.2f} x), "
          f"{ref['newton_per_step']:.2f} Newton it./step, {ref['jacobians_per_step']:.4f} Jacobians/step, "
          f"{ref['python_calls_per_step']:.0f} Python calls/step at {ref['python_us_per_call']:.1f} us")
    print(f"ratio full/structure: {r['ratio']:.3f} (cpu {r['ratio_cpu']:.3f}); fast/reference: {r['speedup_over_reference']:.1f}x")
    return 0 if (s["ok"] and f["ok"] and ref["ok"]) else 1


if __name__ == "__main__":
    sys.exit(main())
