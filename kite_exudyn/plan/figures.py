"""The planner's figures (matplotlib, Agg) from a plan's run folder.

Entry points: :func:`render_planner` (``trajectory.json``: t_s, theta_rad, tension_N, y_m, z_m, ydot_m_s, zdot_m_s,
energy_J, average_power_W -> ``fig2_optimal_trajectory.png``: positions, pitch, tension, power
P = T (y ẏ + z ż)/|r| at the nodes and its running average); :func:`render_crosswind_plan` (pattern 'crosswind'
-> ``cw_plan.png``: 3-D path, bank, alpha, attitude, tension, 3-D power).
"""

from __future__ import annotations


import json
import math
from pathlib import Path

import numpy as np


from .recording import node_power_W
from ..flight.figures import crosswind_trajectory, load_trajectory, node_power_3d_W, planned_fine, plot_positions
from ..comparison import PAPER
from ..energy import running_trapezoid
from ..output.plots import DPI, FIGSIZE_IN, grid_and_legends, new_figure, pyplot, save_figure

__all__ = ['render_planner', 'render_crosswind_plan', 'PLANNER_FIGURES', 'CROSSWIND_PLAN_FIGURES']
PLANNER_FIGURES = ("fig2_optimal_trajectory",)


def _on_time(t: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The time axis of a profile (its own uniform grid over [t0, t1] if its length differs)."""
    return t if v.shape == t.shape else np.linspace(t[0], t[-1], v.shape[0])


def render_planner(run_dir: str | Path, out: str | Path | None = None) -> list[Path]:
    """Figure 2 of a planner run folder (``trajectory.json``); returns the paths."""
    run_dir = Path(run_dir)
    out = Path(out) if out is not None else run_dir
    out.mkdir(parents=True, exist_ok=True)
    tr = load_trajectory(run_dir / "trajectory.json")
    t = tr["t_s"]
    name = "fig2_optimal_trajectory"
    fig, axes = new_figure(name, 4, 1, sharex=True)
    ax = axes[:, 0]
    plot_positions(ax[0], t, tr["y_m"], tr["z_m"])
    if "theta_rad" in tr:
        ax[1].plot(_on_time(t, tr["theta_rad"]), np.degrees(tr["theta_rad"]), ".-")
    ax[1].set_ylabel("pitch θ [deg]")
    if "tension_N" in tr:
        ax[2].plot(_on_time(t, tr["tension_N"]), tr["tension_N"], ".-")
    ax[2].set_ylabel("tension T [N]")
    avg = tr.get("average_power_W")
    have_power = all(k in tr and tr[k].shape == t.shape for k in ("ydot_m_s", "zdot_m_s", "tension_N"))
    if have_power:
        p = node_power_W(tr)
        running = np.concatenate([[p[0]], running_trapezoid(t, p)[1:] / (t[1:] - t[0])])
        ax[3].plot(t, p, ".-", label="P = T (y ẏ + z ż)/|r|")
        ax[3].plot(t, running, "k--", label="running average")
        if not isinstance(avg, (int, float)):
            avg = float(running[-1])
    ax[3].set_ylabel("power [W]")
    ax[3].set_xlabel("time [s]")
    grid_and_legends(ax, fontsize=8)
    e = tr.get("energy_J")
    parts = ["Optimal trajectory (point-mass model)"]
    if isinstance(avg, (int, float)) and math.isfinite(avg):
        parts.append(f"average power {avg:.0f} W")
    if isinstance(e, (int, float)) and math.isfinite(e):
        parts.append(f"{e / 1000:.2f} kJ (paper {PAPER['plan_energy_J'] / 1000:.1f} kJ, "
                     f"{PAPER['plan_power_W']:.0f} W)")
    fig.suptitle(" — ".join(parts), fontsize=11)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    return [save_figure(fig, out, name)]
#: the crosswind figure set: of a plan folder, of a flight folder (the flight's trajectory.json is its plan)
CROSSWIND_PLAN_FIGURES = ("cw_plan",)


def render_crosswind_plan(run_dir: str | Path, out: str | Path | None = None) -> list[Path]:
    """``cw_plan.png`` of a crosswind plan folder (``trajectory.json`` with pattern 'crosswind'): the 3-D path
    (Hermite between the nodes, nodes marked, winch at the origin), bank and angle of attack, pitch, tension and
    the 3-D power T d|r|/dt with its running average. Returns the paths."""
    run_dir = Path(run_dir)
    out = Path(out) if out is not None else run_dir
    out.mkdir(parents=True, exist_ok=True)
    tr = crosswind_trajectory(run_dir)
    plt = pyplot()
    fig = plt.figure(figsize=FIGSIZE_IN["cw_plan"], dpi=DPI)
    gs = fig.add_gridspec(5, 2, width_ratios=(1.1, 1.0))
    ax3 = fig.add_subplot(gs[0:3, 0], projection="3d")
    tf, rf = planned_fine(tr)
    ax3.plot(rf[:, 0], rf[:, 1], rf[:, 2], color="C2", label="planned path")
    ax3.scatter(tr.x_m, tr.y_m, tr.z_m, s=6, color="k", label="nodes")
    ax3.scatter([tr.x_m[0]], [tr.y_m[0]], [tr.z_m[0]], color="g", marker="o", s=40, label="start (at rest)")
    ax3.set_xlabel("x [m]")
    ax3.set_ylabel("y [m]")
    ax3.set_zlabel("z [m]")
    ax3.legend(fontsize=7)
    axf = fig.add_subplot(gs[3:5, 0])
    axf.plot(rf[:, 0], rf[:, 2], color="C2")
    axf.plot(tr.x_m[0], tr.z_m[0], "go", markerfacecolor="none")
    axf.set_xlabel("x [m] (crosswind)")
    axf.set_ylabel("z [m]")
    axf.set_title("seen from the winch", fontsize=9)
    axf.set_aspect("equal", adjustable="datalim")
    axs = [fig.add_subplot(gs[k, 1]) for k in range(5)]
    t = tr.t_s
    axs[0].plot(t, np.degrees(tr.bank_rad), ".-", label="bank φ")
    axs[0].plot(t, np.degrees(tr.alpha_rad), ".-", label="angle of attack α")
    axs[0].set_ylabel("[deg]")
    for key, lab in (("roll_rad", "roll"), ("pitch_rad", "pitch"), ("yaw_rad", "yaw")):
        axs[1].plot(t, np.degrees(getattr(tr, key)), label=lab)
    axs[1].set_ylabel("body attitude [deg]")
    axs[2].plot(t, tr.tension_N, ".-")
    axs[2].set_ylabel("tension T [N]")
    p = node_power_3d_W(tr)
    running = np.concatenate([[p[0]], running_trapezoid(t, p)[1:] / (t[1:] - t[0])])
    axs[3].plot(t, p, ".-", label="P = T d|r|/dt")
    axs[3].plot(t, running, "k--", label="running average")
    axs[3].set_ylabel("power [W]")
    el = np.degrees(np.arcsin(tr.z_m / np.sqrt(tr.x_m ** 2 + tr.y_m ** 2 + tr.z_m ** 2)))
    axs[4].plot(t, np.sqrt(tr.x_m ** 2 + tr.y_m ** 2 + tr.z_m ** 2), label="|r| [m]")
    axe = axs[4].twinx()
    axe.plot(t, el, "--", color="C1")
    axe.set_ylabel("elevation [deg] (dashed)")
    axs[4].set_ylabel("tether |r| [m]")
    axs[4].set_xlabel("time [s]")
    grid_and_legends(axs, ncol=3)
    parts = [f"Crosswind plan (3-D point mass): {tr.energy_J / 1000:.2f} kJ, {tr.average_power_W:.0f} W"]
    d = json.loads((run_dir / "trajectory.json").read_text())
    if isinstance(d.get("fraction_of_bound"), (int, float)):
        parts.append(f"{100 * d['fraction_of_bound']:.1f} % of the bound {d['power_bound_W']:.0f} W")
    fig.suptitle(" — ".join(parts), fontsize=11)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    return [save_figure(fig, out, "cw_plan")]
