"""Benchmark: the flight as users run it (the CLI, with and without the recording) against the structure alone.

Entry points: :func:`run` ``(trajectory_path, duration_s=40.0, rounds=2, seed=3) -> dict``; as a script
``python bench/user_speed.py TRAJECTORY [--duration S] [--rounds N] [--json]``. Writes only temporary run folders.

Each round, interleaved so that every ratio compares runs made at the same host speed (this machine's speed
drifts by up to 2x within an hour):

1. the structure alone (fuselage + two flexible wings + clamps + gravity, no tether, no loads) flying free for
   ``duration_s`` in this process: one ``ks.solve``, the baseline (simulated s per wall s);
2. ``kite-exudyn simulate --trajectory T --duration D --seed S --json`` in a fresh process, recording on: its
   ``real_time_factor`` (simulated time over the flight's wall time, set-up included: wind, trim, build,
   solve, sampling, channels and recording) and the command's whole wall time;
3. the same command with ``--no-rerun``.

Reported per round and as the median over rounds: the ratio CLI (recording on) / structure (target >= 0.5),
on wall time and on process CPU time (the summary's ``cpu_s``; steadier on a shared machine), and the
recording overhead (the flight's wall with / without - 1, target <= 5 %; and the same for the whole
command, imports included).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))


def structure_speed(duration_s: float) -> dict:
    """The structure alone flying free from v = (0, 12, 4) m/s: one solve of ``duration_s`` (bench/sim_speed.py)."""
    from bench.sim_speed import _solve
    from kite_exudyn import load_model
    from kite_exudyn.flight.assembly import BuildOptions, build
    return _solve(build(load_model(), BuildOptions(tether=False, initial_velocity_m_s=(0.0, 12.0, 4.0))), duration_s)


def cli_flight(trajectory_path: str, duration_s: float, seed: int, record: bool, source: str | None = None) -> dict:
    """``kite-exudyn simulate`` in a fresh process: the summary's speed figures and the command's wall time.
    ``source``: a checkout whose ``kite_exudyn`` to run (on PYTHONPATH), e.g. to compare two versions in one run."""
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "kite_exudyn", "simulate", "--trajectory", trajectory_path, "--duration",
               str(duration_s), "--seed", str(seed), "--logs", tmp, "--json"] + ([] if record else ["--no-rerun"])
        t0, ru0 = time.perf_counter(), resource.getrusage(resource.RUSAGE_CHILDREN)
        env = dict(os.environ, PYTHONPATH=source) if source else None
        r = subprocess.run(cmd, capture_output=True, text=True, cwd=source or REPO, env=env)
        command_s, ru1 = time.perf_counter() - t0, resource.getrusage(resource.RUSAGE_CHILDREN)
        if r.returncode != 0:
            raise RuntimeError(f"simulate failed ({r.returncode}): {r.stderr.strip().splitlines()[-1:]}")
        s = json.loads(r.stdout)
        rrd = Path(s["run_dir"]) / "recording.rrd"
        return {"wall_s": s["wall_s"], "real_time_factor": s["real_time_factor"], "command_s": command_s,
                "cpu_s": s.get("cpu_s"),              # (None from a version without it)
                "real_time_factor_cpu": s["duration_s"] / s["cpu_s"] if s.get("cpu_s") else None,
                # the command's processes together (the recording process included), imports included
                "command_cpu_s": (ru1.ru_utime + ru1.ru_stime) - (ru0.ru_utime + ru0.ru_stime),
                "recording_bytes": rrd.stat().st_size if rrd.exists() else 0,
                "net_energy_J": s["net_energy_J"], "status": s["status"]}


def run(trajectory_path: str, duration_s: float = 40.0, rounds: int = 2, seed: int = 3) -> dict:
    """Interleaved rounds of (structure, CLI with recording, CLI without) (module docstring)."""
    out = []
    for _ in range(rounds):
        st = structure_speed(duration_s)
        on = cli_flight(trajectory_path, duration_s, seed, record=True)
        off = cli_flight(trajectory_path, duration_s, seed, record=False)
        out.append({"structure_speed": st["speed"], "structure_speed_cpu": st["speed_cpu"],
                    "structure_newton_per_step": st["newton_per_step"], "recording": on, "no_recording": off,
                    "ratio_cli_over_structure": on["real_time_factor"] / st["speed"],
                    "ratio_cli_over_structure_cpu": on["real_time_factor_cpu"] / st["speed_cpu"],
                    "ratio_cli_no_rerun_over_structure": off["real_time_factor"] / st["speed"],
                    "recording_overhead_percent": 100.0 * (on["wall_s"] / off["wall_s"] - 1.0),
                    "recording_overhead_cpu_percent": 100.0 * (on["cpu_s"] / off["cpu_s"] - 1.0),
                    "recording_overhead_command_percent": 100.0 * (on["command_s"] / off["command_s"] - 1.0),
                    "recording_cpu_s": on["command_cpu_s"] - off["command_cpu_s"]})

    def med(key):
        return statistics.median(r[key] for r in out)

    return {"duration_s": duration_s, "seed": seed, "rounds": out,
            "ratio_cli_over_structure": med("ratio_cli_over_structure"),
            "ratio_cli_no_rerun_over_structure": med("ratio_cli_no_rerun_over_structure"),
            "ratio_cli_over_structure_cpu": med("ratio_cli_over_structure_cpu"),
            "recording_overhead_cpu_percent": med("recording_overhead_cpu_percent"),
            "recording_cpu_s": med("recording_cpu_s"),
            "recording_overhead_percent": med("recording_overhead_percent"),
            "recording_overhead_command_percent": med("recording_overhead_command_percent"),
            "structure_speed": med("structure_speed"),
            "cli_real_time_factor": statistics.median(r["recording"]["real_time_factor"] for r in out),
            "cli_command_s": statistics.median(r["recording"]["command_s"] for r in out)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="bench/user_speed.py", description=__doc__.split("\n")[0])
    ap.add_argument("trajectory", help="trajectory file (JSON) from kite-exudyn optimize")
    ap.add_argument("--duration", type=float, default=40.0)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    r = run(a.trajectory, a.duration, a.rounds)
    if a.json:
        print(json.dumps(r))
        return 0
    for k, x in enumerate(r["rounds"]):
        print(f"round {k + 1}: structure {x['structure_speed']:.2f}x; CLI recording on {x['recording']['real_time_factor']:.2f}x "
              f"({x['recording']['wall_s']:.2f} s flight, {x['recording']['command_s']:.2f} s command), off "
              f"{x['no_recording']['real_time_factor']:.2f}x ({x['no_recording']['wall_s']:.2f} s); ratio "
              f"{x['ratio_cli_over_structure']:.3f}; recording overhead {x['recording_overhead_percent']:+.1f} % "
              f"(command {x['recording_overhead_command_percent']:+.1f} %); on CPU time: ratio "
              f"{x['ratio_cli_over_structure_cpu']:.3f}, recording {x['recording_overhead_cpu_percent']:+.1f} % of the "
              f"flight's process, {x['recording_cpu_s']:.2f} s in all processes")
    print(f"median: CLI/structure {r['ratio_cli_over_structure']:.3f} (CPU {r['ratio_cli_over_structure_cpu']:.3f}; target "
          f">= 0.5), recording overhead {r['recording_overhead_percent']:+.1f} % (CPU of the flight's process "
          f"{r['recording_overhead_cpu_percent']:+.1f} %; target <= 5 %)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
