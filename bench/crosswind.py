"""Benchmark: the 3-D crosswind plan on the default model, re-integrated with solve_ivp (issue 13).

As a script: ``python bench/crosswind.py``. Prints the plan's energy, average power, the physical
bound T_max U(z_max) and the fraction of it, the planar optimum beside it, the planning wall time
(with the load average), and an independent re-integration of the planned controls with
scipy.integrate.solve_ivp (Radau, rtol 1e-10) of :class:`optim.pointmass3d.PointMass3D`: its energy,
terminal offset, largest |alpha|, lowest height and elevation range.
"""

from __future__ import annotations

import math
import os
import sys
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


def main() -> int:
    model = load_model()
    pm = PointMassModel.from_model(model)
    l0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    cw = plan(model, pattern="crosswind")
    wall = time.perf_counter() - t0
    np.save(Path(os.environ.get("TMPDIR", "/tmp")) / "crosswind_U.npy",
            np.column_stack([cw.to_json()["controls_theta_rad"], cw.to_json()["bank_rad"], cw.tension_N]))
    planar = next((r for r in cw.starts if r["start"] == "planar optimum"), None)
    d = cw.to_json()
    U = np.column_stack([d["controls_theta_rad"], d["bank_rad"], cw.tension_N])
    print(f"crosswind plan: {cw.status} ({cw.stop}), E = {cw.energy_J / 1e3:.2f} kJ, {cw.average_power_W:.0f} W, "
          f"start '{cw.start}', {cw.iterations} iterations, {wall:.1f} s (load {l0:.1f}); bound "
          f"{d['power_bound_W']:.0f} W, fraction {100 * d['fraction_of_bound']:.1f} %", flush=True)
    try:
        rr = reintegrate3d(PointMass3D(pm), cw.t_s, U)
    except FloatingPointError as exc:
        rr = None
        fail = str(exc)
    print(f"crosswind plan: {cw.status} ({cw.stop}), E = {cw.energy_J / 1e3:.2f} kJ, {cw.average_power_W:.0f} W, "
          f"start '{cw.start}', {cw.iterations} iterations, {wall:.1f} s (load {l0:.1f} -> {os.getloadavg()[0]:.1f})")
    if planar:
        print(f"planar optimum (same run): {planar['energy_J'] / 1e3:.2f} kJ, {planar['energy_J'] / 40:.0f} W; "
              f"ratio {cw.energy_J / planar['energy_J']:.2f}")
    print(f"bound T_max U(z_max) = {pm.tension_max_N:.0f} N x {d['max_wind_speed_m_s']:.2f} m/s (z_max "
          f"{d['max_height_m']:.0f} m) = {d['power_bound_W']:.0f} W; plan at {100 * d['fraction_of_bound']:.1f} %")
    if rr is None:
        print(f"re-integration with solve_ivp FAILED: {fail}")
        return 1
    xe = rr["final_state"]
    print(f"re-integrated (solve_ivp Radau 1e-10): {rr['energy_J'] / 1e3:.3f} kJ "
          f"({100 * (rr['energy_J'] - cw.energy_J) / cw.energy_J:+.3f} %), terminal offset "
          f"({xe[0]:+.2f}, {xe[1] - pm.y0_m:+.2f}, {xe[2] - pm.z0_m:+.2f}) m, max |alpha| "
          f"{math.degrees(rr['max_abs_alpha_rad']):.2f} deg, min height {rr['min_height_m']:.0f} m, elevation "
          f"{math.degrees(rr['elevation_range_rad'][0]):.1f}..{math.degrees(rr['elevation_range_rad'][1]):.1f} deg, "
          f"crosswind x {min(d['x_m']):.0f}..{max(d['x_m']):.0f} m, bank {math.degrees(min(d['bank_rad'])):.0f}.."
          f"{math.degrees(max(d['bank_rad'])):.0f} deg")
    return 0


if __name__ == "__main__":
    sys.exit(main())
