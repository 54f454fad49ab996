"""A run's rerun recording embedded in the notebook that runs the code: rerun's notebook viewer.

Entry points: :func:`show_recording` (embed ``recording.rrd`` where a notebook runs the code, else do nothing and say
so), :func:`in_notebook` (a Jupyter kernel or marimo), :func:`stream_recording` (a recording file into a
:class:`rerun.RecordingStream`, the part that needs no notebook).

The viewer is rerun's web viewer as a notebook widget (``rerun.notebook.Viewer``, rerun-sdk's ``notebook`` extra:
``pip install 'rerun-sdk[notebook]'``, which brings ``rerun-notebook`` and ``anywidget``); it needs a notebook
front end (JupyterLab, VS Code, Colab, marimo) with a browser. The file is streamed into the widget unchanged, so it
opens on the recording's own stored layout (the blueprint the flight wrote). Where the code runs as a script, or in
the documentation build (which executes the tutorials in its own Python, without a kernel or a browser), nothing is
embedded: the site shows a screenshot of the real viewer instead (``docs/screenshots.py``).
"""

from __future__ import annotations

import sys
import uuid
from pathlib import Path

__all__ = ["in_notebook", "show_recording", "stream_recording"]


def in_notebook() -> bool:
    """True where a notebook front end runs this Python: a Jupyter kernel (IPython's ``IPKernelApp``) or marimo."""
    ip = sys.modules.get("IPython")
    if ip is not None:
        shell = ip.get_ipython()
        if shell is not None and "IPKernelApp" in getattr(shell, "config", {}):
            return True
    return "marimo" in sys.modules and _marimo_running()


def _marimo_running() -> bool:
    try:
        import marimo
        return bool(marimo.running_in_notebook())
    except (ImportError, AttributeError):
        return False


def stream_recording(path: str | Path, recording) -> None:
    """Send the recording file ``path`` (``.rrd``) through ``recording`` (a :class:`rerun.RecordingStream`): its data
    and its stored layout go to whatever sink the stream has (a notebook viewer, a memory sink), under the file's own
    recording id."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"recording: {str(path)!r} does not exist (a run with record=False writes none)")
    recording.log_file_from_path(str(path))
    recording.flush()


def show_recording(path: str | Path, *, width: int | str = "auto", height: int | str = 640) -> bool:
    """show_recording(path, width='auto', height=640) -> bool: embed the recording in this notebook.

    In a notebook (:func:`in_notebook`) with rerun's notebook viewer installed: display a viewer widget and stream the
    file into it (:func:`stream_recording`); True. Elsewhere (a script, the documentation build): nothing, False. In a
    notebook without the viewer package: a one-line note on stderr naming the package to install, False.
    """
    if not in_notebook():
        return False
    import rerun as rr
    try:
        from rerun.notebook import Viewer
        rec = rr.RecordingStream("kite_exudyn", recording_id=str(uuid.uuid4()))
        viewer = Viewer(width=width, height=height, recording=rec)
    except ImportError as exc:               # rerun raises its own ImportError subclass without rerun-notebook
        print(f"recording: the notebook viewer needs rerun-sdk's notebook extra (pip install 'rerun-sdk[notebook]'): "
              f"{exc}", file=sys.stderr)
        return False
    viewer.display()
    stream_recording(path, rec)
    return True
