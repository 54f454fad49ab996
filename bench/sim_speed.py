"""Benchmark: simulated seconds per wall second, structure alone vs the full flying model (issue 3).

Entry points: :func:`run` ``(duration_s=20.0) -> dict``; as a script ``python bench/sim_speed.py
[duration_s] [--json]``. Writes no files.

In ONE process, at the model's default solver settings and step (``simulation.step_s``):
(a) the structure alone: fuselage + two flexible wings + clamps + gravity, no tether, flying free from
    v = (0, 12, 4) m/s (the lead's baseline; note: started tumbling, e.g. omega = (0.3, 0.2, 0.1) rad/s,
    the structure alone needs ~6 Newton iterations per step instead of 1 and runs ~4x slower);
(b) the full model: structure + aerodynamics (10 points, Jones states) + wind (shear and seeded gusts)
    + tether and drum + DCM-PID, trimmed pitch 0.0113 rad, winch force 61 N.
Each over ``duration_s`` simulated seconds in one SolveDynamic call. Reported: both speeds (wall and
process CPU), their ratio, Newton iterations per step, Jacobian updates, and the one-off set-up cost
of the flight loads (first call: numba cache load or compile), which is kept out of the timed solve.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

PITCH_RAD = 0.0113
TENSION_N = 61.0


def _timed_solve(ks, duration_s: float) -> dict:
    from kite_exudyn.assembly import exudyn_output_to
    with exudyn_output_to(None):            # Exudyn's console warnings off: the report is all we print
        c0, w0 = time.process_time(), time.perf_counter()
        ok = ks.solve(duration_s)
        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    it = ks.mbs.sys["dynamicSolver"].it
    steps = max(1, it.numberOfSteps)
    sd = ks.mbs.systemData
    finite = bool(np.all(np.isfinite(sd.GetODE2Coordinates())) and np.all(np.isfinite(sd.GetODE2Coordinates_t())))
    return {"ok": bool(ok) and finite, "wall_s": wall, "cpu_s": cpu, "speed": duration_s / wall, "speed_cpu": duration_s / cpu,
            "newton_per_step": it.newtonStepsCount / steps, "jacobians": int(it.newtonJacobiCount), "steps": int(steps)}


def run(duration_s: float = 20.0, *, newton: dict | None = None, step_s: float | None = None) -> dict:
    """Simulated seconds per wall second of the structure alone and of the full model (see module doc).

    ``newton`` (optional): Newton settings to try on both models, e.g. ``{"relativeTolerance": 1e-8,
    "modifiedNewtonContractivity": 0.05}``; ``step_s`` (optional): another step. Default: the model's.
    """
    from kite_exudyn import load_model
    from kite_exudyn.assembly import BuildOptions, build
    from kite_exudyn.wind import Wind

    m = load_model()
    def tune(ks):
        for k, v in (newton or {}).items():
            setattr(ks.simulation_settings.timeIntegration.newton, k, v)
        return ks

    ks_s = tune(build(m, BuildOptions(tether=False, initial_velocity_m_s=(0.0, 12.0, 4.0), step_s=step_s)))
    structure = _timed_solve(ks_s, duration_s)

    wind = Wind.from_model(m, gusts=True, seed=0, duration_s=duration_s + 10.0)
    ks = tune(build(m, BuildOptions(aero=True, control=True, wind=wind, pitch_schedule=lambda t: PITCH_RAD,
                                    winch_force=lambda t: TENSION_N, initial_tether_tension_N=TENSION_N, step_s=step_s)))
    fl = ks.extra["flight"]
    sd = ks.mbs.systemData
    c0 = time.perf_counter()
    fl.compute(0.0, sd.GetODE2Coordinates(), sd.GetODE2Coordinates_t(), sd.GetODE1Coordinates())  # warm-up
    setup_s = time.perf_counter() - c0
    fl._key = None
    full = _timed_solve(ks, duration_s)
    kern = getattr(fl, "_fast", None)
    return {"duration_s": duration_s, "step_s": step_s or m.simulation.step_s, "newton": dict(newton or {}),
            "structure": structure, "full": full, "ratio": full["speed"] / structure["speed"],
            "flight_loads_setup_s": setup_s,
            "kernel": ("compiled" if getattr(kern, "compiled", False) else "python") if kern is not None else "numpy"}


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    as_json = "--json" in argv
    argv = [a for a in argv if a != "--json"]
    r = run(float(argv[0]) if argv else 20.0)
    if as_json:
        print(json.dumps(r))
        return 0
    s, f = r["structure"], r["full"]
    print(f"simulated {r['duration_s']:g} s at h = {r['step_s']:g} s (kernel: {r['kernel']}, "
          f"flight-loads set-up {r['flight_loads_setup_s']:.2f} s, not timed)")
    print(f"structure alone : {s['speed']:7.2f} x real time (cpu {s['speed_cpu']:.2f} x), "
          f"{s['newton_per_step']:.2f} Newton it./step, {s['jacobians']} Jacobians")
    print(f"full model      : {f['speed']:7.2f} x real time (cpu {f['speed_cpu']:.2f} x), "
          f"{f['newton_per_step']:.2f} Newton it./step, {f['jacobians']} Jacobians")
    print(f"ratio full/structure: {r['ratio']:.3f}")
    return 0 if (s["ok"] and f["ok"]) else 1


if __name__ == "__main__":
    sys.exit(main())
