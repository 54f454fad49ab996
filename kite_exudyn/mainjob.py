"""The main job, ``kite-exudyn run``: plan the pumping cycle, fly it 1 and N cycles, record, draw, compare.

Entry points: :func:`run_main_job` -> :class:`MainJobResult`; :data:`PAPER` (the command is
:mod:`kite_exudyn.commands.run`).

One parent folder ``logs/<run-id>/`` holds a stage folder per step (``plan/``, ``fly_1cycle/``,
``fly_<N>cycles/``), each a complete run folder of its own (summary, channels or trajectory,
recording), the paper's figures under ``figures/``, and a combined ``summary.json`` with the comparison
table. The two flights run in two worker processes at once (the machine has two cores), on the campaigns'
executor (:class:`kite_exudyn.campaigns.FlightExecutor`). A stage that
finished stays valid if a later one fails or is interrupted; the combined summary says which.
"""

from __future__ import annotations


import time
from dataclasses import dataclass
from pathlib import Path

from .params import Model

__all__ = ["PAPER", "MainJobResult", "run_main_job", "comparison_rows", "format_table"]

#: the paper's reference results (SPEC §10)
PAPER = {"plan_energy_J": 19600.0, "plan_power_W": 490.0, "fly1_power_W": 447.0, "fly1_energy_J": 17880.0,
         "flyN_power_W": 490.0, "flyN_energy_per_cycle_J": 19600.0}


@dataclass
class MainJobResult:
    summary: dict
    run_dir: Path

    def to_json(self) -> dict:
        return dict(self.summary)


def _fly(args):
    """Worker: one flight stage (runs in its own process)."""
    model, traj, cycles, seed, parent, stage, record, gusts, duration_s = args
    from .simulate import simulate
    res = simulate(model, trajectory=traj, cycles=cycles, seed=seed, parent=parent, stage=stage, record=record,
                   gusts=gusts, duration_s=duration_s, show_progress=False, progress_label=f"run:       {stage}")
    return res.summary


def comparison_rows(plan: dict | None, fly1: dict | None, flyN: dict | None, cycles: int) -> list[dict]:
    """Rows (quantity, ours, paper, relative difference, unit) of the comparison table; the flights' wing rows
    (peak deflection ratio, linear-validity flag) have no paper value (``paper`` None)."""
    rows = []

    def add(name, ours, paper, unit):
        rel = (ours - paper) / paper if ours is not None and paper is not None else None
        rows.append({"quantity": name, "value": ours, "paper": paper, "relative_difference": rel, "unit": unit})

    def wing(label, fly):
        """The linear-validity monitor of a flight (issue 11): no paper value."""
        if "max_wing_deflection_ratio" not in fly:
            return
        add(f"{label}, peak wing deflection / clamp-to-free-edge length", fly["max_wing_deflection_ratio"], None, "")
        add(f"{label}, linear wing (peak <= {fly['linear_wing_threshold_ratio']:g} L)", fly["linear_wing_valid"], None,
            "")

    if plan:
        add("planner net energy per cycle", plan["energy_J"], PAPER["plan_energy_J"], "J")
        add("planner average power", plan["average_power_W"], PAPER["plan_power_W"], "W")
    if fly1:
        add("1 cycle, average net power", fly1["average_net_power_W"], PAPER["fly1_power_W"], "W")
        add("1 cycle, net energy", fly1["net_energy_J"], PAPER["fly1_energy_J"], "J")
        wing("1 cycle", fly1)
    if flyN:
        per = flyN["energy_per_cycle_J"]
        add(f"{cycles} cycles, average net power", flyN["average_net_power_W"], PAPER["flyN_power_W"], "W")
        add(f"{cycles} cycles, mean energy per cycle", sum(per) / len(per) if per else None,
            PAPER["flyN_energy_per_cycle_J"], "J")
        wing(f"{cycles} cycles", flyN)
    return rows


def format_table(rows: list[dict], walls: dict[str, float]) -> str:
    head = ("quantity", "ours", "paper", "difference")
    body = []
    for r in rows:
        val = r["value"]
        if val is None:
            v = "n/a"
        elif isinstance(val, bool):
            v = "yes" if val else "no"
        elif r["unit"]:
            v = f"{val:.1f} {r['unit']}"
        else:
            v = f"{val:.3g}"
        d = "n/a" if r["relative_difference"] is None else f"{100 * r['relative_difference']:+.1f} %"
        p = "-" if r["paper"] is None else f"{r['paper']:.1f} {r['unit']}"
        body.append((r["quantity"], v, p, d))
    for stage, w in walls.items():
        body.append((f"wall time, {stage}", f"{w:.1f} s", "", ""))
    w = [max(len(x[i]) for x in [head] + body) for i in range(4)]
    lines = ["  ".join(h.ljust(w[i]) for i, h in enumerate(head)), "  ".join("-" * x for x in w)]
    lines += ["  ".join(c.ljust(w[i]) for i, c in enumerate(row)) for row in body]
    return "\n".join(lines)


def run_main_job(model: Model, *, seed: int = 0, cycles: int = 3, segments: int | None = None,
                 logs_dir: str | Path = "logs", record: bool = True, fly_duration_s: float | None = None,
                 max_iterations: int | None = None, log=print) -> MainJobResult:
    """run_main_job(model, seed=0, cycles=3, ...) -> MainJobResult

    Plan (SCP), fly 1 and ``cycles`` cycles with gusts (seed), render figures, compare with the paper.
    ``fly_duration_s`` and ``segments``/``max_iterations`` shorten the job (tests).
    """
    from optim import read_trajectory
    from .planning import plan_stage
    from .runs import new_run, provenance

    t_start = time.perf_counter()
    parent = new_run(logs_dir, kind="run")
    parent.copy_model(model)
    walls, stages, status, message = {}, {}, "completed", ""
    plan_summary = fly1 = flyN = None
    summary, figs = {}, []

    def write(status_now):
        rows = comparison_rows(plan_summary, fly1, flyN, cycles)
        summary.clear()
        summary.update({"run_id": parent.run_id, "run_dir": str(parent.path), "status": status_now, "message": message,
                        "seed": seed, "cycles": cycles, "stages": stages, "comparison": rows,
                        "wall_s_per_stage": walls, "wall_s": time.perf_counter() - t_start,
                        "recordings": {k: str(Path(v["run_dir"]) / "recording.rrd") for k, v in stages.items()
                                       if record and (Path(v["run_dir"]) / "recording.rrd").is_file()},
                        "figures": figs, **provenance(model, seed)})
        parent.write_summary(summary)

    try:
        # 1. plan -------------------------------------------------------------------------------
        log("run: [1/4] planning the pumping cycle (SCP, cvxpy) ...")
        t0 = time.perf_counter()
        stage = new_run(kind="plan", parent=parent)
        res, plan_summary = plan_stage(model, stage, method="scp", segments=segments, max_iterations=max_iterations,
                                       record=record)
        stages["plan"] = plan_summary
        walls["plan"] = time.perf_counter() - t0
        log(f"run:       {res.status}: {res.energy_J / 1000:.2f} kJ ({res.average_power_W:.0f} W) in {walls['plan']:.1f} s")
        write("running")
        if res.status not in ("optimal", "max_iterations"):
            raise RuntimeError(f"planner ended with status {res.status}: {res.message}")
        traj = read_trajectory(stage.file("trajectory.json"))
        # 2./3. fly 1 and N cycles, in parallel --------------------------------------------------
        log(f"run: [2/4] flying 1 cycle and {cycles} cycles on the high-fidelity model (seed {seed}, two processes) ...")
        t0 = time.perf_counter()
        d1 = None if fly_duration_s is None else fly_duration_s
        dN = None if fly_duration_s is None else fly_duration_s * cycles
        jobs = {"fly_1cycle": (model, traj, 1, seed, parent, "fly_1cycle", record, True, d1),
                f"fly_{cycles}cycles": (model, traj, cycles, seed, parent, f"fly_{cycles}cycles", record, True, dN)}
        from .campaigns import FlightExecutor

        def done(job, s, error):
            name = job[5]
            if error is not None:
                raise RuntimeError(f"{name}: {type(error).__name__}: {error}")
            stages[name] = s
            walls[name] = s["wall_s"]
            log(f"run:       {name}: {s['status']} {s['average_net_power_W']:.0f} W average net power, "
                f"{s['wall_s']:.0f} s wall ({s['real_time_factor']:.2f}x real time)")

        with FlightExecutor(workers=2) as ex:          # the campaigns' executor: a local two-process cluster
            ex.run(_fly, list(jobs.values()), done, keys=list(jobs))
        fly1, flyN = stages.get("fly_1cycle"), stages.get(f"fly_{cycles}cycles")
        walls["flights (parallel)"] = time.perf_counter() - t0
        bad = [n for n in ("fly_1cycle", f"fly_{cycles}cycles") if stages[n]["status"] != "completed"]
        if bad:
            status, message = "failed", "; ".join(f"{n}: {stages[n]['status']} {stages[n]['message']}" for n in bad)
            if any(stages[n]["status"] == "interrupted" for n in bad):
                status = "interrupted"
        # 4. figures -----------------------------------------------------------------------------
        log("run: [3/4] rendering the paper's figures ...")
        t0 = time.perf_counter()
        from .figures import render_run
        for name, s in stages.items():
            figs += [str(p) for p in render_run(Path(s["run_dir"]), parent.path / "figures" / name)]
        walls["figures"] = time.perf_counter() - t0
    except KeyboardInterrupt:
        status, message = "interrupted", "interrupted by the user"
    except Exception as exc:      # a stage failed: keep what finished, say what did not
        status, message = "failed", f"{type(exc).__name__}: {exc}"
    write(status)
    log("run: [4/4] comparison with the paper (SPEC §10)")
    return MainJobResult(summary, parent.path)
