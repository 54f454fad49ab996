"""What every figure shares: fixed pixel sizes, the Agg backend, saving, grids and legends, cycle colours.

Entry points: :data:`FIGSIZE_IN` x :data:`DPI` (fixed pixel sizes, so tests can check them), :func:`pyplot` (matplotlib
with the Agg backend), :func:`new_figure`, :func:`save_figure`, :func:`grid_and_legends`, :func:`cycle_colours`,
:func:`usage_error` (a folder that cannot be read: :class:`kite_exudyn.errors.RunFolderError`).
"""

from __future__ import annotations

from pathlib import Path

from ..errors import RunFolderError

__all__ = ['DPI', 'FIGSIZE_IN', 'usage_error', 'pyplot', 'new_figure', 'save_figure', 'grid_and_legends', 'cycle_colours']

DPI = 100
#: figure name -> (width, height) in inches; pixel size = inches x DPI.
FIGSIZE_IN: dict[str, tuple[float, float]] = {
    "fig2_optimal_trajectory": (8.0, 10.0),
    "fig4_states": (8.0, 11.0),
    "fig5_power": (8.0, 8.0),
    "fig6_path_yz": (8.0, 6.0),
    "fig7_states_cycles": (10.0, 11.0),
    "fig8_power_cycles": (10.0, 8.0),
    "fig9_path_yz_cycles": (8.0, 6.0),
    "fig10_path_3d": (8.0, 7.0),
    "fig_control_surfaces": (10.0, 8.0),
    "campaign_power_histogram": (8.0, 5.0),
    "campaign_power_vs_parameter": (8.0, 5.0),
    "cw_plan": (10.0, 11.0),
    "cw_path_3d": (12.0, 8.0),
    "cw_timeseries": (10.0, 11.0),
}

def usage_error(msg: str) -> Exception:
    return RunFolderError(msg)


def pyplot():
    import matplotlib
    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt
    return plt


def new_figure(name: str, nrows: int = 1, ncols: int = 1, **kw):
    plt = pyplot()
    fig, axes = plt.subplots(nrows, ncols, figsize=FIGSIZE_IN[name], dpi=DPI, squeeze=False, **kw)
    return fig, axes


def save_figure(fig, out: Path, name: str) -> Path:
    plt = pyplot()
    path = out / f"{name}.png"
    fig.savefig(path, dpi=DPI)          # no bbox_inches="tight": the pixel size stays fixed
    plt.close(fig)
    return path


def cycle_colours(n: int):
    plt = pyplot()
    cmap = plt.get_cmap("viridis" if n > 3 else "tab10")
    return [cmap(i / max(n - 1, 1)) if n > 3 else cmap(i) for i in range(n)]


def grid_and_legends(axes, fontsize: float = 7, ncol: int = 1) -> None:
    """A light grid on every axis, and a legend in its upper right corner where it has labelled lines."""
    for a in axes:
        a.grid(True, alpha=0.3)
        if a.get_legend_handles_labels()[0]:
            a.legend(loc="upper right", fontsize=fontsize, ncol=ncol)
