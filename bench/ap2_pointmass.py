"""The AP2's planning point mass, identified from its derivative model by the project's wind-tunnel sweep.

As a script: ``python bench/ap2_pointmass.py [--json]``. Writes no files; prints the ``[pointmass]`` values that
``models/ampyx_ap2.toml`` carries (with this command as their provenance).

The sweep and the fit are :func:`kite_exudyn.plan.identification.identify`'s (the one ``kite-exudyn identify``
runs on the flexible kite), with the rigid derivative aircraft as the plant: at each angle of attack of the
derivative model's validity range (-6 to 9 deg, awebox's ``aero_validity``) and each airspeed, the aircraft in
steady straight flight with the elevator that zeroes its pitching moment
(:func:`kite_exudyn.derivatives.trimmed_coefficients`): lift and drag q S C_L, q S C_D. The mass is the
aircraft's, 36.8 kg. The steady-state check against the full kite's trim is the flexible kite's and is not run.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

#: the derivative model's validity range (deg), in the sweep's steps
ALPHAS_DEG = (-6.0, -4.5, -3.0, -1.5, 0.0, 1.5, 3.0, 4.5, 6.0, 7.5, 9.0)


def run() -> dict:
    from kite_exudyn.derivatives import coefficient_table, trimmed_coefficients
    from kite_exudyn.plan.identification import DEFAULT_AIRSPEEDS_M_S, identify
    from kite_exudyn.params import builtin_model_path, load_model
    model = load_model(builtin_model_path("ampyx_ap2"))
    table = coefficient_table(model.derivatives)
    rho, S = model.environment.air_density_kg_m3, model.pointmass.area_m2
    elevators = {}

    def sampler(theta, V):
        cl, cd, de = trimmed_coefficients(table, theta)
        elevators[round(math.degrees(theta), 6)] = math.degrees(de)
        q = 0.5 * rho * V * V * S
        return q * cl, q * cd, {"trim_elevator_deg": math.degrees(de)}

    ident = identify(model, alphas_deg=ALPHAS_DEG, airspeeds_m_s=DEFAULT_AIRSPEEDS_M_S, sampler=sampler,
                     mass_kg=model.kiteplane.total_mass_kg, check_steady_states=False)
    out = ident.to_json()
    out["trim_elevator_deg"] = elevators
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    r = run()
    if args.json:
        print(json.dumps(r))
        return 0
    pm = r["pointmass"]
    print(f"form {r['form']}: C_L = {pm['lift_offset']:.4f} + {pm['lift_slope_per_rad']:.4f} alpha, "
          f"C_D = {pm['drag_a']:.5f} + {pm['drag_linear']:.5f} C_L + {pm['drag_b']:.5f} C_L^2 "
          f"(S = {pm['area_m2']} m^2, "
          f"m = {pm['mass_kg']} kg); relative rms residuals lift {r['lift_residual_rms']:.2e}, drag "
          f"{r['drag_residual_rms']:.2e}")
    print("trim elevator (deg) by alpha (deg): "
          + ", ".join(f"{a:g}: {e:+.2f}" for a, e in r["trim_elevator_deg"].items()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
