"""The rerun recording of a validation run: the analytic and the engine's energies side by side.

Entry points: :class:`ValidationRecorder`, :func:`validation_blueprint`.
"""

from __future__ import annotations


from pathlib import Path
from typing import Mapping

import numpy as np

from ..output.rerun import PALETTE, Recorder, panels, plot_view, scalar_columns

__all__ = ['ValidationRecorder', 'validation_blueprint']


#: How validation energies are grouped into plots: by the last word of the component name
#: (kind, plot name, legend corner: kinetic energy grows from zero, gravity potential falls).
_ENERGY_KINDS = (("total", "total energy [J]", ""), ("kinetic", "kinetic energy [J]", "LeftTop"),
                 ("strain", "strain energy [J]", "RightTop"), ("gravity", "gravity potential energy [J]", "RightTop"))


def _energy_groups(names) -> list[tuple[str, list[str], str]]:
    """[(plot name, component names, legend corner)] for the validation energies."""
    groups: dict[str, list[str]] = {title: [] for _, title, _ in _ENERGY_KINDS}
    other = []
    for n in names:
        for kind, title, _ in _ENERGY_KINDS:
            if n == kind or n.endswith("_" + kind):
                groups[title].append(n)
                break
        else:
            other.append(n)
    corner = {title: c for _, title, c in _ENERGY_KINDS}
    out = [(t, v, corner[t] if len(v) > 1 else "") for t, v in groups.items() if v]
    if other:
        out.append(("other energies [J]", other, "RightTop" if len(other) > 1 else ""))
    return out


def _energy_colours(names) -> dict[str, tuple[int, int, int]]:
    """One colour per body part (the name without its kind), the same in every energy plot."""
    parts: list[str] = []
    out = {}
    for n in names:
        part = next((n[: -len(k) - 1] for k, _, _ in _ENERGY_KINDS if n.endswith("_" + k)), n)
        if part not in parts:
            parts.append(part)
        out[n] = PALETTE[parts.index(part) % len(PALETTE)]
    return out


def validation_blueprint(energy_names=()):
    """validation_blueprint(energy_names) -> rerun Blueprint of a validation run.

    The checks table beside the energy series on ``sim_time``, one plot per kind of energy
    (total, kinetic, strain, gravity; the total alone so that its drift is visible).
    """
    import rerun.blueprint as rrb
    plots = [plot_view(title, [f"/validation/energy/{n}" for n in names], corner)
             for title, names, corner in _energy_groups(energy_names)]
    checks = rrb.TextDocumentView(name="checks", origin="/validation/checks")
    if not plots:
        plots = [rrb.TimeSeriesView(name="energies [J]", origin="/validation/energy")]
    left = rrb.Vertical(checks, plots[0], row_shares=[2, 3])
    right = rrb.Vertical(*plots[1:]) if len(plots) > 1 else None
    return rrb.Blueprint(
        rrb.Horizontal(left, right, column_shares=[1, 1]) if right is not None else left,
        *panels(timeline="sim_time"))


# -- validation -------------------------------------------------------------------------------------

class ValidationRecorder(Recorder):
    """Recording of a validation run: ``/validation/checks`` (text) and ``/validation/energy/<name>``
    scalars [J] on ``sim_time``, one plot per kind of energy (:func:`validation_blueprint`).

    The file is opened when the energy names are known (the first :meth:`log_energy_series`, or
    :meth:`close`), so that the stored layout groups them; checks logged before wait until then.
    """

    def __init__(self, run_dir: str | Path, run_id: str, enabled: bool = True):
        super().__init__(run_dir, run_id, enabled)
        self._energy_names: list[str] = []
        self._checks: str | None = None

    def _blueprint(self):
        return validation_blueprint(self._energy_names)

    def log_checks(self, table_text: str) -> None:
        """The checks table: a markdown table (lines starting with ``|``) or fixed-width plain text."""
        if not self.enabled or self._closed:
            return
        text = str(table_text)
        if not text.lstrip().startswith("|"):
            text = "```\n" + text.rstrip("\n") + "\n```"
        self._checks = text
        if self._rec is not None:
            self._send_checks()

    def _send_checks(self) -> None:
        import rerun as rr
        rec = self.rec
        if rec is None or self._checks is None:
            return
        rec.log("/validation/checks", rr.TextDocument(self._checks, media_type="text/markdown"), static=True)
        self._checks = None
        rec.flush()

    def log_energy_series(self, time_s: np.ndarray, components: Mapping[str, np.ndarray]) -> None:
        """Energy components {name: (n,)} [J] against ``time_s`` (n,), by columns."""
        if not self.enabled or self._closed:
            return
        t = np.asarray(time_s, float).reshape(-1)
        comps = {}
        for name, vals in components.items():
            vals = np.asarray(vals, float).reshape(-1)
            if vals.shape != t.shape:
                raise ValueError(f"log_energy_series: {name!r} has {vals.shape[0]} values, time_s {t.shape[0]}")
            comps[name] = vals
        if self._rec is None:
            self._energy_names = list(comps)
        rec = self.rec
        import rerun as rr
        self._send_checks()
        colours = _energy_colours(comps)
        for name, vals in comps.items():
            path = f"/validation/energy/{name}"
            colour = colours[name]
            rec.log(path, rr.SeriesLines(names=[f"{name} [J]"], colors=[colour], widths=[1.5]), static=True)
            scalar_columns(rec, path, t, vals)
        rec.flush()

    def _before_close(self) -> None:
        self._send_checks()
