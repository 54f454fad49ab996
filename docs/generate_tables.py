"""The README's result, protocol and speed tables, rendered from the main job that measures them.

    python docs/generate_tables.py logs/<run-id>     # store that main job's figures, rewrite the README's tables
    python docs/generate_tables.py                   # rewrite the tables from the stored figures
    python docs/generate_tables.py --check           # exit 1 when the README's tables are not the stored figures'

``logs/<run-id>/`` is the folder ``kite-exudyn run`` writes (the README's quick start, seed 0, three cycles, both
protocols). Its figures are stored in ``docs/results/main_job.json`` (the combined summary, each stage cut to the
fields the tables print; committed, so the tables can be checked without flying), and each table is written between
its marker comments in ``README.md`` (``<!-- table:NAME:begin -->`` ... ``<!-- table:NAME:end -->``, like the quick
start's). ``tests/test_tables.py`` checks that the README's tables are what this script renders from the stored file,
and that the main job of the code under test (CI's) measures the stored figures again.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
STORED = ROOT / "docs" / "results" / "main_job.json"

#: the fields of each stage's summary that the tables print (the rest of a run folder stays in logs/)
STAGE_FIELDS = ("status", "energy_J", "average_power_W", "net_energy_J", "average_net_power_W", "duration_s",
                "cycle_energy_J", "cycle_end_tether_offset_m", "cycle_end_offset_m", "closed_cycles",
                "energy_trend_per_cycle", "max_wing_deflection_ratio", "linear_wing_threshold_ratio",
                "linear_wing_valid", "max_alpha_rad", "alpha_attached_max_rad", "alpha_beyond_range_s",
                "attached_flow_valid", "stall", "wall_s", "cpu_s", "real_time_factor", "tracking")
JOB_FIELDS = ("run_id", "status", "seed", "cycles", "comparison", "protocols", "wall_s_per_stage", "wall_s",
              "model_file", "model_sha256", "package_versions", "git_revision")


def store(run_dir: Path) -> dict:
    """The stored form of a main job's ``summary.json``: the job's fields and each stage cut to :data:`STAGE_FIELDS`."""
    s = json.loads((Path(run_dir) / "summary.json").read_text())
    if "protocols" not in s or s.get("cycles") != 3 or s.get("seed") != 0 or s.get("status") != "completed":
        raise SystemExit(f"generate_tables: {run_dir} is not a completed default main job (`kite-exudyn run`: seed 0, "
                         f"3 cycles, both protocols)")
    out = {k: s.get(k) for k in JOB_FIELDS}
    if out["model_file"]:                       # the machine's checkout path is not a figure: relative to the repo
        f = Path(out["model_file"])
        out["model_file"] = str(f.relative_to(ROOT)) if f.is_relative_to(ROOT) else f.name
    out["stages"] = {name: {k: st[k] for k in STAGE_FIELDS if k in st} for name, st in s["stages"].items()}
    return out


def _num(v: float, digits: int = 0) -> str:
    """A number with thin-space-free thousands separated by a space (the README's style: 32 263)."""
    s = f"{v:,.{digits}f}".replace(",", " ")
    return s


def _pct(v: float | None) -> str:
    return "-" if v is None else f"{100 * v:+.1f} %"


def results_table(job: dict) -> str:
    """The "Results" table: the comparison with the paper (SPEC §10) and the flights' validity monitors."""
    rows = {r["quantity"]: r for r in job["comparison"]}
    st = job["stages"]
    n = job["cycles"]
    f1, fN = st["fly_1cycle"], st[f"fly_{n}cycles"]
    out = ["| quantity | ours | paper (SPEC §10) | difference |", "|---|---|---|---|"]

    def line(label, key, unit, digits):
        r = rows[key]
        out.append(f"| {label} | {_num(r['value'], digits)} {unit} | {_num(r['paper'], 0)} {unit} | "
                   f"{_pct(r['relative_difference'])} |")

    line("planner net energy per cycle", "planner net energy per cycle", "J", 0)
    line("planner average power", "planner average power", "W", 1)
    line("1 cycle, average net power", "1 cycle, average net power", "W", 1)
    line("1 cycle, net energy", "1 cycle, net energy", "J", 0)
    line(f"{n} cycles, average net power", f"{n} cycles, average net power", "W", 1)
    r = rows[f"{n} cycles, mean energy per cycle"]
    per = ", ".join(f"{e / 1000:.1f}" for e in fN["cycle_energy_J"])
    out.append(f"| {n} cycles, mean energy per cycle | {_num(r['value'])} J ({per} kJ) | {_num(r['paper'])} J | "
               f"{_pct(r['relative_difference'])} |")
    out.append(f"| peak wing deflection / clamp-to-free-edge length: 1 cycle / {n} cycles | "
               f"{f1['max_wing_deflection_ratio']:.2f} / {fN['max_wing_deflection_ratio']:.2f} | - | - |")
    yes = lambda b: "yes" if b else "no"         # noqa: E731
    out.append(f"| linear wing (peak <= {f1['linear_wing_threshold_ratio']:g} L): 1 cycle / {n} cycles | "
               f"{yes(f1['linear_wing_valid'])} / {yes(fN['linear_wing_valid'])} | - | - |")
    groups = list(f1["max_alpha_rad"])
    amax = [max(math.degrees(f["max_alpha_rad"][g]) for f in (f1, fN)) for g in groups]
    out.append(f"| largest \\|alpha\\| (both flights): {' / '.join(groups)} | "
               f"{' / '.join(f'{a:.1f}' for a in amax)} deg | - | - |")
    lim = math.degrees(f1["alpha_attached_max_rad"])
    out.append(f"| time beyond \\|alpha\\| = {lim:.4g} deg: 1 cycle / {n} cycles | "
               f"{f1['alpha_beyond_range_s']:.3f} s / {fN['alpha_beyond_range_s']:.3f} s | - | - |")
    out.append(f"| attached flow (\\|alpha\\| <= {lim:.4g} deg, `stall = \"{f1['stall']}\"`): 1 cycle / {n} cycles | "
               f"{yes(f1['attached_flow_valid'])} / {yes(fN['attached_flow_valid'])} | - | - |")
    return "\n".join(out)


def protocols_table(job: dict) -> str:
    """The "Cycles that close" table: both protocols of the main job side by side."""
    n = job["cycles"]
    st = job["stages"]
    out = [f"| protocol (`kite-exudyn run`, seed {job['seed']}, {n} cycles) | plan | 1 cycle | {n} cycles | "
           "energy per cycle / plan | cycle-end tether offsets | cycle-end position offsets | closed | "
           "energy trend per cycle |", "|---|---|---|---|---|---|---|---|---|"]
    names = {"paper: open loop": ("paper: its plan played back open loop", "fly"),
             "identified periodic: closed loop (LQR)": ("ours: identified periodic plan, LQR tracking", "closed")}
    for r in job["protocols"]:
        label, pre = names[r["protocol"]]
        fN = st[f"{pre}_{n}cycles"]
        per = ", ".join(f"{e / 1000:.1f}" for e in fN["cycle_energy_J"])
        dl = ", ".join(f"{v:+.1f}" for v in fN["cycle_end_tether_offset_m"])
        off = ", ".join(f"{v:.1f}" for v in fN["cycle_end_offset_m"])
        out.append(f"| {label} | {_num(r['plan_energy_J'])} J | {r['power_1cycle_W']:.1f} W | "
                   f"{r['power_N_cycles_W']:.1f} W ({per} kJ) | {100 * r['energy_per_cycle_over_plan']:.1f} % | "
                   f"{dl} m | {off} m | {r['closed_cycles']}/{r['cycles_flown']} | "
                   f"{100 * r['energy_trend_per_cycle']:+.1f} % |")
    return "\n".join(out)


def speed_table(job: dict) -> str:
    """The main job's wall time per stage, and each flight's process CPU time and speed (simulated s per wall s)."""
    st = job["stages"]
    walls = job["wall_s_per_stage"]
    labels = {"plan": "plan (the paper's protocol: globalised SCP, 40 segments)",
              "identify": "identification (virtual wind tunnel)", "plan_periodic": "periodic plan on the identified model",
              "flights (parallel)": "the four flights, two at a time on two processes", "figures": "figures"}
    out = ["| stage | wall | process CPU | simulated / wall |", "|---|---|---|---|"]
    for k, w in walls.items():
        if k in st and "cpu_s" in st[k]:
            s = st[k]
            out.append(f"| flight `{k}` ({s['duration_s']:.0f} s, {'LQR' if s.get('tracking') == 'lqr' else 'open loop'}) "
                       f"| {w:.1f} s | {s['cpu_s']:.1f} s | {s['real_time_factor']:.2f}x |")
        else:
            out.append(f"| {labels.get(k, k)} | {w:.1f} s | | |")
    out.append(f"| **the main job** | **{job['wall_s']:.1f} s** | | |")
    rev = (job.get("git_revision") or "unknown")[:10]
    out.append("")
    out.append(f"Run `{job['run_id']}` (git `{rev}`, `{Path(job['model_file'] or 'models/caverly2018.toml').name}`), "
               f"rendered by `python docs/generate_tables.py` from `docs/results/main_job.json`.")
    return "\n".join(out)


TABLES = {"results": results_table, "protocols": protocols_table, "speed": speed_table}


def render(text: str, job: dict) -> str:
    """``text`` (the README) with each table's marked block replaced by the table rendered from ``job``."""
    for name, fn in TABLES.items():
        pat = re.compile(rf"(<!-- table:{name}:begin -->\n)(.*?)(<!-- table:{name}:end -->)", re.S)
        if not pat.search(text):
            raise SystemExit(f"generate_tables: README.md has no <!-- table:{name}:begin/end --> markers")
        text = pat.sub(lambda m: m.group(1) + fn(job) + "\n" + m.group(3), text, count=1)
    return text


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run_dir", nargs="?", type=Path, help="a main job's run folder (logs/<run-id>/) to store first")
    ap.add_argument("--check", action="store_true", help="exit 1 if README.md's tables differ from the stored run's")
    args = ap.parse_args(argv)
    if args.run_dir is not None:
        STORED.parent.mkdir(parents=True, exist_ok=True)
        STORED.write_text(json.dumps(store(args.run_dir), indent=1) + "\n")
    job = json.loads(STORED.read_text())
    text = README.read_text()
    new = render(text, job)
    if args.check:
        if new != text:
            print("generate_tables: README.md's tables differ from docs/results/main_job.json's; run "
                  "`python docs/generate_tables.py`", file=sys.stderr)
            return 1
        return 0
    README.write_text(new)
    print(f"generate_tables: README.md's tables rendered from {STORED.relative_to(ROOT)} (run {job['run_id']})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
