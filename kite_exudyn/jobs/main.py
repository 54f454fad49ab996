"""The main job (``kite-exudyn run``) — plan the pumping cycle, fly it 1 and N cycles, record, draw, compare.

Entry point: :func:`run_main_job` -> :class:`MainJobResult` (what ``kite-exudyn run`` calls; usable from a script).

One parent folder ``logs/<run-id>/`` holds a stage folder per step (``plan/``, ``fly_1cycle/``,
``fly_<N>cycles/``), each a complete run folder of its own (summary, channels or trajectory, recording), the
paper's figures under ``figures/``, and a combined ``summary.json`` with the comparison table
(:mod:`kite_exudyn.comparison`). The two flights run in two worker processes at once (the machine has two cores)
on the campaigns' executor (:class:`kite_exudyn.executor.FlightExecutor`). A stage that finished stays valid
if a later one fails or is interrupted; the combined summary says which. Prints the comparison with the paper
(SPEC §10) and the wall time of each stage; exit status 0 when every stage completed, 1 when a stage failed,
130 when interrupted.
"""

from __future__ import annotations


import time
from dataclasses import dataclass
from pathlib import Path

from ..executor import FlightExecutor
from ..comparison import comparison_rows, protocol_rows
from .figures import render_run
from ..plan.identification import identify, write_identified_model
from ..params import Model
from ..plan.stage import plan_stage
from ..reporting import ProgressLines
from ..runs import RunResult, new_run, provenance
from ..flight.simulate import FlightCallbacks, simulate
from ..reporting import progress

__all__ = ['MainJobResult', 'run_main_job']


@dataclass
class MainJobResult(RunResult):
    """The main job's combined summary (``summary.json`` of the parent folder) and that folder;
    ``raise_for_status()``: self when every stage completed."""

    summary: dict
    run_dir: Path


def _fly(args):
    """Worker: one flight stage (runs in its own process); a progress line every 10 s on stderr."""
    model, traj, cycles, seed, parent, stage, record, duration_s = args[:8]
    tracking = args[8] if len(args) > 8 else "none"
    lines = ProgressLines(f"run:       {stage}")
    res = simulate(model, trajectory=traj, cycles=cycles, seed=seed, parent=parent, stage=stage, record=record,
                   duration_s=duration_s, callbacks=FlightCallbacks(progress=lines, warning=lines.warning),
                   tracking=tracking, recording_process=False)     # the flights fill both cores: record in place
    return res.summary.to_json()


#: the main job's identification sweep: fewer points than ``kite-exudyn identify`` (the fit is the paper's form
#: with residuals below 0.1 % on the full sweep; 15 points fix its 4 coefficients), no steady-state check
MAIN_JOB_ALPHAS_DEG = (-3.0, 0.0, 3.0, 6.0, 10.0)
MAIN_JOB_AIRSPEEDS_M_S = (10.0, 20.0, 30.0)


class _MainJob:
    """The stages of one main job and the combined summary they fill in (rewritten after every stage)."""

    def __init__(self, model: Model, seed: int, cycles: int, logs_dir, record: bool, log):
        self.model, self.seed, self.cycles, self.record, self.log = model, seed, cycles, record, log
        self.t_start = time.perf_counter()
        self.parent = new_run(logs_dir, kind="run")
        self.parent.copy_model(model)
        self.walls, self.stages, self.figures, self.message = {}, {}, [], ""
        self.paper_traj = None           # the paper's plan (stage 1): the periodic plan's warm start
        self.summary: dict = {}

    def write(self, status: str) -> None:
        st, n = self.stages, self.cycles
        rows = comparison_rows(st.get("plan"), st.get("fly_1cycle"), st.get(f"fly_{n}cycles"), n)
        protocols = protocol_rows(st, n)
        recs = {k: str(Path(v["run_dir"]) / "recording.rrd") for k, v in st.items()
                if self.record and (Path(v["run_dir"]) / "recording.rrd").is_file()}
        self.summary = {"run_id": self.parent.run_id, "run_dir": str(self.parent.path), "status": status,
                        "message": self.message, "seed": self.seed, "cycles": n, "stages": st, "comparison": rows,
                        "protocols": protocols,
                        "wall_s_per_stage": self.walls, "wall_s": time.perf_counter() - self.t_start,
                        "recordings": recs, "figures": self.figures, **provenance(self.model, self.seed)}
        self.parent.write_summary(self.summary)

    def plan(self, segments, max_iterations):
        """Stage 1: plan the cycle (SCP); returns its trajectory, or raises when the planner failed."""
        self.log("run: [1/4] planning the pumping cycle (SCP, cvxpy) ...")
        t0 = time.perf_counter()
        res, self.stages["plan"] = plan_stage(self.model, new_run(kind="plan", parent=self.parent), method="scp",
                                              segments=segments, max_iterations=max_iterations, record=self.record)
        self.walls["plan"] = time.perf_counter() - t0
        self.log(f"run:       {res.status}: {res.energy_J / 1000:.2f} kJ ({res.average_power_W:.0f} W) "
                 f"in {self.walls['plan']:.1f} s")
        self.write("running")
        if res.status not in ("optimal", "max_iterations"):
            raise RuntimeError(f"planner ended with status {res.status}: {res.message}")
        return res.trajectory

    def plan_closed_loop(self, segments, max_iterations):
        """Stages 1b/1c: identify the planning model on the full kite, plan the periodic cycle on it; returns the
        periodic trajectory (or raises when the planner failed)."""
        self.log("run: [1b] identifying the planning model (virtual wind tunnel) and planning the periodic cycle ...")
        t0 = time.perf_counter()
        run = new_run(kind="identify", parent=self.parent)
        ident = identify(self.model, alphas_deg=MAIN_JOB_ALPHAS_DEG, airspeeds_m_s=MAIN_JOB_AIRSPEEDS_M_S,
                         check_steady_states=False)
        write_identified_model(ident, run.file("identified.toml"), self.model.source, self.model.sha256)
        self.stages["identify"] = {"run_dir": str(run.path), **ident.to_json()}
        run.write_summary(self.stages["identify"])
        self.walls["identify"] = time.perf_counter() - t0
        t1 = time.perf_counter()
        # the periodic run closes the gap x(t1) - x(t0) of its warm start by its buffers: it needs its own
        # iterations (measured: 63 on the default problem), so a cap meant for the paper's plan is raised to 100
        cap = None if max_iterations is None else max(int(max_iterations), 100)
        res, self.stages["plan_periodic"] = plan_stage(
            ident.apply(self.model), new_run(kind="plan_periodic", parent=self.parent), method="scp",
            segments=segments, max_iterations=cap, record=self.record, periodic=True,
            warm_start=self.paper_traj)
        self.walls["plan_periodic"] = time.perf_counter() - t1
        self.log(f"run:       identified C_L = {ident.lift_offset:.4f} + {ident.lift_slope_per_rad:.3f} alpha, C_D = "
                 f"{ident.drag_a:.4f} + {ident.drag_b:.5f} C_L^2 ({self.walls['identify']:.1f} s); periodic plan "
                 f"{res.status}: {res.energy_J / 1000:.2f} kJ in {self.walls['plan_periodic']:.1f} s")
        self.write("running")
        if res.status not in ("optimal", "max_iterations"):
            raise RuntimeError(f"periodic planner ended with status {res.status}: {res.message}")
        return res.trajectory

    def fly(self, traj, fly_duration_s, closed=None) -> str:
        """Stages 2/3: fly 1 and N cycles (the paper's protocol; and, given ``closed``, the periodic identified
        plan tracked by the LQR) in two processes; returns the status the flights leave."""
        n = self.cycles
        self.log(f"run: [2/4] flying 1 cycle and {n} cycles on the high-fidelity model (seed {self.seed}, "
                 f"{'open loop and closed loop, ' if closed is not None else ''}two processes) ...")
        t0 = time.perf_counter()
        d1 = None if fly_duration_s is None else fly_duration_s
        dN = None if fly_duration_s is None else fly_duration_s * n
        names = ["fly_1cycle", f"fly_{n}cycles"]
        jobs = [(self.model, traj, 1, self.seed, self.parent, names[0], self.record, d1),
                (self.model, traj, n, self.seed, self.parent, names[1], self.record, dN)]
        if closed is not None:
            names += ["closed_1cycle", f"closed_{n}cycles"]
            jobs += [(self.model, closed, 1, self.seed, self.parent, names[2], self.record, d1, "lqr"),
                     (self.model, closed, n, self.seed, self.parent, names[3], self.record, dN, "lqr")]

        def done(job, s, error):
            name = job[5]
            if error is not None:
                raise RuntimeError(f"{name}: {type(error).__name__}: {error}")
            self.stages[name] = s
            self.walls[name] = s["wall_s"]
            self.log(f"run:       {name}: {s['status']} {s['average_net_power_W']:.0f} W average net power, "
                     f"{s['wall_s']:.0f} s wall ({s['real_time_factor']:.2f}x real time)")

        with FlightExecutor(workers=2) as ex:          # the campaigns' executor: a local two-process cluster
            ex.run(_fly, jobs, done, keys=names)
        self.walls["flights (parallel)"] = time.perf_counter() - t0
        bad = [k for k in names if self.stages[k]["status"] != "completed"]
        if not bad:
            return "completed"
        self.message = "; ".join(f"{k}: {self.stages[k]['status']} {self.stages[k]['message']}" for k in bad)
        return "interrupted" if any(self.stages[k]["status"] == "interrupted" for k in bad) else "failed"

    def draw(self) -> None:
        """Stage 4: the paper's figures of every stage, under ``figures/<stage>/``."""
        self.log("run: [3/4] rendering the paper's figures ...")
        t0 = time.perf_counter()
        for name, s in self.stages.items():
            if name == "identify":          # a fit, not a run with channels or a trajectory: its summary says it all
                continue
            self.figures += [str(p) for p in render_run(Path(s["run_dir"]), self.parent.path / "figures" / name)]
        self.walls["figures"] = time.perf_counter() - t0


def run_main_job(model: Model, *, seed: int = 0, cycles: int = 3, segments: int | None = None,
                 logs_dir: str | Path = "logs", record: bool = True, fly_duration_s: float | None = None,
                 max_iterations: int | None = None, log=progress, closed_loop: bool = True) -> MainJobResult:
    """run_main_job(model, seed=0, cycles=3, ..., closed_loop=True) -> MainJobResult

    Plan (SCP), fly 1 and ``cycles`` cycles with gusts (seed), render figures, compare with the paper: the paper's
    open-loop protocol. With ``closed_loop`` also our protocol beside it: identify the planning model on the full
    kite (:func:`kite_exudyn.plan.identification.identify`), plan the periodic cycle on it (warm-started from the paper's
    plan), fly it 1 and ``cycles`` cycles tracked by the LQR (:mod:`kite_exudyn.flight.tracking`); the summary's
    ``protocols`` rows set both side by side (plan energy, 1- and N-cycle power, closure).
    ``fly_duration_s`` and ``segments``/``max_iterations`` shorten the job (tests); ``log`` receives the
    progress lines.
    """
    job = _MainJob(model, seed, cycles, logs_dir, record, log)
    status = "completed"
    try:
        traj = job.plan(segments, max_iterations)
        job.paper_traj = traj
        closed = job.plan_closed_loop(segments, max_iterations) if closed_loop else None
        status = job.fly(traj, fly_duration_s, closed)
        job.draw()
    except KeyboardInterrupt:
        status, job.message = "interrupted", "interrupted by the user"
    except Exception as exc:      # a stage failed: keep what finished, say what did not
        status, job.message = "failed", f"{type(exc).__name__}: {exc}"
    job.write(status)
    log("run: [4/4] comparison with the paper (SPEC §10)")
    return MainJobResult(job.summary, job.parent.path)
