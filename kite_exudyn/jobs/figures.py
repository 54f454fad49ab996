"""``kite-exudyn figures RUN_DIR [--out DIR]``: the figures of any run folder, chosen by what the folder holds.

Entry point: :func:`render_run` ``(run_dir, out=None) -> list[Path]``: a flight folder -> the flight figures
(:mod:`kite_exudyn.flight.figures`), a plan folder -> the planner's (:mod:`kite_exudyn.plan.figures`), crosswind
folders -> their crosswind figures; a folder with neither but with such stage subfolders (the ``run`` job) -> each
stage's figures into ``<out>/<stage>/``.
"""

from __future__ import annotations


import json
from pathlib import Path



from ..flight.figures import render_crosswind, render_simulation
from ..output.plots import usage_error
from ..plan.figures import render_crosswind_plan, render_planner

__all__ = ['render_run']


# -- dispatch -----------------------------------------------------------------------------------
def _kinds(d: Path) -> tuple[bool, bool]:
    return (d / "channels.parquet").is_file() and (d / "summary.json").is_file(), (d / "trajectory.json").is_file()


def _is_crosswind(d: Path) -> bool:
    try:
        return json.loads((d / "trajectory.json").read_text()).get("pattern") == "crosswind"
    except (OSError, ValueError, AttributeError):
        return False


def render_run(run_dir: str | Path, out: str | Path | None = None) -> list[Path]:
    """All figures of a run folder (simulation and/or planner; else its stage subfolders).

    Raises RunFolderError for a missing folder or one without renderable results.
    """
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise usage_error(f"run folder {str(run_dir)!r} does not exist")
    sim, plan = _kinds(run_dir)
    paths: list[Path] = []
    crosswind = plan and _is_crosswind(run_dir)
    if plan:
        paths += render_crosswind_plan(run_dir, out) if crosswind else render_planner(run_dir, out)
    if sim:
        paths += render_simulation(run_dir, out)
        if crosswind:
            paths += render_crosswind(run_dir, out)
    if sim or plan:
        return paths
    stages = sorted(d for d in run_dir.iterdir() if d.is_dir() and any(_kinds(d)))
    if not stages:
        raise usage_error(f"{run_dir}: no channels.parquet + summary.json or trajectory.json "
                     "(nor a stage folder with them)")
    base = Path(out) if out is not None else None
    for d in stages:
        paths += render_run(d, None if base is None else base / d.name)
    return paths
