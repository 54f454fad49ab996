"""Sweep the wind's reference speed and print the planner's optimal average power (Python API example).

Changes one model-file field in code (``wind.reference_speed_m_s``), plans the pumping cycle on the
point-mass model with the globalised SCP planner for each value (no tuning per wind speed: the
planner explores from the equilibrium and a Sobol cover of the inputs), and prints energy and
average power.

    python models/wind_speed_sweep.py            # 5, 6.15 (paper), 7.5 m/s
    python models/wind_speed_sweep.py --quick    # 2 speeds, 8 segments, few iterations (the test)
"""

import argparse

import kite_exudyn as kx
from optim import plan


def main(speeds=(5.0, 6.15, 7.5), segments=None, max_iterations=None) -> list[dict]:
    base = kx.load_model()
    rows = []
    for u in speeds:
        model = base.replace(wind__reference_speed_m_s=u)
        res = plan(model, method="scp", segments=segments, max_iterations=max_iterations, verbose=False)
        rows.append({"reference_speed_m_s": u, "energy_J": res.energy_J, "average_power_W": res.average_power_W,
                     "status": res.status})
    print(f"{'U_ref (m/s)':>11} {'U(400 m) (m/s)':>15} {'energy (kJ)':>12} {'power (W)':>10}  status")
    for r in rows:
        print(f"{r['reference_speed_m_s']:11.2f} {r['reference_speed_m_s'] * 400 ** (1 / 7):15.2f} "
              f"{r['energy_J'] / 1e3:12.2f} {r['average_power_W']:10.1f}  {r['status']}")
    return rows


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--quick", action="store_true")
    a = p.parse_args()
    main((5.0, 6.15), 8, 10) if a.quick else main()
