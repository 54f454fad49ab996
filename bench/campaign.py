"""Benchmark: campaign throughput on dask.distributed, 2 workers against 1 on the same samples, and the
scheduler's overhead per sample; optionally a large campaign run, interrupted and resumed.

Entry points: :func:`run` ``(samples=8, duration_s=40.0) -> dict``; as a script
``python bench/campaign.py [--samples N] [--duration S] [--large N] [--json]``.

Throughput: the same N samples (seeds 0..N-1, the planned cycle or the trim hold, ``duration_s`` each) as
two campaigns in one run, with 1 and with 2 local workers; the ratio of samples per second (target >= 1.8 on
2 cores). Its baseline in the same run: the machine's own ceiling, one CPU-bound pure-Python loop alone against
two at once (on a host whose 2 vCPUs share a physical core, or are throttled, two processes never reach 2x).
The scheduler's own time per sample: the idle gap on each worker between the end of
one sample and the start of the next (worker clocks; the cluster's start and the closing work lie outside).
Overhead per sample, from the samples' own timings (``task_wall_s``: a sample's whole time on its worker, from
receiving the job to returning its row): the scheduler's share = (wall x workers - sum of task times) / N,
relative to a sample's task time (target < 1 %; it includes the cluster's start and the table/figure writing,
so it falls with N); and the sample's own fixed work outside its flight (model load, trim, build, files) =
task time - flight wall time.
``--large N``: N samples of ``duration_s`` flights, interrupted (SIGINT) after half of them and resumed:
every sample must end complete exactly once.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))


def scheduler_gaps(table) -> dict:
    """The scheduler's own time per sample: on each worker, the idle gap between the end of one sample and the
    start of the next (worker-side clocks: task_started_unix_s, task_wall_s); the cluster's start and the
    campaign's closing work lie outside the gaps."""
    import numpy as np
    d = {c: table.column(c).to_pylist() for c in ("worker", "task_started_unix_s", "task_wall_s")}
    gaps, tasks = [], []
    for w in set(d["worker"]):
        runs = sorted((s, s + t) for wk, s, t in zip(d["worker"], d["task_started_unix_s"], d["task_wall_s"]) if wk == w)
        gaps += [b[0] - a[1] for a, b in zip(runs, runs[1:])]
        tasks += [e - s for s, e in runs]
    mean_gap = float(np.mean(gaps)) if gaps else float("nan")
    return {"gap_s_per_sample": mean_gap, "gap_share": mean_gap / float(np.mean(tasks)), "gaps": len(gaps)}


def _campaign(n: int, workers: int, duration_s: float, logs: str, trajectory=None) -> dict:
    from kite_exudyn import load_model
    from kite_exudyn.campaigns.campaign import campaign
    res = campaign(load_model(), seeds=range(n), duration_s=duration_s, workers=workers, logs_dir=logs,
                   trajectory=trajectory)
    gaps = scheduler_gaps(res.samples)
    s = res.summary
    n = max(1, s["completed"] + s["diverged"])
    overhead = s["wall_s"] * s["workers"] - s["sample_task_wall_s_total"]
    task = s["sample_task_wall_s_total"] / n
    return {"workers": s["workers"], "samples": s["samples"], "completed": s["completed"], "wall_s": s["wall_s"],
            "samples_per_s": s["samples"] / s["wall_s"], "sample_wall_s": s["sample_wall_s_total"] / n,
            "sample_task_s": task, "sample_setup_s": task - s["sample_wall_s_total"] / n,
            "overhead_s_per_sample": overhead / s["samples"], "overhead_share": overhead / s["samples"] / task,
            "scheduler_gap_s_per_sample": gaps["gap_s_per_sample"], "scheduler_gap_share": gaps["gap_share"]}


def cpu_ceiling() -> dict:
    """This machine's parallel ceiling: a pure-Python CPU loop alone, then two copies at once in two processes."""
    from concurrent.futures import ProcessPoolExecutor

    from bench.run import host_speed_s             # the fixed loop python -m bench times the host with
    n = 20_000_000
    with ProcessPoolExecutor(2) as pool:
        list(pool.map(host_speed_s, [1000] * 2))     # both processes started before the clocks run
        alone = pool.submit(host_speed_s, n).result()  # one loop, the other process idle
        t0 = time.perf_counter()
        list(pool.map(host_speed_s, [n] * 2))
        pair = time.perf_counter() - t0
    return {"one_loop_s": alone, "two_loops_s": pair, "throughput_ratio": 2 * alone / pair}


def run(samples: int = 8, duration_s: float = 40.0, trajectory=None) -> dict:
    ceiling = cpu_ceiling()
    with tempfile.TemporaryDirectory() as tmp:
        one = _campaign(samples, 1, duration_s, str(Path(tmp) / "one"), trajectory)
        two = _campaign(samples, 2, duration_s, str(Path(tmp) / "two"), trajectory)
    ratio = two["samples_per_s"] / one["samples_per_s"]
    return {"one_worker": one, "two_workers": two, "throughput_ratio": ratio, "cpu_ceiling": ceiling,
            "throughput_over_ceiling": ratio / ceiling["throughput_ratio"]}


def large(samples: int, duration_s: float, logs: str) -> dict:
    """Run a large campaign in a subprocess, interrupt it after half the samples, resume it, check the folder."""
    cmd = [sys.executable, "-m", "kite_exudyn", "campaign", "--seeds", f"0:{samples}", "--duration", str(duration_s),
           "--logs", logs, "--json"]
    t0 = time.perf_counter()
    # SIGINT back to its default in the child: a job started in the background by a non-interactive shell
    # inherits an ignored SIGINT, and the interrupt would then never arrive
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    folder = None
    while p.poll() is None:
        found = list(Path(logs).glob("campaign-*/samples"))
        if found:
            folder = found[0].parent
            done = [d for d in found[0].iterdir() if not d.name.startswith(".") and (d / "summary.json").is_file()]
            if len(done) >= samples // 2:
                os.killpg(p.pid, signal.SIGINT)
                break
        time.sleep(1.0)
    out, _ = p.communicate()
    first = {"returncode": p.returncode, "wall_s": time.perf_counter() - t0}
    t1 = time.perf_counter()
    r = subprocess.run(cmd[:-1] + ["--resume", str(folder), "--json"], capture_output=True, text=True)
    second = json.loads(r.stdout) if r.returncode in (0, 1) else {}
    names = sorted(d.name for d in (folder / "samples").iterdir() if not d.name.startswith("."))
    import pyarrow.parquet as pq
    table = pq.read_table(folder / "samples.parquet")
    task = table.column("task_wall_s").to_numpy()
    walls = first["wall_s"] + (time.perf_counter() - t1)
    over = (walls * 2 - float(task.sum())) / samples
    return {"samples": samples, "interrupted_run": first, "resume_wall_s": time.perf_counter() - t1,
            "overhead_s_per_sample": over, "overhead_share": over / float(task.mean()),
            "scheduler_gaps": scheduler_gaps(table),
            "resume_returncode": r.returncode, "resumed_samples_run": second.get("samples_run_now"),
            "complete_sample_folders": len(names), "all_complete": len(names) == samples == second.get("completed", 0)
            + second.get("diverged", 0)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="bench/campaign.py", description=__doc__.split("\n")[0])
    ap.add_argument("--samples", type=int, default=8)
    ap.add_argument("--duration", type=float, default=40.0)
    ap.add_argument("--large", type=int, default=0, help="also run, interrupt and resume N samples")
    ap.add_argument("--logs", default="logs")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    r = run(a.samples, a.duration)
    if a.large:
        r["large"] = large(a.large, a.duration, a.logs)
    if a.json:
        print(json.dumps(r, indent=1))
        return 0
    for k in ("one_worker", "two_workers"):
        x = r[k]
        print(f"{x['workers']} worker(s): {x['samples']} samples in {x['wall_s']:.1f} s ({x['samples_per_s']:.3f}/s), "
              f"a sample {x['sample_wall_s']:.1f} s flying + {x['sample_setup_s']:.2f} s setting up, overhead {x['overhead_s_per_sample']:.2f} s per sample "
              f"({100 * x['overhead_share']:.1f} %), scheduler gap {1e3 * x['scheduler_gap_s_per_sample']:.1f} ms per sample "
              f"({100 * x['scheduler_gap_share']:.2f} %)")
    c = r["cpu_ceiling"]
    print(f"throughput 2 workers / 1 worker: {r['throughput_ratio']:.2f} (target >= 1.8); this machine's ceiling, "
          f"two CPU loops against one: {c['throughput_ratio']:.2f}; campaign / ceiling {r['throughput_over_ceiling']:.2f}")
    if "large" in r:
        print(json.dumps(r["large"], indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
