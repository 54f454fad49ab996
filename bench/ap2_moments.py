"""Analysis: what the Malz 2019 moments miss on the measured AP2 cycle, per axis and phase; and the replay's
errors with one part of the model replaced at a time.

As a script: ``python bench/ap2_moments.py [--json]`` (the moments; writes no files) or ``python
bench/ap2_moments.py --replay [--figure PNG] [--json]`` (:func:`kite_exudyn.replay.causes.diagnose`: each variant's
1 s windowed replay, about 40 s; the figure of the errors' growth since the restart if asked). Not a test: it
reports numbers for the next model revision (docs/AP2_DATA.md, README "Validation against flight data").

The measured moment about the centre of mass, J dw/dt + w x J w (body rates smoothed over 5 samples before
differencing), against the model's aerodynamic moment at the measured state and deflections
(:mod:`kite_exudyn.derivatives`). Per axis and phase: rms of the measured moment and of the residual, and the
least-squares fit of the residual by a constant coefficient offset (dC, times q S b or q S c) plus the moment of
the measured tension (4.36 s later, along the line toward the winch) about an attachment offset a (body axes):
residual = dC q S L + (a x (R^T f_t)) on that axis.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))


def run() -> dict:
    from scipy.ndimage import uniform_filter1d
    from kite_exudyn.derivatives import DerivativeLoads
    from kite_exudyn.flightdata import flight_phases
    from kite_exudyn.replay.causes import load_case
    model, d, lag, k = load_case()
    loads = DerivativeLoads.from_section(model.derivatives)
    n = d.samples - k
    R, w = d.dcm_body_to_earth[:n], d.body_rate_rad_s[:n]
    J = model.rigid_aircraft.inertia_matrix_kg_m2
    wdot = np.gradient(uniform_filter1d(d.body_rate_rad_s, 5, axis=0), d.time_s, axis=0)[:n]
    measured = wdot @ J.T + np.cross(w, w @ J.T)
    u = np.einsum("nji,nj->ni", R, d.velocity_m_s[:n] - d.wind_m_s[:n])
    deltas = np.c_[d.aileron_rad, d.elevator_rad, d.rudder_rad][:n]
    rho = model.environment.air_density_kg_m3
    F, M, V, alpha, beta = loads.body(u, w, deltas, rho)
    resid = measured - M
    T = d.tether_tension_N[k:k + n]
    f_t = -T[:, None] * d.position_m[:n] / np.linalg.norm(d.position_m[:n], axis=1)[:, None]
    fb = np.einsum("nji,nj->ni", R, f_t)                      # the line's pull in body axes
    qS = 0.5 * rho * V ** 2 * model.derivatives.reference_area_m2
    b, c = model.derivatives.reference_span_m, model.derivatives.reference_chord_m
    phase = flight_phases(d)[k:k + n]
    out = {"ground_lag_s": lag}
    # a x f: roll = a_y f_z - a_z f_y, pitch = a_z f_x - a_x f_z, yaw = a_x f_y - a_y f_x
    columns = {"roll": (qS * b, {"a_y": fb[:, 2], "a_z": -fb[:, 1]}),
               "pitch": (qS * c, {"a_x": -fb[:, 2], "a_z": fb[:, 0]}),
               "yaw": (qS * b, {"a_x": fb[:, 1], "a_y": -fb[:, 0]})}
    for axis, (scale, arms) in columns.items():
        i = ("roll", "pitch", "yaw").index(axis)
        for ph in ("traction", "retraction", "transition", "cycle"):
            m = np.ones(n, bool) if ph == "cycle" else phase == ph
            X = np.c_[scale[m], *(v[m] for v in arms.values())]
            coef, *_ = np.linalg.lstsq(X, resid[m, i], rcond=None)
            fit = X @ coef
            out[f"{axis}/{ph}"] = {
                "measured_rms_N_m": float(np.sqrt(np.mean(measured[m, i] ** 2))),
                "model_error_rms_N_m": float(np.sqrt(np.mean(resid[m, i] ** 2))),
                "after_fit_rms_N_m": float(np.sqrt(np.mean((resid[m, i] - fit) ** 2))),
                "dC": float(coef[0]), **{f"{name}_m": float(x) for name, x in zip(arms, coef[1:])}}
    # the pitch trim: the flown elevator against the one that zeroes the model's C_m at the flown alpha (straight
    # flight, no rates: kite_exudyn.derivatives.trimmed_coefficients), and the mean pitch residual in C_m
    from kite_exudyn.derivatives import trimmed_coefficients
    trim = np.array([trimmed_coefficients(loads.table, float(a))[2] for a in alpha])
    for ph in ("traction", "retraction", "transition", "cycle"):
        m = np.ones(n, bool) if ph == "cycle" else phase == ph
        out[f"trim/{ph}"] = {"alpha_mean_deg": float(np.degrees(alpha[m].mean())),
                             "elevator_flown_mean_deg": float(np.degrees(deltas[m, 1].mean())),
                             "elevator_model_trim_mean_deg": float(np.degrees(trim[m].mean())),
                             "pitch_residual_mean_Cm": float(np.mean(resid[m, 1] / (qS[m] * c)))}
    return out


def replay_causes(figure=None) -> dict:
    """The replay variants of :mod:`kite_exudyn.replay.causes` (1 s windows), and their figure if asked."""
    from kite_exudyn.replay.causes import causes_figure, diagnose, load_case
    model, data, lag, _ = load_case()
    d = diagnose(model, data, lag, window_s=1.0,
                 progress=lambda name, _: print(f"replayed: {name}", file=sys.stderr, flush=True))
    if figure:
        causes_figure(figure, d)
    return d


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--json", action="store_true")
    p.add_argument("--replay", action="store_true", help="the replay with one part of the model replaced at a time")
    p.add_argument("--figure", default=None, metavar="PNG", help="with --replay: the errors' growth figure")
    args = p.parse_args(argv)
    if args.replay:
        from kite_exudyn.replay.causes import load_case, persistence_errors, table_text
        d = replay_causes(args.figure)
        _, data, lag, _ = load_case()
        held = persistence_errors(data, lag)
        if args.json:
            print(json.dumps({"variants": d, "persistence": held}))
        else:
            print(table_text(d))
            print("no model (the start value held): attitude {attitude_rms_deg:.2f} deg, airspeed "
                  "{airspeed_rms_m_s:.2f} m/s, tension {tension_rms_N:.0f} N".format(**held))
        return 0
    r = run()
    if args.json:
        print(json.dumps(r))
        return 0
    print(f"winch signals {r['ground_lag_s']:.2f} s late")
    print(f"{'axis/phase':22s} {'measured':>9s} {'model err':>9s} {'after fit':>9s} {'dC':>8s}  attachment (m)")
    for key, v in r.items():
        if key == "ground_lag_s" or key.startswith("trim/"):
            continue
        arms = ", ".join(f"{n[:-2]} {x:+.4f}" for n, x in v.items() if n.startswith("a_"))
        print(f"{key:22s} {v['measured_rms_N_m']:9.1f} {v['model_error_rms_N_m']:9.1f} {v['after_fit_rms_N_m']:9.1f} "
              f"{v['dC']:+8.4f}  {arms}")
    print("pitch trim: mean alpha, flown elevator, the model's trim elevator at the flown alpha (deg); "
          "mean residual C_m")
    for key, v in r.items():
        if key.startswith("trim/"):
            print(f"{key:22s} {v['alpha_mean_deg']:+6.2f} {v['elevator_flown_mean_deg']:+6.2f} "
                  f"{v['elevator_model_trim_mean_deg']:+6.2f} {v['pitch_residual_mean_Cm']:+8.4f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
