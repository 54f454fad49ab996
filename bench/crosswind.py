"""Benchmark: the 3-D crosswind cycle, planned, re-integrated with solve_ivp and flown 1 and 3 cycles.

As a script: ``python bench/crosswind.py [--model FILE] [--no-fly] [--planar-flights] [--drag-matched]
[--logs DIR]``.

1. Plans the planar cycle (``optim.plan``) and the crosswind cycle (``optim.plan(model, pattern='crosswind',
   planar_plan=...)``: the planar plan is lifted, not planned twice), with their wall times and the load.
2. Prints the crosswind plan's energy and power, the physical bound T_max U(z_max) and the fraction of it, the
   steady two-phase cycle estimate (optim.crosswind.steady_cycle_estimate) and the fraction of it, the planar
   optimum beside it, and an independent re-integration of the planned controls with scipy.integrate.solve_ivp
   (Radau, rtol 1e-10) of :class:`optim.pointmass3d.PointMass3D`: energy, terminal offset, largest |alpha|,
   lowest height, elevation range.
3. Unless ``--no-fly``: flies the crosswind plan on the high-fidelity model 1 and 3 cycles with gusts (seed 0,
   :func:`kite_exudyn.jobs.crosswind.fly_crosswind`, two processes, recordings and figures; ``--planar-flights``:
   the planar plan too, from the model's initial state as the main job flies it) and prints the
   comparison table (kite_exudyn.jobs.crosswind.format_rows) and the flight metrics: power against the plan, tension
   overshoot above 500 N and the drum's inertial force behind it, attitude and bank tracking, path error per
   cycle, tether length at every cycle end.

``--model`` flies (and plans on) another model file, e.g. models/caverly2018_root_clamp_stiff.toml (a wing stiff
enough for linear plate theory); ``--drag-matched`` plans on :func:`optim.crosswind.full_model_drag_point_mass`
(warm-started from the model's own crosswind plan). Run folders go to ``--logs`` (default: a temporary folder,
deleted at the end).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from kite_exudyn.params import load_model  # noqa: E402
from optim import PointMassModel, plan  # noqa: E402
from optim.pointmass3d import PointMass3D  # noqa: E402


def reintegrate3d(m3: PointMass3D, t_nodes, U, samples: int = 20) -> dict:
    """solve_ivp (Radau) of x' = f(x, u(t)), E' = T d|r|/dt with piecewise-linear u, from rest."""
    from scipy.integrate import solve_ivp
    t_nodes, U = np.asarray(t_nodes, float), np.asarray(U, float)
    s = np.concatenate([m3.x0, [0.0]])
    amax, zmin, el = abs(U[0, 0]), s[2], [m3.elevation(s[:6])]
    for k in range(len(t_nodes) - 1):
        ta, tb, ua, ub = t_nodes[k], t_nodes[k + 1], U[k], U[k + 1]

        def uf(t):
            w = (t - ta) / (tb - ta)
            return (1 - w) * ua + w * ub

        def f(t, y):
            u = uf(t)
            return np.concatenate([m3.rhs(y[:6], u), [m3.radial_power(y[:6], u)]])

        ts = np.linspace(ta, tb, samples + 1)
        sol = solve_ivp(f, (ta, tb), s, method="Radau", rtol=1e-10, atol=1e-9, t_eval=ts)
        if not sol.success:
            raise FloatingPointError(f"solve_ivp failed in segment {k}: {sol.message}")
        uu = np.array([uf(t) for t in ts])
        amax = max(amax, float(np.max(np.abs(m3.alpha(sol.y[:6].T, uu)))))
        zmin = min(zmin, float(np.min(sol.y[2])))
        el.extend(m3.elevation(sol.y[:6].T).tolist())
        s = sol.y[:, -1]
    return {"energy_J": float(s[6]), "final_state": s[:6], "max_abs_alpha_rad": amax, "min_height_m": zmin,
            "elevation_range_rad": (float(min(el)), float(max(el)))}


def _controls(cw) -> np.ndarray:
    d = cw.to_json()
    return np.column_stack([d["controls_theta_rad"], d["bank_rad"], cw.tension_N])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default=None, help="model file (default: the built-in model)")
    ap.add_argument("--no-fly", action="store_true", help="plan and re-integrate only")
    ap.add_argument("--drag-matched", action="store_true", help="plan on the point mass with the full kite's drag")
    ap.add_argument("--logs", default=None, help="keep the run folders here (default: a temporary folder)")
    ap.add_argument("--planar-flights", action="store_true", help="fly the planar plan too (the table's planar column)")
    args = ap.parse_args(argv)
    model = load_model(args.model)
    pm = PointMassModel.from_model(model)
    l0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    planar = plan(model)
    wall_planar = time.perf_counter() - t0
    t0 = time.perf_counter()
    cw = plan(model, pattern="crosswind", planar_plan=planar)
    wall = time.perf_counter() - t0
    if args.drag_matched:
        from optim.crosswind import full_model_drag_point_mass, plan_crosswind
        pm = full_model_drag_point_mass(model)
        t1 = time.perf_counter()
        cw = plan_crosswind(model, point_mass=pm, warm_start=_controls(cw))
        print(f"drag-matched point mass (drag_a {pm.drag_a:.4f}): warm start from the model's plan, "
              f"{time.perf_counter() - t1:.1f} s more")
    d = cw.to_json()
    U = _controls(cw)
    print(f"planar plan: {planar.status}, {planar.energy_J / 1e3:.2f} kJ, {planar.average_power_W:.0f} W, "
          f"{wall_planar:.1f} s")
    print(f"crosswind plan: {cw.status} ({cw.stop}), E = {cw.energy_J / 1e3:.2f} kJ, {cw.average_power_W:.0f} W, "
          f"start '{cw.start}', {cw.iterations} iterations, {wall:.1f} s (planar plan lifted, not re-planned; "
          f"load {l0:.1f} -> {os.getloadavg()[0]:.1f}); ratio to planar {cw.energy_J / planar.energy_J:.2f}")
    print(f"bound T_max U(z_max) = {pm.tension_max_N:.0f} N x {d['max_wind_speed_m_s']:.2f} m/s (z_max "
          f"{d['max_height_m']:.0f} m) = {d['power_bound_W']:.0f} W; plan at {100 * d['fraction_of_bound']:.1f} %")
    print(f"steady two-phase cycle estimate {d['steady_cycle_estimate_W']:.0f} W; plan at "
          f"{100 * d['fraction_of_estimate']:.1f} %; 3x planar would be {3 * planar.average_power_W:.0f} W")
    try:
        rr = reintegrate3d(PointMass3D(pm), cw.t_s, U)
    except FloatingPointError as exc:
        print(f"re-integration with solve_ivp FAILED: {exc}")
        return 1
    xe = rr["final_state"]
    print(f"re-integrated (solve_ivp Radau 1e-10): {rr['energy_J'] / 1e3:.3f} kJ "
          f"({100 * (rr['energy_J'] - cw.energy_J) / cw.energy_J:+.3f} %), terminal offset "
          f"({xe[0]:+.2f}, {xe[1] - pm.y0_m:+.2f}, {xe[2] - pm.z0_m:+.2f}) m, max |alpha| "
          f"{math.degrees(rr['max_abs_alpha_rad']):.2f} deg, min height {rr['min_height_m']:.0f} m, elevation "
          f"{math.degrees(rr['elevation_range_rad'][0]):.1f}..{math.degrees(rr['elevation_range_rad'][1]):.1f} deg, "
          f"crosswind x {min(d['x_m']):.0f}..{max(d['x_m']):.0f} m, bank {math.degrees(min(d['bank_rad'])):.0f}.."
          f"{math.degrees(max(d['bank_rad'])):.0f} deg; violations {cw.extra['crosswind_violations']}")
    if args.no_fly:
        return 0
    from kite_exudyn.jobs.crosswind import fly_crosswind, format_rows
    tmp = None
    logs = args.logs
    if logs is None:
        tmp = tempfile.TemporaryDirectory()
        logs = tmp.name
    try:
        res = fly_crosswind(model, cw, planar=planar, cycles=3, seed=0, logs_dir=logs, log=print,
                            fly_planar=args.planar_flights)
        print()
        print(format_rows(res.rows))
        print()
        flights = [("crosswind", c, m) for c, m in res.metrics.items()]
        flights += [("planar", c, m) for c, m in res.planar_metrics.items()]
        for kind, c, m in flights:
            ae, be = m["attitude_error_rad"], m["bank_error_rad"]
            print(f"{kind}, {c} cycle(s): {m['status']}, {m['average_net_power_W']:.0f} W = {100 * m['fraction_of_plan']:.1f} % "
                  f"of the plan; energy per cycle {', '.join(f'{e / 1e3:.1f}' for e in m['energy_per_cycle_J'])} kJ")
            print(f"  peak tension {m['peak_tension_N']:.1f} N at t = {m['peak_tension_time_s']:.2f} s: "
                  f"{m['tension_overshoot_N']:.1f} N above T_max; winch force there {m['winch_force_at_peak_N']:.1f} N, "
                  f"drum inertia m_t s'' {m['drum_inertia_at_peak_N']:.1f} N (drum-law residual of the 50 Hz samples: "
                  f"99 % <= {m['drum_law_residual_N']['p99']:.1f} N, max {m['drum_law_residual_N']['max']:.1f} N "
                  f"at a command jump)")
            print(f"  attitude error rms {math.degrees(ae['rms']):.2f} deg, 95 % {math.degrees(ae['p95']):.2f} deg, "
                  f"max {math.degrees(ae['max']):.1f} deg; bank error rms {math.degrees(be['rms']):.2f} deg, max "
                  f"{math.degrees(be['max']):.1f} deg")
            pe = ", ".join("%.0f / %.0f m" % (p["max"], p["rms"]) for p in m["path_error_m"])
            tl = ", ".join("%.0f" % x for x in m.get("tether_length_at_cycle_end_m", []))
            print(f"  path error per cycle (max / rms): {pe}; tether length at the cycle ends {tl} m; "
                  f"wall {m['wall_s']:.1f} s")
        print(f"\nflights and figures: {res.summary['wall_s']:.1f} s wall; run folder {res.run_dir}"
              + (" (temporary)" if tmp is not None else ""))
    finally:
        if tmp is not None:
            tmp.cleanup()
    return 0


if __name__ == "__main__":
    sys.exit(main())
