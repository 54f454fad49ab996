"""Benchmark: the structured family of crosswind starting guesses (optim.crosswind.guess_family).

As a script: ``python bench/crosswind_guesses.py [--refine K] [--iterations N]``. Every member of the family
(24 figure eights: bank period 8, 12, 16, 24 s x swing 50, 60, 70 deg x reel-out fraction 60, 70 %) is run
by the local crosswind SCP on 10 segments; the record gives its energy, status, iterations and wall time, and
(cheap criteria) its energy and violation after 10, 20 and 30 iterations. The K best converged members
(default 3) are then refined on 20 and 40 segments, as the plan refines its start. Prints one line per run and
a summary; takes a few minutes on 2 cores.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from kite_exudyn.params import load_model  # noqa: E402
from optim import PointMassModel, SCPOptions, SCPSolver  # noqa: E402
from optim.crosswind import CrosswindLimits, _resample, crosswind_problem, guess_family  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--refine", type=int, default=3, help="how many of the best 10-segment optima to refine")
    ap.add_argument("--iterations", type=int, default=100, help="iteration cap of each local run")
    args = ap.parse_args(argv)
    pm = PointMassModel.from_model(load_model())
    lim = CrosswindLimits()
    l0 = os.getloadavg()[0]
    solvers = {n: SCPSolver(crosswind_problem(pm, lim, segments=n), SCPOptions(max_iterations=args.iterations))
               for n in (10, 20, 40)}
    short = {k: SCPSolver(solvers[10].pr, SCPOptions(max_iterations=k)) for k in (10, 20, 30)}
    rows = []
    t_all = time.perf_counter()
    for name, U in guess_family(pm, lim, 10):
        cheap = {}
        for k, s in short.items():
            try:
                r = s.run(None, U)
                cheap[k] = (r.energy_J, r.max_violation)
            except FloatingPointError:
                cheap[k] = None
        t0 = time.perf_counter()
        try:
            r = solvers[10].run(None, U)
        except FloatingPointError as exc:
            print(f"{name}: no collocation solution of the guess ({exc})", flush=True)
            continue
        ok = r.max_violation <= 1.0
        rows.append((name, r, ok, time.perf_counter() - t0))
        txt = ", ".join(f"{k} it: {v[0] / 1e3:.1f} kJ (viol {v[1]:.3g})" if v else f"{k} it: -" for k, v in cheap.items())
        print(f"{name}: 10 seg {r.energy_J / 1e3:.2f} kJ {r.status}, {r.iterations} it, {time.perf_counter() - t0:.1f} s;"
              f" short runs: {txt}", flush=True)
    best = sorted((x for x in rows if x[2]), key=lambda x: -x[1].energy_J)[:args.refine]
    for name, r, _, _ in best:
        U = r.U
        parts = [f"10 seg {r.energy_J / 1e3:.2f} kJ"]
        for n in (20, 40):
            t0 = time.perf_counter()
            try:
                rr = solvers[n].run(None, _resample(U, n))
            except FloatingPointError:
                parts.append(f"{n} seg: no collocation solution")
                break
            U = rr.U
            parts.append(f"{n} seg {rr.energy_J / 1e3:.2f} kJ {rr.status} (viol {rr.max_violation:.3g}), {rr.iterations} it, "
                         f"{time.perf_counter() - t0:.1f} s")
            if rr.max_violation > 1.0:
                break
        print(f"refine {name}: " + "; ".join(parts), flush=True)
    feas = [x for x in rows if x[2]]
    print(f"\n{len(rows)} members ran, {len(feas)} feasible on 10 segments, energies "
          f"{min(x[1].energy_J for x in feas) / 1e3:.1f}..{max(x[1].energy_J for x in feas) / 1e3:.1f} kJ; "
          f"total {time.perf_counter() - t_all:.0f} s (load {l0:.1f} -> {os.getloadavg()[0]:.1f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
