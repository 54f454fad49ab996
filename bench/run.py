"""Run every benchmark in one go and write ``bench/results.md``: one table of ratios, each against its
baseline measured in the same run, plus the machine description.

    python -m bench            # or: python bench/run.py   [--quick]

Rows: simulation real-time factor, full model vs structure only (bench/sim_speed.py); planner SCP vs the
scipy NLP (bench/planner.py); logging overhead, the same simulation with and without the rerun recording
(measured here) and the synthetic recorder loop (bench/logging_overhead.py).
"""

from __future__ import annotations

import json
import os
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
        off = simulate(m, duration_s=duration_s, seed=0, logs_dir=tmp, record=False, show_progress=False)
        on = simulate(m, duration_s=duration_s, seed=0, logs_dir=tmp, record=True, show_progress=False)
    return {"duration_s": duration_s, "wall_without_rerun_s": off.summary["wall_s"],
            "wall_with_rerun_s": on.summary["wall_s"],
            "overhead_percent": 100 * (on.summary["wall_s"] / off.summary["wall_s"] - 1)}


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    quick = "--quick" in argv
    rows, raw = [], {"machine": machine()}
    from bench import sim_speed
    r = sim_speed.run(duration_s=5.0 if quick else 20.0)
    raw["sim_speed"] = r
    rows.append(("simulation speed (sim s / wall s)", f"full model {r['full']['speed']:.2f}x",
                 f"structure only {r['structure']['speed']:.2f}x", f"{r['ratio']:.3f}", ">= 5x real time and >= 0.5"))
    rows.append(("simulation speed (sim s / CPU s)", f"full model {r['full']['speed_cpu']:.2f}x",
                 f"structure only {r['structure']['speed_cpu']:.2f}x",
                 f"{r['full']['speed_cpu'] / r['structure']['speed_cpu']:.3f}",
                 f"Newton it./step {r['full']['newton_per_step']:.2f} vs {r['structure']['newton_per_step']:.2f}"))
    from bench import planner
    p = planner.run(segments=None)
    raw["planner"] = p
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
