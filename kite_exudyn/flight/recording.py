"""The rerun recording of a flight: the 3-D scene and the channels on the ``sim_time`` timeline.

Entry point: :class:`SimRecorder` (``add_samples`` buffers, ``flush`` sends columns, ``close`` writes the footer);
its layout, colours and drawn geometry are in :mod:`kite_exudyn.flight.blueprint`.

Logging is buffered: :meth:`SimRecorder.add_samples` only appends arrays; :meth:`SimRecorder.flush`
sends the buffer with ``send_columns`` (one call per entity, never one per step) and flushes the
file sink, so a run interrupted after a flush keeps a readable recording (``RrdReader`` streams
it; ``rerun rrd verify`` wants the footer that :meth:`close` writes — ``rerun rrd optimize``
repairs a cut file). Call ``close()`` on every exit path; it is idempotent.

Entity paths of a simulation (``/world`` is F_a, z up, metres; SPEC §2):

- ``/world/axes`` (a1, a2, a3, 100 m), ``/world/winch`` (static, ground)
- ``/world/fuselage``: Transform3D per sample (translation = fuselage centre, ``mat3x3`` = C_af
  body->ground, row-major), i.e. the fuselage frame F_f (f1 right-wing span, f2 nose, f3 up). Static
  children in F_f: ``hull`` (cylinder along f2) and ``nose``, ``stabilisers/<htail_r|htail_l|fin>``
  (surfaces at the model's quarter-chord station), ``axes`` (f1, f2, f3, 1 m), ``force_scale``
  (a 100 N arrow), ``marker`` (a screen-sized point for the overview)
- ``/world/wing/right``, ``/world/wing/left`` Mesh3D (triangles static; vertices per sample, global,
  ``undeformed + exaggeration * (deformed - undeformed)``, as the flight hands them over)
- ``/world/load_points`` Points3D, ``/world/aero/lift``, ``/world/aero/drag`` Arrows3D at the load
  points (``force_scale_m_per_N``), ``/world/wind`` Arrows3D ending 1.5 m above the kite
  (``wind_scale_s``), ``/world/tether`` LineStrips3D winch->kite, ``/world/trail/<k>`` the kite
  path, one strip per flush, logged at the flush's last time
- time series ``/kite/<name>``, ``/wind/<name>``, ``/tether/<name>``, ``/power/<name>``,
  ``/aero/<point>/<name>`` (see :func:`kite_exudyn.channels.entity_path`), series named with units
  (angles of attack by their load point) and coloured per plot (:data:`kite_exudyn.flight.blueprint.SIM_PLOTS`);
  display-only ``/kite/attitude_deg/<roll|pitch|yaw|pitch_desired>``, the Euler angles in degrees
  (:data:`kite_exudyn.flight.blueprint.DISPLAY_SERIES`)
- ``/meta/about`` (what the views show: scales, colours, frames), ``/meta/exaggeration``,
  ``/meta/run`` (static text)

Scales: force arrows ``force_scale_m_per_N`` (default 0.02 m/N: 1 m of arrow = 50 N; the largest
load-point forces of a pumping cycle, ~140 N at the wing roots at full tension, are ~3 m, about one
wing span, and the 9 N median drag is 0.2 m); wind ``wind_scale_s`` (default 0.2 s: 1 m = 5 m/s).
"""

from __future__ import annotations


import math
from pathlib import Path
from typing import Mapping

import numpy as np

from ..aero import LOAD_POINT_NAMES
from ..channels import CHANNELS, entity_path
from ..frames import winch_view
from .blueprint import DISPLAY_SERIES, DRAG_COLOUR, HULL_COLOUR, LEFT_WING_COLOUR, LIFT_COLOUR, LOAD_POINT_COLOUR, RIGHT_WING_COLOUR, RecordingPlan, SCALE_COLOUR, SURFACE_COLOUR, TAIL_COLOUR, TETHER_COLOUR, TRAIL_COLOUR, WIND_COLOUR, control_surface_vertices_m, power_range_W, series_colour, series_label, sim_blueprint, stabiliser_corners_m
from ..output.rerun import MARKER_COLOUR, Recorder

__all__ = ['SimRecorder']

_SCENE_KEYS = ("fuselage_position", "C_af", "wing_vertices", "load_points", "lift_N", "drag_N",
               "wind_at_kite_m_s", "tether_end", "surface_vertices")


def _quad_mesh(corners: np.ndarray):
    """Two triangles of a quadrilateral (corners in order)."""
    return np.asarray(corners, dtype=np.float64), np.array([[0, 1, 2], [0, 2, 3]], dtype=np.uint32)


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


# -- simulation ---------------------------------------------------------------------------------------

class SimRecorder(Recorder):
    """Recording of one simulation run on the ``sim_time`` timeline (see the module docstring).

    ``SimRecorder(run_dir, run_id, *, wing_triangles={"right": (T,3) int, "left": ...},
    exaggeration=1.0, enabled=True, force_scale_m_per_N=0.02, wind_scale_s=0.2)``;
    then :meth:`log_static` once (with ``model=`` for the fuselage, tail and camera geometry),
    :meth:`add_samples` per batch, :meth:`flush` now and then (e.g. every ~2 simulated seconds),
    :meth:`close` on every exit path.
    """

    #: the wind arrow ends this far above the fuselage centre [m] (clear of the fuselage and fin)
    WIND_ARROW_HEIGHT_M = 1.5
    #: the force-scale arrow in the close-up shows this force [N]
    SCALE_ARROW_N = 100.0

    def __init__(self, run_dir: str | Path, run_id: str, *, wing_triangles: Mapping[str, np.ndarray],
                 exaggeration: float = 1.0, enabled: bool = True, force_scale_m_per_N: float = 0.02,
                 wind_scale_s: float = 0.2, file_name: str | None = None, plan: "RecordingPlan | None" = None):
        super().__init__(run_dir, run_id, enabled, file_name)
        self.plan = plan
        self.wing_triangles = {k: np.asarray(v, dtype=np.uint32).reshape(-1, 3)
                               for k, v in dict(wing_triangles).items()}
        self.exaggeration = float(exaggeration)
        self.force_scale = float(force_scale_m_per_N)
        self.wind_scale = float(wind_scale_s)
        for name, v in (("force_scale_m_per_N", self.force_scale), ("wind_scale_s", self.wind_scale),
                        ("exaggeration", self.exaggeration)):
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"SimRecorder {name}: expected a finite value > 0, got {v!r}")
        self._view = {"kite_position_m": (0.0, -800.0, 400.0), "span_m": 6.5}
        self._chan_buf: dict[str, list[np.ndarray]] = {}
        self._scene_buf: list[dict] = []
        self._styled: set[str] = set()
        self._trail_last: np.ndarray | None = None
        self._trail_count = 0
        self.samples = 0       # samples sent
        self._pending = 0      # samples buffered

    def _blueprint(self):
        return sim_blueprint(**self._view)

    @property
    def pending(self) -> int:
        """Samples buffered, not yet sent (:meth:`flush` sends them)."""
        return self._pending

    # -- static --------------------------------------------------------------------------------
    def log_static(self, winch_position=(0.0, 0.0, 0.0), fuselage_length_m: float = 4.0,
                   fuselage_radius_m: float = 0.25,
                   stabiliser_outlines: Mapping[str, np.ndarray] | None = None,
                   load_point_names=LOAD_POINT_NAMES, *, model=None) -> None:
        """Ground axes, winch, the body-frame drawing of the kiteplane, wing triangles, /meta texts.

        With ``model`` (:class:`kite_exudyn.params.Model`) the fuselage, the stabiliser surfaces
        (:func:`stabiliser_corners_m`), the close-up camera distance (kiteplane span) and the overview
        aim (initial position) come from it; without, from the keyword arguments
        (``stabiliser_outlines``: {name: (k, 3) body-frame polyline}, drawn as lines).
        """
        wing_span = 3.0
        surfaces: dict[str, np.ndarray] = {}
        if model is not None:
            fuselage_length_m, fuselage_radius_m = model.fuselage.length_m, model.fuselage.radius_m
            surfaces = stabiliser_corners_m(model)
            wing_span = model.wing.span_m
            self._view = {"kite_position_m": tuple(float(v) for v in model.initial.position_m),
                          "span_m": float(model.kiteplane.span_m), "power_range_W": power_range_W(model)}
        rec = self.rec
        if rec is None:
            return
        import rerun as rr
        ui = rr.Radius.ui_points
        L, R = float(fuselage_length_m), float(fuselage_radius_m)
        rec.log("/world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        rec.log("/world/axes", rr.Arrows3D(origins=np.zeros((3, 3)), vectors=np.eye(3) * 100.0,
                                           colors=[[230, 60, 60], [60, 200, 60], [60, 90, 230]],
                                           radii=ui(1.5), labels=["a1", "a2", "a3"], show_labels=False),
                static=True)
        rec.log("/world/winch", rr.Boxes3D(centers=[winch_position], half_sizes=[[5.0, 5.0, 3.0]],
                                           colors=[[150, 150, 150]], labels=["winch"], show_labels=True),
                static=True)
        # F_f: f1 right-wing span, f2 nose, f3 up; rerun's cylinder axis is +z: -90 deg about f1 turns it to +f2
        rec.log("/world/fuselage/hull", rr.Cylinders3D(
            lengths=[L], radii=[R], centers=[[0.0, 0.0, 0.0]],
            rotation_axis_angles=[rr.RotationAxisAngle(axis=[1.0, 0.0, 0.0], degrees=-90.0)],
            colors=[HULL_COLOUR], fill_mode="solid"), static=True)
        rec.log("/world/fuselage/nose", rr.Ellipsoids3D(centers=[[0.0, 0.5 * L, 0.0]], half_sizes=[[R, 2 * R, R]],
                                                        colors=[HULL_COLOUR], fill_mode="solid"), static=True)
        rec.log("/world/fuselage/axes", rr.TransformAxes3D(axis_length=1.0), static=True)
        for name, corners in surfaces.items():
            verts, tri = _quad_mesh(corners)
            rec.log(f"/world/fuselage/stabilisers/{name}", rr.Mesh3D(
                vertex_positions=verts, triangle_indices=tri, albedo_factor=TAIL_COLOUR,
                face_rendering="DoubleSided"), static=True)
            rec.log(f"/world/fuselage/stabilisers/{name}",
                    rr.LineStrips3D(strips=[np.vstack([verts, verts[:1]])], colors=[[120, 70, 10]], radii=0.01),
                    static=True)
        if model is not None and model.control.actuation == "surfaces":
            for name, corners in control_surface_vertices_m(model, np.zeros((1, 5))).items():
                verts, tri = _quad_mesh(corners[0])
                rec.log(f"/world/fuselage/surfaces/{name}", rr.Mesh3D(
                    vertex_positions=verts, triangle_indices=tri, albedo_factor=SURFACE_COLOUR,
                    face_rendering="DoubleSided"), static=True)
        for name, outline in (stabiliser_outlines or {}).items():
            rec.log(f"/world/fuselage/stabilisers/{name}",
                    rr.LineStrips3D(strips=[np.asarray(outline, dtype=np.float64)], colors=[TAIL_COLOUR]),
                    static=True)
        rec.log("/world/fuselage/force_scale", rr.Arrows3D(
            origins=[[R + wing_span + 0.6, 0.0, 0.0]], vectors=[[0.0, 0.0, self.SCALE_ARROW_N * self.force_scale]],
            colors=[SCALE_COLOUR], radii=0.03, labels=[f"{self.SCALE_ARROW_N:g} N"], show_labels=True), static=True)
        rec.log("/world/fuselage/marker", rr.Points3D([[0.0, 0.0, 0.0]], radii=ui(7.0), colors=[MARKER_COLOUR],
                                                      labels=["kite"], show_labels=True), static=True)
        colours = {"right": RIGHT_WING_COLOUR, "left": LEFT_WING_COLOUR}
        for side, tri in self.wing_triangles.items():
            rec.log(f"/world/wing/{side}", rr.Mesh3D.from_fields(
                triangle_indices=tri, albedo_factor=colours.get(side, [150, 150, 150]),
                face_rendering="DoubleSided"), static=True)
        rec.log("/world/load_points", rr.Points3D.from_fields(labels=list(load_point_names), show_labels=False,
                                                                radii=0.06, colors=LOAD_POINT_COLOUR), static=True)
        rec.log("/world/aero/lift", rr.Arrows3D.from_fields(colors=LIFT_COLOUR, radii=0.03), static=True)
        rec.log("/world/aero/drag", rr.Arrows3D.from_fields(colors=DRAG_COLOUR, radii=0.03), static=True)
        rec.log("/world/wind", rr.Arrows3D.from_fields(colors=WIND_COLOUR, radii=0.05, labels=["wind"],
                                                       show_labels=False), static=True)
        rec.log("/world/tether", rr.LineStrips3D.from_fields(colors=TETHER_COLOUR, radii=ui(1.0)), static=True)
        rec.log("/meta/exaggeration", rr.TextDocument(
            f"wing deflection exaggeration in the 3-D view: {self.exaggeration:g}x\n"
            f"force arrows: {self.force_scale:g} m per N; wind arrow: {self.wind_scale:g} m per m/s"),
            static=True)
        rec.log("/meta/run", rr.TextDocument(f"run {self.run_id}"), static=True)
        self._log_winch_frame(rec)
        rec.log("/meta/about", rr.TextDocument(self.about_text(), media_type="text/markdown"), static=True)

    def log_planned_path(self, points_m) -> None:
        """The planned path (n, 3) in F_a (m) as a static dashed-grey line ``/world/planned_path``, beside the flown
        trail (one cycle of the plan: the flight repeats it)."""
        rec = self.rec
        if rec is None:
            return
        import rerun as rr
        rec.log("/world/planned_path", rr.LineStrips3D(strips=[np.asarray(points_m, dtype=np.float64)],
                                                       colors=[[90, 90, 90]], radii=rr.Radius.ui_points(1.0)),
                static=True)
        rec.log("/winch_view/planned_path", rr.LineStrips2D([self._winch(points_m)], colors=[[150, 150, 150]],
                                                            radii=rr.Radius.ui_points(1.0), draw_order=1.0),
                static=True)

    def _winch(self, points_m) -> np.ndarray:
        """Points (n, 3) in F_a -> the 2-D view from the winch ``/winch_view`` (:func:`kite_exudyn.frames.winch_view`
        toward the initial position; screen y down, so up is -v)."""
        uv = winch_view(np.asarray(points_m, dtype=np.float64), self._view["kite_position_m"])
        return np.column_stack([uv[:, 0], -uv[:, 1]])

    def _log_winch_frame(self, rec) -> None:
        """The view from the winch's fixed marks: a cross at the initial tether direction and a 100 m scale bar."""
        import rerun as rr
        rec.log("/winch_view/marks", rr.LineStrips2D([[[-20.0, 0.0], [20.0, 0.0]], [[0.0, -20.0], [0.0, 20.0]],
                                                      [[-150.0, 120.0], [-50.0, 120.0]]],
                                                     colors=[[200, 200, 200]], radii=rr.Radius.ui_points(1.0),
                                                     labels=["", "start direction", "100 m"], show_labels=True,
                                                     draw_order=0.5), static=True)
        rec.log("/winch_view/kite", rr.Points2D.from_fields(colors=[MARKER_COLOUR], radii=rr.Radius.ui_points(5.0),
                                                            draw_order=3.0), static=True)

    def about_text(self) -> str:
        """The ``/meta/about`` text: what the 3-D views draw, at which scale, in which colour."""
        n_per_m = 1.0 / self.force_scale
        ms_per_m = 1.0 / self.wind_scale
        return "\n".join([
            f"**run** {self.run_id}. **Close-up**: the camera rides with the fuselage frame "
            "(f1 right wing, f2 nose, f3 up); **overview**: the line from the +x side, grid 100 m.",
            f"**Force arrows** at the 10 load points: lift green, drag red, "
            f"**1 m = {n_per_m:.4g} N** ({self.force_scale:g} m/N); the white arrow beside the right "
            f"wingtip is {self.SCALE_ARROW_N:g} N. **Wind** (blue): 1 m = {ms_per_m:.4g} m/s "
            f"({self.wind_scale:g} m per m/s), ending {self.WIND_ARROW_HEIGHT_M:g} m above the kite.",
            f"Wings: right blue, left red, deflection drawn **x{self.exaggeration:g}**; tail orange; "
            "load points yellow; tether grey; trail purple; control surfaces (surfaces mode) cyan, at their "
            "true deflection.",
        ] + self._power_range_text() + ([self.plan.about()] if self.plan is not None else []))

    def _power_range_text(self) -> list[str]:
        r = self._view.get("power_range_W")
        if r is None:
            return []
        return [f"**Power** plot: {r[0] / 1e3:.2g} to {r[1] / 1e3:.2g} kW (T_max x wind at the start); "
                "double-click it for the one-step torque spikes."]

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
                rec.log(path, rr.SeriesLines(names=[series_label(name)], colors=[series_colour(path)],
                                             widths=[1.5]), static=True)
                self._styled.add(path)
            cols.scalars(path, values)
        for path, (name, factor, label) in DISPLAY_SERIES.items():
            if name not in chan:
                continue
            if path not in self._styled:
                rec.log(path, rr.SeriesLines(names=[label], colors=[series_colour(path)], widths=[1.5]),
                        static=True)
                self._styled.add(path)
            cols.scalars(path, factor * chan[name])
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
            cols.add("/winch_view/kite", "Points2D", "positions", "Position2D", _list_fsl(self._winch(pos), 2, 1, k))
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
        for name in scenes[0].get("surface_vertices", {}):       # surfaces mode: the deflected flaps (F_f)
            v = np.concatenate([np.asarray(s["surface_vertices"][name], dtype=np.float64) for s in scenes])
            cols.vec3(f"/world/fuselage/surfaces/{name}", "Mesh3D", "vertex_positions", "Position3D",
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
            vec = wind.reshape(k, 3) * self.wind_scale
            tip = pos + np.array([0.0, 0.0, self.WIND_ARROW_HEIGHT_M])
            cols.vec3("/world/wind", "Arrows3D", "origins", "Position3D", tip - vec, 1)
            cols.vec3("/world/wind", "Arrows3D", "vectors", "Vector3D", vec, 1)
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
                    rr.LineStrips3D(strips=[path], colors=[TRAIL_COLOUR], radii=rr.Radius.ui_points(1.5)))
            rec.log(f"/winch_view/trail/{self._trail_count:05d}",
                    rr.LineStrips2D([self._winch(path)], colors=[TRAIL_COLOUR], radii=rr.Radius.ui_points(1.5),
                                    draw_order=2.0))
            rec.reset_time()
            self._trail_last = pos[-1].copy()
            self._trail_count += 1

    def _before_close(self) -> None:
        if self._pending:
            self.flush()
