"""Rerun recordings of runs: simulation (3-D scene + channels), planner iterations, validation.

Entry points: :class:`SimRecorder` (``sim_time`` timeline), :class:`PlannerRecorder`
(``iteration`` timeline), :class:`ValidationRecorder`; :func:`sim_blueprint`.

One recording per run, ``<run_dir>/recording.rrd``, from a per-run ``rr.RecordingStream``
(``recording_id`` = run id, never the global stream) with the wall-clock timeline switched off,
so the same inputs give recordings that ``rerun rrd compare`` finds equal (the files are not
byte-identical: rerun stamps every chunk and row with a time-based id). rerun is imported
lazily, inside the recorders, never at module import. Every recorder takes ``enabled=False``
(``--no-rerun``) and then writes nothing and never imports rerun.

Logging is buffered: :meth:`SimRecorder.add_samples` only appends arrays; :meth:`SimRecorder.flush`
sends the buffer with ``send_columns`` (one call per entity, never one per step) and flushes the
file sink, so a run interrupted after a flush keeps a readable recording (``RrdReader`` streams
it; ``rerun rrd verify`` wants the footer that :meth:`close` writes — ``rerun rrd optimize``
repairs a cut file). Call ``close()`` on every exit path; it is idempotent.

Entity paths of a simulation (``/world`` is F_a, z up, metres):

- ``/world/axes``, ``/world/winch`` (static); ``/world/fuselage`` Transform3D per sample (translation =
  fuselage centre, ``mat3x3`` = C_af body->ground, row-major), with static ``/world/fuselage/hull``
  (cylinder along body x) and ``/world/fuselage/stabilisers/<name>`` (body-frame polylines)
- ``/world/wing/right``, ``/world/wing/left`` Mesh3D (triangles static; vertices per sample, global,
  ``undeformed + exaggeration * (deformed - undeformed)``)
- ``/world/load_points`` Points3D, ``/world/aero/lift``, ``/world/aero/drag`` Arrows3D (``force_scale_m_per_N``),
  ``/world/wind`` Arrows3D at the kite (``wind_scale_s``), ``/world/tether`` LineStrips3D winch->kite,
  ``/world/trail/<k>`` the kite path, one strip per flush, logged at the flush's last time
- time series ``/kite/<name>``, ``/wind/<name>``, ``/tether/<name>``, ``/power/<name>``,
  ``/aero/<point>/<name>`` (see :func:`kite_exudyn.channels.entity_path`), series named with units
- ``/meta/exaggeration``, ``/meta/run`` (static text)
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping

import numpy as np

from .channels import CHANNELS, LOAD_POINTS, entity_path, series_name

__all__ = ["SimRecorder", "PlannerRecorder", "ValidationRecorder", "sim_blueprint", "node_power_W", "RECORDING_NAME",
           "APPLICATION_ID"]

APPLICATION_ID = "kite_exudyn"
RECORDING_NAME = "recording.rrd"

_SCENE_KEYS = ("fuselage_position", "C_af", "wing_vertices", "load_points", "lift_N", "drag_N",
               "wind_at_kite_m_s", "tether_end")


def _open_stream(path: Path, run_id: str, blueprint):
    """A per-run file-backed stream without the wall-clock timeline."""
    import rerun as rr
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=str(run_id), send_properties=False)
    rec.set_log_time_enabled(False)
    path.parent.mkdir(parents=True, exist_ok=True)
    rec.save(str(path), default_blueprint=blueprint)
    return rec


class _Recorder:
    """Common life cycle: lazy stream, idempotent close that is safe after errors."""

    def __init__(self, run_dir: str | Path, run_id: str, enabled: bool = True):
        self.run_dir = Path(run_dir)
        self.run_id = str(run_id)
        self.enabled = bool(enabled)
        self.path = self.run_dir / RECORDING_NAME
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
            self._rec = _open_stream(self.path, self.run_id, self._blueprint())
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


def _time_column(t_s: np.ndarray):
    import rerun as rr
    return rr.TimeColumn("sim_time", duration=np.asarray(t_s, dtype=np.float64))


def _scalar_columns(rec, path: str, t_s: np.ndarray, values: np.ndarray) -> None:
    import rerun as rr
    rec.send_columns(path, indexes=[_time_column(t_s)],
                     columns=rr.Scalars.columns(scalars=np.asarray(values, dtype=np.float64)))


def _scene_signature(s: dict) -> tuple:
    return (tuple(sorted(k for k in s if k != "time_s")), tuple(sorted(s.get("wing_vertices", {}))))


def _list_fsl(values: np.ndarray, width: int, per_row: int, rows: int):
    """list<fixed_size_list<float32, width>> with ``per_row`` items in each of ``rows`` rows."""
    import pyarrow as pa
    inner = pa.FixedSizeListArray.from_arrays(
        pa.array(np.ascontiguousarray(values, dtype=np.float32).reshape(-1)),
        type=pa.list_(pa.field("item", pa.float32(), nullable=False), width))
    offsets = pa.array(np.arange(rows + 1, dtype=np.int32) * per_row)
    return pa.ListArray.from_arrays(offsets, inner)


def _list_strips(points: np.ndarray, per_strip: int, rows: int):
    """list<LineStrip3D> with one strip of ``per_strip`` points per row."""
    import pyarrow as pa
    fsl_t = pa.list_(pa.field("item", pa.float32(), nullable=False), 3)
    pts = pa.FixedSizeListArray.from_arrays(pa.array(np.ascontiguousarray(points, dtype=np.float32).reshape(-1)),
                                            type=fsl_t)
    strip_t = pa.list_(pa.field("item", fsl_t, nullable=False))
    strips = pa.ListArray.from_arrays(pa.array(np.arange(rows + 1, dtype=np.int32) * per_strip), pts, type=strip_t)
    return pa.ListArray.from_arrays(pa.array(np.arange(rows + 1, dtype=np.int32)), strips)


class _Columns:
    """One Arrow record batch of many entities' component columns on ``sim_time``, sent in one call.

    This is rerun's dataframe ingestion (``rr.send_record_batch``; one chunk per entity), about 4x
    cheaper per flush than one ``send_columns`` call per entity and free of the per-element Python
    conversions of ``Transform3D.columns(mat3x3=...)`` and ``LineStrips3D.columns``.
    """

    def __init__(self, t_s: np.ndarray):
        import pyarrow as pa
        self.t_s = np.asarray(t_s, dtype=np.float64)
        self.rows = int(self.t_s.shape[0])
        ns = np.round(np.asarray(t_s, dtype=np.float64) * 1e9).astype(np.int64)
        self.fields = [pa.field("sim_time", pa.duration("ns"),
                                metadata={"rerun:kind": "index", "rerun:index_name": "sim_time"})]
        self.arrays = [pa.array(ns, type=pa.duration("ns"))]

    def add(self, entity: str, archetype: str, field: str, component_type: str, array) -> None:
        import pyarrow as pa
        component = f"{archetype}:{field}"
        self.fields.append(pa.field(f"{entity}:{component}", array.type, metadata={
            "rerun:kind": "data", "rerun:entity_path": entity, "rerun:archetype": f"rerun.archetypes.{archetype}",
            "rerun:component": component, "rerun:component_type": f"rerun.components.{component_type}"}))
        self.arrays.append(array)

    def scalars(self, entity: str, values: np.ndarray) -> None:
        import pyarrow as pa
        offsets = pa.array(np.arange(self.rows + 1, dtype=np.int32))
        self.add(entity, "Scalars", "scalars", "Scalar",
                 pa.ListArray.from_arrays(offsets, pa.array(np.asarray(values, dtype=np.float64))))

    def vec3(self, entity, archetype, field, component_type, values, per_row: int) -> None:
        self.add(entity, archetype, field, component_type, _list_fsl(values, 3, per_row, self.rows))

    def send(self, rec) -> None:
        import pyarrow as pa
        import rerun as rr
        if len(self.arrays) > 1:
            rr.send_record_batch(pa.RecordBatch.from_arrays(self.arrays, schema=pa.schema(self.fields)),
                                 recording=rec)


def sim_blueprint():
    """The default layout: 3-D scene and kite close-up beside the time-series views."""
    import rerun.blueprint as rrb
    ts = rrb.TimeSeriesView
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial3DView(name="scene", origin="/world"),
                rrb.Spatial3DView(name="kite close-up", origin="/world/fuselage",
                                  contents=["/world/**", "- /world/trail/**", "- /world/tether"]),
            ),
            rrb.Vertical(
                ts(name="position", origin="/kite", contents=["/kite/r_x_m", "/kite/r_y_m", "/kite/r_z_m"]),
                ts(name="Euler angles", origin="/kite",
                   contents=["/kite/roll_rad", "/kite/pitch_rad", "/kite/yaw_rad", "/kite/pitch_desired_rad"]),
                ts(name="wingtip deflection", origin="/kite",
                   contents=["/kite/wingtip_deflection_m", "/kite/left_wingtip_deflection_m"]),
                ts(name="angle of attack", origin="/aero"),
            ),
            rrb.Vertical(
                ts(name="tension", origin="/tether", contents=["/tether/tension_N", "/tether/winch_force_N"]),
                ts(name="reel-out speed", origin="/tether", contents=["/tether/reel_out_speed_m_s"]),
                ts(name="power", origin="/power",
                   contents=["/power/p_net_W", "/power/p_tether_W", "/power/p_attitude_W"]),
                ts(name="wind", origin="/wind"),
            ),
            column_shares=[2, 1, 1],
        ),
        rrb.TimePanel(state="collapsed"),
        collapse_panels=False,
    )


class SimRecorder(_Recorder):
    """Recording of one simulation run on the ``sim_time`` timeline (see the module docstring).

    ``SimRecorder(run_dir, run_id, *, wing_triangles={"right": (T,3) int, "left": ...},
    exaggeration=1.0, enabled=True, force_scale_m_per_N=0.05, wind_scale_s=0.5)``;
    then :meth:`log_static` once, :meth:`add_samples` per batch, :meth:`flush` now and then
    (e.g. every ~2 simulated seconds), :meth:`close` on every exit path.
    """

    def __init__(self, run_dir: str | Path, run_id: str, *, wing_triangles: Mapping[str, np.ndarray],
                 exaggeration: float = 1.0, enabled: bool = True, force_scale_m_per_N: float = 0.05,
                 wind_scale_s: float = 0.5):
        super().__init__(run_dir, run_id, enabled)
        self.wing_triangles = {k: np.asarray(v, dtype=np.uint32).reshape(-1, 3)
                               for k, v in dict(wing_triangles).items()}
        self.exaggeration = float(exaggeration)
        self.force_scale = float(force_scale_m_per_N)
        self.wind_scale = float(wind_scale_s)
        self._chan_buf: dict[str, list[np.ndarray]] = {}
        self._scene_buf: list[dict] = []
        self._styled: set[str] = set()
        self._trail_last: np.ndarray | None = None
        self._trail_count = 0
        self.samples = 0       # samples sent
        self._pending = 0      # samples buffered

    def _blueprint(self):
        return sim_blueprint()

    # -- static --------------------------------------------------------------------------------
    def log_static(self, winch_position=(0.0, 0.0, 0.0), fuselage_length_m: float = 4.0,
                   fuselage_radius_m: float = 0.25,
                   stabiliser_outlines: Mapping[str, np.ndarray] | None = None,
                   load_point_names=LOAD_POINTS) -> None:
        """Ground axes, winch, fuselage hull and stabilisers (body frame), wing triangles, metadata."""
        rec = self.rec
        if rec is None:
            return
        import rerun as rr
        rec.log("/world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        rec.log("/world/axes", rr.Arrows3D(origins=np.zeros((3, 3)), vectors=np.eye(3) * 20.0,
                                           colors=[[230, 60, 60], [60, 200, 60], [60, 90, 230]],
                                           labels=["a1", "a2", "a3"]), static=True)
        rec.log("/world/winch", rr.Boxes3D(centers=[winch_position], half_sizes=[[2.0, 2.0, 1.0]],
                                           colors=[[120, 120, 120]], labels=["winch"]), static=True)
        rec.log("/world/fuselage/hull", rr.Cylinders3D(
            lengths=[fuselage_length_m], radii=[fuselage_radius_m], centers=[[0.0, 0.0, 0.0]],
            rotation_axis_angles=[rr.RotationAxisAngle(axis=[0, 1, 0], degrees=90.0)],
            colors=[[200, 200, 210]]), static=True)
        rec.log("/world/fuselage/axes", rr.TransformAxes3D(axis_length=1.0), static=True)
        for name, outline in (stabiliser_outlines or {}).items():
            rec.log(f"/world/fuselage/stabilisers/{name}",
                    rr.LineStrips3D(strips=[np.asarray(outline, dtype=np.float64)], colors=[[240, 160, 40]]),
                    static=True)
        colours = {"right": [70, 130, 220], "left": [220, 90, 90]}
        for side, tri in self.wing_triangles.items():
            rec.log(f"/world/wing/{side}", rr.Mesh3D.from_fields(
                triangle_indices=tri, albedo_factor=colours.get(side, [150, 150, 150])), static=True)
        rec.log("/world/load_points", rr.Points3D.from_fields(labels=list(load_point_names),
                                                                radii=0.08, colors=[255, 220, 0]), static=True)
        rec.log("/world/aero/lift", rr.Arrows3D.from_fields(colors=[40, 180, 80]), static=True)
        rec.log("/world/aero/drag", rr.Arrows3D.from_fields(colors=[200, 60, 60]), static=True)
        rec.log("/world/wind", rr.Arrows3D.from_fields(colors=[90, 170, 250], labels=["wind"]), static=True)
        rec.log("/world/tether", rr.LineStrips3D.from_fields(colors=[60, 60, 60], radii=0.03), static=True)
        rec.log("/meta/exaggeration", rr.TextDocument(
            f"wing deflection exaggeration in the 3-D view: {self.exaggeration:g}x\n"
            f"force arrows: {self.force_scale:g} m per N; wind arrow: {self.wind_scale:g} m per m/s"),
            static=True)
        rec.log("/meta/run", rr.TextDocument(f"run {self.run_id}"), static=True)

    # -- samples -------------------------------------------------------------------------------
    def add_samples(self, channels: Mapping[str, np.ndarray], scene: Mapping | None = None) -> None:
        """Buffer k samples: ``channels`` {name: (k,)} with ``time_s``; ``scene`` as in the module doc.

        Unregistered channel names raise ValueError. Nothing is sent until :meth:`flush`.
        """
        if not self.enabled or self._closed:
            return
        if "time_s" not in channels:
            raise ValueError("add_samples: channels need 'time_s'")
        unknown = [n for n in channels if n not in CHANNELS]
        if unknown:
            raise ValueError(f"unregistered channel(s) {', '.join(map(repr, unknown))}")
        t = np.asarray(channels["time_s"], dtype=np.float64).reshape(-1)
        k = t.shape[0]
        for name, values in channels.items():
            v = np.asarray(values, dtype=np.float64).reshape(-1)
            if v.shape[0] != k:
                raise ValueError(f"add_samples: channel {name!r} has {v.shape[0]} samples, time_s {k}")
            self._chan_buf.setdefault(name, []).append(v)
        if scene:
            s = {key: scene[key] for key in _SCENE_KEYS if key in scene}
            if "wing_vertices_undeformed" in scene:
                s["wing_vertices_undeformed"] = scene["wing_vertices_undeformed"]
            s["time_s"] = t
            self._scene_buf.append(s)
        self._pending += k

    def flush(self) -> None:
        """Send everything buffered by columns, then flush the file sink."""
        if not self.enabled or self._closed or self._pending == 0:
            if self.enabled and not self._closed:
                self._flush_stream()
            return
        rec = self.rec
        chan = {n: np.concatenate(parts) for n, parts in self._chan_buf.items()}
        scenes, self._scene_buf, self._chan_buf = self._scene_buf, [], {}
        self._pending = 0
        t = chan["time_s"]
        cols = self._send_channels(rec, t, chan)
        if scenes:
            self._send_scene(rec, scenes, cols)
        else:
            cols.send(rec)
        self.samples += t.shape[0]
        rec.flush()

    def _send_channels(self, rec, t: np.ndarray, chan: dict[str, np.ndarray]) -> None:
        import rerun as rr
        cols = _Columns(t)
        for name, values in chan.items():
            if name == "time_s":
                continue
            path = entity_path(name)
            if path not in self._styled:
                rec.log(path, rr.SeriesLines(names=[series_name(name)]), static=True)
                self._styled.add(path)
            cols.scalars(path, values)
        return cols

    def _send_scene(self, rec, scenes: list[dict], channel_cols: "_Columns") -> None:
        """Send the scene; ``channel_cols`` goes along in the same record batch when the samples align."""
        # consecutive batches with the same scene keys go together (normally: all of them)
        groups: list[list[dict]] = []
        for s in scenes:
            sig = _scene_signature(s)
            if groups and _scene_signature(groups[-1][0]) == sig:
                groups[-1].append(s)
            else:
                groups.append([s])
        t_scene = np.concatenate([s["time_s"] for s in scenes])
        aligned = len(groups) == 1 and np.array_equal(t_scene, channel_cols.t_s)
        if not aligned:
            channel_cols.send(rec)
        for group in groups:
            self._send_scene_group(rec, group, channel_cols if aligned else None)

    def _send_scene_group(self, rec, scenes: list[dict], cols: "_Columns | None" = None) -> None:
        import rerun as rr

        def cat(key):
            if key not in scenes[0]:
                return None
            return np.concatenate([np.asarray(s[key], dtype=np.float64) for s in scenes])

        t_all = np.concatenate([s["time_s"] for s in scenes])
        k = t_all.shape[0]
        cols = cols if cols is not None else _Columns(t_all)
        pos = cat("fuselage_position")
        if pos is not None:
            pos = pos.reshape(k, 3)
            cols.vec3("/world/fuselage", "Transform3D", "translation", "Translation3D", pos, 1)
            C = cat("C_af")
            if C is not None:  # rerun stores Mat3x3 column-major; C_af is given row-major
                cols.add("/world/fuselage", "Transform3D", "mat3x3", "TransformMat3x3",
                         _list_fsl(C.reshape(k, 3, 3).transpose(0, 2, 1).reshape(-1, 9), 9, 1, k))
        for side in self.wing_triangles:
            if side not in scenes[0].get("wing_vertices", {}):
                continue
            verts = []
            for s in scenes:
                v = np.asarray(s["wing_vertices"][side], dtype=np.float64)
                und = s.get("wing_vertices_undeformed")
                if und is not None and side in und and self.exaggeration != 1.0:
                    u = np.asarray(und[side], dtype=np.float64)
                    v = u + self.exaggeration * (v - u)
                verts.append(v)
            v = np.concatenate(verts)
            cols.vec3(f"/world/wing/{side}", "Mesh3D", "vertex_positions", "Position3D",
                      v.reshape(-1, 3), v.shape[1])
        lp = cat("load_points")
        if lp is not None:
            lp = lp.reshape(k, -1, 3)
            npts = lp.shape[1]
            flat = lp.reshape(-1, 3)
            cols.vec3("/world/load_points", "Points3D", "positions", "Position3D", flat, npts)
            for key, path in (("lift_N", "/world/aero/lift"), ("drag_N", "/world/aero/drag")):
                f = cat(key)
                if f is not None:
                    cols.vec3(path, "Arrows3D", "origins", "Position3D", flat, npts)
                    cols.vec3(path, "Arrows3D", "vectors", "Vector3D", f.reshape(-1, 3) * self.force_scale, npts)
        wind = cat("wind_at_kite_m_s")
        if wind is not None and pos is not None:
            cols.vec3("/world/wind", "Arrows3D", "origins", "Position3D", pos, 1)
            cols.vec3("/world/wind", "Arrows3D", "vectors", "Vector3D", wind.reshape(k, 3) * self.wind_scale, 1)
        tend = cat("tether_end")
        if tend is not None:
            tend = tend.reshape(k, 3)
            pts = np.stack([np.zeros_like(tend), tend], axis=1).reshape(-1, 3)  # winch at the origin
            cols.add("/world/tether", "LineStrips3D", "strips", "LineStrip3D", _list_strips(pts, 2, k))
        cols.send(rec)
        if pos is not None:
            path = pos if self._trail_last is None else np.vstack([self._trail_last[None], pos])
            rec.set_time("sim_time", duration=float(t_all[-1]))
            rec.log(f"/world/trail/{self._trail_count:05d}",
                    rr.LineStrips3D(strips=[path], colors=[[160, 80, 200]], radii=0.15))
            rec.reset_time()
            self._trail_last = pos[-1].copy()
            self._trail_count += 1

    def _before_close(self) -> None:
        if self._pending:
            self.flush()


class PlannerRecorder(_Recorder):
    """Recording of a planner run on the ``iteration`` timeline.

    Entities: ``/planner/path`` (y-z path as a strip in the x = 0 plane, F_a), ``/planner/profiles/theta_deg``
    and ``/planner/profiles/tension_N`` (strips in their own 3-D spaces: x = t [s], z = value),
    scalars ``/planner/energy/energy_J`` (with ``/planner/energy/paper_J``), ``/planner/violation``,
    ``/planner/trust_radius``, ``/planner/subproblem_s``; :meth:`log_final` adds ``/planner/final/*``
    (path and series on a ``trajectory_time`` timeline) and a summary text.
    """

    def __init__(self, run_dir: str | Path, run_id: str, enabled: bool = True):
        super().__init__(run_dir, run_id, enabled)
        self._styled = False
        self._seq = -1
        self.paper_energy_J = 19600.0

    def _blueprint(self):
        import rerun.blueprint as rrb
        return rrb.Blueprint(rrb.Horizontal(
            rrb.Vertical(rrb.Spatial3DView(name="y-z path", origin="/planner",
                                           contents=["/planner/path", "/planner/final/path"]),
                         rrb.Spatial3DView(name="pitch θ [deg] vs t [s]", origin="/planner/profiles/theta_deg"),
                         rrb.Spatial3DView(name="tension T [N] vs t [s]", origin="/planner/profiles/tension_N")),
            rrb.Vertical(rrb.TimeSeriesView(name="energy", origin="/planner/energy"),
                         rrb.TimeSeriesView(name="violation", contents=["/planner/violation"]),
                         rrb.TimeSeriesView(name="trust radius", contents=["/planner/trust_radius"]),
                         rrb.TimeSeriesView(name="subproblem time", contents=["/planner/subproblem_s"]),
                         rrb.TextDocumentView(name="summary", origin="/planner/final/summary")),
        ), collapse_panels=False)

    def _style(self, rec) -> None:
        import rerun as rr
        rec.log("/planner", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        for path, name in (("/planner/energy/energy_J", "net energy [J]"),
                           ("/planner/energy/paper_J", "paper, 19.6 kJ [J]"),
                           ("/planner/violation", "constraint violation"),
                           ("/planner/trust_radius", "trust radius"),
                           ("/planner/subproblem_s", "subproblem time [s]")):
            rec.log(path, rr.SeriesLines(names=[name]), static=True)
        self._styled = True

    def log_iteration(self, info: Mapping) -> None:
        """One iteration: keys iteration, t_s, y_m, z_m, theta_rad, tension_N (arrays), energy_J,
        violation, trust_radius, subproblem_s (missing scalars are skipped; extra keys are ignored).

        The ``iteration`` timeline is the planner's iteration number while it increases, else the
        next integer (continuation stages that restart their count stay in order)."""
        rec = self.rec
        if rec is None:
            return
        import rerun as rr
        if not self._styled:
            self._style(rec)
        # the planner may restart its count per continuation stage: keep the timeline increasing
        it = int(info.get("iteration", self._seq + 1))
        self._seq = it if it > self._seq else self._seq + 1
        rec.set_time("iteration", sequence=self._seq)
        y, z = np.asarray(info["y_m"], float), np.asarray(info["z_m"], float)
        rec.log("/planner/path", rr.LineStrips3D(strips=[np.column_stack([np.zeros_like(y), y, z])],
                                                 colors=[[120, 120, 220]], radii=0.5))
        t = np.asarray(info["t_s"], float)
        if "theta_rad" in info:
            th = np.degrees(np.asarray(info["theta_rad"], float))
            tt = t if th.shape == t.shape else np.linspace(t[0], t[-1], th.shape[0])
            rec.log("/planner/profiles/theta_deg", rr.LineStrips3D(
                strips=[np.column_stack([tt, np.zeros_like(th), th])], colors=[[220, 120, 40]], radii=0.1))
        if "tension_N" in info:
            T = np.asarray(info["tension_N"], float)
            tt = t if T.shape == t.shape else np.linspace(t[0], t[-1], T.shape[0])
            rec.log("/planner/profiles/tension_N", rr.LineStrips3D(
                strips=[np.column_stack([tt, np.zeros_like(T), T / 10.0])], colors=[[40, 160, 200]], radii=0.1))
        for key, path in (("energy_J", "/planner/energy/energy_J"), ("violation", "/planner/violation"),
                          ("trust_radius", "/planner/trust_radius"), ("subproblem_s", "/planner/subproblem_s")):
            if info.get(key) is not None:
                rec.log(path, rr.Scalars(float(info[key])))
        rec.log("/planner/energy/paper_J", rr.Scalars(self.paper_energy_J))
        rec.reset_time()
        rec.flush()

    def log_final(self, trajectory: Mapping, paper_energy_J: float = 19600.0) -> None:
        """The final trajectory: path, series of θ, T, y, z, power on ``trajectory_time``, summary text."""
        rec = self.rec
        if rec is None:
            return
        import rerun as rr
        self.paper_energy_J = float(paper_energy_J)
        t = np.asarray(trajectory["t_s"], float)
        y, z = np.asarray(trajectory["y_m"], float), np.asarray(trajectory["z_m"], float)
        rec.log("/planner/final/path", rr.LineStrips3D(strips=[np.column_stack([np.zeros_like(y), y, z])],
                                                       colors=[[30, 180, 60]], radii=1.0), static=True)
        idx = [rr.TimeColumn("trajectory_time", duration=t)]
        series = {"y_m": ("y [m]", y), "z_m": ("z [m]", z)}
        if "theta_rad" in trajectory:
            series["theta_rad"] = ("θ [rad]", np.asarray(trajectory["theta_rad"], float))
        if "tension_N" in trajectory:
            series["tension_N"] = ("T [N]", np.asarray(trajectory["tension_N"], float))
        if all(k in trajectory for k in ("ydot_m_s", "zdot_m_s", "tension_N")):
            series["power_W"] = ("P [W]", node_power_W(trajectory))
        for key, (label, vals) in series.items():
            if vals.shape != t.shape:
                continue
            rec.log(f"/planner/final/{key}", rr.SeriesLines(names=[label]), static=True)
            rec.send_columns(f"/planner/final/{key}", indexes=idx, columns=rr.Scalars.columns(scalars=vals))
        e = trajectory.get("energy_J")
        lines = [f"# planner run {self.run_id}", ""]
        if e is not None:
            lines.append(f"net energy {float(e):.1f} J vs paper {self.paper_energy_J:.0f} J "
                         f"({100.0 * float(e) / self.paper_energy_J:.1f} %)")
        if trajectory.get("average_power_W") is not None:
            lines.append(f"average power {float(trajectory['average_power_W']):.1f} W (paper 490 W)")
        rec.log("/planner/final/summary", rr.TextDocument("\n\n".join(lines), media_type="text/markdown"),
                static=True)
        rec.flush()


def node_power_W(traj: Mapping) -> np.ndarray:
    """P = T (y ẏ + z ż) / |r| at the trajectory nodes [W] (SPEC §7)."""
    y, z = np.asarray(traj["y_m"], float), np.asarray(traj["z_m"], float)
    yd, zd = np.asarray(traj["ydot_m_s"], float), np.asarray(traj["zdot_m_s"], float)
    T = np.asarray(traj["tension_N"], float)
    return T * (y * yd + z * zd) / np.hypot(y, z)


class ValidationRecorder(_Recorder):
    """Recording of a validation run: ``/validation/checks`` (text) and ``/validation/energy/<name>``
    scalars on ``sim_time``."""

    def _blueprint(self):
        import rerun.blueprint as rrb
        return rrb.Blueprint(rrb.Horizontal(
            rrb.TextDocumentView(name="checks", origin="/validation/checks"),
            rrb.TimeSeriesView(name="energies", origin="/validation/energy")), collapse_panels=False)

    def log_checks(self, table_text: str) -> None:
        """The checks table (markdown or plain text)."""
        rec = self.rec
        if rec is None:
            return
        import rerun as rr
        rec.log("/validation/checks", rr.TextDocument(table_text, media_type="text/markdown"), static=True)
        rec.flush()

    def log_energy_series(self, time_s: np.ndarray, components: Mapping[str, np.ndarray]) -> None:
        """Energy components {name: (n,)} against ``time_s`` (n,), by columns."""
        rec = self.rec
        if rec is None:
            return
        import rerun as rr
        t = np.asarray(time_s, float).reshape(-1)
        for name, vals in components.items():
            vals = np.asarray(vals, float).reshape(-1)
            if vals.shape != t.shape:
                raise ValueError(f"log_energy_series: {name!r} has {vals.shape[0]} values, time_s {t.shape[0]}")
            path = f"/validation/energy/{name}"
            rec.log(path, rr.SeriesLines(names=[name]), static=True)
            _scalar_columns(rec, path, t, vals)
        rec.flush()
