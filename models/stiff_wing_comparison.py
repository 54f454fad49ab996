"""Compare the paper's extremely flexible wing with stiffer variants (Python API example).

For each Young's modulus: the clamped-wing frequencies (Rayleigh-Ritz), and a short high-fidelity flight
at the trim inputs with gusts: tip deflection and average net power.

    python models/stiff_wing_comparison.py            # 3 variants, 10 s flights
    python models/stiff_wing_comparison.py --quick    # 2 variants, 0.5 s flights (the test)
"""

import argparse

import kite_exudyn as kx


def main(factors=(1.0, 4.0, 16.0), duration_s: float = 10.0, logs_dir: str = "logs") -> list[dict]:
    base = kx.load_model()
    rows = []
    for f in factors:
        model = base.replace(wing__youngs_modulus_Pa=base.wing.youngs_modulus_Pa * f)
        freqs = kx.clamped_frequencies_hz(kx.wing_matrices(model.wing))
        res = kx.simulate(model, duration_s=duration_s, seed=0, logs_dir=logs_dir, record=False)
        tip = res.channels["wingtip_deflection_m"]
        rows.append({"E_Pa": model.wing.youngs_modulus_Pa, "f1_Hz": float(freqs[0]), "f2_Hz": float(freqs[1]),
                     "tip_max_m": float(tip.max()), "average_net_power_W": res.summary["average_net_power_W"],
                     "status": res.status})
    print(f"{'E (MPa)':>8} {'f1 (Hz)':>8} {'f2 (Hz)':>8} {'tip max (m)':>12} {'P_net (W)':>10}")
    for r in rows:
        print(f"{r['E_Pa'] / 1e6:8.0f} {r['f1_Hz']:8.3f} {r['f2_Hz']:8.3f} {r['tip_max_m']:12.3f} "
              f"{r['average_net_power_W']:10.1f}")
    return rows


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--quick", action="store_true")
    p.add_argument("--logs", default="logs")
    a = p.parse_args()
    main((1.0, 4.0), 0.5, a.logs) if a.quick else main(logs_dir=a.logs)
