"""``kite-exudyn optimize`` (kite_exudyn.commands.optimize): run folder, trajectory file, exit statuses."""

import json

import pytest

from kite_exudyn.commands import main
from kite_exudyn.trajectory import read_trajectory


def test_optimize_writes_run_folder_and_trajectory(tmp_path, capsys):
    out = tmp_path / "traj.json"
    code = main(["optimize", "--segments", "4", "--max-iterations", "15", "--logs", str(tmp_path / "logs"),
                 "-o", str(out), "--no-rerun", "--json"])
    summary = json.loads(capsys.readouterr().out)
    assert code == 0, summary
    run = tmp_path / "logs" / summary["run_id"]
    assert (run / "model.toml").is_file() and (run / "summary.json").is_file()
    tr = read_trajectory(run / "trajectory.json")
    assert len(tr.t_s) == 5 and tr.method == "scp" and tr.status == summary["status"]
    assert read_trajectory(out).energy_J == pytest.approx(summary["energy_J"], rel=1e-15)   # one float, two JSON files
    pmm = tr.point_mass_model
    for k in ("mass_kg", "area_m2", "air_density_kg_m3", "lift_slope_per_rad", "drag_a", "drag_b", "gravity_m_s2",
              "wind_reference_m_s", "wind_exponent", "y0_m", "z0_m", "duration_s", "theta_min_rad",
              "theta_max_rad", "tension_max_N", "alpha_max_rad", "terminal_y_tol_m", "cyclic_tension_tol_N"):
        assert k in pmm
    assert summary["provenance"]["model_sha256"]
    # warm start from the file just written
    code = main(["optimize", "--segments", "4", "--warm-start", str(out), "--logs", str(tmp_path / "logs"),
                 "--no-rerun", "--json"])
    again = json.loads(capsys.readouterr().out)
    assert code == 0 and again["start"] == "warm start"


def test_infeasible_problem_exits_1_and_names_the_constraint(tmp_path, capsys):
    model = tmp_path / "m.toml"
    from kite_exudyn.params import default_model_path
    model.write_text(default_model_path().read_text().replace("tension_max_N = 500.0", "tension_max_N = 0.0"))
    code = main(["optimize", str(model), "--segments", "3", "--max-iterations", "8", "--logs",
                 str(tmp_path / "logs"), "--no-rerun", "--json"])
    summary = json.loads(capsys.readouterr().out)
    assert code == 1
    assert summary["status"] == "infeasible" and "terminal" in summary["message"]


@pytest.mark.parametrize("argv", [["--segments", "0"], ["--solver", "NOPE"], ["--max-iterations", "0"]])
def test_bad_options_exit_2_with_one_line(tmp_path, capsys, argv):
    code = main(["optimize", "--logs", str(tmp_path), "--no-rerun"] + argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
