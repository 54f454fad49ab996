"""Benchmark: the planner on a family of model variants, against best-known optima. Not a test.

Entry points: :data:`CASES` (name -> ``Model.replace`` keywords), :func:`case_model`, :func:`check_plan`,
:func:`reference` and :func:`check`; as a script::

    python bench/planner_family.py reference [--starts N] [--methods scp,nlp] [--cases a,b] [--out FILE]
    python bench/planner_family.py check [--nlp] [--cases a,b] [--table FILE] [--json FILE]
    python bench/planner_family.py rescore CHECK_JSON [--table FILE]
    python bench/planner_family.py nlp [--starts N] [--cases a,b] [--table FILE] [--json FILE]

The family (one model change at a time from ``models/caverly2018.toml``): wind reference speed 4.5 to
8.0 m/s in 0.5 m/s steps; tension cap 300, 400, 600, 700 N; pitch bounds +-25, 30, 35, 45 deg;
point-mass area 3.5, 4.0, 4.5, 5.0 m^2; alpha_max 15 and 25 deg; cycle duration 30, 50, 60 s with
the segments scaled (1 s segments, as the default's 40 on 40 s); and the default itself.

``reference`` computes a best-known optimum per case by a multistart of each local solver that refines far
more candidates than the planner does (the planner's misses are mis-rankings on its coarse grid): of
``--starts`` starts (default 32: one seeded random start, :func:`optim.globalise.random_start` with seed
2026 on 6 nodes, and a scrambled Sobol cover of the input box with seed 2026, unlike the planner's seed
0), every local optimum on 5 segments is refined on 10 segments, the 8 best distinct ones on 20, the 4
best on the case's own grid (:func:`optim.plan_global` with ``GlobalOptions(levels=(5, 10, 20),
keep=(64, 8, 4), seed=2026)``; no knowledge of any answer). The best result is re-integrated with
``solve_ivp`` (:func:`optim.reintegrate`, Radau, rtol 1e-10) and checked against every constraint of the
problem (:func:`check_plan`); the terminal box's excess after re-integration is recorded apart (see
:func:`check_plan`). A case's record holds the model change, the best-known energy, the solver and start
that found it, the re-integrated energy, and how many starts of each solver it used. The table is merged
into ``--out`` (default ``bench/planner_family_reference.json``) after every case (SCP on every case
first, then the NLP), so a run can be stopped and resumed.

``check`` runs the default planner (``optim.plan(model)``, as ``kite-exudyn optimize`` does) on every
case and prints: energy and its ratio to the best known, the re-integrated energy, the worst
constraint violation after re-integration, status, and wall time; then the default problem's wall
time and the family median. ``--nlp`` adds the NLP cross-check (``optim.plan(model, method='nlp')``).
If the planner beats a case's reference the ratio is above 1: the reference then was not the optimum.
``check`` writes its JSON after every case; ``rescore`` re-rates a check's rows against the reference as it
stands now (a reference run may have gone on meanwhile).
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
from optim import GlobalOptions, PointMassModel, plan, plan_global, reintegrate  # noqa: E402
from optim.globalise import random_start  # noqa: E402

DEG = math.pi / 180.0
REFERENCE = REPO / "bench" / "planner_family_reference.json"
WITHIN = 0.005
#: the reference funnel: grids before the case's own (segments), how many distinct results go on from each
FUNNEL_LEVELS = (5, 10, 20)
FUNNEL_KEEP = (64, 8, 4)
#: seed of the reference's starts (the planner's Sobol cover uses seed 0)
FUNNEL_SEED = 2026
#: nodes of the random start (theta and T uniform in their bounds at each)
START_NODES = 6


def _cases() -> dict:
    c = {"default": {}}
    for u in (4.5, 5.0, 5.5, 6.0, 6.5, 7.0, 7.5, 8.0):
        c[f"wind {u:.1f} m/s"] = {"wind__reference_speed_m_s": u}
    for t in (300.0, 400.0, 600.0, 700.0):
        c[f"tension cap {t:.0f} N"] = {"optimisation__tension_max_N": t}
    for p in (25, 30, 35, 45):
        c[f"pitch +-{p} deg"] = {"optimisation__theta_min_rad": -p * DEG, "optimisation__theta_max_rad": p * DEG}
    for s in (3.5, 4.0, 4.5, 5.0):
        c[f"area {s:.1f} m^2"] = {"pointmass__area_m2": s}
    for a in (15, 25):
        c[f"alpha_max {a} deg"] = {"optimisation__alpha_max_rad": a * DEG}
    for d in (30, 50, 60):
        c[f"duration {d} s"] = {"optimisation__duration_s": float(d), "optimisation__segments": d}
    return c


#: case name -> keywords of ``Model.replace`` (one model change from the default)
CASES = _cases()


def case_model(name: str, base=None):
    """The model of case ``name`` (the default model with the case's change)."""
    base = load_model() if base is None else base
    change = CASES[name]
    return base.replace(**change) if change else base


def check_plan(pm: PointMassModel, t_nodes, U) -> dict:
    """check_plan(pm, t_nodes, U[N+1, 2]) -> dict: the nodal controls re-integrated and every constraint checked.

    Re-integrates with :func:`optim.reintegrate` (solve_ivp Radau, rtol = atol = 1e-10, alpha sampled at
    20 points per segment) and returns the energy (J) and each constraint group's excess in its own
    unit (0 when met): alpha (rad over alpha_max), terminal_y / terminal_z (m outside the box),
    theta_bounds (rad), tension_bounds (N), cyclic_theta (rad), cyclic_tension (N); ``max_excess`` the
    largest, ``ok`` whether every excess is within the tolerance the planner's own problem grants
    (``PumpingCycleProblem.tolerance_scales``: 1e-3 rad, 1e-2 m, 1e-6 rad, 1e-4 N, 1e-3 rad, 1e-2 N), and
    ``ok_but_terminal`` the same without the terminal box, with ``terminal_excess_m`` beside it: the
    planner's collocation misses the stiff layer after the release at rest (tests/test_optim_honesty.py),
    so plans that end on the box edge are centimetres outside it when re-integrated (the default: 9 cm).
    """
    U = np.asarray(U, dtype=float)
    rr = reintegrate(pm, t_nodes, U)
    xe = rr["final_state"]
    ex = {"alpha": max(0.0, rr["max_abs_alpha_rad"] - pm.alpha_max_rad),
          "terminal_y": max(0.0, abs(xe[0] - pm.y0_m) - pm.terminal_y_tol_m),
          "terminal_z": max(0.0, abs(xe[1] - pm.z0_m) - pm.terminal_z_tol_m),
          "theta_bounds": max(0.0, float(np.max(U[:, 0])) - pm.theta_max_rad, pm.theta_min_rad - float(np.min(U[:, 0]))),
          "tension_bounds": max(0.0, float(np.max(U[:, 1])) - pm.tension_max_N,
                                pm.tension_min_N - float(np.min(U[:, 1]))),
          "cyclic_theta": max(0.0, abs(U[-1, 0] - U[0, 0]) - pm.cyclic_theta_tol_rad),
          "cyclic_tension": max(0.0, abs(U[-1, 1] - U[0, 1]) - pm.cyclic_tension_tol_N)}
    # the problem's own tolerances (PumpingCycleProblem.tolerance_scales)
    tol = {"alpha": 1e-3, "terminal_y": 1e-2, "terminal_z": 1e-2, "theta_bounds": 1e-6, "tension_bounds": 1e-4,
           "cyclic_theta": 1e-3, "cyclic_tension": 1e-2}
    worst = max(ex, key=lambda k: ex[k] / tol[k])
    return {"energy_J": rr["energy_J"], "excess": {k: float(v) for k, v in ex.items()}, "worst": worst,
            "max_excess_scaled": float(ex[worst] / tol[worst]), "ok": bool(all(ex[k] <= tol[k] for k in ex)),
            "ok_but_terminal": bool(all(ex[k] <= tol[k] for k in ex if not k.startswith("terminal"))),
            "terminal_excess_m": float(max(ex["terminal_y"], ex["terminal_z"]))}


def _load():
    try:
        return os.getloadavg()[0]
    except OSError:
        return float("nan")


def _funnel(pm, method, starts):
    """One reference multistart of ``method``: (U, t_nodes, energy J, feasible, start name, iterations, wall s)."""
    opt = GlobalOptions(levels=FUNNEL_LEVELS, explore_starts=starts - 1, keep=FUNNEL_KEEP, seed=FUNNEL_SEED)
    U0 = random_start(pm, FUNNEL_SEED, START_NODES - 1)
    t0 = time.perf_counter()
    g = plan_global(pm, method=method, start=U0, start_name=f"random {FUNNEL_SEED}", options=opt)
    t_nodes = np.linspace(0.0, pm.duration_s, pm.segments + 1)
    rec = g.best_record
    return (np.asarray(g.best.U, dtype=float), t_nodes, float(rec.energy_J), bool(rec.feasible), rec.start,
            g.iterations, time.perf_counter() - t0)


def _read(path):
    p = Path(path)
    return json.loads(p.read_text()) if p.exists() else {}


def _write(path, table):
    Path(path).write_text(json.dumps(table, indent=1, sort_keys=False) + "\n")


def _summarise(entry):
    """The entry's best known: the best ok run of either reference solver or of the ``known`` list (results of
    other runs, e.g. a planner that beat the reference, each with its source)."""
    runs = ([r for m in ("scp", "nlp") for r in entry["runs"].get(m, []) if r["ok"]]
            + [dict(r, method=r.get("method", "scp")) for r in entry.get("known", []) if r.get("ok")])
    entry["starts"] = {m: sum(r.get("starts", 0) for r in entry["runs"].get(m, [])) for m in ("scp", "nlp")}
    if not runs:
        entry.update({"best_energy_J": None, "solver": None, "start": None, "reintegrated_J": None})
        return
    b = max(runs, key=lambda r: r["energy_J"])
    entry.update({"best_energy_J": b["energy_J"], "solver": b["method"], "start": b["start"],
                  "reintegrated_J": b["reintegrated_J"], "source": b.get("source", "reference funnel")})
    for m in ("scp", "nlp"):
        ok = [r["energy_J"] for r in entry["runs"].get(m, []) if r["ok"]]
        entry[f"best_{m}_J"] = max(ok) if ok else None


def reference(starts=32, methods=("scp", "nlp"), cases=None, out=REFERENCE, command="", log=print) -> dict:
    """reference(starts, methods, cases, out) -> the table (module docstring), merged into ``out`` per case."""
    table = _read(out)
    table["description"] = ("best-known optima of bench/planner_family.py (reference mode): per case and solver, "
                            "a funnel multistart (bench/planner_family.py module docstring) of 'starts' starts, "
                            "re-integrated with solve_ivp; the issue asks for >= 32 starts per solver")
    table["command"] = command
    table["machine"] = {"platform": platform.platform(), "cpus": os.cpu_count(), "python": platform.python_version()}
    table.setdefault("cases", {})
    base = load_model()
    for method in methods:
        for name in (cases or list(CASES)):
            pm = PointMassModel.from_model(case_model(name, base))
            entry = table["cases"].setdefault(name, {"change": CASES[name], "runs": {}})
            entry["change"] = CASES[name]
            old = entry["runs"].get(method, [])
            if old and old[0].get("starts", 0) >= starts:
                continue
            try:
                U, tn, E, feas, sname, it, wall = _funnel(pm, method, starts)
                chk = check_plan(pm, tn, U)
                row = {"method": method, "starts": starts, "start": sname, "energy_J": E, "solver_feasible": feas,
                       "reintegrated_J": chk["energy_J"], "worst": chk["worst"],
                       "max_excess_scaled": chk["max_excess_scaled"], "excess": chk["excess"],
                       "terminal_excess_m": chk["terminal_excess_m"],
                       "ok": bool(feas and chk["ok_but_terminal"]), "ok_strict": bool(feas and chk["ok"]),
                       "iterations": it, "wall_s": wall}
            except (FloatingPointError, ValueError, np.linalg.LinAlgError) as exc:
                row = {"method": method, "starts": starts, "start": None, "energy_J": None, "ok": False,
                       "error": str(exc)}
            entry["runs"][method] = [row]
            _summarise(entry)
            _write(out, table)
            log(f"{name:18s} {method} {starts} starts "
                + (f"{row['energy_J']:9.1f} J from {row['start']}  ok {row['ok']}  terminal "
                   f"{100 * row['terminal_excess_m']:.1f} cm out  {row['iterations']:5d} it  {row['wall_s']:6.1f} s"
                   if row.get("energy_J") is not None else f"failed: {row.get('error')}")
                + f"  (load {_load():.1f})", flush=True)
    return table


def check(cases=None, nlp=False, ref=REFERENCE, log=print, out=None) -> dict:
    """check(cases, nlp) -> dict: the default planner on every case against the reference (module docstring)."""
    base = load_model()
    rows = []
    for name in (cases or list(CASES)):
        table = _read(ref).get("cases", {})        # re-read: a reference run may be filling it meanwhile
        model = case_model(name, base)
        pm = PointMassModel.from_model(model)
        for method in (("scp", "nlp") if nlp else ("scp",)):
            l0 = _load()
            t0, c0 = time.perf_counter(), time.process_time()
            p = plan(model, method=method)
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            chk = check_plan(pm, p.t_s, np.stack([p.theta_rad, p.tension_N], axis=1))
            entry = table.get(name, {})
            best = entry.get("best_energy_J")
            row = {"case": name, "method": method, "energy_J": p.energy_J, "status": p.status, "start": p.start,
                   "iterations": p.iterations, "wall_s": wall, "load": l0, "reintegrated_J": chk["energy_J"],
                   "worst": chk["worst"], "max_excess_scaled": chk["max_excess_scaled"], "constraints_ok": chk["ok"],
                   "ok_but_terminal": chk["ok_but_terminal"], "terminal_excess_m": chk["terminal_excess_m"],
                   "best_known_J": best, "reference_starts": entry.get("starts"),
                   "ratio": (p.energy_J / best) if best else None,
                   "cpu_s": cpu, "runs": [{k: v for k, v in r.items() if k != "subproblem_s"} for r in p.starts]}
            row["within"] = bool(row["ratio"] is not None and row["ratio"] >= 1 - WITHIN and chk["ok_but_terminal"])
            rows.append(row)
            log(_line(row), flush=True)
            if out is not None:
                Path(out).write_text(json.dumps(_summary(rows, log=None), indent=1) + "\n")
    return _summary(rows, log)


#: the NLP cross-check's globalisation (``nlp`` mode): a smaller cover than the planner's (the NLP is about 10x
#: slower per local run), one funnel; ``--starts`` sets the Sobol count
NLP_LEVELS, NLP_KEEP = (5, 20), (2, 1)


def nlp_check(starts=7, cases=None, ref=REFERENCE, log=print, out=None) -> dict:
    """nlp_check(starts, cases) -> dict: the NLP (scipy SLSQP, its own multiple-shooting discretisation) globalised
    with ``starts`` Sobol starts and the equilibrium on 5 segments, 5 -> 20 -> the case's grid keeping (2, 1), on
    every case against the best known; each plan re-integrated and checked like the planner's."""
    base = load_model()
    rows = []
    opt = GlobalOptions(levels=NLP_LEVELS, explore_starts=starts, keep=NLP_KEEP)
    for name in (cases or list(CASES)):
        entry = _read(ref).get("cases", {}).get(name, {})
        pm = PointMassModel.from_model(case_model(name, base))
        l0, t0 = _load(), time.perf_counter()
        c0 = time.process_time()
        g = plan_global(pm, method="nlp", options=opt)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        res = g.best
        chk = check_plan(pm, np.asarray(res.t_nodes, dtype=float), np.asarray(res.U, dtype=float))
        best = entry.get("best_energy_J")
        row = {"case": name, "method": "nlp", "energy_J": float(res.energy_J), "status": res.status,
               "start": g.best_record.start, "iterations": g.iterations, "wall_s": wall, "cpu_s": cpu, "load": l0,
               "starts": starts + 1, "reintegrated_J": chk["energy_J"], "worst": chk["worst"],
               "max_excess_scaled": chk["max_excess_scaled"], "constraints_ok": chk["ok"],
               "ok_but_terminal": chk["ok_but_terminal"], "terminal_excess_m": chk["terminal_excess_m"],
               "best_known_J": best, "reference_starts": entry.get("starts"),
               "ratio": (float(res.energy_J) / best) if best else None,
               "explore": sorted(((r.start, r.energy_J, r.feasible) for r in g.records if r.stage == "explore"),
                                 key=lambda t: -t[1])[:5],
               "refined": [(r.segments, r.start, r.energy_J, r.feasible) for r in g.records if r.stage == "refine"]}
        row["within"] = bool(row["ratio"] is not None and row["ratio"] >= 1 - WITHIN and chk["ok_but_terminal"])
        rows.append(row)
        log(_line(row), flush=True)
        if out is not None:
            Path(out).write_text(json.dumps({"rows": rows, "starts": starts + 1}, indent=1) + "\n")
    return {"rows": rows, "within": sum(r["within"] for r in rows), "cases": len(rows)}


def _summary(rows, log=print) -> dict:
    scp = [r for r in rows if r["method"] == "scp"]
    walls = [r["wall_s"] for r in scp]
    summary = {"rows": rows, "median_wall_s": float(np.median(walls)) if walls else None,
               "default_wall_s": next((r["wall_s"] for r in scp if r["case"] == "default"), None),
               "within": sum(r["within"] for r in scp), "cases": len(scp)}
    if log is not None:
        log(f"default problem wall {summary['default_wall_s'] or float('nan'):.1f} s; family median "
            f"{summary['median_wall_s'] or float('nan'):.1f} s; within {100 * WITHIN:.1f} % of best known with every "
            f"constraint but the terminal box met: {summary['within']}/{summary['cases']}")
    return summary


def rescore(check_json, ref=REFERENCE, log=print) -> dict:
    """rescore(check_json) -> summary: the rows of a check re-rated against the reference as it stands."""
    table = _read(ref).get("cases", {})
    rows = json.loads(Path(check_json).read_text())["rows"]
    for row in rows:
        entry = table.get(row["case"], {})
        best = entry.get("best_energy_J")
        row.update({"best_known_J": best, "reference_starts": entry.get("starts"),
                    "ratio": (row["energy_J"] / best) if best else None})
        row["within"] = bool(row["ratio"] is not None and row["ratio"] >= 1 - WITHIN and row["ok_but_terminal"])
        log(_line(row))
    return _summary(rows, log)


def _line(r):
    ratio = f"{100 * r['ratio']:6.2f} %" if r["ratio"] is not None else "   n/a  "
    st = r.get("reference_starts") or {}
    return (f"{r['case']:18s} {r['method']}  {r['energy_J'] / 1e3:8.3f} kJ  {ratio} of "
            f"{(r['best_known_J'] or float('nan')) / 1e3:8.3f} kJ (starts scp {st.get('scp', 0)}, nlp {st.get('nlp', 0)})"
            f"  re-int {r['reintegrated_J'] / 1e3:8.3f} kJ  worst {r['worst']} {r['max_excess_scaled']:.2g}"
            f" (terminal {100 * r['terminal_excess_m']:.1f} cm out)"
            f"  {r['status']:14s} {r['wall_s']:6.1f} s (load {r['load']:.1f})")


def markdown(summary) -> str:
    lines = ["| case | solver | energy (kJ) | best known (kJ) | ratio | reference starts scp / nlp | re-integrated (kJ) "
             "| worst constraint (tolerance units) | terminal box excess (cm) | status | wall (s) |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in summary["rows"]:
        st = r.get("reference_starts") or {}
        ratio = "n/a" if r["ratio"] is None else f"{100 * r['ratio']:.2f} %"
        lines.append(f"| {r['case']} | {r['method'].upper()} | {r['energy_J'] / 1e3:.3f} | "
                     f"{(r['best_known_J'] or float('nan')) / 1e3:.3f} | "
                     f"{ratio} | "
                     f"{st.get('scp', 0)} / {st.get('nlp', 0)} | {r['reintegrated_J'] / 1e3:.3f} | "
                     f"{r['worst']} {r['max_excess_scaled']:.2g} | {100 * r['terminal_excess_m']:.1f} | {r['status']} | "
                     f"{r['wall_s']:.1f} |")
    return "\n".join(lines) + "\n"


def _arg(argv, flag, default=None):
    return argv[argv.index(flag) + 1] if flag in argv else default


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if not argv or argv[0] not in ("reference", "check", "rescore", "nlp"):
        print(__doc__.split("\n\n")[1], file=sys.stderr)
        return 2
    cases = _arg(argv, "--cases")
    cases = [c.strip() for c in cases.split(",")] if cases else None
    unknown = [c for c in (cases or []) if c not in CASES]
    if unknown:
        print(f"--cases: unknown case(s) {unknown}; expected names of {list(CASES)}", file=sys.stderr)
        return 2
    if argv[0] == "reference":
        cmd = "python bench/planner_family.py " + " ".join(argv)
        reference(starts=int(_arg(argv, "--starts", 32)), methods=tuple(_arg(argv, "--methods", "scp,nlp").split(",")),
                  cases=cases, out=_arg(argv, "--out", REFERENCE), command=cmd)
        return 0
    if argv[0] == "nlp":
        s = nlp_check(starts=int(_arg(argv, "--starts", 7)), cases=cases, ref=_arg(argv, "--ref", REFERENCE),
                      out=_arg(argv, "--json"))
        print(f"NLP within {100 * WITHIN:.1f} % of the best known: {s['within']}/{s['cases']}")
        if _arg(argv, "--table"):
            Path(_arg(argv, "--table")).write_text(markdown(s))
        return 0
    if argv[0] == "rescore":
        s = rescore(argv[1], ref=_arg(argv, "--ref", REFERENCE))
    else:
        s = check(cases=cases, nlp="--nlp" in argv, ref=_arg(argv, "--ref", REFERENCE), out=_arg(argv, "--json"))
    if _arg(argv, "--table"):
        Path(_arg(argv, "--table")).write_text(markdown(s))
    return 0


if __name__ == "__main__":
    sys.exit(main())
