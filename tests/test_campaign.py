"""Monte-Carlo campaigns on dask.distributed (kite_exudyn.campaigns.campaign).

References: the statistics are recomputed here from the samples' own summary.json files with numpy and
scipy's Student t (independent of the campaign's code path); resume and fault handling are checked by what
ends up on disk (which sample folders exist, which were run again).
"""

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from scipy.stats import t as student

from kite_exudyn import load_model
from kite_exudyn.executor import FlightExecutor
from kite_exudyn.campaigns.campaign import campaign, parameter_sets, statistics
from kite_exudyn.params import ModelError

DURATION_S = 0.4            # a short flight: the samples take about a second each


@pytest.fixture(scope="module")
def model():
    return load_model()


@pytest.fixture(scope="module")
def hold_trajectory(tmp_path_factory):
    """A two-node constant trajectory (the point-mass trim inputs), so samples skip the full-model trim."""
    from optim import write_trajectory
    p = tmp_path_factory.mktemp("traj") / "hold.json"
    n = [0.0, 40.0]
    write_trajectory(p, {"t_s": n, "theta_rad": [0.0113, 0.0113], "tension_N": [61.0, 61.0], "y_m": [-800.0, -800.0],
                         "z_m": [400.0, 400.0], "ydot_m_s": [0.0, 0.0], "zdot_m_s": [0.0, 0.0], "energy_J": 0.0,
                         "average_power_W": 0.0, "method": "test", "iterations": 0, "wall_s": 0.0,
                         "max_constraint_violation": 0.0, "status": "optimal", "point_mass_model": {}})
    return str(p)


@pytest.fixture(scope="module")
def four(model, hold_trajectory, tmp_path_factory):
    logs = tmp_path_factory.mktemp("campaign")
    return campaign(model, seeds=range(4), trajectory=hold_trajectory, duration_s=DURATION_S, workers=2, logs_dir=logs)


def _ci(values):
    v = np.asarray(values, float)
    n = len(v)
    m, s = v.mean(), v.std(ddof=1)
    h = student.ppf(0.975, n - 1) * s / np.sqrt(n)
    return m, s, (m - h, m + h)


def test_local_two_worker_campaign_of_four_samples(four):
    res = four
    assert res.status == "completed" and res.summary["completed"] == 4 and res.summary["workers"] == 2
    folders = sorted(p.name for p in (res.folder / "samples").iterdir())
    assert folders == [f"set00-seed{s:04d}" for s in range(4)]
    table = pq.read_table(res.folder / "samples.parquet")
    assert table.num_rows == 4 and set(table.column("status").to_pylist()) == {"completed"}
    assert len(set(table.column("worker").to_pylist())) >= 1
    # a sample's time on its worker contains its flight, and it started within the campaign's own wall time
    task, flight = table.column("task_wall_s").to_numpy(), table.column("wall_s").to_numpy()
    started = table.column("task_started_unix_s").to_numpy()
    assert np.all(task > flight) and np.all(np.ptp(started) < res.summary["wall_s"])
    # the statistics equal those computed from the samples' own summaries (rounding of a 4-term mean: 1e-12)
    sums = [json.loads((res.folder / "samples" / f / "summary.json").read_text()) for f in folders]
    m, s, (lo, hi) = _ci([x["average_net_power_W"] for x in sums])
    st = res.statistics[0]["average_net_power_W"]
    assert st["n"] == 4
    # the same 4-term mean, standard deviation and t quantile in another order: a few eps of the mean; the std
    # subtracts the mean (cancellation mean/std ~ 1e2 at most here): 1e-12 relative holds both
    assert st["mean"] == pytest.approx(m, rel=1e-12, abs=1e-12) and st["std"] == pytest.approx(s, rel=1e-12)
    assert st["ci95"] == pytest.approx([lo, hi], rel=1e-12, abs=1e-12)
    e = [np.mean(x["energy_per_cycle_J"]) for x in sums]
    assert res.statistics[0]["energy_per_cycle_J"]["mean"] == pytest.approx(np.mean(e), rel=1e-12, abs=1e-12)
    # different seeds, different gusts
    assert len(set(np.round([x["average_net_power_W"] for x in sums], 9))) == 4
    on_disk = json.loads((res.folder / "summary.json").read_text())
    assert on_disk["statistics"][0]["average_net_power_W"]["mean"] == pytest.approx(m, rel=1e-12, abs=1e-12)
    assert (res.folder / "recording.rrd").is_file() and any((res.folder / "figures").iterdir())


def test_resume_runs_exactly_the_missing_sample(model, hold_trajectory, four):
    import shutil
    removed = four.folder / "samples" / "set00-seed0002"
    kept = {p.name: (p / "summary.json").stat().st_mtime_ns for p in (four.folder / "samples").iterdir()
            if p != removed}
    shutil.rmtree(removed)
    again = campaign(model, seeds=range(4), trajectory=hold_trajectory, duration_s=DURATION_S, workers=2,
                     logs_dir=four.folder.parent)
    assert again.folder == four.folder                       # the same campaign: its folder is found again
    assert again.summary["samples_run_now"] == 1 and again.summary["completed"] == 4
    assert (removed / "summary.json").is_file()
    for name, mtime in kept.items():                          # the complete ones were not run again
        assert (four.folder / "samples" / name / "summary.json").stat().st_mtime_ns == mtime
    by_resume = campaign(model, resume=four.folder)           # nothing left: resume runs nothing
    assert by_resume.summary["samples_run_now"] == 0 and by_resume.summary["completed"] == 4


def test_a_worker_killed_during_a_sample_still_completes_every_sample(model, hold_trajectory, tmp_path):
    """SIGKILL one worker process while it flies a sample: its nanny starts a new worker, the scheduler hands the
    sample to a worker again (allowed-failures = 1), and the campaign ends with all samples completed."""
    from dask.distributed import Client, LocalCluster
    import dask
    with dask.config.set({"distributed.scheduler.allowed-failures": 1, "logging.distributed": "error"}):
        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
    try:
        pids = client.run(os.getpid)
        out = {}

        def go():
            out["res"] = campaign(model, seeds=range(4), trajectory=hold_trajectory, duration_s=1.5, client=client,
                                  logs_dir=tmp_path)

        th = threading.Thread(target=go)
        th.start()
        killed = None
        t0 = time.time()
        while killed is None and time.time() - t0 < 120:
            busy = [w for w, tasks in client.processing().items() if tasks]
            running = list(tmp_path.glob("campaign-*/samples/.tmp-*"))
            if busy and running:
                time.sleep(0.5)                               # inside the flight
                killed = pids[busy[0]]
                os.kill(killed, signal.SIGKILL)
            time.sleep(0.1)
        th.join(timeout=300)
        assert killed is not None
        res = out["res"]
        assert res.summary["completed"] == 4 and res.summary["failed"] == 0, res.summary
        assert not list(res.folder.glob("samples/.tmp-*"))   # no leftover of the killed attempt
    finally:
        client.close()
        cluster.close()


def test_a_sweep_of_two_values_gives_two_statistics_rows(model, hold_trajectory, tmp_path):
    sweep = {"wing.youngs_modulus_Pa": [1e8, 4e8]}
    assert parameter_sets(model, sweep) == [{"wing.youngs_modulus_Pa": 1e8}, {"wing.youngs_modulus_Pa": 4e8}]
    res = campaign(model, seeds=[0, 1], sweep=sweep, trajectory=hold_trajectory, duration_s=DURATION_S, workers=2,
                   logs_dir=tmp_path)
    assert [s["parameters"] for s in res.statistics] == [{"wing.youngs_modulus_Pa": 1e8}, {"wing.youngs_modulus_Pa": 4e8}]
    assert [s["completed"] for s in res.statistics] == [2, 2]
    table = pq.read_table(res.folder / "samples.parquet")
    assert sorted(table.column("wing.youngs_modulus_Pa").to_pylist()) == [1e8, 1e8, 4e8, 4e8]
    with pytest.raises(ModelError, match="wing.bogus"):
        parameter_sets(model, {"wing.bogus": [1.0]})
    with pytest.raises(ModelError, match="youngs_modulus_Pa"):
        parameter_sets(model, {"wing.youngs_modulus_Pa": [-1.0]})


def test_statistics_count_statuses_and_use_only_completed_flights():
    rows = [{"set_index": 0, "status": st, "average_net_power_W": p, "mean_energy_per_cycle_J": 40 * p}
            for st, p in (("completed", 100.0), ("completed", 120.0), ("completed", 110.0), ("diverged", -5e3),
                          ("failed", float("nan")))]
    s = statistics(rows, [{}])[0]
    assert (s["completed"], s["diverged"], s["failed"]) == (3, 1, 1)
    m, sd, ci = _ci([100.0, 120.0, 110.0])
    # a 3-term mean and the t interval of integers: a few eps
    assert s["average_net_power_W"]["mean"] == pytest.approx(m, rel=1e-12)
    assert s["average_net_power_W"]["ci95"] == pytest.approx(ci, rel=1e-12)


def _fails(job):
    raise RuntimeError(f"broken sample {job}")


def test_a_job_that_fails_twice_is_reported_with_its_error():
    seen = []
    with FlightExecutor(workers=1) as ex:
        ex.run(_fails, ["x"], lambda job, result, error: seen.append((job, result, error)))
    (job, result, error), = seen
    assert job == "x" and result is None and "broken sample x" in str(error)


def test_campaign_cli_bad_input_exit_2(tmp_path):
    bad = tmp_path / "sweep.toml"
    bad.write_text("wing.bogus = [1]\n")
    for args in (["--seeds", "a:b"], ["--sweep", str(bad)], ["--cycles", "0"], ["--resume", str(tmp_path)]):
        r = subprocess.run([sys.executable, "-m", "kite_exudyn", "campaign", *args, "--logs", str(tmp_path)],
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 2, (args, r.stderr)
        assert r.stderr.strip().count("\n") == 0 and "Traceback" not in r.stderr
