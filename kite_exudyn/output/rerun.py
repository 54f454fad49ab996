"""The rerun side every recording shares: one file-backed stream per run, the palette, the view helpers.

Entry points: :class:`Recorder` (lazy stream, idempotent ``close``; the flight, planner, validation and campaign
recorders derive from it), :func:`open_stream`, :func:`time_column` / :func:`scalar_columns` (columnar logging),
:func:`plot_view` / :func:`panels` (blueprint pieces), :data:`PALETTE`, :data:`APPLICATION_ID`,
:data:`RECORDING_NAME`.

One recording per run, ``<run_dir>/recording.rrd``, from a per-run ``rr.RecordingStream`` (``recording_id`` = run
id, never the global stream) with the wall-clock timeline switched off, so the same inputs give recordings that
``rerun rrd compare`` finds equal (the files are not byte-identical: rerun stamps every chunk and row with a
time-based id). rerun is imported lazily, inside the functions, never at module import. Every recorder takes
``enabled=False`` (``--no-rerun``) and then writes nothing and never imports rerun. The default blueprint is stored
in the file, so ``rerun recording.rrd`` opens on the layout its recorder describes.
"""

from __future__ import annotations


from pathlib import Path

import numpy as np


__all__ = ['Recorder', 'open_stream', 'time_column', 'scalar_columns', 'plot_view', 'panels', 'PALETTE', 'MARKER_COLOUR', 'APPLICATION_ID', 'RECORDING_NAME']

APPLICATION_ID = "kite_exudyn"
RECORDING_NAME = "recording.rrd"

#: Series colours, in the order a plot uses them: the Okabe-Ito colour-blind-safe set, lightened
#: where needed to read on the viewer's dark background.
PALETTE: tuple[tuple[int, int, int], ...] = (
    (86, 180, 233),    # sky blue
    (230, 159, 0),     # orange
    (0, 200, 140),     # bluish green
    (240, 80, 80),     # red
    (204, 121, 167),   # reddish purple
    (240, 228, 66),    # yellow
    (190, 190, 190),   # light grey
)
MARKER_COLOUR = (255, 230, 60)


# -- blueprints -------------------------------------------------------------------------------------

def panels(**states):
    import rerun.blueprint as rrb
    return (rrb.BlueprintPanel(state=states.get("blueprint", "collapsed")),
            rrb.SelectionPanel(state=states.get("selection", "collapsed")),
            rrb.TimePanel(state=states.get("time", "collapsed"), timeline=states.get("timeline")))


def plot_view(name: str, contents, legend: str = "", origin: str = "/", y_range=None):
    """A time-series view of ``contents``; legend in ``legend`` corner, hidden when empty; ``y_range`` (lo, hi)
    fixes the visible y range (double-click in the viewer fits all data)."""
    import rerun.blueprint as rrb
    leg = rrb.PlotLegend(corner=getattr(rrb.Corner2D, legend), visible=True) if legend else \
        rrb.PlotLegend(visible=False)
    axis = rrb.ScalarAxis(range=tuple(float(v) for v in y_range)) if y_range is not None else None
    return rrb.TimeSeriesView(name=name, origin=origin, contents=list(contents), plot_legend=leg, axis_y=axis)


def open_stream(path: Path, run_id: str, blueprint):
    """A per-run file-backed stream without the wall-clock timeline."""
    import rerun as rr
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=str(run_id), send_properties=False)
    rec.set_log_time_enabled(False)
    path.parent.mkdir(parents=True, exist_ok=True)
    rec.save(str(path), default_blueprint=blueprint)
    return rec


class Recorder:
    """Common life cycle: lazy stream, idempotent close that is safe after errors."""

    def __init__(self, run_dir: str | Path, run_id: str, enabled: bool = True, file_name: str | None = None):
        self.run_dir = Path(run_dir)
        self.run_id = str(run_id)
        self.enabled = bool(enabled)
        self.path = self.run_dir / (file_name or RECORDING_NAME)
        self._rec = None
        self._closed = False

    def _blueprint(self):  # overridden
        return None

    @property
    def rec(self):
        """The underlying ``rr.RecordingStream`` (opened on first use); None when disabled/closed."""
        if not self.enabled or self._closed:
            return None
        if self._rec is None:
            self._rec = open_stream(self.path, self.run_id, self._blueprint())
        return self._rec

    def _flush_stream(self) -> None:
        if self._rec is not None:
            self._rec.flush()

    def close(self) -> None:
        """Flush what is buffered and write the footer; idempotent, never raises a second time."""
        if self._closed:
            return
        try:
            if self.enabled:
                self._before_close()
        finally:
            self._closed = True
            rec, self._rec = self._rec, None
            if rec is not None:
                try:
                    rec.flush()
                finally:
                    rec.disconnect()

    def _before_close(self) -> None:  # overridden
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


def time_column(t_s: np.ndarray):
    import rerun as rr
    return rr.TimeColumn("sim_time", duration=np.asarray(t_s, dtype=np.float64))


def scalar_columns(rec, path: str, t_s: np.ndarray, values: np.ndarray) -> None:
    import rerun as rr
    rec.send_columns(path, indexes=[time_column(t_s)],
                     columns=rr.Scalars.columns(scalars=np.asarray(values, dtype=np.float64)))
