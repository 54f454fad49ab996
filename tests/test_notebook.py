"""The notebook viewer (kite_exudyn.output.notebook): a recording streamed unchanged into a rerun stream, embedded only
where a notebook runs the code."""

import sys
import types
import uuid

import numpy as np
import pytest


def _small_recording(path):
    """A recording with a blueprint and one scalar series, written by rerun itself."""
    import rerun as rr
    import rerun.blueprint as rrb
    rec = rr.RecordingStream("kite_exudyn", recording_id="source-" + uuid.uuid4().hex)
    rec.save(str(path), default_blueprint=rrb.Blueprint(rrb.TimeSeriesView(origin="/kite")))
    for k in range(50):
        rec.set_time("sim_time", duration=0.02 * k)
        rec.log("/kite/r_x_m", rr.Scalars(np.sin(0.1 * k)))
    rec.flush()
    return [np.sin(0.1 * k) for k in range(50)]


def test_a_recording_streams_through_a_rerun_stream_unchanged(tmp_path):
    import rerun as rr

    from kite_exudyn.output.notebook import stream_recording
    src = tmp_path / "recording.rrd"
    values = _small_recording(src)
    rec = rr.RecordingStream("kite_exudyn", recording_id=str(uuid.uuid4()))
    mem = rec.memory_recording()                    # the sink a notebook viewer's callback would be
    stream_recording(src, rec)
    out = tmp_path / "streamed.rrd"
    out.write_bytes(mem.drain_as_bytes())
    reader = rr.chunk.RrdReader(str(out))
    # the file's recording keeps its own id (the stream's own store holds nothing but its start)
    store = next(e for e in reader.recordings() if e.recording_id.startswith("source-"))
    got = []
    for chunk in reader.stream(store=store).filter(content="/kite/r_x_m", components="Scalars:scalars"):
        b = chunk.to_record_batch()
        got += [x[0] for x in b.column(b.schema.get_field_index("Scalars:scalars")).to_pylist()]
    assert got == values                              # float64 scalars, bit for bit
    assert len(reader.blueprints()) >= 1              # the stored layout goes along
    with pytest.raises(FileNotFoundError, match="does not exist"):
        stream_recording(tmp_path / "none.rrd", rec)


def test_show_recording_embeds_only_in_a_notebook(tmp_path, monkeypatch, capsys):
    from kite_exudyn.output import notebook
    src = tmp_path / "recording.rrd"
    _small_recording(src)
    monkeypatch.delitem(sys.modules, "IPython", raising=False)
    assert notebook.in_notebook() is False and notebook.show_recording(src) is False      # a script, the site build
    # a Jupyter kernel (IPython's IPKernelApp in the shell's config) without the viewer package: a note, no widget
    shell = types.SimpleNamespace(config={"IPKernelApp": {}})
    monkeypatch.setitem(sys.modules, "IPython", types.SimpleNamespace(get_ipython=lambda: shell))
    assert notebook.in_notebook() is True
    try:
        import rerun_notebook  # noqa: F401
        pytest.fail("rerun-notebook is installed here: this check is of the environment without it")
    except ImportError:
        pass
    assert notebook.show_recording(src) is False
    assert "pip install 'rerun-sdk[notebook]'" in capsys.readouterr().err
