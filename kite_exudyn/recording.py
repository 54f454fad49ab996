"""Rerun recordings of runs: simulation (3-D scene + channels), planner iterations, validation.

Entry points: :class:`SimRecorder` (``sim_time`` timeline), :class:`PlannerRecorder`
(``iteration`` and ``plan_time`` timelines), :class:`ValidationRecorder`; the default layouts
:func:`sim_blueprint`, :func:`planner_blueprint`, :func:`validation_blueprint`; the drawing
geometry :func:`stabiliser_corners_m`; :data:`SIM_PLOTS` (which series goes in which plot).

One recording per run, ``<run_dir>/recording.rrd``, from a per-run ``rr.RecordingStream``
(``recording_id`` = run id, never the global stream) with the wall-clock timeline switched off,
so the same inputs give recordings that ``rerun rrd compare`` finds equal (the files are not
byte-identical: rerun stamps every chunk and row with a time-based id). rerun is imported
lazily, inside the recorders, never at module import. Every recorder takes ``enabled=False``
(``--no-rerun``) and then writes nothing and never imports rerun. The default blueprint is stored
in the file, so ``rerun recording.rrd`` opens on the layout described here.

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
  (angles of attack by their load point) and coloured per plot (:data:`SIM_PLOTS`); display-only
  ``/kite/attitude_deg/<roll|pitch|yaw|pitch_desired>``, the Euler angles in degrees
  (:data:`DISPLAY_SERIES`)
- ``/meta/about`` (what the views show: scales, colours, frames), ``/meta/exaggeration``,
  ``/meta/run`` (static text)

Scales: force arrows ``force_scale_m_per_N`` (default 0.02 m/N: 1 m of arrow = 50 N; the largest
load-point forces of a pumping cycle, ~140 N at the wing roots at full tension, are ~3 m, about one
wing span, and the 9 N median drag is 0.2 m); wind ``wind_scale_s`` (default 0.2 s: 1 m = 5 m/s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import numpy as np

from .aero import LOAD_POINT_NAMES
from .channels import CHANNELS, entity_path, series_name
from .params import SURFACE_NAMES
from .wind import Wind

__all__ = ["SimRecorder", "PlannerRecorder", "ValidationRecorder", "sim_blueprint", "planner_blueprint",
           "validation_blueprint", "stabiliser_corners_m", "node_power_W", "SIM_PLOTS",
           "DISPLAY_SERIES", "PALETTE", "CLOSE_UP_EYE_SPANS", "RECORDING_NAME", "APPLICATION_ID",
           "RecordingPlan"]

APPLICATION_ID = "kite_exudyn"
RECORDING_NAME = "recording.rrd"

_SCENE_KEYS = ("fuselage_position", "C_af", "wing_vertices", "load_points", "lift_N", "drag_N",
               "wind_at_kite_m_s", "tether_end", "surface_vertices")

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

_WING_POINTS = tuple(p for p in LOAD_POINT_NAMES if p.startswith("wing_"))
_BODY_POINTS = tuple(p for p in LOAD_POINT_NAMES if not p.startswith("wing_"))

#: Display-only series of the flight recording: entity -> (channel, factor, legend label). The Euler
#: angles are drawn in degrees: over a pumping cycle's +-0.6 rad the plot's 0.1 rad ticks are too
#: dense to be labelled at 1920x1080 (only "0" shows), its 10 deg ticks are not.
DISPLAY_SERIES: dict[str, tuple[str, float, str]] = {
    f"/kite/attitude_deg/{n[:-4]}": (n, 180.0 / math.pi, f"{n[:-4]} [deg]")
    for n in ("pitch_desired_rad", "pitch_rad", "roll_rad", "yaw_rad")}


def _ent(*names: str) -> tuple[str, ...]:
    return tuple(entity_path(n) for n in names)


#: The time-series plots of a flight, by column: (plot name, entity paths, legend corner).
#: One unit per plot; a plot of one series has no legend (its name says what it is). Legend corners
#: are where a pumping cycle (reel-out with high tension first, then reel-in) leaves room.
SIM_PLOTS: tuple[tuple[tuple[str, tuple[str, ...], str], ...], ...] = (
    (("position y (downwind is -y) [m]", _ent("r_y_m"), ""),
     ("position z (height) [m]", _ent("r_z_m"), ""),
     ("position x (crosswind) [m]", _ent("r_x_m"), "")),
    (("attitude (Euler angles) [deg]", tuple(DISPLAY_SERIES), "RightTop"),
     ("angle of attack, wings [rad]", _ent(*(f"alpha_{p}_rad" for p in _WING_POINTS)), "RightTop"),
     ("angle of attack, tail [rad]", _ent(*(f"alpha_{p}_rad" for p in _BODY_POINTS)), "RightTop")),
    (("reel-out speed [m/s]", _ent("reel_out_speed_m_s"), ""),
     ("wingtip deflection [m]", _ent("wingtip_deflection_m", "left_wingtip_deflection_m"), "RightTop"),
     ("wind at the kite [m/s]", _ent("wind_x_m_s", "wind_y_m_s", "wind_z_m_s"), "RightTop")),
    (("tether tension [N]", _ent("tension_N", "winch_force_N"), "RightTop"),
     ("power [W]", _ent("p_net_W", "p_tether_W", "p_attitude_W"), "RightTop"),
     ("energy [J]", _ent("e_net_J", "e_tether_J"), "RightBottom")),
)

_COLOUR_OVERRIDES = {"/kite/attitude_deg/pitch_desired": PALETTE[6]}


def _series_colours() -> dict[str, tuple[int, int, int]]:
    """Entity -> colour: by position in its plot (:data:`SIM_PLOTS`), so a plot's series differ."""
    out: dict[str, tuple[int, int, int]] = {}
    for column in SIM_PLOTS:
        for _, paths, _ in column:
            for i, path in enumerate(paths):
                out.setdefault(path, _COLOUR_OVERRIDES.get(path, PALETTE[i % len(PALETTE)]))
    return out


_SERIES_COLOURS = _series_colours()


def _series_label(name: str) -> str:
    """Legend label of a channel: ``series_name`` (with unit); for an angle of attack the load point
    alone (its plot's name carries the quantity and unit, and six short labels leave the data visible)."""
    spec = CHANNELS[name]
    if spec.group.startswith("aero/") and name == f"alpha_{spec.group[5:]}_rad":
        return spec.group[5:]
    return series_name(name)


def _series_colour(path: str) -> tuple[int, int, int]:
    """The colour of an entity's series: from its plot, else a palette entry fixed by the name."""
    if path in _SERIES_COLOURS:
        return _SERIES_COLOURS[path]
    return PALETTE[sum(path.encode()) % len(PALETTE)]


# -- colours of the 3-D scene (also listed in /meta/about) ---------------------------------------
_C_RIGHT_WING = (70, 130, 220)
_C_LEFT_WING = (220, 90, 90)
_C_HULL = (205, 205, 215)
_C_TAIL = (240, 160, 40)
_C_SURFACE = (40, 200, 200)    # control surfaces (surfaces mode), deflected per sample
_C_LIFT = (60, 200, 90)
_C_DRAG = (235, 70, 70)
_C_WIND = (90, 170, 250)
_C_TETHER = (170, 170, 170)
_C_TRAIL = (190, 110, 240)
_C_MARKER = (255, 230, 60)
_C_LOAD_POINT = (255, 220, 0)
_C_SCALE = (235, 235, 235)

#: Default camera of the kite close-up in F_f, in spans of the kiteplane: behind (-f2), above (+f3)
#: and to the right (+f1) of the fuselage centre, looking at it.
CLOSE_UP_EYE_SPANS = (0.75, -1.0, 0.6)


def stabiliser_corners_m(model) -> dict[str, np.ndarray]:
    """stabiliser_corners_m(model) -> {"htail_r" | "htail_l" | "fin": (4, 3) corners in F_f [m]}

    Each surface is a flat rectangle: span ``span_m`` from the fuselage surface (radius R) outward
    (f1 for the tail halves, f3 for the fin), chord ``area_m2 / span_m`` along f2 with the quarter-chord
    line at ``quarter_chord_position_m`` (leading edge a quarter chord ahead of it). Corners in the
    order root LE, tip LE, tip TE, root TE. The load points of these surfaces (assembly: quarter chord,
    mid-span) lie on them.
    """
    R = model.fuselage.radius_m
    out = {}
    for name, st, span_axis, sign in (("htail_r", model.horizontal_stabiliser, 0, 1.0),
                                      ("htail_l", model.horizontal_stabiliser, 0, -1.0),
                                      ("fin", model.vertical_stabiliser, 2, 1.0)):
        c = st.area_m2 / st.span_m
        y_le = st.quarter_chord_position_m + 0.25 * c
        y_te = y_le - c
        corners = np.zeros((4, 3))
        corners[:, 1] = (y_le, y_le, y_te, y_te)
        corners[:, span_axis] = sign * np.array([R, R + st.span_m, R + st.span_m, R])
        out[name] = corners
    return out


def control_surface_vertices_m(model, deflections_rad) -> dict[str, np.ndarray]:
    """control_surface_vertices_m(model, deflections (k, 5)) -> {surface: (k, 4, 3) corners in F_f [m]}

    The five control surfaces (:data:`kite_exudyn.params.SURFACE_NAMES`) drawn as flat flaps turned about their
    hinge lines by the deflections: the elevators on the tail halves and the rudder on the fin (the rectangles of
    :func:`stabiliser_corners_m`), the ailerons on the outer third of each wing's span (the outer load strip, drawn
    on the undeformed wing plane at the fuselage centre's height: the plate's deflection is left out). The hinge
    lies at (1 - E) of the chord from the leading edge; a positive deflection moves the trailing edge toward -n
    (n = span x chord axis: down for the elevators and ailerons, toward +f1 for the rudder), which raises the
    strip's lift. Corners: root hinge, tip hinge, tip trailing edge, root trailing edge.
    """
    d = np.atleast_2d(np.asarray(deflections_rad, dtype=float))
    cs, R, w = model.control_surfaces, model.fuselage.radius_m, model.wing
    st = stabiliser_corners_m(model)
    f1, f2, f3 = np.eye(3)
    # (root and tip points of the leading edge, chord, span axis e_s, chord ratio): e_c = +f2 toward the nose
    geo = {"elevator_r": (st["htail_r"][0], st["htail_r"][1], f1, cs.elevator_chord_ratio),
           "elevator_l": (st["htail_l"][0], st["htail_l"][1], f1, cs.elevator_chord_ratio),
           "aileron_r": (np.array([R + 2 * w.span_m / 3, w.leading_edge_position_m, 0.0]),
                         np.array([R + w.span_m, w.leading_edge_position_m, 0.0]), f1, cs.aileron_chord_ratio),
           "aileron_l": (np.array([-R - 2 * w.span_m / 3, w.leading_edge_position_m, 0.0]),
                         np.array([-R - w.span_m, w.leading_edge_position_m, 0.0]), f1, cs.aileron_chord_ratio),
           "rudder": (st["fin"][0], st["fin"][1], f3, cs.rudder_chord_ratio)}
    chords = {"elevator_r": st["htail_r"][0, 1] - st["htail_r"][3, 1],
              "elevator_l": st["htail_l"][0, 1] - st["htail_l"][3, 1],
              "aileron_r": w.chord_m, "aileron_l": w.chord_m, "rudder": st["fin"][0, 1] - st["fin"][3, 1]}
    out = {}
    for j, name in enumerate(SURFACE_NAMES):
        root, tip, es, E = geo[name]
        c = chords[name]
        n = np.cross(es, f2)
        hinge = np.stack([root, tip]) - (1 - E) * c * f2          # (2, 3)
        back = -np.cos(d[:, j])[:, None] * f2 - np.sin(d[:, j])[:, None] * n     # hinge -> trailing edge
        te = hinge[None, :, :] + E * c * back[:, None, :]
        out[name] = np.concatenate([np.broadcast_to(hinge, (d.shape[0], 2, 3)), te[:, ::-1, :]], axis=1)
    return out


def _quad_mesh(corners: np.ndarray):
    """Two triangles of a quadrilateral (corners in order)."""
    return np.asarray(corners, dtype=np.float64), np.array([[0, 1, 2], [0, 2, 3]], dtype=np.uint32)


# -- blueprints -------------------------------------------------------------------------------------

def _panels(**states):
    import rerun.blueprint as rrb
    return (rrb.BlueprintPanel(state=states.get("blueprint", "collapsed")),
            rrb.SelectionPanel(state=states.get("selection", "collapsed")),
            rrb.TimePanel(state=states.get("time", "collapsed"), timeline=states.get("timeline")))


def _plot(name: str, contents, legend: str = "", origin: str = "/", y_range=None):
    """A time-series view of ``contents``; legend in ``legend`` corner, hidden when empty; ``y_range`` (lo, hi)
    fixes the visible y range (double-click in the viewer fits all data)."""
    import rerun.blueprint as rrb
    leg = rrb.PlotLegend(corner=getattr(rrb.Corner2D, legend), visible=True) if legend else \
        rrb.PlotLegend(visible=False)
    axis = rrb.ScalarAxis(range=tuple(float(v) for v in y_range)) if y_range is not None else None
    return rrb.TimeSeriesView(name=name, origin=origin, contents=list(contents), plot_legend=leg, axis_y=axis)


def power_range_W(model) -> tuple[float, float]:
    """The power plot's visible range (W): a cycle's scale P = T_max U(z0) (the tension bound times the shear
    wind at the start height), from -0.5 P to P. A one-step control-torque spike at a step of the desired pitch
    (-58 kW on the default model, README "sampling artefact") lies outside it and no longer sets the scale."""
    u = float(Wind.from_model(model, gusts=False).shear_speed(float(model.initial.position_m[2])))
    p = max(float(model.optimisation.tension_max_N) * u, 1.0)
    return (-0.5 * p, p)


def sim_blueprint(kite_position_m=(0.0, -800.0, 400.0), span_m: float = 6.5, power_range_W=None):
    """sim_blueprint(kite_position_m=(0, -800, 400), span_m=6.5, power_range_W=None) -> rerun Blueprint of a flight.

    Left: an **overview** of the whole line from the side (+x; ground grid every 100 m; tether, trail,
    a kite marker of constant screen size, labels only on the kite and winch), the **kite close-up**
    whose origin is the fuselage frame ``/world/fuselage`` (the camera rides with the kite: behind,
    above and to the right at 1.4 spans, :data:`CLOSE_UP_EYE_SPANS`; ground frame, winch,
    tether and trail excluded) and the ``/meta/about`` text (scales and colours). Right: the
    time-series plots of :data:`SIM_PLOTS`, one unit per plot. ``kite_position_m`` (the initial
    position) aims the overview; ``span_m`` sizes the close-up camera distance; ``power_range_W`` (lo, hi) fixes
    the power plot's visible range (:func:`power_range_W`; None: fit the data).
    """
    import rerun.blueprint as rrb
    p = np.asarray(kite_position_m, dtype=float)
    reach = max(float(np.linalg.norm(p)), 50.0)
    # aim between winch and kite, raised a little: a pumping cycle climbs above its start
    target = 0.5 * p + np.array([0.0, 0.0, 0.12 * reach])
    overview_eye = rrb.EyeControls3D(position=target + np.array([1.0 * reach, 0.0, 0.1 * reach]),
                                     look_target=target, eye_up=[0.0, 0.0, 1.0])
    eye = np.asarray(CLOSE_UP_EYE_SPANS) * span_m
    close_eye = rrb.EyeControls3D(position=eye, look_target=[0.0, 0.0, 0.0], eye_up=[0.0, 0.0, 1.0],
                                  speed=span_m)
    kite = ["+ /world/fuselage/**", "- /world/fuselage/marker", "+ /world/wing/**", "+ /world/load_points",
            "+ /world/aero/**", "+ /world/wind"]
    overview = rrb.Spatial3DView(
        name="overview: whole line, side view", origin="/world",
        contents=["+ /world/**", "- /world/fuselage/axes", "- /world/fuselage/force_scale",
                  "- /world/load_points", "- /world/aero/**", "- /world/wind"],
        eye_controls=overview_eye, line_grid=rrb.LineGrid3D(visible=True, spacing=100.0))
    close_up = rrb.Spatial3DView(name="kite close-up (camera rides with the fuselage frame)",
                                 origin="/world/fuselage", contents=kite, eye_controls=close_eye,
                                 line_grid=rrb.LineGrid3D(visible=False))
    about = rrb.TextDocumentView(name="about these views", origin="/meta/about")
    plots = [rrb.Vertical(*[_plot(name, paths, legend, y_range=power_range_W if name == "power [W]" else None)
                            for name, paths, legend in column]) for column in SIM_PLOTS]
    return rrb.Blueprint(
        rrb.Horizontal(rrb.Vertical(overview, close_up, about, row_shares=[3, 4, 1.2]),
                       rrb.Horizontal(*plots), column_shares=[2, 3.6]),
        *_panels(timeline="sim_time"))


def planner_blueprint(tab: str = "plan", timeline: str = "plan_time", path_centre_m=None, path_size_m: float = 300.0):
    """planner_blueprint(tab='plan', timeline='plan_time', path_centre_m=None, path_size_m=300) -> Blueprint

    Left: the **y-z path** as a 2-D view with drawn axes (the planned path, the path of the
    iteration at the time cursor, the terminal box and, on ``plan_time``, the kite at the cursor),
    above an **x-y-z path** 3-D view (the same paths, generic for a crosswind plan; seen from +x at
    about 1.5 ``path_size_m`` (at least 0.45 of the distance from the winch) from
    ``path_centre_m`` when given). Right, two tabs of 2 x 2 plots:
    ``plan`` — θ [deg], T [N], α [deg] and power [W] of the final plan on the ``plan_time`` timeline;
    ``convergence`` — the best feasible energy so far (readable at the plan's scale: the explore runs'
    infeasible iterates reach -200 kJ), the energy of every iterate, log10 violation, trust radius and
    subproblem time on the ``iteration`` timeline; below them the summary text. Only the active timeline's series are drawn, so the
    time panel starts on ``timeline`` and the matching ``tab`` is shown.
    """
    import rerun.blueprint as rrb
    final = rrb.Grid(
        _plot("pitch θ [deg]", ["/planner/final/theta_deg"]),
        _plot("tether tension T [N]", ["/planner/final/tension_N"]),
        _plot("angle of attack α [deg]", ["/planner/final/alpha_deg"]),
        _plot("power P = T ṙ [W]", ["/planner/final/power_W"]),
        grid_columns=2, name="plan (timeline plan_time)")
    conv = rrb.Grid(
        _plot("best feasible energy so far [J]", ["/planner/energy/best_feasible_J", "/planner/energy/paper_J"],
              "RightBottom"),
        _plot("net energy, every iterate [J]", ["/planner/energy/energy_J", "/planner/energy/paper_J"], "RightBottom"),
        _plot("log10 constraint violation", ["/planner/violation_log10"]),
        _plot("trust radius", ["/planner/trust_radius"]),
        _plot("subproblem time [s]", ["/planner/subproblem_s"]),
        grid_columns=3, name="convergence (timeline iteration)")
    path2d = rrb.Spatial2DView(name="y-z path [m] (up = z; wind toward -y)", origin="/planner/yz")
    eye = None
    if path_centre_m is not None:
        c = np.asarray(path_centre_m, dtype=float)
        d = 1.5 * max(float(path_size_m), 0.3 * float(np.linalg.norm(c)), 50.0)
        eye = rrb.EyeControls3D(position=c + np.array([d, -0.3 * d, 0.3 * d]), look_target=c, eye_up=[0.0, 0.0, 1.0])
    path3d = rrb.Spatial3DView(
        name="x-y-z path [m]", origin="/planner",
        contents=["+ /planner/path", "+ /planner/final/path", "+ /planner/final/kite"], eye_controls=eye,
        line_grid=rrb.LineGrid3D(visible=True, spacing=100.0))
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(path2d, path3d, row_shares=[3, 2]),
            rrb.Vertical(rrb.Tabs(final, conv, active_tab=0 if tab == "plan" else 1),
                         rrb.TextDocumentView(name="summary", origin="/planner/final/summary"),
                         row_shares=[6, 1]),
            column_shares=[1, 1.25]),
        *_panels(timeline=timeline))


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
    plots = [_plot(title, [f"/validation/energy/{n}" for n in names], corner)
             for title, names, corner in _energy_groups(energy_names)]
    checks = rrb.TextDocumentView(name="checks", origin="/validation/checks")
    if not plots:
        plots = [rrb.TimeSeriesView(name="energies [J]", origin="/validation/energy")]
    left = rrb.Vertical(checks, plots[0], row_shares=[2, 3])
    right = rrb.Vertical(*plots[1:]) if len(plots) > 1 else None
    return rrb.Blueprint(
        rrb.Horizontal(left, right, column_shares=[1, 1]) if right is not None else left,
        *_panels(timeline="sim_time"))


# -- streams ----------------------------------------------------------------------------------------

@dataclass(frozen=True)
class RecordingPlan:
    """Which channel samples a flight's recording holds: every sample up to ``full_until_s``, then every
    ``stride``-th (``rate_hz``), so a long flight's recording stays viewable as a whole at a size set by its
    length; ``channels.parquet`` keeps every sample. :meth:`for_flight` chooses; :meth:`about` states the choice
    (under ``/meta/about``)."""

    full_until_s: float
    stride: int
    sample_s: float
    duration_s: float = math.inf

    #: a flight records every sample up to this length (s)
    FULL_RATE_S = 120.0
    #: the recording's rate after it (Hz), for flights up to LONG_S
    DEFAULT_RATE_HZ = 10.0
    #: a longer flight's decimated part holds at most DEFAULT_RATE_HZ x LONG_S samples (its rate falls)
    LONG_S = 3600.0

    @property
    def rate_hz(self) -> float:
        return 1.0 / (self.stride * self.sample_s)

    @classmethod
    def for_flight(cls, duration_s: float, sample_s: float, rate_hz: float | None = None) -> "RecordingPlan":
        """The plan of a flight of ``duration_s`` sampled every ``sample_s``: ``rate_hz`` after the first
        FULL_RATE_S when given (rounded to a whole number of samples; at or above the sample rate: every sample),
        else DEFAULT_RATE_HZ, lowered for flights longer than LONG_S to keep the sample count of an hour."""
        if rate_hz is not None and not (math.isfinite(rate_hz) and rate_hz > 0):
            raise ValueError(f"record_rate_hz: expected a rate > 0 Hz, got {rate_hz!r}")
        if rate_hz is None:
            rest = max(duration_s - cls.FULL_RATE_S, 1e-9)
            rate_hz = min(cls.DEFAULT_RATE_HZ, cls.DEFAULT_RATE_HZ * cls.LONG_S / rest)
        stride = max(1, int(round(1.0 / (rate_hz * sample_s))))
        return cls(cls.FULL_RATE_S, stride, float(sample_s), float(duration_s))

    def keep(self, t_s: np.ndarray, sample_s: float | None = None) -> np.ndarray:
        """Boolean mask of the samples at times ``t_s`` that go into the recording (by sample index, so the
        same samples whatever the batches)."""
        t = np.asarray(t_s, float)
        idx = np.rint(t / (sample_s or self.sample_s)).astype(np.int64)
        return (t <= self.full_until_s + 1e-9) | (idx % self.stride == 0)

    def about(self) -> str:
        if self.stride == 1 or self.duration_s <= self.full_until_s:
            return f"**Recording**: every channel sample ({1.0 / self.sample_s:.3g} Hz) for the whole flight."
        return (f"**Recording**: every sample ({1.0 / self.sample_s:.3g} Hz) for the first {self.full_until_s:g} s, "
                f"then the scene and the series at {self.rate_hz:.3g} Hz (every {self.stride}th sample); "
                "channels.parquet has every sample (`--record-rate` chooses).")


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


# -- simulation ---------------------------------------------------------------------------------------

class SimRecorder(_Recorder):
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
            colors=[_C_HULL], fill_mode="solid"), static=True)
        rec.log("/world/fuselage/nose", rr.Ellipsoids3D(centers=[[0.0, 0.5 * L, 0.0]], half_sizes=[[R, 2 * R, R]],
                                                        colors=[_C_HULL], fill_mode="solid"), static=True)
        rec.log("/world/fuselage/axes", rr.TransformAxes3D(axis_length=1.0), static=True)
        for name, corners in surfaces.items():
            verts, tri = _quad_mesh(corners)
            rec.log(f"/world/fuselage/stabilisers/{name}", rr.Mesh3D(
                vertex_positions=verts, triangle_indices=tri, albedo_factor=_C_TAIL,
                face_rendering="DoubleSided"), static=True)
            rec.log(f"/world/fuselage/stabilisers/{name}",
                    rr.LineStrips3D(strips=[np.vstack([verts, verts[:1]])], colors=[[120, 70, 10]], radii=0.01),
                    static=True)
        if model is not None and model.control.actuation == "surfaces":
            for name, corners in control_surface_vertices_m(model, np.zeros((1, 5))).items():
                verts, tri = _quad_mesh(corners[0])
                rec.log(f"/world/fuselage/surfaces/{name}", rr.Mesh3D(
                    vertex_positions=verts, triangle_indices=tri, albedo_factor=_C_SURFACE,
                    face_rendering="DoubleSided"), static=True)
        for name, outline in (stabiliser_outlines or {}).items():
            rec.log(f"/world/fuselage/stabilisers/{name}",
                    rr.LineStrips3D(strips=[np.asarray(outline, dtype=np.float64)], colors=[_C_TAIL]),
                    static=True)
        rec.log("/world/fuselage/force_scale", rr.Arrows3D(
            origins=[[R + wing_span + 0.6, 0.0, 0.0]], vectors=[[0.0, 0.0, self.SCALE_ARROW_N * self.force_scale]],
            colors=[_C_SCALE], radii=0.03, labels=[f"{self.SCALE_ARROW_N:g} N"], show_labels=True), static=True)
        rec.log("/world/fuselage/marker", rr.Points3D([[0.0, 0.0, 0.0]], radii=ui(7.0), colors=[_C_MARKER],
                                                      labels=["kite"], show_labels=True), static=True)
        colours = {"right": _C_RIGHT_WING, "left": _C_LEFT_WING}
        for side, tri in self.wing_triangles.items():
            rec.log(f"/world/wing/{side}", rr.Mesh3D.from_fields(
                triangle_indices=tri, albedo_factor=colours.get(side, [150, 150, 150]),
                face_rendering="DoubleSided"), static=True)
        rec.log("/world/load_points", rr.Points3D.from_fields(labels=list(load_point_names), show_labels=False,
                                                                radii=0.06, colors=_C_LOAD_POINT), static=True)
        rec.log("/world/aero/lift", rr.Arrows3D.from_fields(colors=_C_LIFT, radii=0.03), static=True)
        rec.log("/world/aero/drag", rr.Arrows3D.from_fields(colors=_C_DRAG, radii=0.03), static=True)
        rec.log("/world/wind", rr.Arrows3D.from_fields(colors=_C_WIND, radii=0.05, labels=["wind"],
                                                       show_labels=False), static=True)
        rec.log("/world/tether", rr.LineStrips3D.from_fields(colors=_C_TETHER, radii=ui(1.0)), static=True)
        rec.log("/meta/exaggeration", rr.TextDocument(
            f"wing deflection exaggeration in the 3-D view: {self.exaggeration:g}x\n"
            f"force arrows: {self.force_scale:g} m per N; wind arrow: {self.wind_scale:g} m per m/s"),
            static=True)
        rec.log("/meta/run", rr.TextDocument(f"run {self.run_id}"), static=True)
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
                rec.log(path, rr.SeriesLines(names=[_series_label(name)], colors=[_series_colour(path)],
                                             widths=[1.5]), static=True)
                self._styled.add(path)
            cols.scalars(path, values)
        for path, (name, factor, label) in DISPLAY_SERIES.items():
            if name not in chan:
                continue
            if path not in self._styled:
                rec.log(path, rr.SeriesLines(names=[label], colors=[_series_colour(path)], widths=[1.5]),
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
                    rr.LineStrips3D(strips=[path], colors=[_C_TRAIL], radii=rr.Radius.ui_points(1.5)))
            rec.reset_time()
            self._trail_last = pos[-1].copy()
            self._trail_count += 1

    def _before_close(self) -> None:
        if self._pending:
            self.flush()


# -- planner ----------------------------------------------------------------------------------------

def _nice_step(span: float, ticks: int = 6) -> float:
    """A 1-2-5 x 10^k step giving about ``ticks`` intervals over ``span``."""
    raw = max(float(span), 1e-9) / ticks
    mag = 10.0 ** math.floor(math.log10(raw))
    return next(m * mag for m in (1.0, 2.0, 5.0, 10.0) if m * mag >= raw * (1 - 1e-9))


def node_power_W(traj: Mapping) -> np.ndarray:
    """P = T (y ẏ + z ż) / |r| at the trajectory nodes [W] (SPEC §7)."""
    y, z = np.asarray(traj["y_m"], float), np.asarray(traj["z_m"], float)
    yd, zd = np.asarray(traj["ydot_m_s"], float), np.asarray(traj["zdot_m_s"], float)
    T = np.asarray(traj["tension_N"], float)
    return T * (y * yd + z * zd) / np.hypot(y, z)


class PlannerRecorder(_Recorder):
    """Recording of a planner run: convergence on ``iteration``, the final plan on ``plan_time``.

    Per iteration (:meth:`log_iteration`): ``/planner/path`` (the y-z path as a 3-D strip in the
    x = 0 plane, F_a), ``/planner/yz/iteration`` (the same in the 2-D y-z view), scalars
    ``/planner/energy/energy_J`` (with ``/planner/energy/paper_J``), ``/planner/energy/best_feasible_J`` (the
    best energy of the iterates so far with ``violation <= 1``, the planner's feasibility in tolerance units;
    logged from the first feasible iterate on), ``/planner/violation`` and
    ``/planner/violation_log10``, ``/planner/trust_radius``, ``/planner/subproblem_s``, and the
    profiles ``/planner/profiles/theta_deg``, ``/planner/profiles/tension_N`` (strips, x = t [s],
    z = value; T / 10). :meth:`log_final` adds ``/planner/final/*``: the path (3-D and
    ``/planner/yz/final``), the scalar series ``y_m, z_m, theta_rad, theta_deg, tension_N, alpha_deg,
    power_W`` on ``plan_time`` (also indexed by the older ``trajectory_time``), the kite at the
    cursor (``/planner/final/kite``, ``/planner/yz/kite``), the terminal box and a summary text.
    The 2-D view ``/planner/yz`` draws x = y and screen-down = -z, with grid and tick labels in metres
    under ``/planner/yz/axes``.
    """

    def __init__(self, run_dir: str | Path, run_id: str, enabled: bool = True):
        super().__init__(run_dir, run_id, enabled)
        self._styled = False
        self._seq = -1
        self._axes_logged = False
        self._first_path: tuple | None = None
        self.paper_energy_J = 19600.0
        self._best_feasible_J = -math.inf

    def _blueprint(self):
        if self._first_path is None:
            return planner_blueprint()
        return planner_blueprint(path_centre_m=self._first_path[0], path_size_m=self._first_path[1])

    def _style(self, rec) -> None:
        import rerun as rr
        rec.log("/planner", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        for path, name, colour in (("/planner/energy/energy_J", "net energy [J]", PALETTE[0]),
                                   ("/planner/energy/paper_J", "paper, 19.6 kJ [J]", PALETTE[6]),
                                   ("/planner/energy/best_feasible_J", "best feasible so far [J]", PALETTE[1]),
                                   ("/planner/violation", "constraint violation", PALETTE[3]),
                                   ("/planner/violation_log10", "log10 constraint violation", PALETTE[3]),
                                   ("/planner/trust_radius", "trust radius", PALETTE[2]),
                                   ("/planner/subproblem_s", "subproblem time [s]", PALETTE[4])):
            rec.log(path, rr.SeriesLines(names=[name], colors=[colour], widths=[1.5]), static=True)
        self._styled = True

    def _log_axes(self, rec, y: np.ndarray, z: np.ndarray) -> None:
        """Grid, frame, tick labels and axis names of the 2-D y-z view around the points (y, z) [m]."""
        import rerun as rr
        y_lo, y_hi, z_lo, z_hi = float(np.min(y)), float(np.max(y)), float(np.min(z)), float(np.max(z))
        size = max(y_hi - y_lo, z_hi - z_lo, 20.0)
        step = _nice_step(size, 6)
        y_lo, y_hi = math.floor((y_lo - 0.05 * size) / step) * step, math.ceil((y_hi + 0.05 * size) / step) * step
        z_lo, z_hi = math.floor((z_lo - 0.05 * size) / step) * step, math.ceil((z_hi + 0.05 * size) / step) * step
        ys = np.arange(y_lo, y_hi + 0.5 * step, step)
        zs = np.arange(z_lo, z_hi + 0.5 * step, step)
        grid = [[[v, -z_lo], [v, -z_hi]] for v in ys] + [[[y_lo, -v], [y_hi, -v]] for v in zs]
        rec.log("/planner/yz/axes/grid", rr.LineStrips2D(grid, colors=[[70, 70, 70]], radii=rr.Radius.ui_points(0.5),
                                                         draw_order=0.0), static=True)
        frame = [[y_lo, -z_hi], [y_lo, -z_lo], [y_hi, -z_lo]]
        rec.log("/planner/yz/axes/frame", rr.LineStrips2D([frame], colors=[[200, 200, 200]],
                                                          radii=rr.Radius.ui_points(1.0), draw_order=1.0), static=True)
        off = 0.04 * (y_hi - y_lo + z_hi - z_lo)

        def fmt(v):
            return f"{v:.0f}" if step >= 1 else f"{v:g}"

        pts = [[v, -z_lo + off] for v in ys] + [[y_lo - 1.6 * off, -v] for v in zs] + \
              [[0.5 * (y_lo + y_hi), -z_lo + 2.4 * off], [y_lo - 1.6 * off, -z_hi - 1.2 * off]]
        labels = [fmt(v) for v in ys] + [fmt(v) for v in zs] + ["y [m]", "z [m]"]
        rec.log("/planner/yz/axes/labels", rr.Points2D(pts, labels=labels, show_labels=True, radii=0.0,
                                                       colors=[[220, 220, 220]], draw_order=2.0), static=True)

    def log_iteration(self, info: Mapping) -> None:
        """One iteration: keys iteration, t_s, y_m, z_m, theta_rad, tension_N (arrays), energy_J,
        violation, trust_radius, subproblem_s (missing scalars are skipped; extra keys are ignored).

        The ``iteration`` timeline is the planner's iteration number while it increases, else the
        next integer (continuation stages that restart their count stay in order)."""
        if self._rec is None and self.enabled and not self._closed:
            y, z = np.asarray(info["y_m"], float), np.asarray(info["z_m"], float)
            if y.size:
                self._first_path = ((0.0, 0.5 * (y.min() + y.max()), 0.5 * (z.min() + z.max())),
                                    float(max(np.ptp(y), np.ptp(z))))
        rec = self.rec
        if rec is None:
            return
        import rerun as rr
        if not self._styled:
            self._style(rec)
        # the planner may restart its count per continuation stage: keep the timeline increasing
        it = int(info.get("iteration", self._seq + 1))
        self._seq = it if it > self._seq else self._seq + 1
        y, z = np.asarray(info["y_m"], float), np.asarray(info["z_m"], float)
        if not self._axes_logged and y.size:
            self._log_axes(rec, y, z)
            self._axes_logged = True
        rec.set_time("iteration", sequence=self._seq)
        rec.log("/planner/path", rr.LineStrips3D(strips=[np.column_stack([np.zeros_like(y), y, z])],
                                                 colors=[[120, 120, 220]], radii=rr.Radius.ui_points(1.5)))
        rec.log("/planner/yz/iteration", rr.LineStrips2D([np.column_stack([y, -z])], colors=[[120, 150, 255]],
                                                         radii=rr.Radius.ui_points(1.5), draw_order=3.0,
                                                         labels=[f"iteration {self._seq}"]))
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
        v = info.get("violation")
        if v is not None and float(v) > 0 and math.isfinite(float(v)):
            rec.log("/planner/violation_log10", rr.Scalars(math.log10(float(v))))
        e = info.get("energy_J")
        if e is not None and v is not None and float(v) <= 1.0 and math.isfinite(float(e)):
            self._best_feasible_J = max(self._best_feasible_J, float(e))
        if math.isfinite(self._best_feasible_J):
            rec.log("/planner/energy/best_feasible_J", rr.Scalars(self._best_feasible_J))
        rec.log("/planner/energy/paper_J", rr.Scalars(self.paper_energy_J))
        rec.reset_time()
        rec.flush()

    def log_final(self, trajectory: Mapping, paper_energy_J: float = 19600.0) -> None:
        """The final trajectory: paths, series of θ, T, α, y, z, power on ``plan_time``, summary text."""
        rec = self.rec
        if rec is None:
            return
        import rerun as rr
        if not self._styled:
            self._style(rec)
        self.paper_energy_J = float(paper_energy_J)
        t = np.asarray(trajectory["t_s"], float)
        y, z = np.asarray(trajectory["y_m"], float), np.asarray(trajectory["z_m"], float)
        rec.log("/planner/final/path", rr.LineStrips3D(strips=[np.column_stack([np.zeros_like(y), y, z])],
                                                       colors=[[30, 200, 70]], radii=rr.Radius.ui_points(2.5)),
                static=True)
        pm = trajectory.get("point_mass_model") if isinstance(trajectory.get("point_mass_model"), Mapping) else {}
        box = None
        if all(k in pm for k in ("y0_m", "z0_m", "terminal_y_tol_m", "terminal_z_tol_m")):
            y0, z0, dy, dz = (float(pm[k]) for k in ("y0_m", "z0_m", "terminal_y_tol_m", "terminal_z_tol_m"))
            box = np.array([[y0 - dy, z0 - dz], [y0 + dy, z0 - dz], [y0 + dy, z0 + dz], [y0 - dy, z0 + dz],
                            [y0 - dy, z0 - dz]])
        if y.size:
            ay = np.concatenate([y, box[:, 0]]) if box is not None else y
            az = np.concatenate([z, box[:, 1]]) if box is not None else z
            self._log_axes(rec, ay, az)
            self._axes_logged = True
        rec.log("/planner/yz/final", rr.LineStrips2D([np.column_stack([y, -z])], colors=[[30, 200, 70]],
                                                     radii=rr.Radius.ui_points(2.5), draw_order=4.0), static=True)
        if box is not None:
            rec.log("/planner/yz/terminal_box", rr.LineStrips2D(
                [np.column_stack([box[:, 0], -box[:, 1]])], colors=[[240, 200, 60]], radii=rr.Radius.ui_points(1.0),
                draw_order=3.5, labels=["terminal box"], show_labels=True), static=True)
        idx = [rr.TimeColumn("plan_time", duration=t), rr.TimeColumn("trajectory_time", duration=t)]
        series = {"y_m": ("y [m]", y), "z_m": ("z [m]", z)}
        if "theta_rad" in trajectory:
            th = np.asarray(trajectory["theta_rad"], float)
            series["theta_rad"] = ("θ [rad]", th)
            series["theta_deg"] = ("θ [deg]", np.degrees(th))
        if "tension_N" in trajectory:
            series["tension_N"] = ("T [N]", np.asarray(trajectory["tension_N"], float))
        if trajectory.get("alpha_rad") is not None:        # the planner writes the nodes' angle of attack
            series["alpha_deg"] = ("α [deg]", np.degrees(np.asarray(trajectory["alpha_rad"], float)))
        if all(k in trajectory for k in ("ydot_m_s", "zdot_m_s", "tension_N")):
            series["power_W"] = ("P [W]", node_power_W(trajectory))
        colours = {"theta_deg": PALETTE[1], "tension_N": PALETTE[0], "alpha_deg": PALETTE[2], "power_W": PALETTE[4]}
        for key, (label, vals) in series.items():
            if vals.shape != t.shape:
                continue
            rec.log(f"/planner/final/{key}", rr.SeriesLines(names=[label], colors=[colours.get(key, PALETTE[6])],
                                                            widths=[2.0]), static=True)
            rec.send_columns(f"/planner/final/{key}", indexes=idx, columns=rr.Scalars.columns(scalars=vals))
        if y.shape == t.shape:
            rec.send_columns("/planner/yz/kite", indexes=idx[:1],
                             columns=rr.Points2D.columns(positions=np.column_stack([y, -z])).partition([1] * len(t)))
            rec.log("/planner/yz/kite", rr.Points2D.from_fields(colors=_C_MARKER, radii=rr.Radius.ui_points(6.0),
                                                                draw_order=5.0), static=True)
            rec.send_columns("/planner/final/kite", indexes=idx[:1], columns=rr.Points3D.columns(
                positions=np.column_stack([np.zeros_like(y), y, z])).partition([1] * len(t)))
            rec.log("/planner/final/kite", rr.Points3D.from_fields(colors=_C_MARKER, radii=rr.Radius.ui_points(6.0)),
                    static=True)
        e = trajectory.get("energy_J")
        facts = [f"**planner run** {self.run_id}"]
        if e is not None:
            facts.append(f"net energy **{float(e):.1f} J** vs paper {self.paper_energy_J:.0f} J "
                         f"({100.0 * float(e) / self.paper_energy_J:.1f} %)")
        if trajectory.get("average_power_W") is not None:
            facts.append(f"average power {float(trajectory['average_power_W']):.1f} W (paper 490 W)")
        text = "; ".join(facts) + ".\n\nThe plan is on the timeline `plan_time` (tab *plan*); the convergence " \
            "on the timeline `iteration` (tab *convergence*): pick the timeline at the bottom left."
        rec.log("/planner/final/summary", rr.TextDocument(text, media_type="text/markdown"), static=True)
        rec.flush()


# -- validation -------------------------------------------------------------------------------------

class ValidationRecorder(_Recorder):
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
            _scalar_columns(rec, path, t, vals)
        rec.flush()

    def _before_close(self) -> None:
        self._send_checks()


class CampaignRecorder(_Recorder):
    """Recording of a campaign's statistics (:mod:`kite_exudyn.campaigns`), on a ``sample`` timeline (samples in
    completion order): ``/campaign/set<i>/power_W`` the average net power of each completed sample,
    ``/campaign/set<i>/mean_W`` and ``ci_low_W`` / ``ci_high_W`` the running mean and its 95 % interval, and a
    bar chart ``/campaign/set<i>/histogram`` of the powers; ``/campaign/summary`` the statistics as text."""

    def _blueprint(self):
        import rerun.blueprint as rrb
        return rrb.Blueprint(rrb.Horizontal(
            rrb.TimeSeriesView(name="average net power per sample [W]", origin="/campaign"),
            rrb.Vertical(rrb.BarChartView(name="power histogram", origin="/campaign/set00/histogram"),
                         rrb.TextDocumentView(name="statistics", origin="/campaign/summary"))),
            collapse_panels=True)

    def log_campaign(self, series: list[dict], table_markdown: str) -> None:
        """``series``: per parameter set ``label``, ``power_W`` (completed samples in completion order),
        ``mean_W``, ``ci_low_W``, ``ci_high_W`` (running, same length; None where undefined) and ``histogram``
        (counts); ``table_markdown``: the statistics table."""
        rec = self.rec
        if rec is None:
            return
        import rerun as rr
        for i, ser in enumerate(series):
            base = f"/campaign/set{i:02d}"
            colour = PALETTE[i % len(PALETTE)]
            label = ser["label"]
            rec.log(f"{base}/power_W", rr.SeriesPoints(names=[f"{label} [W]"], colors=[colour], marker_sizes=[3.0]),
                    static=True)
            rec.log(f"{base}/mean_W", rr.SeriesLines(names=[f"mean, {label} [W]"], colors=[colour], widths=[2.0]),
                    static=True)
            for k, p in enumerate(ser["power_W"]):
                rec.set_time("sample", sequence=k)
                rec.log(f"{base}/power_W", rr.Scalars(p))
                rec.log(f"{base}/mean_W", rr.Scalars(ser["mean_W"][k]))
                if ser["ci_low_W"][k] is not None:
                    rec.log(f"{base}/ci_low_W", rr.Scalars(ser["ci_low_W"][k]))
                    rec.log(f"{base}/ci_high_W", rr.Scalars(ser["ci_high_W"][k]))
            if len(ser["histogram"]):
                rec.log(f"{base}/histogram", rr.BarChart(np.asarray(ser["histogram"], dtype=np.float64)), static=True)
        rec.log("/campaign/summary", rr.TextDocument(table_markdown, media_type="text/markdown"), static=True)
        rec.flush()
