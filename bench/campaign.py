"""Benchmark: campaign throughput on dask.distributed, 2 workers against 1 on the same samples, and the
scheduler's overhead per sample; optionally a large campaign run, interrupted and resumed.

Entry points: :func:`run` ``(samples=8, duration_s=40.0) -> dict``; as a script
``python bench/campaign.py [--samples N] [--duration S] [--large N] [--json]``.

Throughput: the same N samples (seeds 0..N-1, the planned cycle or the trim hold, ``duration_s`` each) as
two campaigns in one run, with 1 and with 2 local workers; the ratio of samples per second (target >= 1.8 on
2 cores). Overhead per sample: wall x workers - the samples' own wall times, per sample, relative to a
sample's wall time (target < 1 %; it includes the cluster's start and the table/figure writing).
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


def _campaign(n: int, workers: int, duration_s: float, logs: str, trajectory=None) -> dict:
    from kite_exudyn import load_model
    from kite_exudyn.campaigns import campaign
    res = campaign(load_model(), seeds=range(n), duration_s=duration_s, workers=workers, logs_dir=logs,
                   trajectory=trajectory)
    s = res.summary
    overhead = s["wall_s"] * s["workers"] - s["sample_wall_s_total"]
    per_sample = s["sample_wall_s_total"] / max(1, s["completed"] + s["diverged"])
    return {"workers": s["workers"], "samples": s["samples"], "completed": s["completed"], "wall_s": s["wall_s"],
            "samples_per_s": s["samples"] / s["wall_s"], "sample_wall_s": per_sample,
            "overhead_s_per_sample": overhead / s["samples"], "overhead_share": overhead / s["samples"] / per_sample}


def run(samples: int = 8, duration_s: float = 40.0, trajectory=None) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        one = _campaign(samples, 1, duration_s, str(Path(tmp) / "one"), trajectory)
        two = _campaign(samples, 2, duration_s, str(Path(tmp) / "two"), trajectory)
    return {"one_worker": one, "two_workers": two, "throughput_ratio": two["samples_per_s"] / one["samples_per_s"]}


def large(samples: int, duration_s: float, logs: str) -> dict:
    """Run a large campaign in a subprocess, interrupt it after half the samples, resume it, check the folder."""
    cmd = [sys.executable, "-m", "kite_exudyn", "campaign", "--seeds", f"0:{samples}", "--duration", str(duration_s),
           "--logs", logs, "--json"]
    t0 = time.perf_counter()
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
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
    return {"samples": samples, "interrupted_run": first, "resume_wall_s": time.perf_counter() - t1,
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
              f"a sample {x['sample_wall_s']:.1f} s, overhead {x['overhead_s_per_sample']:.2f} s per sample "
              f"({100 * x['overhead_share']:.1f} %)")
    print(f"throughput 2 workers / 1 worker: {r['throughput_ratio']:.2f} (target >= 1.8)")
    if "large" in r:
        print(json.dumps(r["large"], indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
