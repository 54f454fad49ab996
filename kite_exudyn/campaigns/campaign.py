"""Monte-Carlo flight campaigns: many gusty flights over seeds and swept parameters, on dask.distributed.

Entry points: :func:`campaign` (model, seeds, sweep, ...) -> :class:`CampaignResult`; :class:`kite_exudyn.executor.FlightExecutor`
runs the flights;
:func:`read_sweep` (a sweep TOML file), :func:`parameter_sets`, :func:`statistics`.

A campaign folder ``logs/campaign-<hash>/`` (the hash of what defines the samples: model file, sweep, seeds,
trajectory, cycles, duration) holds ``campaign.json`` (the specification), copies of the inputs, one ordinary
run folder per sample under ``samples/<sample-id>/`` (channels, summary, optional recording), ``samples.parquet``
(one row per sample), ``summary.json`` (per parameter set: counts and the mean, standard deviation and 95 %
confidence interval of the average net power and of the energy per cycle), ``figures/`` and a rerun
``recording.rrd`` of the statistics.

Faults and restarts:

- each sample runs in a temporary folder that is renamed into place when its flight has ended, so a sample
  folder exists only complete; a complete sample is never run again: running the same campaign again (same
  folder) or ``resume=DIR`` runs exactly the missing and the interrupted ones;
- a sample interrupted, or left in its temporary folder by a killed worker, goes on from its last checkpoint
  (:func:`kite_exudyn.flight.simulate.simulate` ``resume=``) when the campaign runs again;
- a worker killed mid-sample: the scheduler gives the task to another worker once
  (``distributed.scheduler.allowed-failures = 1`` on the local cluster), and a sample whose task raised is tried
  once more (``retries=1``); a sample that fails twice is recorded ``failed`` with its error;
- a diverged flight is a result (``diverged``), not a failure; Ctrl-C stops the campaign, every finished sample
  stays valid, and the tables and statistics are written for what has finished.
"""

from __future__ import annotations


import hashlib
import itertools
import json
import math
import os
import shutil
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable, Sequence

import numpy as np

from optim import Trajectory, read_trajectory, write_trajectory
from optim import plan as plan_cycle

from ..checkpoint import CHECKPOINT_NAME, CheckpointError
from .figures import campaign_figures
from ..params import Model, ModelError, load_model, model_to_dict
from .recording import CampaignRecorder
from ..runs import RunDir, RunResult, check_logs_writable, dumps, provenance, write_json_atomic
from ..flight.simulate import simulate
from ..executor import FlightExecutor

__all__ = ['campaign', 'CampaignResult', 'read_sweep', 'parameter_sets', 'statistics', 'sample_id', 'SAMPLE_COLUMNS']

#: the campaign's model as one standalone file, in its folder (what every sample loads)
RESOLVED_MODEL = "model.resolved.toml"
#: columns of samples.parquet besides the swept parameters
SAMPLE_COLUMNS = ("sample_id", "set_index", "seed", "status", "message", "average_net_power_W",
                  "mean_energy_per_cycle_J", "net_energy_J", "peak_tension_N", "peak_wingtip_deflection_m",
                  "duration_s", "wall_s", "worker", "run_dir", "task_wall_s",
                  "task_started_unix_s")


# -- parameters ---------------------------------------------------------------------------------------------

def _flatten(table: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in table.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


def read_sweep(path) -> dict[str, list]:
    """read_sweep(path) -> {"section.field": [values]}: a TOML file of model field paths and their values, e.g.
    ``wing.youngs_modulus_Pa = [1e8, 4e8]``. Raises ModelError (one line) for a file that cannot be read."""
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text())
    except OSError as exc:
        raise ModelError(f"sweep file {str(p)!r}: cannot be read ({exc.strerror or exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ModelError(f"sweep file {str(p)!r}: not valid TOML ({exc})") from None
    sweep = _flatten(data)
    for key, values in sweep.items():
        if not isinstance(values, list) or not values:
            raise ModelError(f"sweep {key}: expected a non-empty list of values, got {values!r}")
    return sweep


def parameter_sets(model: Model, sweep: dict[str, Sequence] | None) -> list[dict]:
    """The cross product of the swept values, each checked by building the model (one-line ModelError naming
    the field). ``[{}]`` without a sweep."""
    if not sweep:
        return [{}]
    fields = model_to_dict(model)
    for key in sweep:
        sec, _, name = key.partition(".")
        if sec not in fields or name not in fields[sec]:
            raise ModelError(f"sweep {key}: unknown model field (expected section.field, e.g. wing.youngs_modulus_Pa)")
    keys = sorted(sweep)
    sets = [dict(zip(keys, combo)) for combo in itertools.product(*(list(sweep[k]) for k in keys))]
    for ps in sets:
        apply_parameters(model, ps)                 # raises ModelError naming the field and value
    return sets


def apply_parameters(model: Model, params: dict) -> Model:
    """The model with ``{"section.field": value}`` changed (validated)."""
    if not params:
        return model
    return model.replace(**{k.replace(".", "__", 1): v for k, v in params.items()})


def sample_id(set_index: int, seed: int) -> str:
    return f"set{set_index:02d}-seed{seed:04d}"


# -- one sample ---------------------------------------------------------------------------------------------

def _worker_name() -> str:
    try:
        from dask.distributed import get_worker
        return get_worker().address
    except (ImportError, ValueError):
        return f"pid {os.getpid()}"


def run_sample(job: dict) -> dict:
    """One flight of a campaign, in a worker: into ``samples/.tmp-<id>-<hex>/``, renamed to ``samples/<id>/``
    when it has ended (completed, diverged or interrupted). Returns its row of samples.parquet."""
    t0, started = time.perf_counter(), time.time()
    samples = Path(job["folder"]) / "samples"
    final = samples / job["sample_id"]
    done = json.loads((final / "summary.json").read_text()) if (final / "summary.json").is_file() else None
    if done is not None and done.get("status") != "interrupted":   # complete (a retried task after the rename)
        return _row(job, done)
    model = apply_parameters(load_model(job["model_file"]), job["parameters"])
    traj = None
    if job.get("trajectory_file"):
        traj = read_trajectory(job["trajectory_file"])
    kw = dict(trajectory=traj, cycles=job["cycles"], duration_s=job["duration_s"], seed=job["seed"],
              record=job["record"], checkpoint_every_s=job.get("checkpoint_every_s"))
    res = None
    # an interrupted sample, or one whose worker was killed (its temporary folder left behind): on from its last
    # checkpoint when the checkpoint is of this sample's flight; else the sample starts again
    stopped = ([final] if done is not None else []) + sorted(samples.glob(f".tmp-{job['sample_id']}-*"))
    for folder in stopped:
        if (folder / CHECKPOINT_NAME).is_file():
            try:
                res = simulate(model, resume=folder, **kw)
                break
            except CheckpointError:
                continue
    if res is None:
        if done is not None:
            shutil.rmtree(final)
        tmp_name = f".tmp-{job['sample_id']}-{os.urandom(3).hex()}"
        parent = RunDir(run_id=f"{job['campaign_id']}/samples", path=samples)
        res = simulate(model, parent=parent, stage=tmp_name, trajectory_path=job.get("trajectory_file"), **kw)
    s = res.summary.to_json()
    s.update(run_id=f"{job['campaign_id']}/samples/{job['sample_id']}", run_dir=str(final),
             campaign_parameters=job["parameters"], worker=_worker_name())
    s["task_wall_s"] = time.perf_counter() - t0        # the whole sample on its worker: load, build, fly, write
    s["task_started_unix_s"] = started                 # when the worker began it (the scheduler's gaps between tasks)
    write_json_atomic(res.run_dir / "summary.json", s)
    if res.run_dir != final:
        if final.exists():                             # a partial earlier attempt (cannot be complete here)
            shutil.rmtree(final)
        os.replace(res.run_dir, final)
    for left in samples.glob(f".tmp-{job['sample_id']}-*"):   # other attempts' folders
        shutil.rmtree(left, ignore_errors=True)
    return _row(job, s)


def _row(job: dict, s: dict) -> dict:
    per = s.get("energy_per_cycle_J") or []
    defl = s.get("wingtip_deflection_range_m") or []
    return {"sample_id": job["sample_id"], "set_index": job["set_index"], "seed": job["seed"],
            "parameters": job["parameters"], "status": s.get("status", "failed"), "message": s.get("message", ""),
            "average_net_power_W": float(s.get("average_net_power_W", math.nan)),
            "mean_energy_per_cycle_J": float(np.mean(per)) if per else math.nan,
            "net_energy_J": float(s.get("net_energy_J", math.nan)),
            "peak_tension_N": float(s.get("peak_tension_N", math.nan)),
            "peak_wingtip_deflection_m": float(max(abs(v) for v in defl)) if defl else math.nan,
            "duration_s": float(s.get("duration_s", math.nan)), "wall_s": float(s.get("wall_s", math.nan)),
            "worker": s.get("worker", ""), "run_dir": s.get("run_dir", ""),
            "task_wall_s": float(s.get("task_wall_s", math.nan)),
            "task_started_unix_s": float(s.get("task_started_unix_s", math.nan))}


# -- statistics ---------------------------------------------------------------------------------------------

def _mean_ci(values: np.ndarray) -> dict:
    """Mean, sample standard deviation and the 95 % confidence interval of the mean (Student's t)."""
    from scipy.stats import t as student
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    n = len(v)
    if n == 0:
        return {"n": 0, "mean": None, "std": None, "ci95": [None, None]}
    mean = float(v.mean())
    if n == 1:
        return {"n": 1, "mean": mean, "std": None, "ci95": [None, None]}
    std = float(v.std(ddof=1))
    half = float(student.ppf(0.975, n - 1)) * std / math.sqrt(n)
    return {"n": n, "mean": mean, "std": std, "ci95": [mean - half, mean + half]}


def statistics(rows: Iterable[dict], sets: Sequence[dict]) -> list[dict]:
    """Per parameter set: counts by status and the mean, std and 95 % CI of the completed samples' average net
    power and energy per cycle (only completed flights enter: a diverged flight's power is not a cycle's)."""
    rows = list(rows)
    out = []
    for i, ps in enumerate(sets):
        mine = [r for r in rows if r["set_index"] == i]
        done = [r for r in mine if r["status"] == "completed"]
        out.append({"set_index": i, "parameters": ps, "samples": len(mine),
                    "completed": len(done), "diverged": sum(r["status"] == "diverged" for r in mine),
                    "failed": sum(r["status"] == "failed" for r in mine),
                    "interrupted": sum(r["status"] == "interrupted" for r in mine),
                    "average_net_power_W": _mean_ci([r["average_net_power_W"] for r in done]),
                    "energy_per_cycle_J": _mean_ci([r["mean_energy_per_cycle_J"] for r in done])})
    return out


# -- the campaign -------------------------------------------------------------------------------------------

@dataclass
class CampaignResult(RunResult):
    """A campaign's outcome: its folder, the samples table (pyarrow), the statistics per parameter set and the
    summary (as written to ``summary.json``); ``raise_for_status()``: self when every sample ran (diverged
    flights are results too)."""

    folder: Path
    samples: object
    statistics: list[dict]
    summary: dict
    sets: list[dict] = field(default_factory=list)



def _spec_hash(spec: dict) -> str:
    return hashlib.sha256(json.dumps(spec, sort_keys=True, default=str).encode()).hexdigest()[:12]


def _progress_line(done: int, total: int, failed: int, diverged: int, t0: float) -> str:
    rate = done / max(time.perf_counter() - t0, 1e-9)
    eta = (total - done) / rate if rate > 0 else math.inf
    return (f"campaign: {done}/{total} samples ({diverged} diverged, {failed} failed), "
            f"{60 * rate:.1f} samples/min, ETA {eta:.0f} s" if math.isfinite(eta) else
            f"campaign: {done}/{total} samples ({diverged} diverged, {failed} failed)")


def campaign(model: Model, *, seeds: Iterable[int] = range(20), sweep: dict | None = None, trajectory=None,
             plan: bool = False, cycles: int = 1, duration_s: float | None = None, client=None,
             workers: int | None = None, scheduler: str | None = None, logs_dir: str | Path = "logs",
             resume: str | Path | None = None, record: bool = False,
             progress: Callable[[str], None] | None = None) -> CampaignResult:
    """campaign(model, seeds=range(20), sweep=None, trajectory=None, plan=False, cycles=1, ...) -> CampaignResult

    Fly the model (with every parameter set of ``sweep``: {"section.field": [values]}) once per seed, in parallel
    (module docstring). ``trajectory``: a trajectory file path (or an optim.Trajectory) to fly; ``plan=True``:
    plan the pumping cycle once here (SCP) and fly it; neither: the full model's trim held (simulate's default).
    ``client`` / ``scheduler`` / ``workers``: see :class:`FlightExecutor`. ``resume``: a campaign folder to
    complete (its own specification is used). ``progress``: a callable receiving one status line per finished
    sample (default: none).
    """
    if resume is not None:
        folder, spec, model = _resumed(Path(resume))
    else:
        folder, spec = _new_folder(model, [int(s) for s in seeds], sweep, trajectory, plan, cycles, duration_s,
                                   logs_dir, record)
    say = progress or (lambda line: None)
    t0 = time.perf_counter()
    traj_file = folder / "trajectory.json"       # given, planned once here (kept in the folder), or none
    if spec["plan"] and not traj_file.is_file():
        say("campaign: planning the pumping cycle (SCP) ...")
        write_trajectory(traj_file, plan_cycle(model, method="scp", verbose=False).to_json())
    jobs, rows = _jobs(folder, spec)
    total = len(rows) + len(jobs)
    status, message, n_workers = "completed", "", 0
    if jobs:
        say(f"campaign: {folder} — {len(jobs)} of {total} samples to run"
            + (f" ({len(rows)} already complete)" if rows else ""))
        status, message, n_workers = _fly_all(jobs, rows, total, folder, workers, scheduler, client, say, t0)
    return _finish(folder, model, spec, rows, jobs, status, message, n_workers, t0)


def _resumed(folder: Path):
    """(folder, spec, model) of an existing campaign folder (its own specification and resolved model)."""
    spec_file = folder / "campaign.json"
    if not spec_file.is_file():
        raise ModelError(f"resume {str(folder)!r}: not a campaign folder (no campaign.json)")
    return folder, json.loads(spec_file.read_text()), load_model(folder / RESOLVED_MODEL)


def _new_folder(model, seeds, sweep, trajectory, plan, cycles, duration_s, logs_dir, record):
    """(folder, spec) of a new campaign: ``<logs>/campaign-<hash of the spec>/`` (the same folder again when the
    same campaign was started before: it resumes), with the model, trajectory and sweep it flies."""
    if cycles < 1:
        raise ValueError(f"cycles: expected an integer >= 1, got {cycles!r}")
    if not seeds:
        raise ValueError("seeds: expected at least one seed")
    sets = parameter_sets(model, sweep)
    logs = check_logs_writable(logs_dir)
    traj_text = None
    if isinstance(trajectory, Trajectory):
        traj_text = dumps(trajectory.to_dict(), indent=1) + "\n"
    elif trajectory is not None:
        traj_text = Path(trajectory).read_text()
    spec = {"model_parameters_sha256": hashlib.sha256(json.dumps(model_to_dict(model), sort_keys=True).encode()).hexdigest(),
            "model_file": model.source, "model_bases": [b for b, _ in model.bases],
            "sweep": {k: list(v) for k, v in (sweep or {}).items()}, "sets": sets, "seeds": seeds,
            "trajectory_sha256": hashlib.sha256(traj_text.encode()).hexdigest() if traj_text else None,
            "plan": bool(plan), "cycles": int(cycles), "duration_s": duration_s, "record": bool(record)}
    folder = logs / f"campaign-{_spec_hash({k: v for k, v in spec.items() if k != 'record'})}"
    fresh = not folder.exists()
    (folder / "samples").mkdir(parents=True, exist_ok=True)
    if fresh:
        RunDir(folder.name, folder).copy_model(model)                       # the user's file(s), for reference
        _model_toml(folder, model)                                          # what the workers load
        if traj_text:
            (folder / "trajectory.json").write_text(traj_text)
        if sweep:
            (folder / "sweep.json").write_text(json.dumps(spec["sweep"], indent=1))
        write_json_atomic(folder / "campaign.json", spec)
    return folder, spec


def _jobs(folder: Path, spec: dict):
    """(jobs still to fly, rows of the samples already complete); removes leftovers of killed attempts that have no
    checkpoint to go on from."""
    traj_file = folder / "trajectory.json"
    jobs, rows = [], []
    for i, ps in enumerate(spec["sets"]):
        for seed in spec["seeds"]:
            sid = sample_id(i, seed)
            done = folder / "samples" / sid / "summary.json"
            job = {"folder": str(folder), "campaign_id": folder.name, "sample_id": sid, "set_index": i, "seed": seed,
                   "parameters": ps, "model_file": str(folder / RESOLVED_MODEL), "cycles": spec["cycles"],
                   "duration_s": spec["duration_s"], "record": spec["record"],
                   "trajectory_file": str(traj_file) if traj_file.is_file() else None}
            s = json.loads(done.read_text()) if done.is_file() else None
            if s is not None and s.get("status") != "interrupted":
                rows.append(_row(job, s))
            else:                            # missing, or interrupted: flown (on from its checkpoint) again
                jobs.append(job)
    for stale in (folder / "samples").glob(".tmp-*"):
        if not (stale / CHECKPOINT_NAME).is_file():    # a killed attempt with a checkpoint is resumed by run_sample
            shutil.rmtree(stale, ignore_errors=True)
    return jobs, rows


def _fly_all(jobs, rows, total, folder, workers, scheduler, client, say, t0):
    """Fly the jobs on a :class:`FlightExecutor`, appending a row per finished sample to ``rows``; returns
    (status, message, number of workers). Ctrl-C ends it ``interrupted`` with the finished samples kept."""
    counts = {"failed": 0, "diverged": sum(r["status"] == "diverged" for r in rows), "done": len(rows)}
    status, message, n_workers = "completed", "", 0

    def on_done(job, result, error):
        if error is not None:
            result = {**_row(job, {"status": "failed", "message": f"{type(error).__name__}: {error}"}), "worker": ""}
            counts["failed"] += 1
        elif result["status"] == "diverged":
            counts["diverged"] += 1
        rows.append(result)
        counts["done"] += 1
        say(_progress_line(counts["done"], total, counts["failed"], counts["diverged"], t0))

    try:
        with FlightExecutor(workers=workers, scheduler=scheduler, client=client) as ex:
            n_workers = ex.n_workers
            ex.run(run_sample, jobs, on_done, keys=[j["sample_id"] for j in jobs])
    except KeyboardInterrupt:
        status, message = "interrupted", f"interrupted after {counts['done']} of {total} samples"
    if status == "completed":
        for stale in (folder / "samples").glob(".tmp-*"):    # attempts whose worker was killed
            shutil.rmtree(stale, ignore_errors=True)
    return status, message, n_workers


def _finish(folder, model, spec, rows, jobs, status, message, n_workers, t0) -> CampaignResult:
    """Statistics, samples.parquet, summary.json, figures and the recording of a campaign's rows."""
    sets = spec["sets"]
    stats = statistics(rows, sets)
    if status == "completed" and any(r["status"] == "failed" for r in rows):
        status, message = "failed", f"{sum(r['status'] == 'failed' for r in rows)} sample(s) failed"
    table = _write_tables(folder, rows, sets)
    total = len(sets) * len(spec["seeds"])
    ran = [r for r in rows if np.isfinite(r["wall_s"])]
    summary = {"campaign_id": folder.name, "run_dir": str(folder), "status": status, "message": message,
               "samples": total, "completed": sum(r["status"] == "completed" for r in rows),
               "diverged": sum(r["status"] == "diverged" for r in rows),
               "failed": sum(r["status"] == "failed" for r in rows), "missing": total - len(rows),
               "parameter_sets": sets, "seeds": spec["seeds"], "cycles": spec["cycles"],
               "duration_s": spec["duration_s"], "statistics": stats, "wall_s": time.perf_counter() - t0,
               "workers": n_workers, "samples_run_now": len(jobs),
               "sample_wall_s_total": float(sum(r["wall_s"] for r in ran)),
               "sample_task_wall_s_total": float(sum(r["task_wall_s"] for r in ran if np.isfinite(r["task_wall_s"]))),
               "samples_table": str(folder / "samples.parquet"), **provenance(model, None)}
    write_json_atomic(folder / "summary.json", summary)
    summary["figures"] = [str(p) for p in campaign_figures(folder, rows, stats, sets)]
    write_json_atomic(folder / "summary.json", summary)
    _record_statistics(folder, folder.name, rows, stats, sets)
    return CampaignResult(folder, table, stats, summary, sets)


def _model_toml(folder: Path, model: Model) -> Path:
    """The campaign's model as one standalone model file the workers load (values only: no comments, no base)."""
    lines = []
    for sec, table in model_to_dict(model).items():
        lines.append(f"[{sec}]")
        for k, v in table.items():
            lines.append(f"{k} = {json.dumps(v) if not isinstance(v, bool) else str(v).lower()}")
        lines.append("")
    p = folder / RESOLVED_MODEL
    p.write_text("\n".join(lines))
    return p


def _write_tables(folder: Path, rows: list[dict], sets: list[dict]):
    """samples.parquet: one row per sample, the swept parameters as columns (atomic rename)."""
    import pyarrow as pa
    import pyarrow.parquet as pq
    keys = sorted({k for ps in sets for k in ps})
    rows = sorted(rows, key=lambda r: r["sample_id"])
    cols = {c: [r[c] for r in rows] for c in SAMPLE_COLUMNS}
    for k in keys:
        cols[k] = [float(r["parameters"].get(k, math.nan)) if not isinstance(r["parameters"].get(k), bool)
                   else float(r["parameters"][k]) for r in rows]
    table = pa.table(cols)
    tmp = folder / ".samples.parquet.tmp"
    pq.write_table(table, tmp)
    os.replace(tmp, folder / "samples.parquet")
    return table


def _record_statistics(folder: Path, run_id: str, rows: list[dict], stats: list[dict], sets: list[dict]) -> None:
    """A rerun recording of the statistics: the power of every sample and each set's running mean with its
    95 % interval, in completion order, and the statistics table."""
    done = [r for r in rows if r["status"] == "completed"]
    series = []
    for i, ps in enumerate(sets):
        powers = [r["average_net_power_W"] for r in done if r["set_index"] == i]
        running = [_mean_ci(powers[:k + 1]) for k in range(len(powers))]
        counts = np.histogram(powers, bins=min(20, max(3, len(powers) // 2)))[0] if powers else []
        series.append({"label": ", ".join(f"{k} = {v:g}" for k, v in ps.items()) or "model", "power_W": powers,
                       "mean_W": [c["mean"] for c in running], "ci_low_W": [c["ci95"][0] for c in running],
                       "ci_high_W": [c["ci95"][1] for c in running], "histogram": counts})
    lines = ["| set | parameters | completed | diverged | failed | mean power [W] | 95 % CI [W] |",
             "|---|---|---|---|---|---|---|"]
    for s in stats:
        p = s["average_net_power_W"]
        ci = "" if p["ci95"][0] is None else f"{p['ci95'][0]:.1f} .. {p['ci95'][1]:.1f}"
        mean = "" if p["mean"] is None else f"{p['mean']:.1f}"
        par = ", ".join(f"{k} = {v:g}" for k, v in s["parameters"].items()) or "-"
        lines.append(f"| {s['set_index']} | {par} | {s['completed']} | {s['diverged']} | {s['failed']} | {mean} | {ci} |")
    with CampaignRecorder(folder, run_id) as rec:
        rec.log_campaign(series, "\n".join(lines))
