"""Compare the paper's extremely flexible wing with stiffer variants and the other clamp reading (Python API example).

Each row is a model: the default (paper's clamp, E = 100 MPa) with E scaled in code (``model.replace``), and the
model files in this folder that inherit from it (``base = "caverly2018"``, :func:`kite_exudyn.load_model`
records the bases). For each: the clamp, the clamped-wing frequencies (Rayleigh-Ritz), and a short
high-fidelity flight at the full-model trim with gusts: tip deflection and average net power.

    python models/stiff_wing_comparison.py            # E x 1, 4, 16 and the two root-clamp files, 10 s flights
    python models/stiff_wing_comparison.py --quick    # E x 1, 4 and the stiff root clamp, 0.5 s flights (the test)
"""

import argparse
from pathlib import Path

import kite_exudyn as kx

HERE = Path(__file__).resolve().parent


def models(factors, files):
    """(label, model) pairs: the default with E scaled, then the inheriting model files."""
    default = kx.load_model()
    for f in factors:
        yield f"E x {f:g}", default.replace(wing__youngs_modulus_Pa=default.wing.youngs_modulus_Pa * f)
    for name in files:
        model = kx.load_model(HERE / name)
        yield f"{name} (base {Path(model.bases[0][0]).stem})", model


def main(factors=(1.0, 4.0, 16.0), files=("caverly2018_root_clamp.toml", "caverly2018_root_clamp_stiff.toml"),
         duration_s: float = 10.0, logs_dir: str = "logs") -> list[dict]:
    rows = []
    for label, model in models(factors, files):
        freqs = kx.clamped_frequencies_hz(kx.wing_matrices(model.wing))
        res = kx.simulate(model, duration_s=duration_s, seed=0, logs_dir=logs_dir, record=False)
        tip = res.channels["wingtip_deflection_m"]
        rows.append({"model": label, "clamp": model.wing.clamp, "E_Pa": model.wing.youngs_modulus_Pa,
                     "f1_Hz": float(freqs[0]), "f2_Hz": float(freqs[1]), "tip_max_m": float(tip.max()),
                     "average_net_power_W": res.summary.average_net_power_W, "status": res.status})
    print(f"{'model':<54} {'clamp':>6} {'E (MPa)':>8} {'f1 (Hz)':>8} {'f2 (Hz)':>8} {'tip max (m)':>12} "
          f"{'P_net (W)':>10}")
    for r in rows:
        print(f"{r['model']:<54} {r['clamp']:>6} {r['E_Pa'] / 1e6:8.0f} {r['f1_Hz']:8.3f} {r['f2_Hz']:8.3f} "
              f"{r['tip_max_m']:12.3f} {r['average_net_power_W']:10.1f}")
    return rows


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--quick", action="store_true")
    p.add_argument("--logs", default="logs")
    a = p.parse_args()
    if a.quick:
        main((1.0, 4.0), ("caverly2018_root_clamp_stiff.toml",), 0.5, a.logs)
    else:
        main(logs_dir=a.logs)
