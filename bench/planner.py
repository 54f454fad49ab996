"""Benchmark: the SCP planner against the scipy NLP cross-check on the default problem, in one run.

Entry points: :func:`run` ``(segments=None) -> dict``; as a script ``python bench/planner.py [--json]``.

Both solve SPEC §7 with the model file's values (N = 40, t1 = 40 s) through the same globalisation
(:func:`optim.plan_global`: coarse exploration from the paper's equilibrium guess and a Sobol cover
of the inputs, refinement of the best): the SCP (cvxpy + Clarabel, :mod:`optim.scp`) and the scipy
SLSQP multiple-shooting NLP (:func:`optim.solve_nlp`). The robustness over starts and models is
bench/planner_robustness.py.
Reported for each: energy (J, own discretisation and re-integrated with solve_ivp Radau),
average power, constraint violation, iterations, wall time; then the ratios SCP/NLP energy
(target >= 0.995) and NLP/SCP wall time (target >= 5), and the comparison with the paper's
19.6 kJ (490 W).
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

from kite_exudyn.params import load_model  # noqa: E402
from kite_exudyn.comparison import PAPER  # noqa: E402
from optim import PAPER_ENERGY_J, PointMassModel, plan, reintegrate, trim  # noqa: E402


def _entry(pm, r):
    U = np.stack([r.theta_rad, r.tension_N], axis=1)
    rr = reintegrate(pm, r.t_s, U)
    xe = rr["final_state"]
    return {"status": r.status, "start": r.start, "energy_J": r.energy_J, "energy_reintegrated_J": rr["energy_J"],
            "average_power_W": r.energy_J / pm.duration_s, "max_constraint_violation": r.max_constraint_violation,
            "terminal_offset_reintegrated_m": [float(xe[0] - pm.y0_m), float(xe[1] - pm.z0_m)],
            "max_abs_alpha_reintegrated_deg": float(np.degrees(rr["max_abs_alpha_rad"])),
            "iterations": r.iterations, "wall_s": r.wall_s, "starts": r.starts}


def run(segments: int | None = None) -> dict:
    """run(segments=None) -> dict: SCP and NLP on the default problem (module docstring)."""
    model = load_model()
    pm = PointMassModel.from_model(model)
    tr = trim(pm)
    t0 = time.perf_counter()
    scp = plan(model, method="scp", segments=segments, verbose=False)
    nlp = plan(model, method="nlp", segments=segments, verbose=False)
    s, n = _entry(pm, scp), _entry(pm, nlp)
    return {
        "benchmark": "planner",
        "segments": len(scp.t_s) - 1,
        "trim": {"theta_deg": tr.theta_deg, "tension_N": tr.tension_N, "paper_theta_deg": 0.65, "paper_tension_N": 61.0},
        "scp": s, "nlp": n,
        "energy_ratio_scp_over_nlp": s["energy_J"] / n["energy_J"],
        "wall_ratio_nlp_over_scp": n["wall_s"] / s["wall_s"],
        "targets": {"energy_ratio_min": 0.995, "wall_ratio_min": 5.0},
        "paper_energy_J": PAPER_ENERGY_J, "paper_average_power_W": PAPER["plan_power_W"],
        "scp_over_paper": s["energy_J"] / PAPER_ENERGY_J,
        "total_wall_s": time.perf_counter() - t0,
    }


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    res = run()
    if "--json" in argv:
        print(json.dumps(res, indent=2))
        return 0
    s, n = res["scp"], res["nlp"]
    print(f"trim: theta_eq = {res['trim']['theta_deg']:.4f} deg, T_eq = {res['trim']['tension_N']:.2f} N "
          f"(paper 0.65 deg, 61 N)")
    for name, e in (("SCP", s), ("NLP", n)):
        print(f"{name}: {e['status']:8s} E = {e['energy_J'] / 1e3:7.3f} kJ (re-integrated {e['energy_reintegrated_J'] / 1e3:7.3f}),"
              f" {e['average_power_W']:5.0f} W, violation {e['max_constraint_violation']:.2g}, "
              f"{e['iterations']} iterations, {e['wall_s']:.1f} s  [{e['start']}]")
    print(f"energy SCP/NLP = {res['energy_ratio_scp_over_nlp']:.4f} (target >= 0.995); "
          f"wall NLP/SCP = {res['wall_ratio_nlp_over_scp']:.1f}x (target >= 5x)")
    for name, e in (("SCP", s), ("NLP", n)):
        print(f"{name} local optima by start: " + "; ".join(
            f"{st['start']}: {st['energy_J'] / 1e3:.2f} kJ" for st in e["starts"]))
    print(f"paper: 19.6 kJ (490 W); SCP/paper = {res['scp_over_paper']:.3f}. The local optima differ mainly in the "
          f"reel-out -> reel-in switch time (PLANNER_NOTES); the runs above are the plan's explore and refine stages.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
