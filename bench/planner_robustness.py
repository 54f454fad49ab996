"""Benchmark: robustness of the globalised planner over starts and models, not a test.

Entry points: :func:`run` ``(models=..., methods=..., seeds=20) -> dict``; as a script
``python bench/planner_robustness.py [--quick] [--no-local] [--nlp-local] [--out FILE] [--json FILE]``.

For each model (the default; wind reference speed 5 and 7 m/s; point-mass area 3.5 m^2) and each
solver (SCP and the SLSQP cross-check), the globalised plan of :mod:`optim.globalise` is run from
the paper's equilibrium start and from 20 seeded random starts (:func:`optim.globalise.random_start`,
seeds 1..20: theta and T uniform in their bounds at 9 nodes). Local runs shared by several plans
(the Sobol exploration, common refinements) are computed once (``plan_global(cache=...)``); each
plan's wall time is the sum of its own runs' times, i.e. that of a stand-alone plan. For contrast,
the local SCP alone (no globalisation) on the full grid from the same starts (``--no-local`` skips
it; ``--nlp-local`` adds the local NLP, slow). "best" is the largest feasible energy any run of
either solver reached at that model; a plan is "within" if it ends within 0.5 % of it.

Also measured on the default model: the planning stage as run by ``kite-exudyn optimize``
(``optim.plan``, no cache) for SCP and NLP, and the SCP plan re-integrated with solve_ivp (Radau).
The machine's load average is printed beside every wall time.
"""

from __future__ import annotations

import json
import math
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from kite_exudyn.params import load_model  # noqa: E402
from optim import PointMassModel, PumpingCycleProblem, SCPOptions, SCPSolver, plan, plan_global, reintegrate  # noqa: E402
from optim.globalise import equilibrium_start, random_start, resample  # noqa: E402
from optim.nlp import solve_nlp  # noqa: E402

MODELS = {
    "default": {},
    "wind 5 m/s": {"wind__reference_speed_m_s": 5.0},
    "wind 7 m/s": {"wind__reference_speed_m_s": 7.0},
    "area 3.5 m^2": {"pointmass__area_m2": 3.5},
}
WITHIN = 0.005


def _load():
    try:
        return os.getloadavg()[0]
    except OSError:
        return float("nan")


def _starts(pm, seeds):
    return [("equilibrium", equilibrium_start(pm, 8))] + [(f"random {k}", random_start(pm, k, 8)) for k in seeds]


def _stats(vals):
    v = np.asarray(vals, dtype=float)
    return {"min": float(np.min(v)), "median": float(np.median(v)), "max": float(np.max(v))}


def run(models=tuple(MODELS), methods=("scp", "nlp"), seeds=range(1, 21), local=True, nlp_local=False,
        log=print) -> dict:
    """run(models, methods, seeds) -> dict of per-model, per-method tables (module docstring)."""
    base = load_model()
    out = {"machine": {"platform": platform.platform(), "cpus": os.cpu_count(), "python": platform.python_version()},
           "within_rel": WITHIN, "models": {}}
    for mname in models:
        model = base.replace(**MODELS[mname]) if MODELS[mname] else base
        pm = PointMassModel.from_model(model)
        starts = _starts(pm, seeds)
        entry = {"plans": {}, "local": {}}
        for method in methods:
            cache, rows = {}, []
            for name, U in starts:
                g = plan_global(pm, method=method, start=U, start_name=name, cache=cache)
                rec = g.best_record
                rows.append({"start": name, "energy_J": rec.energy_J if rec.feasible else -math.inf,
                             "feasible": rec.feasible, "status": rec.status, "iterations": g.iterations,
                             "wall_s": float(sum(r.wall_s for r in g.records)), "best_from": rec.start})
                log(f"{mname:12s} {method} plan  [{name:11s}] {rows[-1]['energy_J']:9.1f} J  {g.iterations:4d} it  "
                    f"{rows[-1]['wall_s']:6.1f} s  (best from {rec.start}; load {_load():.1f})")
            entry["plans"][method] = rows
        if local:
            for method in (("scp", "nlp") if nlp_local else ("scp",)):
                rows = []
                solver = SCPSolver(PumpingCycleProblem(pm), SCPOptions()) if method == "scp" else None
                for name, U in starts:
                    t0 = time.perf_counter()
                    if method == "scp":
                        try:
                            r = solver.run(None, resample(U, pm.segments))
                            feas, E, it = r.max_violation <= 1.0, r.energy_J, r.iterations
                        except FloatingPointError:
                            feas, E, it = False, -math.inf, 0
                    else:
                        r = solve_nlp(pm, guesses=[(name, resample(U, pm.segments))])
                        feas, E, it = r.status == "optimal", r.energy_J, r.iterations
                    rows.append({"start": name, "energy_J": E if feas else -math.inf, "feasible": bool(feas),
                                 "iterations": int(it), "wall_s": time.perf_counter() - t0})
                    log(f"{mname:12s} {method} local [{name:11s}] {rows[-1]['energy_J']:9.1f} J  {it:4d} it  "
                        f"{rows[-1]['wall_s']:6.1f} s  (load {_load():.1f})")
                entry["local"][method] = rows
        allE = [r["energy_J"] for rows in list(entry["plans"].values()) + list(entry["local"].values())
                for r in rows if r["feasible"]]
        best = max(allE)
        entry["best_any_J"] = best
        entry["summary"] = {}
        for kind, group in (("plan", entry["plans"]), ("local", entry["local"])):
            for method, rows in group.items():
                E = [r["energy_J"] for r in rows]
                within = sum(1 for e in E if e >= (1 - WITHIN) * best)
                entry["summary"][f"{method} {kind}"] = {
                    "energy_kJ": _stats([e / 1e3 if math.isfinite(e) else np.nan for e in E]) if all(map(math.isfinite, E))
                    else {"min": float("nan"), **{k: v for k, v in _stats([e / 1e3 for e in E if math.isfinite(e)]).items() if k != "min"}},
                    "infeasible": sum(1 for r in rows if not r["feasible"]),
                    "within": within, "runs": len(rows), "fraction_within": within / len(rows),
                    "iterations": _stats([r["iterations"] for r in rows]),
                    "wall_s": _stats([r["wall_s"] for r in rows])}
        out["models"][mname] = entry
    return out


def stage_timing(log=print) -> dict:
    """The planning stage of ``kite-exudyn optimize`` on the default model (plan(), no cache)."""
    model = load_model()
    pm = PointMassModel.from_model(model)
    res = {}
    for method in ("scp", "nlp"):
        l0 = _load()
        t0 = time.perf_counter()
        p = plan(model, method=method)
        wall = time.perf_counter() - t0
        res[method] = {"energy_J": p.energy_J, "status": p.status, "iterations": p.iterations, "wall_s": wall,
                       "load_before": l0, "load_after": _load(), "start": p.start}
        if method == "scp":
            U = np.stack([p.theta_rad, p.tension_N], axis=1)
            rr = reintegrate(pm, p.t_s, U)
            xe = rr["final_state"]
            res[method]["reintegrated_J"] = rr["energy_J"]
            res[method]["reintegration_rel"] = (rr["energy_J"] - p.energy_J) / p.energy_J
            res[method]["terminal_offset_m"] = [float(xe[0] - pm.y0_m), float(xe[1] - pm.z0_m)]
            res[method]["max_abs_alpha_deg"] = math.degrees(rr["max_abs_alpha_rad"])
            res[method]["theta_range_deg"] = [math.degrees(float(np.min(p.theta_rad))), math.degrees(float(np.max(p.theta_rad)))]
            res[method]["tension_range_N"] = [float(np.min(p.tension_N)), float(np.max(p.tension_N))]
        log(f"planning stage {method}: {p.energy_J:.1f} J, {p.status}, {p.iterations} it, {wall:.1f} s "
            f"(load {l0:.1f} -> {_load():.1f})")
    res["wall_ratio_nlp_over_scp"] = res["nlp"]["wall_s"] / res["scp"]["wall_s"]
    return res


def markdown(r: dict, timing: dict | None) -> str:
    lines = ["# Planner robustness: globalised SCP and NLP over starts and models", "",
             f"Machine: {r['machine']['platform']}, {r['machine']['cpus']} CPUs, Python {r['machine']['python']}. "
             f"Command: `nice -n 10 .venv/bin/python bench/planner_robustness.py --out bench/results_planner.md`. "
             f"Each plan from the equilibrium and 20 seeded random starts; 'within' = final energy within "
             f"{100 * r['within_rel']:.1f} % of the best any run of either solver reached at that model.", ""]
    if timing:
        s, n = timing["scp"], timing["nlp"]
        lines += ["## Planning stage, default model (`optim.plan`, as `kite-exudyn optimize` runs it)", "",
                  "| solver | energy | status | iterations | wall | load (1 min) |", "|---|---|---|---|---|---|",
                  f"| SCP | {s['energy_J'] / 1e3:.3f} kJ | {s['status']} | {s['iterations']} | {s['wall_s']:.1f} s | "
                  f"{s['load_before']:.1f} -> {s['load_after']:.1f} |",
                  f"| NLP | {n['energy_J'] / 1e3:.3f} kJ | {n['status']} | {n['iterations']} | {n['wall_s']:.1f} s | "
                  f"{n['load_before']:.1f} -> {n['load_after']:.1f} |", "",
                  f"NLP/SCP wall time {timing['wall_ratio_nlp_over_scp']:.1f}x. SCP plan re-integrated with solve_ivp "
                  f"(Radau, rtol 1e-10): {s['reintegrated_J'] / 1e3:.3f} kJ ({100 * s['reintegration_rel']:+.4f} %), "
                  f"terminal offset ({s['terminal_offset_m'][0]:+.3f}, {s['terminal_offset_m'][1]:+.3f}) m "
                  f"(box +-5, +-10 m), max |alpha| {s['max_abs_alpha_deg']:.3f} deg (limit 20), "
                  f"pitch {s['theta_range_deg'][0]:.1f}..{s['theta_range_deg'][1]:.1f} deg, "
                  f"tension {s['tension_range_N'][0]:.1f}..{s['tension_range_N'][1]:.1f} N.", ""]
    for mname, e in r["models"].items():
        lines += [f"## {mname}: best {e['best_any_J'] / 1e3:.3f} kJ", "",
                  "| solver | kind | energy min / median / max (kJ) | infeasible | within 0.5 % | iterations min / median / max | wall s min / median / max |",
                  "|---|---|---|---|---|---|---|"]
        for key, s in e["summary"].items():
            m, k = key.split()
            en, it, w = s["energy_kJ"], s["iterations"], s["wall_s"]
            lines.append(f"| {m.upper()} | {'globalised plan' if k == 'plan' else 'local run alone, 40 segments'} | "
                         f"{en['min']:.2f} / {en['median']:.2f} / {en['max']:.2f} | {s['infeasible']} | "
                         f"{s['within']}/{s['runs']} ({100 * s['fraction_within']:.0f} %) | "
                         f"{it['min']:.0f} / {it['median']:.0f} / {it['max']:.0f} | {w['min']:.1f} / {w['median']:.1f} / {w['max']:.1f} |")
        lines.append("")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    quick = "--quick" in argv
    out = argv[argv.index("--out") + 1] if "--out" in argv else None
    js = argv[argv.index("--json") + 1] if "--json" in argv else None
    t0 = time.perf_counter()
    timing = None if quick or "--no-timing" in argv else stage_timing()
    r = run(models=("default",) if quick else tuple(MODELS), methods=("scp",) if quick else ("scp", "nlp"),
            seeds=range(1, 4) if quick else range(1, 21), local="--no-local" not in argv, nlp_local="--nlp-local" in argv)
    r["stage_timing"] = timing
    r["total_wall_s"] = time.perf_counter() - t0
    text = markdown(r, timing)
    print(text)
    if out:
        Path(out).write_text(text)
    if js:
        Path(js).write_text(json.dumps(r, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
