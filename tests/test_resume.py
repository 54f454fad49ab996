"""Checkpoints and resume: a flight stopped (SIGKILL, SIGINT, a stop request) and resumed from its last checkpoint
gives the channels of the flight that never stopped, bit for bit; bad resumes are refused without touching the
folder.

Reference: the uninterrupted flight of the same seed, chunked the same way (each chunk a fresh solve from the state
the previous one ended in, so a resumed flight does exactly the same arithmetic: equality is exact, not a tolerance).
"""

import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from kite_exudyn import load_model
from kite_exudyn.channels import read_channels
from kite_exudyn.checkpoint import CHECKPOINT_NAME, CheckpointError, read_checkpoint
from kite_exudyn.flight.flight import PARTS_DIR
from kite_exudyn.flight.simulate import FlightCallbacks, simulate

DURATION, EVERY, SEED = 3.0, 1.0, 3      # three chunks; the flights below stop in the third


@pytest.fixture(scope="module")
def model():
    return load_model()


@pytest.fixture(scope="module")
def uninterrupted(model, tmp_path_factory):
    res = simulate(model, duration_s=DURATION, seed=SEED, checkpoint_every_s=EVERY, record=False,
                   logs_dir=tmp_path_factory.mktemp("whole"))
    assert res.status == "completed"
    return res


@pytest.fixture(scope="module")
def uninterrupted_cli(tmp_path_factory):
    """The same uninterrupted flight from the CLI: the reference of the CLI flights below. (The test process may
    run another Exudyn build than the CLI's: a test module that imports exudyn itself loads the regular build,
    the CLI the fast one; their arithmetic differs at the last bits, which Newton's stopping test can carry on.)"""
    logs = tmp_path_factory.mktemp("whole-cli")
    r = subprocess.run(_cli("--duration", DURATION, "--seed", SEED, "--checkpoint-every", EVERY, "--json", "--no-rerun",
                            "--logs", logs), capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-800:]
    s = json.loads(r.stdout)
    return SimpleNamespace(channels=read_channels(Path(s["run_dir"]) / "channels.parquet"), summary=s)


def _assert_same_flight(run_dir: Path, ref) -> None:
    got = read_channels(run_dir / "channels.parquet")
    want = {k: ref.channels[k] for k in ref.channels}
    assert set(got) == set(want)
    for k in want:
        assert np.array_equal(got[k], want[k]), k          # bit-identical (see the module docstring)
    s = json.loads((run_dir / "summary.json").read_text())
    for key in ("status", "duration_s", "net_energy_J", "energy_per_cycle_J", "peak_tension_N", "samples",
                "wingtip_deflection_range_m", "alpha_wing_range_rad", "max_wing_deflection_ratio"):
        assert s[key] == ref.summary[key], key


def _cli(*args, **kw):
    return [sys.executable, "-m", "kite_exudyn", "simulate", *map(str, args)]


def _start_and_stop_in_third_chunk(tmp_path, sig):
    """Start the CLI flight, wait for its checkpoint at t = 2 s (the third chunk's start), send ``sig``."""
    proc = subprocess.Popen(_cli("--duration", DURATION, "--seed", SEED, "--checkpoint-every", EVERY, "--json",
                                 "--logs", tmp_path), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 300
    step = None
    while time.monotonic() < deadline and proc.poll() is None:
        cks = list(tmp_path.glob(f"*/{CHECKPOINT_NAME}"))
        if cks:
            try:
                step = read_checkpoint(cks[0].parent).meta["step"]
            except CheckpointError:
                step = None
            if step == 1000:                  # t = 2 s: the third chunk is being flown
                break
        time.sleep(0.05)
    assert proc.poll() is None and step == 1000, proc.stderr.read() if proc.poll() is not None else step
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=120)
    return proc.returncode, out, err, cks[0].parent


def test_sigkill_in_the_third_chunk_then_resume_gives_the_uninterrupted_channels(uninterrupted_cli, tmp_path):
    code, out, err, run = _start_and_stop_in_third_chunk(tmp_path, signal.SIGKILL)
    assert code == -9
    assert (run / PARTS_DIR).is_dir() and not (run / "summary.json").exists()    # killed: nothing joined
    # the recording is written by a process of its own, which ends the file (footer included) when the killed
    # flight's pipe closes: the killed run's recording verifies (in the flight's process the footer was lost)
    env = dict(os.environ, RERUN_ANALYTICS="0", HOME=str(tmp_path / "home"))
    deadline, verified = time.monotonic() + 120, None
    while time.monotonic() < deadline and verified is None:
        r = subprocess.run([str(Path(sys.executable).with_name("rerun")), "rrd", "verify", str(run / "recording.rrd")],
                           env=env, capture_output=True, text=True, timeout=120)
        verified = True if r.returncode == 0 else None
        time.sleep(0.5)
    assert verified, r.stderr[-500:]
    r = subprocess.run(_cli("--resume", run, "--json"), capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-800:]
    s = json.loads(r.stdout)
    assert s["status"] == "completed" and s["run_dir"] == str(run)
    assert not (run / PARTS_DIR).exists()
    _assert_same_flight(run, uninterrupted_cli)
    assert (run / "recording.rrd").is_file() and (run / "recording.from-2s.rrd").is_file()


def test_sigint_in_the_third_chunk_then_resume_gives_the_uninterrupted_channels(uninterrupted_cli, tmp_path):
    code, out, err, run = _start_and_stop_in_third_chunk(tmp_path, signal.SIGINT)
    assert code == 130, err[-500:]
    assert json.loads(out)["status"] == "interrupted"
    r = subprocess.run(_cli("--resume", run, "--json", "--no-rerun"), capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-800:]
    _assert_same_flight(run, uninterrupted_cli)


def test_stop_request_then_resume_in_process(model, uninterrupted, tmp_path):
    stopped = simulate(model, duration_s=DURATION, seed=SEED, checkpoint_every_s=EVERY, record=False,
                       logs_dir=tmp_path, callbacks=FlightCallbacks(stop=lambda t: t >= 2.5))
    assert stopped.status == "interrupted"
    assert read_checkpoint(stopped.run_dir).meta["time_s"] == pytest.approx(2.0, rel=1e-15)
    res = simulate(model, duration_s=DURATION, seed=SEED, checkpoint_every_s=EVERY, record=False,
                   resume=stopped.run_dir)
    assert res.run_dir == stopped.run_dir and res.status == "completed"
    _assert_same_flight(res.run_dir, uninterrupted)


def _folder_digest(folder: Path) -> dict:
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def stopped_run(model, tmp_path_factory):
    res = simulate(model, duration_s=DURATION, seed=SEED, checkpoint_every_s=EVERY, record=False,
                   logs_dir=tmp_path_factory.mktemp("stopped"), callbacks=FlightCallbacks(stop=lambda t: t >= 1.2))
    assert res.status == "interrupted"
    return res.run_dir


def _bad_resume(run: Path, *extra):
    before = _folder_digest(run)
    r = subprocess.run(_cli(*extra, "--resume", run), capture_output=True, text=True, timeout=300)
    assert r.returncode == 2, r.stderr[-500:]
    assert r.stderr.strip().count("\n") == 0 and "Traceback" not in r.stderr
    assert _folder_digest(run) == before                 # nothing in the folder changed
    return r.stderr.strip()


def test_resume_refuses_a_folder_without_a_checkpoint(tmp_path):
    (tmp_path / "run").mkdir()
    assert "no checkpoint" in _bad_resume(tmp_path / "run")


def test_resume_refuses_another_model(stopped_run, tmp_path):
    src = Path(load_model().source).read_text()
    other = tmp_path / "other.toml"
    other.write_text(src.replace("output_step_s = 0.02 ", "output_step_s = 0.04 ", 1))
    assert other.read_text() != src
    assert "model_sha256" in _bad_resume(stopped_run, other)


def test_resume_refuses_another_trajectory_or_seed(stopped_run, tmp_path):
    from kite_exudyn.trajectory import write_trajectory
    assert "seed" in _bad_resume(stopped_run, "--seed", SEED + 1)
    n = np.linspace(0.0, 2.0, 11)
    k = len(n)
    traj = write_trajectory(tmp_path / "programme.json", {
        "t_s": n.tolist(), "theta_rad": [0.0113] * k, "tension_N": [61.0] * k, "y_m": [-800.0] * k,
        "z_m": [400.0] * k, "ydot_m_s": [0.0] * k, "zdot_m_s": [0.0] * k, "energy_J": 0.0, "average_power_W": 0.0,
        "method": "test", "iterations": 0, "wall_s": 0.0, "max_constraint_violation": 0.0, "status": "optimal",
        "point_mass_model": {}})
    assert "trajectory_sha256" in _bad_resume(stopped_run, "--trajectory", traj)


def test_resume_refuses_a_corrupt_checkpoint(stopped_run, tmp_path):
    import shutil
    run = tmp_path / "corrupt"
    shutil.copytree(stopped_run, run)
    ck = run / CHECKPOINT_NAME
    data = bytearray(ck.read_bytes())
    data[len(data) // 2] ^= 0xFF                          # one flipped byte: the zip's CRC-32 catches it
    ck.write_bytes(bytes(data))
    assert "corrupt checkpoint" in _bad_resume(run)
    ck.write_bytes(bytes(data[:100]))                     # cut off
    assert "corrupt checkpoint" in _bad_resume(run)


def test_resume_refuses_a_completed_flight(uninterrupted):
    assert "completed" in _bad_resume(uninterrupted.run_dir)


def test_a_campaign_sample_left_by_a_killed_worker_resumes_from_its_checkpoint(model, uninterrupted, tmp_path):
    """run_sample (a campaign's worker task) finds the temporary folder of a killed attempt with its checkpoint
    and flies on from it; the sample ends complete, in its final folder, with the uninterrupted channels."""
    from kite_exudyn.campaigns.campaign import run_sample
    from kite_exudyn.runs import RunDir
    samples = tmp_path / "campaign" / "samples"
    samples.mkdir(parents=True)
    sid = "set000-seed0003"
    killed = simulate(model, duration_s=DURATION, seed=SEED, checkpoint_every_s=EVERY, record=False,
                      parent=RunDir("campaign/samples", samples), stage=f".tmp-{sid}-abc123",
                      callbacks=FlightCallbacks(stop=lambda t: t >= 2.5))
    (killed.run_dir / "summary.json").unlink()           # a killed worker writes no summary
    job = {"folder": str(tmp_path / "campaign"), "campaign_id": "campaign", "sample_id": sid, "set_index": 0,
           "seed": SEED, "parameters": {}, "model_file": model.source, "cycles": 1, "duration_s": DURATION,
           "record": False, "trajectory_file": None, "checkpoint_every_s": EVERY}
    row = run_sample(job)
    assert row["status"] == "completed"
    assert not killed.run_dir.exists() and (samples / sid / "summary.json").is_file()
    got = read_channels(samples / sid / "channels.parquet")
    assert all(np.array_equal(got[k], uninterrupted.channels[k]) for k in uninterrupted.channels)
