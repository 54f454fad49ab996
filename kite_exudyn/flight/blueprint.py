"""What a flight's recording shows and how: its plots, colours, drawn geometry, default layout and sample plan.

Entry points: :func:`sim_blueprint` (the default layout), :data:`SIM_PLOTS` (which series goes in which plot),
:data:`DISPLAY_SERIES`, :func:`stabiliser_corners_m` / :func:`control_surface_vertices_m` (the drawn surfaces),
:func:`power_range_W`, :class:`RecordingPlan` (which samples a long flight's recording holds);
:class:`kite_exudyn.flight.recording.SimRecorder` writes what is laid out here.
"""

from __future__ import annotations


import math
from dataclasses import dataclass

import numpy as np

from ..aero import LOAD_POINT_NAMES
from ..channels import CHANNELS, entity_path, series_name
from ..params import SURFACE_NAMES
from ..wind import Wind
from ..output.rerun import PALETTE, panels, plot_view

__all__ = ["sim_blueprint", "SIM_PLOTS", "DISPLAY_SERIES", "stabiliser_corners_m", "control_surface_vertices_m", "power_range_W", "RecordingPlan", "CLOSE_UP_EYE_SPANS", "series_label", "series_colour",
           "DRAG_COLOUR", "HULL_COLOUR", "LEFT_WING_COLOUR", "LIFT_COLOUR", "LOAD_POINT_COLOUR", "RIGHT_WING_COLOUR", "SCALE_COLOUR", "SURFACE_COLOUR", "TAIL_COLOUR", "TETHER_COLOUR", "TRAIL_COLOUR", "WIND_COLOUR"]

_WING_POINTS = tuple(p for p in LOAD_POINT_NAMES if p.startswith("wing_"))
_BODY_POINTS = tuple(p for p in LOAD_POINT_NAMES if not p.startswith("wing_"))

#: Display-only series of the flight recording: entity -> (channel, factor, legend label). The Euler
#: angles are drawn in degrees: over a pumping cycle's +-0.6 rad the plot's 0.1 rad ticks are too
#: dense to be labelled at 1920x1080 (only "0" shows), its 10 deg ticks are not.
DISPLAY_SERIES: dict[str, tuple[str, float, str]] = {
    f"/kite/attitude_deg/{n[:-4]}": (n, 180.0 / math.pi, f"{n[:-4]} [deg]")
    for n in ("pitch_desired_rad", "pitch_rad", "roll_rad", "yaw_rad", "roll_desired_rad", "yaw_desired_rad",
              "bank_rad", "bank_desired_rad")}
_ATTITUDE = tuple(p for p in DISPLAY_SERIES if "bank" not in p)
_BANK = ("/kite/attitude_deg/bank", "/kite/attitude_deg/bank_desired")


def _ent(*names: str) -> tuple[str, ...]:
    return tuple(entity_path(n) for n in names)


#: The time-series plots of a flight, by column: (plot name, entity paths, legend corner).
#: One unit per plot; a plot of one series has no legend (its name says what it is). Legend corners
#: are where a pumping cycle (reel-out with high tension first, then reel-in) leaves room.
SIM_PLOTS: tuple[tuple[tuple[str, tuple[str, ...], str], ...], ...] = (
    (("position y (downwind is -y) [m]", _ent("r_y_m"), ""),
     ("position z (height) [m]", _ent("r_z_m"), ""),
     ("position x (crosswind) [m]", _ent("r_x_m"), "")),
    (("attitude (Euler angles) [deg]", _ATTITUDE, "RightTop"),
     ("bank about the apparent wind, flown and desired [deg]", _BANK, "RightTop"),
     ("angle of attack, wings [rad]", _ent(*(f"alpha_{p}_rad" for p in _WING_POINTS)), "RightTop"),
     ("angle of attack, tail [rad]", _ent(*(f"alpha_{p}_rad" for p in _BODY_POINTS)), "RightTop")),
    (("reel-out speed [m/s]", _ent("reel_out_speed_m_s"), ""),
     ("wingtip deflection [m]", _ent("wingtip_deflection_m", "left_wingtip_deflection_m"), "RightTop"),
     ("wind at the kite [m/s]", _ent("wind_x_m_s", "wind_y_m_s", "wind_z_m_s"), "RightTop")),
    (("tether tension [N]", _ent("tension_N", "winch_force_N"), "RightTop"),
     ("power [W]", _ent("p_net_W", "p_tether_W", "p_attitude_W"), "RightTop"),
     ("energy [J]", _ent("e_net_J", "e_tether_J"), "RightBottom")),
)

#: the desired attitude in the colour of its flown angle's neighbour in the palette (pitch desired grey, as before)
_COLOUR_OVERRIDES = {"/kite/attitude_deg/pitch_desired": PALETTE[6], "/kite/attitude_deg/roll_desired": PALETTE[5],
                     "/kite/attitude_deg/yaw_desired": PALETTE[4], "/kite/attitude_deg/bank_desired": PALETTE[6]}


def _series_colours() -> dict[str, tuple[int, int, int]]:
    """Entity -> colour: by position in its plot (:data:`SIM_PLOTS`), so a plot's series differ."""
    out: dict[str, tuple[int, int, int]] = {}
    for column in SIM_PLOTS:
        for _, paths, _ in column:
            for i, path in enumerate(paths):
                out.setdefault(path, _COLOUR_OVERRIDES.get(path, PALETTE[i % len(PALETTE)]))
    return out


_SERIES_COLOURS = _series_colours()


def series_label(name: str) -> str:
    """Legend label of a channel: ``series_name`` (with unit); for an angle of attack the load point
    alone (its plot's name carries the quantity and unit, and six short labels leave the data visible)."""
    spec = CHANNELS[name]
    if spec.group.startswith("aero/") and name == f"alpha_{spec.group[5:]}_rad":
        return spec.group[5:]
    return series_name(name)


def series_colour(path: str) -> tuple[int, int, int]:
    """The colour of an entity's series: from its plot, else a palette entry fixed by the name."""
    if path in _SERIES_COLOURS:
        return _SERIES_COLOURS[path]
    return PALETTE[sum(path.encode()) % len(PALETTE)]


# -- colours of the 3-D scene (also listed in /meta/about) ---------------------------------------
RIGHT_WING_COLOUR = (70, 130, 220)
LEFT_WING_COLOUR = (220, 90, 90)
HULL_COLOUR = (205, 205, 215)
TAIL_COLOUR = (240, 160, 40)
SURFACE_COLOUR = (40, 200, 200)    # control surfaces (surfaces mode), deflected per sample
LIFT_COLOUR = (60, 200, 90)
DRAG_COLOUR = (235, 70, 70)
WIND_COLOUR = (90, 170, 250)
TETHER_COLOUR = (170, 170, 170)
TRAIL_COLOUR = (190, 110, 240)
LOAD_POINT_COLOUR = (255, 220, 0)
SCALE_COLOUR = (235, 235, 235)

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
    a kite marker of constant screen size, labels only on the kite and winch) beside the **view from the winch**
    (``/winch_view``: the planned path, the flown trail and the kite as a camera at the ground station looking
    along the initial tether sees them, :func:`kite_exudyn.frames.winch_view`; a crosswind figure eight face-on,
    which the side view sees edge-on), the **kite close-up**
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
    winch = rrb.Spatial2DView(name="view from the winch, along the tether (m at the start's range)",
                              origin="/winch_view")
    about = rrb.TextDocumentView(name="about these views", origin="/meta/about")
    plots = [rrb.Vertical(*[plot_view(name, paths, legend, y_range=power_range_W if name == "power [W]" else None)
                            for name, paths, legend in column]) for column in SIM_PLOTS]
    return rrb.Blueprint(
        rrb.Horizontal(rrb.Vertical(rrb.Horizontal(overview, winch), close_up, about, row_shares=[3, 4, 1.2]),
                       rrb.Horizontal(*plots), column_shares=[2, 3.6]),
        *panels(timeline="sim_time"))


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
