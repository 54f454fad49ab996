"""Flying a three-dimensional crosswind plan on the high-fidelity kiteplane, and measuring the flight.

Entry points: :func:`fly_crosswind` (plan -> 1- and N-cycle flights with gusts, metrics, figures, the comparison
rows) -> :class:`CrosswindFlights`; :func:`flight_metrics` (tracking errors, tension overshoot, energy per cycle of
one flight against its plan); :func:`flight_model` (the model started in the plan's initial attitude);
:func:`comparison_rows` / :func:`format_rows` (the table with the planar result
beside the crosswind one); :func:`planned_path` (the plan's path between its nodes); :func:`flown_bank_alpha`
(the planner's bank and angle of attack of a flown attitude).

This is the library the command layer calls for ``kite-exudyn run --pattern crosswind``::

    from .. import load_model
    from .crosswind import fly_crosswind, format_rows
    from optim import plan
    model = load_model()
    planar, cw = plan(model), plan(model, pattern="crosswind")    # or plan_crosswind(model, planar_plan=planar)
    res = fly_crosswind(model, cw, planar=planar, cycles=3, seed=0, logs_dir="logs")
    print(format_rows(res.rows))                                  # res.summary, res.figures, res.run_dir

The simulator flies a crosswind trajectory file as it is (:func:`kite_exudyn.simulate` with the trajectory's
roll, pitch, yaw and tension per node, :class:`kite_exudyn.schedule.Schedule`): the DCM PID tracks the planned
body attitude C_fa = C_2(roll) C_1(pitch) C_3(yaw) and the winch applies the planned force; nothing closes a loop
on the path. What is measured (:func:`flight_metrics`):

- attitude tracking: the angle of C_fa C_da^T between the flown and the commanded attitude (rad);
- bank: the flown attitude's bank about the apparent wind in the planner's definition (:func:`flown_bank_alpha`,
  :mod:`optim.pointmass3d`) against the planned bank;
- path: distance between the flown fuselage centre and the planned path (cubic Hermite between the plan's nodes,
  its positions and velocities) at the same time in the cycle, per cycle; the paid-out tether length at every
  cycle end (the drift of the open-loop flight);
- tension: the peak tension at the kite above the winch-force limit T_max, and why: the tether is a spring-damper
  between the kite and a drum of mass m_t, m_t s'' = f - T_w (:mod:`kite_exudyn.tether`), so the tension at the
  kite exceeds the winch force by exactly the drum's inertial force m_t s''; the metrics give that force at the
  peak and the largest residual of the drum law in the sampled channels (a check of the flight, not a fit);
- power: average net power of the flight and of each cycle against the plan's.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from optim import Trajectory, read_trajectory, write_trajectory
from optim.pointmass3d import flown_bank_alpha

from ..frames import dcm_from_euler
from ..trajectory import planned_path

from ..executor import FlightExecutor
from ..channels import read_channels
from ..energy import running_trapezoid
from .figures import render_run
from .main import MainJobResult
from ..params import Model
from ..plan.stage import plan_stage
from ..reporting import ProgressLines, progress
from ..runs import new_run, provenance
from ..schedule import Schedule
from ..flight.simulate import FlightCallbacks, simulate

__all__ = ["CrosswindFlights", "fly_crosswind", "flight_model", "flight_metrics", "comparison_rows", "format_rows",
           "planned_path",
           "flown_bank_alpha", "attitude_error_rad"]


def attitude_error_rad(C_fa, C_da) -> np.ndarray:
    """attitude_error_rad(C_fa[..., 3, 3], C_da[..., 3, 3]) -> angle (rad) of the rotation C_fa C_da^T.

    The angle from the trace, acos((tr C_fd - 1)/2), switched to asin(|(C_fd - C_fd^T)^v|) below 0.1 rad, where
    the trace form loses digits (cancellation in 1 - cos); the two agree to rounding there.
    """
    C = np.einsum("...ij,...kj->...ik", np.asarray(C_fa, float), np.asarray(C_da, float))
    c = np.clip(0.5 * (np.trace(C, axis1=-2, axis2=-1) - 1.0), -1.0, 1.0)
    v = 0.5 * np.stack([C[..., 2, 1] - C[..., 1, 2], C[..., 0, 2] - C[..., 2, 0], C[..., 1, 0] - C[..., 0, 1]], -1)
    s = np.linalg.norm(v, axis=-1)
    return np.where(c > math.cos(0.1), np.arcsin(np.clip(s, 0.0, 1.0)), np.arccos(c))


# -- one flight against its plan -------------------------------------------------------------------------
def flight_metrics(channels: dict, traj, model, summary: dict | None = None) -> dict:
    """flight_metrics(channels, traj, model, summary=None) -> dict: one flight measured against its plan.

    ``channels``: a flight's channels (:func:`kite_exudyn.channels.read_channels`); ``traj``: the
    :class:`optim.Trajectory` it flew; ``model``: the flown model (tether mass and the winch-force limit). Keys
    (units in the names): ``plan_average_power_W``, ``average_net_power_W``, ``fraction_of_plan``,
    ``energy_per_cycle_J``; ``attitude_error_rad`` {max, rms, p95}; ``bank_error_rad`` {rms, max} (samples with
    an apparent wind of at least 1 m/s); ``path_error_m`` per cycle {max, rms}; ``tether_length_at_cycle_end_m``
    (first entry: the start); ``peak_tension_N``, ``peak_tension_time_s``, ``tension_overshoot_N`` (peak minus
    T_max, >= 0), ``winch_force_at_peak_N``, ``drum_inertia_at_peak_N`` (m_t s'' there, s'' from the sampled
    reel-out speed), ``drum_law_residual_N`` {max, p99} (|f - T_w - m_t s''| over the samples: central differences
    of the 50 Hz reel-out speed, so it carries their O(dt^2 s'''') error, largest where the commands
    have kinks or jumps: the nodes, the cycle wraps).
    """

    t = np.asarray(channels["time_s"], float)
    cyc = float(traj.t_s[-1] - traj.t_s[0])
    out: dict = {"duration_s": float(t[-1]) if len(t) else 0.0, "plan_average_power_W": float(traj.average_power_W)}
    if summary is not None:
        out.update(status=summary.get("status"), message=summary.get("message"), wall_s=summary.get("wall_s"),
                   run_dir=summary.get("run_dir"))
    if len(t) < 3 or t[-1] <= 0:                  # a flight that stopped at once: nothing to measure
        out.update(cycles=0, average_net_power_W=0.0, fraction_of_plan=0.0, energy_per_cycle_J=[])
        return out
    n_cycles = max(1, int(math.ceil(t[-1] / cyc - 1e-6)))
    out["cycles"] = n_cycles
    e = np.asarray(channels["e_net_J"], float) if "e_net_J" in channels else running_trapezoid(
        t, np.asarray(channels["p_net_W"], float))
    out["average_net_power_W"] = float(e[-1] / t[-1]) if t[-1] > 0 else 0.0
    out["fraction_of_plan"] = out["average_net_power_W"] / out["plan_average_power_W"] if traj.average_power_W else None
    ends = [min(c * cyc, t[-1]) for c in range(n_cycles + 1)]
    out["energy_per_cycle_J"] = [float(np.interp(b, t, e) - np.interp(a, t, e)) for a, b in zip(ends[:-1], ends[1:])]
    # attitude: flown C_fa (from the Euler channels: C_fa = C_2(roll) C_1(pitch) C_3(yaw), exact up to rounding)
    # against the commanded C_da of the same schedule the flight used
    C = dcm_from_euler(channels["roll_rad"], channels["pitch_rad"], channels["yaw_rad"])
    sched = Schedule.from_trajectory(traj, periodic=True)
    rpy = np.array([sched.at(tk)[:3] for tk in t])
    err = attitude_error_rad(C, dcm_from_euler(rpy[:, 0], rpy[:, 1], rpy[:, 2]))
    out["attitude_error_rad"] = {"max": float(err.max()), "rms": float(np.sqrt(np.mean(err ** 2))),
                                 "p95": float(np.percentile(err, 95))}
    # bank about the apparent wind, the planner's definition
    v_rel = np.column_stack([channels["v_x_m_s"] - channels["wind_x_m_s"], channels["v_y_m_s"] - channels["wind_y_m_s"],
                             channels["v_z_m_s"] - channels["wind_z_m_s"]])
    ok = np.hypot(v_rel[:, 0], v_rel[:, 1]) >= 1.0          # wings level is defined for a non-vertical wind
    bank, _ = flown_bank_alpha(C[ok], v_rel[ok])
    tc = traj.t_s[0] + np.mod(t[ok] - traj.t_s[0], cyc)
    db = np.angle(np.exp(1j * (bank - np.interp(tc, traj.t_s, traj.bank_rad))))     # wrapped to (-pi, pi]
    out["bank_error_rad"] = {"rms": float(np.sqrt(np.mean(db ** 2))) if db.size else None,
                             "max": float(np.max(np.abs(db))) if db.size else None}
    # path against the plan, per cycle; tether length at the cycle ends
    r = np.column_stack([channels["r_x_m"], channels["r_y_m"], channels["r_z_m"]])
    d = np.linalg.norm(r - planned_path(traj, t), axis=1)
    per = []
    for a, b in zip(ends[:-1], ends[1:]):
        m = (t >= a - 1e-9) & (t <= b + 1e-9)
        per.append({"max": float(d[m].max()), "rms": float(np.sqrt(np.mean(d[m] ** 2)))})
    out["path_error_m"] = per
    if "tether_length_m" in channels:
        out["tether_length_at_cycle_end_m"] = [float(np.interp(b, t, channels["tether_length_m"])) for b in ends]
    # tension: peak above the winch-force limit, and the drum law f - T_w = m_t s'' behind it
    T, Tw = np.asarray(channels["tension_N"], float), np.asarray(channels["winch_force_N"], float)
    sdd = np.gradient(np.asarray(channels["reel_out_speed_m_s"], float), t)
    inertia = model.tether.mass_kg * sdd
    k = int(np.argmax(T))
    Tmax = float(model.optimisation.tension_max_N)
    out.update(peak_tension_N=float(T[k]), peak_tension_time_s=float(t[k]), tension_max_N=Tmax,
               tension_overshoot_N=max(0.0, float(T[k]) - Tmax), winch_force_at_peak_N=float(Tw[k]),
               drum_inertia_at_peak_N=float(inertia[k]),
               drum_law_residual_N={"max": float(np.max(np.abs((T - Tw - inertia)[1:-1]))),
                                    "p99": float(np.percentile(np.abs((T - Tw - inertia)[1:-1]), 99))})
    return out


# -- the comparison table ----------------------------------------------------------------------------------
def comparison_rows(crosswind_plan: dict, flights: dict[int, dict], planar_plan: dict | None = None,
                    planar_flights: dict[int, dict] | None = None) -> list[dict]:
    """comparison_rows(crosswind_plan, flights, planar_plan=None, planar_flights=None) -> rows.

    ``crosswind_plan``/``planar_plan``: plan summaries (``energy_J``, ``average_power_W``, ``wall_s``, for the
    crosswind one also ``power_bound_W``, ``fraction_of_bound``, ``steady_cycle_estimate_W``); ``flights``:
    {cycles: :func:`flight_metrics` dict}. Each row: quantity, crosswind value, planar value (or None), unit.
    """
    rows = []

    def add(q, cw, pl, unit):
        rows.append({"quantity": q, "crosswind": cw, "planar": pl, "unit": unit})

    pp = planar_plan or {}
    add("plan: net energy per cycle", crosswind_plan.get("energy_J"), pp.get("energy_J"), "J")
    add("plan: average power", crosswind_plan.get("average_power_W"), pp.get("average_power_W"), "W")
    if crosswind_plan.get("power_bound_W") is not None:
        add("plan: physical bound T_max U(z_max)", crosswind_plan["power_bound_W"], pp.get("power_bound_W"), "W")
        add("plan: fraction of the bound", crosswind_plan.get("fraction_of_bound"), pp.get("fraction_of_bound"), "")
    if crosswind_plan.get("steady_cycle_estimate_W") is not None:
        add("plan: steady two-phase cycle estimate", crosswind_plan["steady_cycle_estimate_W"], None, "W")
    add("plan: wall time", crosswind_plan.get("wall_s"), pp.get("wall_s"), "s")
    pf = planar_flights or {}
    for c in sorted(flights):
        f, g = flights[c], pf.get(c, {})
        label = f"{c} cycle{'s' if c > 1 else ''}"
        add(f"{label}: average net power", f.get("average_net_power_W"), g.get("average_net_power_W"), "W")
        add(f"{label}: fraction of the plan", f.get("fraction_of_plan"), g.get("fraction_of_plan"), "")
        add(f"{label}: peak tension", f.get("peak_tension_N"), g.get("peak_tension_N"), "N")
        add(f"{label}: tension overshoot above T_max", f.get("tension_overshoot_N"), g.get("tension_overshoot_N"), "N")
        add(f"{label}: attitude error, rms", _deg(f.get("attitude_error_rad", {}).get("rms")),
            _deg(g.get("attitude_error_rad", {}).get("rms")), "deg")
        pe = f.get("path_error_m") or []
        add(f"{label}: path error, largest", max((p["max"] for p in pe), default=None),
            max((p["max"] for p in g.get("path_error_m") or []), default=None), "m")
        add(f"{label}: wall time", f.get("wall_s"), g.get("wall_s"), "s")
    return rows


def _deg(v):
    return None if v is None else math.degrees(v)


def format_rows(rows: list[dict]) -> str:
    """The rows of :func:`comparison_rows` as a plain-text table (crosswind, planar, ratio)."""
    head = ("quantity", "crosswind", "planar", "ratio")

    def fmt(v, unit):
        if v is None:
            return "n/a"
        if unit == "":
            return f"{100 * v:.1f} %"
        return f"{v:.1f} {unit}" if abs(v) < 1e4 else f"{v:.0f} {unit}"

    body = []
    for r in rows:
        cw, pl = r["crosswind"], r["planar"]
        ratio = f"{cw / pl:.2f}" if cw is not None and pl not in (None, 0) and r["unit"] in ("J", "W") else ""
        body.append((r["quantity"], fmt(cw, r["unit"]), fmt(pl, r["unit"]), ratio))
    w = [max(len(x[i]) for x in [head] + body) for i in range(4)]
    lines = ["  ".join(h.ljust(w[i]) for i, h in enumerate(head)), "  ".join("-" * x for x in w)]
    return "\n".join(lines + ["  ".join(c.ljust(w[i]) for i, c in enumerate(row)) for row in body])


# -- flying it ---------------------------------------------------------------------------------------------
@dataclass
class CrosswindFlights:
    """Result of :func:`fly_crosswind`: ``summary`` (also written as the parent folder's summary.json),
    ``rows`` (:func:`comparison_rows`), ``metrics`` {cycles: :func:`flight_metrics`}, ``figures`` (paths),
    ``run_dir`` (the parent run folder), ``planar_metrics`` {cycles: ...} of the planar flights (if flown)."""

    summary: dict
    rows: list
    metrics: dict
    figures: list = field(default_factory=list)
    run_dir: Path | None = None
    planar_metrics: dict = field(default_factory=dict)

    def to_json(self) -> dict:
        return dict(self.summary)


def flight_model(model, traj):
    """flight_model(model, traj) -> the model with its initial attitude set to the plan's at t = 0.

    A plan starts at rest at the model's initial position, in its own attitude at t = 0 (the pitch theta(0)
    and bank phi(0) the optimiser chose, e.g. roll -27 deg, pitch -18 deg, yaw -9 deg); the simulator starts
    the kite in the model's initial attitude (the paper's: level, nose to +y). A step of tens of degrees
    between the two at t = 0 throws the DCM PID (k_p = 40 kN m/rad on a 1 kg kite) into a torque that Newton's
    first iterate cannot follow: such a flight fails in its first step (measured: 'wind shear: height
    z = -1.1e5 m' at t = 2 ms; the planar plans' pure pitch steps of up to 20 deg have flown). Flying from the
    planned initial attitude starts the flight in the plan's initial state.
    """
    return model.replace(initial__roll_rad=float(traj.roll_rad[0]), initial__pitch_rad=float(traj.pitch_rad[0]),
                         initial__yaw_rad=float(traj.yaw_rad[0]))


def _fly(job):
    """Worker: one flight stage (runs in its own process): (model, traj, cycles, seed, parent, stage, record,
    duration_s) -> the flight's summary as a dict; a progress line every 10 s on stderr."""
    model, traj, cycles, seed, parent, stage, record, duration_s = job
    lines = ProgressLines(f"crosswind: {stage}")
    res = simulate(model, trajectory=traj, cycles=cycles, seed=seed, parent=parent, stage=stage, record=record,
                   duration_s=duration_s, callbacks=FlightCallbacks(progress=lines, warning=lines.warning),
                   recording_process=False)         # the flights fill both cores: record in place
    return res.summary.to_json()


def _plan_summary(p) -> dict:
    """The fields of a plan (an optim.PlanResult, a trajectory dict or a plan summary) the table needs."""
    if p is None:
        return {}
    d = p.to_json() if hasattr(p, "to_json") else dict(p)
    keys = ("energy_J", "average_power_W", "wall_s", "power_bound_W", "fraction_of_bound", "steady_cycle_estimate_W",
            "max_height_m", "status", "start", "iterations", "pattern")
    return {k: d.get(k) for k in keys if k in d}


def fly_crosswind(model, plan, *, planar=None, cycles: int = 3, seed: int = 0, logs_dir: str | Path = "logs",
                  parent=None, record: bool = True, figures: bool = True, workers: int = 2,
                  duration_s: float | None = None, fly_planar: bool = False, log=None) -> CrosswindFlights:
    """fly_crosswind(model, plan, planar=None, cycles=3, seed=0, logs_dir='logs', ...) -> CrosswindFlights

    Fly a crosswind ``plan`` (an :class:`optim.PlanResult` with pattern 'crosswind', or an
    :class:`optim.Trajectory`) on the high-fidelity ``model`` for 1 and ``cycles`` cycles with gusts (``seed``),
    each a stage folder ``fly_1cycle/``, ``fly_<N>cycles/`` of one parent run folder (``parent``, a
    :class:`kite_exudyn.runs.RunDir`, or a new one under ``logs_dir``) that also gets ``crosswind_trajectory.json``, the
    figures (``figures/<stage>/``: the paper's set and the crosswind set of
    :func:`kite_exudyn.flight.figures.render_crosswind`) and ``summary.json`` with the comparison rows. ``planar``: the
    planar plan (PlanResult or summary) for the table's planar column; with ``fly_planar`` (and a planar
    PlanResult or Trajectory) it is flown too, 1 and ``cycles`` cycles in stages ``planar_fly_1cycle/``,
    ``planar_fly_<N>cycles/`` (from the model's own initial state, as the main job flies it), so the table
    has the planar flights of the same run beside. The flights run side by side in ``workers`` processes (1:
    one after the other in this process). ``duration_s`` shortens each cycle (tests). ``log``: a function of
    one string for progress lines (default: none). The crosswind flights start at rest in the plan's initial
    attitude (:func:`flight_model`), as the plan does.
    """

    say = log or (lambda s: None)
    t_start = time.perf_counter()
    run = parent if parent is not None else new_run(logs_dir, kind="crosswind")
    # the flown plan at the top as crosswind_trajectory.json (each flight stage keeps its own trajectory.json;
    # not trajectory.json here, so that ``kite-exudyn figures`` of this folder descends into the stages)
    if isinstance(plan, Trajectory):
        traj, plan_d = plan, _plan_summary(plan.to_dict())
        write_trajectory(run.file("crosswind_trajectory.json"), traj.to_dict())
    else:
        plan_d = _plan_summary(plan)
        write_trajectory(run.file("crosswind_trajectory.json"), plan.to_json())
        traj = read_trajectory(run.file("crosswind_trajectory.json"))
    if traj.pattern != "crosswind":
        raise ValueError(f"plan: expected a crosswind plan (pattern 'crosswind'), got pattern {traj.pattern!r}")
    counts = [1, cycles] if cycles > 1 else [1]

    def stage(c, prefix=""):
        return f"{prefix}fly_{c}cycle{'s' if c > 1 else ''}"

    fm = flight_model(model, traj)
    dur = (lambda c: None if duration_s is None else duration_s * c)
    jobs = [(fm, traj, c, seed, run, stage(c), record, dur(c)) for c in counts]
    planar_traj = None
    if fly_planar and planar is not None and not isinstance(planar, dict):
        if isinstance(planar, Trajectory):
            planar_traj = planar
        else:
            write_trajectory(run.file("planar_trajectory.json"), planar.to_json())
            planar_traj = read_trajectory(run.file("planar_trajectory.json"))
        jobs += [(model, planar_traj, c, seed, run, stage(c, "planar_"), record, dur(c)) for c in counts]
    summaries = {}
    say(f"crosswind: flying 1{f' and {cycles}' if cycles > 1 else ''} cycle(s) of the crosswind plan "
        f"({traj.average_power_W:.0f} W planned){' and of the planar plan' if planar_traj is not None else ''}, "
        f"seed {seed}")
    if workers >= 2 and len(jobs) > 1:

        def done(job, s, error):
            if error is not None:
                raise RuntimeError(f"{job[5]}: {type(error).__name__}: {error}")
            summaries[job[5]] = s

        with FlightExecutor(workers=min(workers, len(jobs))) as ex:
            ex.run(_fly, jobs, done, keys=[j[5] for j in jobs])
    else:
        for job in jobs:
            summaries[job[5]] = _fly(job)
    metrics, planar_metrics = {}, {}
    for job in jobs:
        name, c, tr = job[5], job[2], job[1]
        s = summaries[name]
        m = flight_metrics(read_channels(Path(s["run_dir"]) / "channels.parquet"), tr, model, s)
        (planar_metrics if name.startswith("planar_") else metrics)[c] = m
        say(f"crosswind: {name}: {s['status']} {s['message']}, {m['average_net_power_W']:.0f} W "
            f"({100 * (m['fraction_of_plan'] or 0):.1f} % of the plan), peak tension "
            f"{m.get('peak_tension_N', float('nan')):.1f} N, {s['wall_s']:.1f} s wall")
    planar_d = _plan_summary(planar)
    rows = comparison_rows(plan_d, metrics, planar_d or None, planar_metrics or None)
    figs = []
    if figures:
        for job in jobs:
            s = summaries[job[5]]
            figs += [str(p) for p in render_run(Path(s["run_dir"]), run.path / "figures" / job[5])]
    status = "completed" if all(s["status"] == "completed" for s in summaries.values()) else "failed"
    summary = {"run_id": run.run_id, "run_dir": str(run.path), "status": status, "pattern": "crosswind", "seed": seed,
               "cycles": cycles, "plan": plan_d, "planar_plan": planar_d or None,
               "flights": {stage(c): m for c, m in metrics.items()},
               "planar_flights": {stage(c, "planar_"): m for c, m in planar_metrics.items()} or None,
               "comparison": rows, "figures": figs,
               "recordings": {name: str(Path(s["run_dir"]) / "recording.rrd") for name, s in summaries.items()
                              if record and (Path(s["run_dir"]) / "recording.rrd").is_file()},
               "wall_s": time.perf_counter() - t_start, **provenance(model, seed)}
    run.write_summary(summary)
    return CrosswindFlights(summary=summary, rows=rows, metrics=metrics, figures=figs, run_dir=run.path,
                            planar_metrics=planar_metrics)


def run_crosswind_job(model: Model, *, seed: int = 0, cycles: int = 3, segments: int | None = None,
                      logs_dir: str | Path = "logs", record: bool = True, fly_duration_s: float | None = None,
                      log=progress) -> MainJobResult:
    """run_crosswind_job(model, seed=0, cycles=3, ...) -> MainJobResult (``kite-exudyn run --pattern crosswind``)

    Plan the planar cycle (stage ``plan/``) and the 3-D crosswind cycle from it (``plan_crosswind/``), then fly
    both 1 and ``cycles`` cycles with gusts (``fly_*``, ``planar_fly_*``: :func:`kite_exudyn.jobs.crosswind.fly_crosswind`,
    the crosswind flights from the plan's initial attitude), with the figures and the comparison table of the
    crosswind result beside the planar one (``summary["comparison"]``, :func:`kite_exudyn.jobs.crosswind.format_rows`).
    """
    t0 = time.perf_counter()
    parent = new_run(logs_dir, kind="run-crosswind")
    parent.copy_model(model)
    stages, walls, status, message = {}, {}, "completed", ""
    summary: dict = {}
    try:
        log("run: [1/3] planning the planar cycle (SCP, cvxpy) ...")
        planar, stages["plan"] = plan_stage(model, new_run(kind="plan", parent=parent), segments=segments,
                                            record=record)
        walls["plan"] = time.perf_counter() - t0
        log(f"run:       {planar.status}: {planar.energy_J / 1000:.2f} kJ ({planar.average_power_W:.0f} W)")
        log("run: [2/3] planning the crosswind cycle from it ...")
        t1 = time.perf_counter()
        cw, stages["plan_crosswind"] = plan_stage(model, new_run(kind="plan_crosswind", parent=parent),
                                                  segments=segments, record=record, pattern="crosswind",
                                                  planar_plan=planar)
        walls["plan_crosswind"] = time.perf_counter() - t1
        log(f"run:       {cw.status}: {cw.energy_J / 1000:.2f} kJ ({cw.average_power_W:.0f} W, "
            f"{cw.energy_J / planar.energy_J:.2f} x planar)")
        for res in (planar, cw):
            if res.status not in ("optimal", "max_iterations"):
                raise RuntimeError(f"planner ended with status {res.status}: {res.message}")
        log(f"run: [3/3] flying both plans 1 and {cycles} cycles (seed {seed}, two processes) ...")
        t1 = time.perf_counter()
        flights = fly_crosswind(model, cw, planar=planar, cycles=cycles, seed=seed, parent=parent, record=record,
                                duration_s=fly_duration_s, fly_planar=True, log=log)
        walls["flights and figures"] = time.perf_counter() - t1
        summary = dict(flights.summary)
        status = summary["status"]
        if status != "completed":
            message = "; ".join(f"{k}: {v['status']} {v['message']}" for k, v in
                                {**summary["flights"], **(summary["planar_flights"] or {})}.items()
                                if v.get("status") != "completed")
    except KeyboardInterrupt:
        status, message = "interrupted", "interrupted by the user"
    except Exception as exc:      # a stage failed: keep what finished, say what did not
        status, message = "failed", f"{type(exc).__name__}: {exc}"
    summary.update({"run_id": parent.run_id, "run_dir": str(parent.path), "status": status, "message": message,
                    "pattern": "crosswind", "seed": seed, "cycles": cycles, "stages": stages,
                    "wall_s_per_stage": walls, "wall_s": time.perf_counter() - t0})
    summary.setdefault("comparison", [])
    parent.write_summary(summary)
    return MainJobResult(summary, parent.path)
