"""The paper's flight figures (matplotlib, Agg) from a flight's run folder.

Entry points: :func:`render_simulation` ``(run_dir, out=None) -> list[Path]``, :func:`render_crosswind`. A folder that
cannot be read raises :class:`kite_exudyn.errors.RunFolderError` naming the file.

- Simulation folder (``channels.parquet`` + ``summary.json``): one cycle -> ``fig4_states.png``
  (y, z; upward wingtip deflection (the right wing's w(c, l)) with the linear-validity threshold 0.1 L;
  roll/pitch/yaw; wind; angle of attack of the wing points),
  ``fig5_power.png`` (net power, tension, reel-out rate), ``fig6_path_yz.png``; several cycles
  (summary ``cycles`` > 1, cycle length = ``duration_s / cycles``) -> ``fig7_states_cycles.png``,
  ``fig8_power_cycles.png``, ``fig9_path_yz_cycles.png``, ``fig10_path_3d.png`` (cycles coloured,
  start/end markers). Titles carry the run's average net power (summary ``average_net_power_W``).
- Crosswind flight folder -> also ``cw_path_3d.png`` and ``cw_timeseries.png`` (:func:`render_crosswind`: flown
  path against the plan, power, tension, bank, wingtip deflection).
"""

from __future__ import annotations


import json
import math
from pathlib import Path
from typing import Mapping

import numpy as np

from optim import TrajectoryError, read_trajectory
from optim.pointmass3d import flown_bank_alpha

from ..frames import dcm_from_euler, winch_view
from ..trajectory import planned_path

from ..channels import read_channels
from ..params import SURFACE_NAMES
from ..errors import RunFolderError
from ..comparison import PAPER
from ..tether import radial_power_W
from ..output.plots import DPI, FIGSIZE_IN, cycle_colours, grid_and_legends, new_figure, pyplot, save_figure, usage_error

__all__ = ['render_simulation', 'render_crosswind', 'SIM_FIGURES', 'CYCLE_FIGURES', 'CROSSWIND_FIGURES', 'load_trajectory', 'plot_positions', 'crosswind_trajectory', 'node_power_3d_W', 'planned_fine']
SIM_FIGURES = ("fig4_states", "fig5_power", "fig6_path_yz")
CYCLE_FIGURES = ("fig7_states_cycles", "fig8_power_cycles", "fig9_path_yz_cycles", "fig10_path_3d")
WING_POINTS = ("wing_r1", "wing_r2", "wing_r3", "wing_l1", "wing_l2", "wing_l3")


# -- simulation ---------------------------------------------------------------------------------
def _load_sim(run_dir: Path) -> tuple[dict[str, np.ndarray], dict]:
    try:
        summary = json.loads((run_dir / "summary.json").read_text())
    except (OSError, ValueError) as exc:
        raise usage_error(f"{run_dir / 'summary.json'}: cannot read summary ({exc})") from None
    if not isinstance(summary, dict):
        raise usage_error(f"{run_dir / 'summary.json'}: expected a JSON object")
    try:
        ch = read_channels(run_dir / "channels.parquet")
    except Exception as exc:  # pyarrow raises several types for damaged files
        raise usage_error(f"{run_dir / 'channels.parquet'}: cannot read channels ({exc})".replace("\n", " ")) from None
    needed = ["time_s", "r_y_m", "r_z_m", "p_net_W", "tension_N", "reel_out_speed_m_s"]
    missing = [n for n in needed if n not in ch]
    if missing:
        raise usage_error(f"{run_dir / 'channels.parquet'}: missing channel(s) {', '.join(missing)}")
    if ch["time_s"].shape[0] < 2:
        raise usage_error(f"{run_dir / 'channels.parquet'}: fewer than 2 samples")
    return ch, summary


def _average_power(ch: Mapping[str, np.ndarray], summary: Mapping) -> float:
    v = summary.get("average_net_power_W")
    if isinstance(v, (int, float)) and math.isfinite(v):
        return float(v)
    t, p = ch["time_s"], ch["p_net_W"]
    return float(np.trapezoid(p, t) / (t[-1] - t[0]))


def _cycle_index(t: np.ndarray, summary: Mapping) -> tuple[np.ndarray, int, float]:
    cycles = int(summary.get("cycles") or 1)
    duration = summary.get("duration_s")
    if not isinstance(duration, (int, float)) or not duration > 0:
        duration = float(t[-1] - t[0])
    length = float(duration) / max(cycles, 1)
    idx = np.clip(np.floor((t - t[0]) / length + 1e-9).astype(int), 0, max(cycles - 1, 0))
    return idx, cycles, length


def _plot_by_cycle(ax, t, y, idx, colours, label=None, **kw):
    for c, col in enumerate(colours):
        m = idx == c
        if m.any():
            ax.plot(t[m], y[m], color=col, label=(f"{label}, cycle {c + 1}" if label else f"cycle {c + 1}"), **kw)


def _states_figure(ch, summary, name, idx=None, colours=None) -> object:
    t = ch["time_s"]
    fig, axes = new_figure(name, 5, 1, sharex=True)
    ax = axes[:, 0]
    avg = _average_power(ch, summary)
    multi = idx is not None

    def line(a, key, label, scale=1.0, style="-", colour=None):
        if key not in ch:
            return
        y = ch[key] * scale
        if multi and colour is None:
            _plot_by_cycle(a, t, y, idx, colours, label=label, linestyle=style)
        else:
            a.plot(t, y, style, label=label, color=colour)

    plot_positions(ax[0], t, ch["r_y_m"], ch["r_z_m"], idx, colours)
    # upward elastic deflection of the right wing's leading-edge tip (the paper's w(c, l), sign: up) and of the left
    # wing's tip (its trailing-edge tip under the paper's clamp, whose leading edge is clamped)
    line(ax[1], "wingtip_deflection_m", None if multi else "right LE tip")
    if "left_wingtip_deflection_m" in ch:
        left = "left TE tip" if summary.get("wing_clamp") == "paper" else "left LE tip"
        ax[1].plot(t, ch["left_wingtip_deflection_m"], "--", color="0.5", linewidth=0.9, label=left)
    L, thr = summary.get("wing_clamp_to_free_edge_m"), summary.get("linear_wing_threshold_ratio")
    if L and thr:                        # the linear-validity threshold (kite_exudyn.validity), in metres
        ax[1].axhline(thr * L, color="tab:red", linestyle=":", linewidth=0.9,
                      label=f"{thr:g} L = {thr * L:.3g} m (linear range)")
    ax[1].set_ylabel("wingtip deflection, up [m]")
    for key, lab, st in (("roll_rad", "roll", "-"), ("pitch_rad", "pitch", "-"), ("yaw_rad", "yaw", "-")):
        if key in ch:
            ax[2].plot(t, np.degrees(ch[key]), st, label=lab)
    if "pitch_desired_rad" in ch:
        ax[2].plot(t, np.degrees(ch["pitch_desired_rad"]), "k:", label="pitch desired")
    ax[2].set_ylabel("Euler angles [deg]")
    for key, lab in (("wind_x_m_s", "x"), ("wind_y_m_s", "y"), ("wind_z_m_s", "z")):
        if key in ch:
            ax[3].plot(t, ch[key], label=f"wind {lab}")
    ax[3].set_ylabel("wind [m/s]")
    for p in WING_POINTS:
        key = f"alpha_{p}_rad"
        if key in ch:
            ax[4].plot(t, np.degrees(ch[key]), label=p, linewidth=0.9)
    ax[4].set_ylabel("angle of attack [deg]")
    ax[4].set_xlabel("time [s]")
    if multi:
        for a in ax:
            _cycle_bounds(a, t, idx)
    grid_and_legends(ax, ncol=3)
    fig.suptitle(f"{'Multi-cycle' if multi else 'One-cycle'} simulation states — average net power "
                 f"{avg:.0f} W", fontsize=11)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    return fig


def plot_positions(ax, t, y, z, idx=None, colours=None):
    """y on the left axis (solid), z on a twin right axis (dashed): their offsets differ by ~1 km."""
    az = ax.twinx()
    if idx is not None:
        _plot_by_cycle(ax, t, y, idx, colours)
        _plot_by_cycle(az, t, z, idx, colours, linestyle="--")
        ax.set_ylabel("y [m] (solid)")
        az.set_ylabel("z [m] (dashed)")
    else:
        ax.plot(t, y, color="C0", label="y")
        az.plot(t, z, "--", color="C1", label="z")
        ax.set_ylabel("y [m]", color="C0")
        az.set_ylabel("z [m]", color="C1")
        ax.plot([], [], "--", color="C1", label="z")   # z in the left axis' legend
    return az


def _cycle_bounds(ax, t, idx):
    for c in range(1, int(idx.max()) + 1 if idx.size else 0):
        first = np.argmax(idx == c)
        if idx[first] == c:
            ax.axvline(t[first], color="0.6", linewidth=0.8, linestyle=":")


def _cycle_powers(ch, idx, cycles, length=None):
    """Average net power of each cycle (W): the energy channel's difference over the cycle (interpolated at the
    cycle boundaries, so the sample on a boundary is counted once, as in the summary's ``cycle_energy_J``) over its
    length; the trapezoid of the power per cycle where the flight has no energy channel."""
    t, p = ch["time_s"], ch["p_net_W"]
    out = []
    if "e_net_J" in ch and length:
        for c in range(cycles):
            a, b = t[0] + c * length, min(t[0] + (c + 1) * length, t[-1])
            out.append(float((np.interp(b, t, ch["e_net_J"]) - np.interp(a, t, ch["e_net_J"])) / (b - a))
                       if b > a else float("nan"))
        return out
    for c in range(cycles):
        m = idx == c
        if m.sum() >= 2:
            out.append(float(np.trapezoid(p[m], t[m]) / (t[m][-1] - t[m][0])))
        else:
            out.append(float("nan"))
    return out


def _cycle_scale_ylim(ax, p) -> None:
    """The power axis at the cycle's scale: the 0.5-99.5 % quantiles of the samples, padded by 10 %. One-step
    control-torque spikes at the cycle wraps (single samples of tens of kW) would otherwise set it."""
    lo, hi = np.quantile(p, [0.005, 0.995])
    pad = 0.1 * max(hi - lo, 1.0)
    ax.set_ylim(lo - pad, hi + pad)


def _power_figure(ch, summary, name, idx=None, colours=None, cycles=1, length=None):
    t = ch["time_s"]
    fig, axes = new_figure(name, 3, 1, sharex=True)
    ax = axes[:, 0]
    avg = _average_power(ch, summary)
    if idx is not None:
        _plot_by_cycle(ax[0], t, ch["p_net_W"], idx, colours)
        _cycle_scale_ylim(ax[0], ch["p_net_W"])
        for c, pw in enumerate(_cycle_powers(ch, idx, cycles, length)):
            m = idx == c
            if m.any() and math.isfinite(pw):
                ax[0].hlines(pw, t[m][0], t[m][-1], colors=[colours[c]], linestyles="--",
                             label=f"cycle {c + 1} average {pw:.0f} W")
        _plot_by_cycle(ax[1], t, ch["tension_N"], idx, colours)
        _plot_by_cycle(ax[2], t, ch["reel_out_speed_m_s"], idx, colours)
        for a in ax:
            _cycle_bounds(a, t, idx)
    else:
        ax[0].plot(t, ch["p_net_W"], label="net")
        if "p_tether_W" in ch:
            ax[0].plot(t, ch["p_tether_W"], linewidth=0.8, alpha=0.7, label="tether")
        if "p_attitude_W" in ch:
            ax[0].plot(t, ch["p_attitude_W"], linewidth=0.8, alpha=0.7, label="attitude control")
        ax[0].axhline(avg, color="k", linestyle="--", linewidth=1, label=f"average {avg:.0f} W")
        ax[1].plot(t, ch["tension_N"], label="tension at the kite")
        if "winch_force_N" in ch:
            ax[1].plot(t, ch["winch_force_N"], "--", linewidth=0.8, label="winch force")
        ax[2].plot(t, ch["reel_out_speed_m_s"])
    ax[0].set_ylabel("power [W]")
    ax[1].set_ylabel("tension [N]")
    ax[2].set_ylabel("reel-out rate [m/s]")
    ax[2].set_xlabel("time [s]")
    grid_and_legends(ax, ncol=2)
    energy = float(np.trapezoid(ch["p_net_W"], t))
    paper = PAPER["flyN_power_W"] if idx is not None else PAPER["fly1_power_W"]
    fig.suptitle(f"Net power: average {avg:.0f} W, {energy / 1000:.2f} kJ over {t[-1] - t[0]:.0f} s "
                 f"(paper {paper:.0f} W)", fontsize=11)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    return fig


def _surfaces_figure(ch, summary, name):
    """Surfaces mode: the five deflections and their rates (deg, deg/s), the controller's demand against what the
    allocation delivered (demand + residual) per axis, and the saturated control steps shaded."""
    t = ch["time_s"]
    fig, axes = new_figure(name, 3, 1, sharex=True)
    ax = axes[:, 0]
    sat = ch.get("allocation_saturated")
    for s in SURFACE_NAMES:
        ax[0].plot(t, np.degrees(ch[f"delta_{s}_rad"]), linewidth=0.9, label=s)
        ax[1].plot(t, np.degrees(ch[f"delta_rate_{s}_rad_s"]), linewidth=0.7, label=s)
    for i, (ax_name, what) in enumerate((("f1", "pitch"), ("f2", "roll"), ("f3", "yaw"))):
        line, = ax[2].plot(t, ch[f"tau_demand_{ax_name}_N_m"], linewidth=0.9, label=f"{what} demand")
        ax[2].plot(t, ch[f"tau_demand_{ax_name}_N_m"] + ch[f"allocation_residual_{ax_name}_N_m"], "--",
                   color=line.get_color(), linewidth=0.8, label=f"{what} allocated")
    if sat is not None and sat.any():
        for a in ax:
            a.fill_between(t, 0, 1, where=sat > 0, transform=a.get_xaxis_transform(), color="0.85", step="mid",
                           label=None)
    ax[0].set_ylabel("deflection [deg]")
    ax[1].set_ylabel("rate [deg/s]")
    ax[2].set_ylabel("moment [N m]")
    ax[2].set_xlabel("time [s]")
    grid_and_legends(ax, ncol=3)
    sf = (summary.get("surfaces") or {}).get("saturated_fraction")
    fig.suptitle("Control surfaces" + (f": saturated {100 * sf:.1f} % of the control steps (shaded)"
                                       if sf is not None else ""), fontsize=11)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    return fig


def _path_figure(ch, summary, name, idx=None, colours=None, planned=None):
    y, z = ch["r_y_m"], ch["r_z_m"]
    fig, axes = new_figure(name)
    ax = axes[0, 0]
    if planned is not None:                        # the planned path beside the flown one (paper Figs. 9-10)
        ax.plot(planned["y_m"], planned["z_m"], color="k", linestyle="--", linewidth=1.2, label="planned")
    if idx is not None:
        for c, col in enumerate(colours):
            m = idx == c
            if m.any():
                ax.plot(y[m], z[m], color=col, label=f"cycle {c + 1}")
                ax.plot(y[m][0], z[m][0], "o", color=col, markersize=6)
                ax.plot(y[m][-1], z[m][-1], "s", color=col, markersize=6)
    else:
        ax.plot(y, z, label="path")
    ax.plot(y[0], z[0], "go", markersize=8, label="start", markerfacecolor="none")
    ax.plot(y[-1], z[-1], "rs", markersize=8, label="end", markerfacecolor="none")
    ax.set_xlabel("y [m]")
    ax.set_ylabel("z [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"Kite path in the y-z plane — average net power {_average_power(ch, summary):.0f} W")
    fig.tight_layout()
    return fig


def _path3d_figure(ch, summary, name, idx, colours):
    plt = pyplot()
    fig = plt.figure(figsize=FIGSIZE_IN[name], dpi=DPI)
    ax = fig.add_subplot(projection="3d")
    x = ch.get("r_x_m", np.zeros_like(ch["r_y_m"]))
    y, z = ch["r_y_m"], ch["r_z_m"]
    for c, col in enumerate(colours):
        m = idx == c
        if m.any():
            ax.plot(x[m], y[m], z[m], color=col, label=f"cycle {c + 1}")
            ax.scatter([x[m][0]], [y[m][0]], [z[m][0]], color=col, marker="o")
            ax.scatter([x[m][-1]], [y[m][-1]], [z[m][-1]], color=col, marker="s")
    ax.scatter([x[0]], [y[0]], [z[0]], color="g", marker="o", s=50, label="start")
    ax.scatter([x[-1]], [y[-1]], [z[-1]], color="r", marker="s", s=50, label="end")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.legend(fontsize=8)
    ax.set_title(f"Kite path in 3-D — average net power {_average_power(ch, summary):.0f} W")
    return fig


def render_simulation(run_dir: str | Path, out: str | Path | None = None) -> list[Path]:
    """Figures 4-6 (one cycle) or 7-10 (``cycles`` > 1) of a simulation run folder; returns the paths."""
    run_dir = Path(run_dir)
    out = Path(out) if out is not None else run_dir
    out.mkdir(parents=True, exist_ok=True)
    ch, summary = _load_sim(run_dir)
    idx, cycles, length = _cycle_index(ch["time_s"], summary)
    paths = []
    if cycles <= 1:
        paths.append(save_figure(_states_figure(ch, summary, "fig4_states"), out, "fig4_states"))
        paths.append(save_figure(_power_figure(ch, summary, "fig5_power"), out, "fig5_power"))
        paths.append(save_figure(_path_figure(ch, summary, "fig6_path_yz"), out, "fig6_path_yz"))
    else:
        colours = cycle_colours(cycles)
        paths.append(save_figure(_states_figure(ch, summary, "fig7_states_cycles", idx, colours), out,
                           "fig7_states_cycles"))
        paths.append(save_figure(_power_figure(ch, summary, "fig8_power_cycles", idx, colours, cycles, length), out,
                           "fig8_power_cycles"))
        planned = None
        if (run_dir / "trajectory.json").is_file():
            try:
                planned = load_trajectory(run_dir / "trajectory.json")
            except RunFolderError:   # a figure without the plan rather than none
                planned = None
        paths.append(save_figure(_path_figure(ch, summary, "fig9_path_yz_cycles", idx, colours, planned), out,
                           "fig9_path_yz_cycles"))
        paths.append(save_figure(_path3d_figure(ch, summary, "fig10_path_3d", idx, colours), out, "fig10_path_3d"))
    if summary.get("actuation") == "surfaces" and "delta_elevator_r_rad" in ch:   # the deflections, rates, allocation
        paths.append(save_figure(_surfaces_figure(ch, summary, "fig_control_surfaces"), out, "fig_control_surfaces"))
    return paths


# -- planner ------------------------------------------------------------------------------------
def load_trajectory(path: Path) -> dict:
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise usage_error(f"{path}: cannot read trajectory ({exc})") from None
    if isinstance(data, dict) and "t_s" not in data and isinstance(data.get("trajectory"), dict):
        data = {**data, **data["trajectory"]}
    if not isinstance(data, dict):
        raise usage_error(f"{path}: expected a JSON object")
    missing = [k for k in ("t_s", "y_m", "z_m") if k not in data]
    if missing:
        raise usage_error(f"{path}: missing field(s) {', '.join(missing)}")
    out = dict(data)
    for k in ("t_s", "theta_rad", "tension_N", "y_m", "z_m", "ydot_m_s", "zdot_m_s"):
        if k in data:
            try:
                out[k] = np.asarray(data[k], dtype=np.float64).reshape(-1)
            except (TypeError, ValueError):
                raise usage_error(f"{path}: field {k} is not a list of numbers") from None
    if out["t_s"].shape[0] < 2 or out["y_m"].shape != out["t_s"].shape or out["z_m"].shape != out["t_s"].shape:
        raise usage_error(f"{path}: t_s, y_m, z_m must be lists of the same length >= 2")
    return out
CROSSWIND_FIGURES = ("cw_path_3d", "cw_timeseries")


def crosswind_trajectory(run_dir: Path):
    """The run folder's crosswind trajectory (optim.Trajectory), or a UsageError naming what is wrong."""
    try:
        tr = read_trajectory(run_dir / "trajectory.json")
    except TrajectoryError as exc:
        raise usage_error(str(exc)) from None
    if tr.pattern != "crosswind":
        raise usage_error(f"{run_dir / 'trajectory.json'}: expected a crosswind trajectory (pattern 'crosswind'), "
                     f"got {tr.pattern!r}")
    return tr


def node_power_3d_W(tr) -> np.ndarray:
    """P = T d|r|/dt = T (x xdot + y ydot + z zdot)/|r| at the nodes (W), the 3-D planner's power."""
    r = np.column_stack([tr.x_m, tr.y_m, tr.z_m])
    v = np.column_stack([tr.xdot_m_s, tr.ydot_m_s, tr.zdot_m_s])
    return radial_power_W(tr.tension_N, r, v)


def planned_fine(tr, n: int = 801):
    t = np.linspace(tr.t_s[0], tr.t_s[-1], n)
    return t, planned_path(tr, t, periodic=False)


def render_crosswind(run_dir: str | Path, out: str | Path | None = None) -> list[Path]:
    """The crosswind figure set of a flight folder (channels, summary and the crosswind ``trajectory.json`` the
    flight flew): ``cw_path_3d.png`` (the flown path by cycle against the planned one, in 3-D, seen from the
    winch along the tether (:func:`kite_exudyn.frames.winch_view`) and from the side) and ``cw_timeseries.png``
    (net power against the planned power, tension at the kite with the winch force and T_max, bank flown, desired
    and planned, roll and yaw flown and desired, wingtip deflections). Returns the paths."""
    run_dir = Path(run_dir)
    out = Path(out) if out is not None else run_dir
    out.mkdir(parents=True, exist_ok=True)
    ch, summary = _load_sim(run_dir)
    tr = crosswind_trajectory(run_dir)
    t = ch["time_s"]
    idx, cycles, _ = _cycle_index(t, summary)
    colours = cycle_colours(max(cycles, 1))
    avg = _average_power(ch, summary)
    return [_cw_paths(ch, tr, t, idx, cycles, colours, avg, out), _cw_timeseries(ch, tr, t, idx, cycles, avg, out)]


def _cw_paths(ch, tr, t, idx, cycles, colours, avg, out) -> Path:
    """``cw_path_3d.png``: the flown path by cycle against the planned one (3-D, from the winch, from the side)."""
    plt = pyplot()
    fig = plt.figure(figsize=FIGSIZE_IN["cw_path_3d"], dpi=DPI)
    gs = fig.add_gridspec(2, 2, width_ratios=(1.4, 1.0))
    ax3 = fig.add_subplot(gs[:, 0], projection="3d")
    axw = fig.add_subplot(gs[0, 1])
    axs = fig.add_subplot(gs[1, 1])
    x, y, z = ch.get("r_x_m", np.zeros_like(t)), ch["r_y_m"], ch["r_z_m"]
    tf, rf = planned_fine(tr)
    toward = np.array([tr.x_m[0], tr.y_m[0], tr.z_m[0]])       # the camera at the winch looks at the plan's start
    wf = winch_view(rf, toward)
    wk = winch_view(np.column_stack([x, y, z]), toward)
    ax3.plot(rf[:, 0], rf[:, 1], rf[:, 2], "k--", linewidth=1.2, label="plan")
    axw.plot(wf[:, 0], wf[:, 1], "k--", linewidth=1.2, label="plan")
    axs.plot(rf[:, 1], rf[:, 2], "k--", linewidth=1.2, label="plan")
    for c, col in enumerate(colours):
        m = idx == c
        if m.any():
            lab = f"flown, cycle {c + 1}" if cycles > 1 else "flown"
            ax3.plot(x[m], y[m], z[m], color=col, label=lab)
            axw.plot(wk[m, 0], wk[m, 1], color=col, label=lab)
            axs.plot(y[m], z[m], color=col, label=lab)
    for a, (u, w) in ((axw, (wk[:, 0], wk[:, 1])), (axs, (y, z))):
        a.plot(u[0], w[0], "go", markerfacecolor="none", markersize=8, label="start")
        a.set_aspect("equal", adjustable="datalim")
        a.grid(True, alpha=0.3)
    ax3.scatter([x[0]], [y[0]], [z[0]], color="g", marker="o", s=40, label="start")
    ax3.set_xlabel("x [m]")
    ax3.set_ylabel("y [m]")
    ax3.set_zlabel("z [m]")
    ax3.legend(fontsize=7)
    axw.set_xlabel("right, seen from the winch [m at the start's range]")
    axw.set_ylabel("up [m]")
    axw.set_title("seen from the winch, along the tether to the start", fontsize=9)
    axw.legend(fontsize=7)
    axs.set_xlabel("y [m] (wind toward -y)")
    axs.set_ylabel("z [m]")
    axs.set_title("seen from the side (+x)", fontsize=9)
    err = np.linalg.norm(np.column_stack([x, y, z]) - planned_path(tr, t), axis=1)
    fig.suptitle(f"Crosswind flight, {cycles} cycle{'s' if cycles > 1 else ''}: average net power {avg:.0f} W "
                 f"(plan {tr.average_power_W:.0f} W); largest distance from the planned path {err.max():.0f} m",
                 fontsize=11)
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    return save_figure(fig, out, "cw_path_3d")


def _cw_timeseries(ch, tr, t, idx, cycles, avg, out) -> Path:
    """``cw_timeseries.png``: net power against the planned, tension with the winch force and T_max, bank flown,
    desired and planned, roll and yaw flown and desired, wingtip deflections."""
    fig, axes = new_figure("cw_timeseries", 5, 1, sharex=True)
    ax = axes[:, 0]
    cyc = float(tr.t_s[-1] - tr.t_s[0])
    tp = tr.t_s[0] + np.mod(t - tr.t_s[0], cyc)
    ax[0].plot(t, ch["p_net_W"], linewidth=0.8, label=f"net, flown (average {avg:.0f} W)")
    ax[0].plot(t, np.interp(tp, tr.t_s, node_power_3d_W(tr)), "k--", linewidth=1.0,
               label=f"planned (average {tr.average_power_W:.0f} W)")
    ax[0].set_ylabel("power [W]")
    lo, hi = np.percentile(ch["p_net_W"], [0.5, 99.5])
    pad = 0.1 * (hi - lo)
    ax[0].set_ylim(lo - pad, hi + pad)          # the attitude jumps at the cycle wraps are single-sample spikes
    ax[1].plot(t, ch["tension_N"], linewidth=0.9, label=f"at the kite (peak {ch['tension_N'].max():.0f} N)")
    if "winch_force_N" in ch:
        ax[1].plot(t, ch["winch_force_N"], "--", linewidth=0.8, label="winch force")
    tmax = (tr.point_mass_model or {}).get("tension_max_N")
    if isinstance(tmax, (int, float)):
        ax[1].axhline(tmax, color="r", linewidth=0.8, linestyle=":", label=f"T_max {tmax:.0f} N")
    ax[1].set_ylabel("tension [N]")
    C = dcm_from_euler(ch["roll_rad"], ch["pitch_rad"], ch["yaw_rad"])
    v_rel = np.column_stack([ch["v_x_m_s"] - ch["wind_x_m_s"], ch["v_y_m_s"] - ch["wind_y_m_s"],
                             ch["v_z_m_s"] - ch["wind_z_m_s"]])
    ok = np.hypot(v_rel[:, 0], v_rel[:, 1]) >= 1.0
    bank = np.full(len(t), np.nan)
    bank[ok] = flown_bank_alpha(C[ok], v_rel[ok])[0]
    ax[2].plot(t, np.degrees(bank), linewidth=0.9, label="flown (body attitude, apparent wind at the kite)")
    if "bank_desired_rad" in ch:          # the attitude controller's desired bank (schedule + a tracker's correction)
        ax[2].plot(t, np.degrees(ch["bank_desired_rad"]), ":", color="tab:red", linewidth=1.0, label="desired")
    ax[2].plot(t, np.degrees(np.interp(tp, tr.t_s, tr.bank_rad)), "k--", linewidth=1.0, label="planned")
    ax[2].set_ylabel("bank φ [deg]")
    for key, lab, col in (("roll", "roll", "tab:blue"), ("yaw", "yaw", "tab:green")):
        if f"{key}_rad" in ch:
            ax[3].plot(t, np.degrees(np.unwrap(ch[f"{key}_rad"])), color=col, linewidth=0.9, label=f"{lab}, flown")
        if f"{key}_desired_rad" in ch:
            ax[3].plot(t, np.degrees(np.unwrap(ch[f"{key}_desired_rad"])), ":", color=col, linewidth=1.1,
                       label=f"{lab}, desired")
    ax[3].set_ylabel("Euler angles [deg]")
    if "wingtip_deflection_m" in ch:
        ax[4].plot(t, ch["wingtip_deflection_m"], label="right wingtip w(c, l)")
    if "left_wingtip_deflection_m" in ch:
        ax[4].plot(t, ch["left_wingtip_deflection_m"], "--", label="left wingtip")
    ax[4].set_ylabel("deflection [m]")
    ax[4].set_xlabel("time [s]")
    for a in ax:
        if cycles > 1:
            _cycle_bounds(a, t, idx)
        grid_and_legends([a], ncol=2)
    fig.suptitle(f"Crosswind flight: power, tension, bank, attitude, wing deflection — {avg:.0f} W average "
                 f"({100 * avg / tr.average_power_W:.0f} % of the plan)", fontsize=11)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    return save_figure(fig, out, "cw_timeseries")
