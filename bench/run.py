"""Run every benchmark in one go and write ``bench/results.md``: one table of ratios, each against its
baseline measured in the same run, plus the machine description.

    python -m bench            # or: python bench/run.py   [--quick]

Rows: simulation real-time factor, full model vs structure only (bench/sim_speed.py); the flight as users
run it, the CLI with and without its recording against the structure alone, interleaved
(bench/user_speed.py); planner SCP vs the scipy NLP (bench/planner.py); logging overhead, the same
simulation with and without the rerun recording (measured here) and the synthetic recorder loop
(bench/logging_overhead.py); the main job; the host's speed at the start and the end.
"""

from __future__ import annotations

import json
import os
import statistics
import platform
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))


def machine() -> dict:
    cpu = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    from kite_exudyn.runs import git_revision, package_versions
    return {"cpu": cpu, "cores": os.cpu_count(), "platform": platform.platform(), "python": platform.python_version(),
            "packages": package_versions(), "git_revision": git_revision(),
            "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}


def logging_overhead_real(duration_s: float = 10.0) -> dict:
    """The same gusty trim flight with and without the rerun recording (Parquet in both)."""
    from kite_exudyn import load_model, simulate
    m = load_model()
    with tempfile.TemporaryDirectory() as tmp:
        off = simulate(m, duration_s=duration_s, seed=0, logs_dir=tmp, record=False)
        on = simulate(m, duration_s=duration_s, seed=0, logs_dir=tmp, record=True)
    return {"duration_s": duration_s, "wall_without_rerun_s": off.summary["wall_s"],
            "wall_with_rerun_s": on.summary["wall_s"],
            "overhead_percent": 100 * (on.summary["wall_s"] / off.summary["wall_s"] - 1)}


def three_cycle_flight(trajectory_path: str) -> dict:
    """The main job's long flight alone: 3 cycles (120 s) with gusts and the recording, one process."""
    from kite_exudyn import load_model, simulate
    from optim import read_trajectory
    with tempfile.TemporaryDirectory() as tmp:
        res = simulate(load_model(), trajectory=read_trajectory(trajectory_path), cycles=3, seed=0, logs_dir=tmp,
                       record=True, trajectory_path=trajectory_path)
    s = res.summary
    return {"status": s["status"], "wall_s": s["wall_s"], "duration_s": s["duration_s"],
            "real_time_factor": s["real_time_factor"], "average_net_power_W": s["average_net_power_W"]}


def main_job() -> dict:
    """``kite-exudyn run`` (the README's main job) in a fresh process on this machine: wall time."""
    import resource
    import subprocess
    with tempfile.TemporaryDirectory() as tmp:
        t0, ru0 = time.perf_counter(), resource.getrusage(resource.RUSAGE_CHILDREN)
        r = subprocess.run([sys.executable, "-m", "kite_exudyn", "run", "--logs", tmp, "--json"], capture_output=True,
                           text=True)
        wall, ru1 = time.perf_counter() - t0, resource.getrusage(resource.RUSAGE_CHILDREN)
        d = json.loads(r.stdout) if r.returncode == 0 else {}
    # CPU time of all its processes (the flights' worker and recording processes included): on 2 cores the wall
    # time is at least half of it
    cpu = (ru1.ru_utime + ru1.ru_stime) - (ru0.ru_utime + ru0.ru_stime)
    return {"returncode": r.returncode, "wall_s": wall, "cpu_s": cpu, "stages_s": d.get("wall_s_per_stage", {}),
            "status": d.get("status")}


def host_speed_s(n: int = 10_000_000) -> float:
    """A fixed pure-Python loop (s): the host's speed at a moment. Measured at the start and at the end of the run:
    on a shared virtual machine it drifts (measured here: by a factor 2 within an hour), and a ratio
    is only trustworthy when its two sides ran at the same speed."""
    t0 = time.perf_counter()
    x = 0
    for i in range(n):
        x += i * i
    return time.perf_counter() - t0


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    quick = "--quick" in argv
    rows, raw = [], {"machine": machine()}
    speed_start = host_speed_s()
    from bench import planner, sim_speed
    p = planner.run(segments=None)
    raw["planner"] = p
    with tempfile.TemporaryDirectory() as tmp:
        from kite_exudyn import load_model
        from optim import write_trajectory
        traj = sim_speed.plan_trajectory(load_model())          # the planned cycle all flights below fly
        traj_path = str(Path(tmp) / "trajectory.json")
        write_trajectory(traj_path, traj.to_dict())
        r = sim_speed.run(duration_s=10.0 if quick else 40.0, trajectory=traj)
        raw["sim_speed"] = r
        f, st, ref = r["full"], r["structure"], r["reference"]
        rows.append(("pumping flight (planned cycle, gusts), sim s / wall s", f"fast path {f['speed']:.2f}x",
                     f"structure only {st['speed']:.2f}x", f"{r['ratio']:.3f} (CPU {r['ratio_cpu']:.3f})", ">= 0.6"))
        rows.append(("same, per step", f"{f['newton_per_step']:.2f} Newton it., {f['jacobians_per_step']:.4f} Jac., "
                     f"{f['python_us_per_residual']:.1f} us Python/residual",
                     f"reference path {ref['newton_per_step']:.2f} it., {ref['jacobians_per_step']:.4f} Jac., "
                     f"{ref['python_calls_per_step']:.0f} Python calls", f"{r['speedup_over_reference']:.2f} (fast/ref. CPU)",
                     "Newton it./step near the structure's"))
        from bench import user_speed
        us = user_speed.run(traj_path, duration_s=10.0 if quick else 40.0, rounds=1 if quick else 2)
        raw["user_speed"] = us
        on = [x["recording"] for x in us["rounds"]]
        rows.append(("CLI simulate --trajectory T --duration 40, recording on / structure alone (median of "
                     f"{len(us['rounds'])} interleaved)", f"CLI {us['cli_real_time_factor']:.2f}x "
                     f"({statistics.median(x['wall_s'] for x in on):.2f} s flight, {us['cli_command_s']:.1f} s command)",
                     f"structure {us['structure_speed']:.2f}x", f"{us['ratio_cli_over_structure']:.3f} "
                     f"(CPU {us['ratio_cli_over_structure_cpu']:.3f})", ">= 0.5"))
        rows.append(("recording overhead, the same CLI flight with / without the recording",
                     f"{us['recording_overhead_percent']:+.1f} % of the flight's wall",
                     f"CPU: {us['recording_overhead_cpu_percent']:+.1f} % in the flight's process",
                     f"{us['recording_cpu_s']:.2f} s CPU in all processes", "<= 5 %"))
        if not quick:
            tc = three_cycle_flight(traj_path)
            raw["three_cycles"] = tc
            rows.append(("120 s three-cycle flight (gusts, recording)", f"{tc['wall_s']:.1f} s wall",
                         f"{tc['duration_s']:.0f} s simulated", f"{tc['real_time_factor']:.2f}x", "<= 12 s"))
    rows.append(("planner wall time", f"SCP {p['scp']['wall_s']:.1f} s", f"NLP {p['nlp']['wall_s']:.1f} s",
                 f"{p['wall_ratio_nlp_over_scp']:.2f} (NLP/SCP)", ">= 5"))
    rows.append(("planner energy", f"SCP {p['scp']['energy_J'] / 1e3:.2f} kJ", f"NLP {p['nlp']['energy_J'] / 1e3:.2f} kJ",
                 f"{p['energy_ratio_scp_over_nlp']:.4f} (SCP/NLP)", ">= 0.995"))
    lo = logging_overhead_real(3.0 if quick else 10.0)
    raw["logging_real"] = lo
    rows.append(("logging overhead, real run", f"with rerun {lo['wall_with_rerun_s']:.1f} s",
                 f"without {lo['wall_without_rerun_s']:.1f} s", f"{lo['overhead_percent']:+.1f} %", "<= 5 %"))
    from bench import logging_overhead
    ls = logging_overhead.run(2000 if quick else 20000)
    raw["logging_synthetic"] = ls
    rows.append(("recorder loop, synthetic", f"recorded {ls['recorded_loop_s']:.2f} s", f"bare {ls['baseline_loop_s']:.2f} s",
                 f"{ls['logging_us_per_sample']:.0f} us/sample", "per 120 s run: "
                 f"{ls['per_120s_run_s']:.2f} s"))
    if not quick:
        mj = main_job()
        raw["main_job"] = mj
        rows.append(("main job, kite-exudyn run (2 cores)", f"{mj['wall_s']:.1f} s wall", f"status {mj['status']}",
                     f"{mj['cpu_s']:.1f} s CPU in all processes", "<= 45 s"))
    speed_end = host_speed_s()
    raw["host_speed_s"] = {"start": speed_start, "end": speed_end}
    rows.append(("host speed, a fixed Python loop", f"end of run {speed_end:.2f} s", f"start {speed_start:.2f} s",
                 f"{speed_end / speed_start:.2f}", "near 1 (else the ratios above mix host speeds)"))
    head = ("benchmark", "measured", "baseline (same run)", "ratio", "target")
    w = [max(len(str(x[i])) for x in [head] + rows) for i in range(5)]
    table = "\n".join(["| " + " | ".join(str(c).ljust(w[i]) for i, c in enumerate(r)) + " |"
                       for r in [head, tuple("-" * x for x in w)] + rows])
    mach = raw["machine"]
    text = (f"# Benchmark results\n\nMeasured by `python -m bench` on {mach['date']}, git {mach['git_revision']}.\n\n"
            f"Machine: {mach['cpu']}, {mach['cores']} cores, {mach['platform']}, Python {mach['python']}; "
            f"exudyn {mach['packages'].get('exudyn')}, numpy {mach['packages'].get('numpy')}, "
            f"cvxpy {mach['packages'].get('cvxpy')}, rerun-sdk {mach['packages'].get('rerun-sdk')}.\n\n{table}\n\n"
            f"<details><summary>raw figures (JSON)</summary>\n\n```json\n{json.dumps(raw, indent=1, default=str)}\n```\n</details>\n")
    print(table)
    if not quick:
        (REPO / "bench" / "results.md").write_text(text)
        print(f"\nwritten to {REPO / 'bench' / 'results.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
