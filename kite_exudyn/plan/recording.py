"""The rerun recording of a planner run: the SCP iterations and the planned cycle.

Entry points: :class:`PlannerRecorder` (``iteration`` and ``plan_time`` timelines), :func:`planner_blueprint`,
:func:`node_power_W` (the tether power at the plan's nodes).
"""

from __future__ import annotations


import math
from pathlib import Path
from typing import Mapping

import numpy as np

from ..comparison import PAPER
from ..frames import winch_view
from ..tether import radial_power_W
from ..output.rerun import MARKER_COLOUR, PALETTE, Recorder, panels, plot_view

__all__ = ['PlannerRecorder', 'planner_blueprint', 'node_power_W']


def planner_blueprint(tab: str = "plan", timeline: str = "plan_time", path_centre_m=None, path_size_m: float = 300.0,
                      winch_view: bool = False):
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
    time panel starts on ``timeline`` and the matching ``tab`` is shown. ``winch_view`` (a crosswind plan): a third
    path view, the **view from the winch** (``/planner/winch``: the paths as a camera at the ground station looking
    along the initial tether sees them, :func:`kite_exudyn.frames.winch_view`; the y-z view sees a figure eight
    edge-on), and a bank φ plot in the plan tab.
    """
    import rerun.blueprint as rrb
    final = rrb.Grid(
        plot_view("pitch θ [deg]", ["/planner/final/theta_deg"]),
        plot_view("tether tension T [N]", ["/planner/final/tension_N"]),
        plot_view("angle of attack α [deg]", ["/planner/final/alpha_deg"]),
        plot_view("power P = T ṙ [W]", ["/planner/final/power_W"]),
        *([plot_view("bank φ [deg]", ["/planner/final/bank_deg"])] if winch_view else []),
        grid_columns=2, name="plan (timeline plan_time)")
    conv = rrb.Grid(
        plot_view("best feasible energy so far [J]", ["/planner/energy/best_feasible_J", "/planner/energy/paper_J"],
              "RightBottom"),
        plot_view("net energy, every iterate [J]", ["/planner/energy/energy_J", "/planner/energy/paper_J"], "RightBottom"),
        plot_view("log10 constraint violation", ["/planner/violation_log10"]),
        plot_view("trust radius", ["/planner/trust_radius"]),
        plot_view("subproblem time [s]", ["/planner/subproblem_s"]),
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
            (rrb.Vertical(path2d, rrb.Spatial2DView(name="view from the winch, along the tether [m at the start's range]",
                                                    origin="/planner/winch"), path3d, row_shares=[2, 3, 2])
             if winch_view else rrb.Vertical(path2d, path3d, row_shares=[3, 2])),
            rrb.Vertical(rrb.Tabs(final, conv, active_tab=0 if tab == "plan" else 1),
                         rrb.TextDocumentView(name="summary", origin="/planner/final/summary"),
                         row_shares=[6, 1]),
            column_shares=[1, 1.25]),
        *panels(timeline=timeline))


# -- planner ----------------------------------------------------------------------------------------

def _nice_step(span: float, ticks: int = 6) -> float:
    """A 1-2-5 x 10^k step giving about ``ticks`` intervals over ``span``."""
    raw = max(float(span), 1e-9) / ticks
    mag = 10.0 ** math.floor(math.log10(raw))
    return next(m * mag for m in (1.0, 2.0, 5.0, 10.0) if m * mag >= raw * (1 - 1e-9))


def node_power_W(traj: Mapping) -> np.ndarray:
    """P = T (y ẏ + z ż) / |r| at the trajectory nodes [W] (SPEC §7)."""
    r = np.stack([np.asarray(traj["y_m"], float), np.asarray(traj["z_m"], float)], axis=-1)
    v = np.stack([np.asarray(traj["ydot_m_s"], float), np.asarray(traj["zdot_m_s"], float)], axis=-1)
    return radial_power_W(traj["tension_N"], r, v)


class PlannerRecorder(Recorder):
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
        self.paper_energy_J = PAPER["plan_energy_J"]
        self._best_feasible_J = -math.inf
        self._crosswind = False
        self._toward: np.ndarray | None = None       # the winch view's direction: the first path's start

    def _blueprint(self):
        if self._first_path is None:
            return planner_blueprint(winch_view=self._crosswind)
        return planner_blueprint(path_centre_m=self._first_path[0], path_size_m=self._first_path[1],
                                 winch_view=self._crosswind)

    def _winch(self, x, y, z) -> np.ndarray:
        """The path (x, y, z) in the 2-D view from the winch (screen y down: up is -v)."""
        p = np.column_stack([x, y, z])
        if self._toward is None:
            self._toward = p[0].copy()
        uv = winch_view(p, self._toward)
        return np.column_stack([uv[:, 0], -uv[:, 1]])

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
            self._crosswind = info.get("pattern") == "crosswind" or "x_m" in info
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
        x = np.asarray(info["x_m"], float) if "x_m" in info else np.zeros_like(y)
        rec.log("/planner/path", rr.LineStrips3D(strips=[np.column_stack([x, y, z])],
                                                 colors=[[120, 120, 220]], radii=rr.Radius.ui_points(1.5)))
        if self._crosswind and y.size:
            rec.log("/planner/winch/iteration", rr.LineStrips2D([self._winch(x, y, z)], colors=[[120, 150, 255]],
                                                                radii=rr.Radius.ui_points(1.5), draw_order=3.0,
                                                                labels=[f"iteration {self._seq}"]))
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

    def log_final(self, trajectory: Mapping, paper_energy_J: float = PAPER["plan_energy_J"]) -> None:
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
        x = np.asarray(trajectory["x_m"], float) if trajectory.get("x_m") is not None else np.zeros_like(y)
        rec.log("/planner/final/path", rr.LineStrips3D(strips=[np.column_stack([x, y, z])],
                                                       colors=[[30, 200, 70]], radii=rr.Radius.ui_points(2.5)),
                static=True)
        if self._crosswind or np.any(x != 0.0):
            w = self._winch(x, y, z)
            rec.log("/planner/winch/final", rr.LineStrips2D([w], colors=[[30, 200, 70]], radii=rr.Radius.ui_points(2.5),
                                                            draw_order=4.0), static=True)
            rec.log("/planner/winch/marks", rr.LineStrips2D(
                [[[-10.0, 0.0], [10.0, 0.0]], [[0.0, -10.0], [0.0, 10.0]], [[w[:, 0].min(), w[:, 1].max() + 20.0],
                                                                              [w[:, 0].min() + 100.0, w[:, 1].max() + 20.0]]],
                colors=[[200, 200, 200]], radii=rr.Radius.ui_points(1.0), labels=["", "start direction", "100 m"],
                show_labels=True, draw_order=1.0), static=True)
            if w.shape[0] == t.shape[0]:
                rec.send_columns("/planner/winch/kite", indexes=[rr.TimeColumn("plan_time", duration=t)],
                                 columns=rr.Points2D.columns(positions=w).partition([1] * len(t)))
                rec.log("/planner/winch/kite", rr.Points2D.from_fields(colors=MARKER_COLOUR,
                                                                       radii=rr.Radius.ui_points(6.0), draw_order=5.0),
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
        if trajectory.get("bank_rad") is not None:
            series["bank_deg"] = ("φ [deg]", np.degrees(np.asarray(trajectory["bank_rad"], float)))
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
            rec.log("/planner/yz/kite", rr.Points2D.from_fields(colors=MARKER_COLOUR, radii=rr.Radius.ui_points(6.0),
                                                                draw_order=5.0), static=True)
            rec.send_columns("/planner/final/kite", indexes=idx[:1], columns=rr.Points3D.columns(
                positions=np.column_stack([x, y, z])).partition([1] * len(t)))
            rec.log("/planner/final/kite", rr.Points3D.from_fields(colors=MARKER_COLOUR, radii=rr.Radius.ui_points(6.0)),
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
