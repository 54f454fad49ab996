"""Figures from run folders (kite_exudyn.jobs.figures, ``kite-exudyn figures``) on synthetic runs."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_recording import write_fake_run  # noqa: E402

from kite_exudyn.commands import main  # noqa: E402
from kite_exudyn.flight.figures import CYCLE_FIGURES, SIM_FIGURES  # noqa: E402
from kite_exudyn.output.plots import DPI, FIGSIZE_IN  # noqa: E402
from kite_exudyn.plan.figures import PLANNER_FIGURES  # noqa: E402


def _check_png(path: Path, name: str):
    assert path.is_file() and path.stat().st_size > 10_000, path
    img = mpimg.imread(path)
    w, h = FIGSIZE_IN[name]
    assert img.shape[:2] == (round(h * DPI), round(w * DPI)), (name, img.shape)
    assert img[..., :3].std() > 0.01       # not a blank canvas


def _run_cli(argv, capsys):
    code = main(argv)
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def _planner_dir(d: Path) -> Path:
    d.mkdir(parents=True)
    t = np.linspace(0, 40, 41)
    y, z = -800 + 30 * np.sin(2 * np.pi * t / 40), 400 + 20 * np.sin(4 * np.pi * t / 40)
    traj = {"t_s": t.tolist(), "theta_rad": (0.1 * np.sin(t / 6)).tolist(), "tension_N": (250 + 200 * np.sin(t / 6)).tolist(),
            "y_m": y.tolist(), "z_m": z.tolist(), "ydot_m_s": np.gradient(y, t).tolist(),
            "zdot_m_s": np.gradient(z, t).tolist(), "energy_J": 19000.0, "average_power_W": 475.0}
    (d / "trajectory.json").write_text(json.dumps(traj))
    return d


def test_one_cycle_simulation_figures(tmp_path, capsys):
    run = tmp_path / "sim1"
    write_fake_run(run, batches=2, k=100, record=False)
    out = tmp_path / "figs"
    code, stdout, err = _run_cli(["figures", str(run), "--out", str(out), "--json"], capsys)
    assert code == 0, err
    paths = json.loads(stdout)["figures"]
    assert [Path(p).name for p in paths] == [f"{n}.png" for n in SIM_FIGURES]
    for n in SIM_FIGURES:
        _check_png(out / f"{n}.png", n)


def test_three_cycle_simulation_figures_default_out(tmp_path, capsys):
    run = tmp_path / "sim3"
    write_fake_run(run, batches=3, k=100, record=False, cycles=3)
    code, stdout, err = _run_cli(["figures", str(run), "--json"], capsys)
    assert code == 0, err
    assert [Path(p).name for p in json.loads(stdout)["figures"]] == [f"{n}.png" for n in CYCLE_FIGURES]
    for n in CYCLE_FIGURES:
        _check_png(run / f"{n}.png", n)


def test_planner_figure(tmp_path, capsys):
    d = _planner_dir(tmp_path / "plan")
    code, stdout, err = _run_cli(["figures", str(d)], capsys)
    assert code == 0, err
    assert stdout.strip().endswith("fig2_optimal_trajectory.png")
    _check_png(d / "fig2_optimal_trajectory.png", PLANNER_FIGURES[0])


def test_job_folder_with_stages(tmp_path):
    from kite_exudyn.jobs.figures import render_run
    job = tmp_path / "job"
    _planner_dir(job / "plan")
    write_fake_run(job / "sim1", batches=1, k=50, record=False)
    names = sorted(p.relative_to(tmp_path / "o").as_posix() for p in render_run(job, tmp_path / "o"))
    assert names == sorted(["plan/fig2_optimal_trajectory.png"] + [f"sim1/{n}.png" for n in SIM_FIGURES])


@pytest.mark.parametrize("setup", ["missing", "empty", "bad_json", "bad_parquet", "bad_trajectory"])
def test_bad_folder_exits_2_with_one_line(tmp_path, capsys, setup):
    d = tmp_path / "run"
    if setup != "missing":
        d.mkdir()
    if setup == "bad_json":
        write_fake_run(d, batches=1, k=10, record=False)
        (d / "summary.json").write_text("{not json")
    elif setup == "bad_parquet":
        (d / "summary.json").write_text("{}")
        (d / "channels.parquet").write_bytes(b"PAR1 garbage")
    elif setup == "bad_trajectory":
        (d / "trajectory.json").write_text(json.dumps({"t_s": [0, 1]}))
    code, stdout, err = _run_cli(["figures", str(d)], capsys)
    assert code == 2 and stdout == ""
    assert err.startswith("error: ") and err.count("\n") == 1, err


def test_cli_entry_point_subprocess(tmp_path):
    script = Path(sys.executable).with_name("kite-exudyn")   # the installed entry point
    r = subprocess.run([str(script), "figures", str(tmp_path / "nope")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and r.stderr.count("\n") == 1
