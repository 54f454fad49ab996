"""Trajectory-file fixtures shared by the tests of the trajectory record (planar and crosswind)."""

import numpy as np


def planar_trajectory_dict(n: int = 5) -> dict:
    """A minimal planar trajectory-file dict with ``n`` nodes over 40 s (held at (-800, 400) m, pitch ramp)."""
    t = np.linspace(0, 40, n)
    return {"t_s": t.tolist(), "theta_rad": np.linspace(0, 0.4, n).tolist(), "tension_N": [61.0] * n,
            "y_m": [-800.0] * n, "z_m": [400.0] * n, "ydot_m_s": [0.0] * n, "zdot_m_s": [0.0] * n,
            "energy_J": 0.0, "average_power_W": 0.0, "method": "scp", "iterations": 3, "wall_s": 0.1,
            "max_constraint_violation": 0.0, "status": "optimal", "point_mass_model": {"mass_kg": 1.0}}
