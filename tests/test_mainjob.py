"""End-to-end: `kite-exudyn run` on a shortened configuration; every output exists and agrees with itself."""

import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from kite_exudyn import load_model
from kite_exudyn.channels import read_channels
from kite_exudyn.jobs.main import run_main_job
from kite_exudyn.comparison import PAPER, format_table

ROOT = Path(__file__).resolve().parents[1]
EPS = np.finfo(float).eps


@pytest.fixture(scope="module")
def job(tmp_path_factory):
    logs = tmp_path_factory.mktemp("logs")
    return run_main_job(load_model(), seed=0, cycles=2, segments=8, max_iterations=8, fly_duration_s=1.0,
                        logs_dir=logs, log=lambda m: None)


def test_every_stage_and_output_exists(job):
    s = job.summary
    assert s["status"] == "completed", s["message"]
    assert set(s["stages"]) == {"plan", "fly_1cycle", "fly_2cycles", "identify", "plan_periodic", "closed_1cycle",
                                "closed_2cycles"}
    for name, st in s["stages"].items():
        d = Path(st["run_dir"])
        assert d.parent == job.run_dir
        assert (d / "summary.json").is_file()
        if name == "identify":
            assert (d / "identified.toml").is_file() and st["form"] in ("paper", "quadratic polar")
            continue
        assert (d / "recording.rrd").stat().st_size > 0
        if name not in ("plan", "plan_periodic"):
            assert (d / "channels.parquet").is_file() and (d / "model.toml").is_file()
            assert (d / "trajectory.json").is_file()
    assert (job.run_dir / "summary.json").is_file()
    figs = [Path(p) for p in s["figures"]]
    assert any(p.name == "fig2_optimal_trajectory.png" for p in figs)
    assert any(p.name == "fig5_power.png" for p in figs) and any(p.name == "fig10_path_3d.png" for p in figs)
    assert all(p.stat().st_size > 10_000 for p in figs)


def test_table_equals_summaries_and_summaries_equal_channel_integrals(job):
    s = job.summary
    rows = {r["quantity"]: r for r in s["comparison"]}
    plan = s["stages"]["plan"]
    fly1 = s["stages"]["fly_1cycle"]
    assert rows["planner net energy per cycle"]["value"] == plan["energy_J"]
    assert rows["1 cycle, average net power"]["value"] == fly1["average_net_power_W"]
    assert rows["1 cycle, average net power"]["paper"] == PAPER["fly1_power_W"]
    r = rows["2 cycles, average net power"]
    assert r["relative_difference"] == pytest.approx((r["value"] - r["paper"]) / r["paper"], rel=4 * EPS, abs=4 * EPS)
    for name in ("fly_1cycle", "fly_2cycles"):
        st = s["stages"][name]
        c = read_channels(Path(st["run_dir"]) / "channels.parquet")
        e = np.trapezoid(c["p_net_W"], c["time_s"])
        # the sampler's running trapezoidal sum (carried across flushes) against numpy's over the record: the same
        # N terms summed in another order, <= N eps x the integral of |p| apart; 8 N eps
        tol = 8 * len(c["time_s"]) * EPS * np.trapezoid(np.abs(c["p_net_W"]), c["time_s"])
        assert st["net_energy_J"] == pytest.approx(e, rel=0, abs=tol)
        assert st["average_net_power_W"] == pytest.approx(e / c["time_s"][-1], rel=0, abs=tol / c["time_s"][-1])
        on_disk = json.loads((Path(st["run_dir"]) / "summary.json").read_text())
        assert on_disk["net_energy_J"] == st["net_energy_J"]
    table = format_table(s["comparison"], s["wall_s_per_stage"])
    assert f"{plan['energy_J']:.1f} J" in table and "19600.0 J" in table
    # the linear-validity rows: the flights' own summary values, no paper value
    r = rows["1 cycle, peak wing deflection / clamp-to-free-edge length"]
    assert r["value"] == fly1["max_wing_deflection_ratio"] and r["paper"] is None and r["relative_difference"] is None
    assert rows["2 cycles, linear wing (peak <= 0.1 L)"]["value"] is s["stages"]["fly_2cycles"]["linear_wing_valid"]
    assert ("yes" if fly1["linear_wing_valid"] else "no") in table
    # the angle-of-attack rows: the flights' own summary values (deg = rad x 180 / pi, one rounding), no paper value
    for group in ("wings", "stabilisers", "fin", "fuselage"):
        r = rows[f"1 cycle, largest |alpha|, {group}"]
        assert r["value"] == pytest.approx(np.degrees(fly1["max_alpha_rad"][group]), rel=2 * EPS) and r["paper"] is None
    assert rows["2 cycles, time beyond |alpha| = 20 deg"]["value"] == s["stages"]["fly_2cycles"]["alpha_beyond_range_s"]
    assert (rows["1 cycle, attached flow (|alpha| <= 20 deg, stall none)"]["value"] is fly1["attached_flow_valid"]
            is (fly1["alpha_beyond_range_s"] == 0.0))


def test_both_protocols_side_by_side_from_their_stages(job):
    s = job.summary
    st = s["stages"]
    rows = {r["protocol"]: r for r in s["protocols"]}
    assert set(rows) == {"paper: open loop", "identified periodic: closed loop (LQR)"}
    paper, ours = rows["paper: open loop"], rows["identified periodic: closed loop (LQR)"]
    assert paper["plan_energy_J"] == st["plan"]["energy_J"] and ours["plan_energy_J"] == st["plan_periodic"]["energy_J"]
    assert paper["power_1cycle_W"] == st["fly_1cycle"]["average_net_power_W"]
    assert ours["power_N_cycles_W"] == st["closed_2cycles"]["average_net_power_W"]
    assert st["closed_2cycles"]["tracking"] == "lqr" and st["fly_2cycles"]["tracking"] == "none"
    assert st["plan_periodic"]["periodic"] is True and st["plan_periodic"]["pointmass_source"] == "identified"
    assert ours["closed_cycles"] == st["closed_2cycles"]["closed_cycles"]
    assert ours["max_end_offset_m"] == max(st["closed_2cycles"]["cycle_end_offset_m"])


def test_readme_quickstart_block_installs_runs_and_tests():
    readme = (ROOT / "README.md").read_text()
    block = re.search(r"<!-- quickstart:begin -->\n```bash\n(.*?)```\n<!-- quickstart:end -->", readme, re.S)
    assert block, "README quick-start block with markers"
    lines = [ln for ln in block.group(1).splitlines() if ln.strip()]
    assert len(lines) == 2, "exactly two quick-start commands"
    assert "pip install" in lines[0] and "kite-exudyn run" in lines[0]
    assert "pytest" in lines[1]


def _run_ci_on(tmp_path, install_cmd, test_cmd):
    """Run the real .ci/run in a copy of the checkout's layout (the script and a README whose quick-start block holds
    the two given commands); returns the completed process."""
    (tmp_path / ".ci").mkdir(parents=True)
    shutil.copy(ROOT / ".ci" / "run", tmp_path / ".ci" / "run")
    (tmp_path / ".venv").mkdir()                                 # a stale environment, which CI must remove first
    (tmp_path / "README.md").write_text("# a project\n\ntext\n<!-- quickstart:begin -->\n```bash\n"
                                        f"{install_cmd}\n{test_cmd}\n```\n<!-- quickstart:end -->\n\nmore text\n")
    return subprocess.run(["bash", str(tmp_path / ".ci" / "run")], cwd="/", capture_output=True, text=True, timeout=60)


def test_ci_runs_the_readme_quickstart_block(tmp_path):
    """CI runs exactly the README block's two commands, in order, from the checkout's root, after removing any old
    .venv, and fails when either fails (checked by running .ci/run itself on a stand-in README)."""
    ok = _run_ci_on(tmp_path / "ok", "test ! -e .venv && pwd > installed.txt",
                    "test -e installed.txt && echo tested > tested.txt")
    assert ok.returncode == 0, ok.stdout + ok.stderr
    assert (tmp_path / "ok" / "installed.txt").read_text().strip() == str(tmp_path / "ok")
    assert (tmp_path / "ok" / "tested.txt").read_text().strip() == "tested"
    failing_tests = _run_ci_on(tmp_path / "tests", "true", "exit 3")
    assert failing_tests.returncode != 0
    failing_install = _run_ci_on(tmp_path / "install", "false", "echo tested > tested.txt")
    assert failing_install.returncode != 0 and not (tmp_path / "install" / "tested.txt").exists()


def test_readme_model_reference_is_the_generated_table():
    from kite_exudyn.params import model_reference_markdown
    assert model_reference_markdown() in (ROOT / "README.md").read_text()
