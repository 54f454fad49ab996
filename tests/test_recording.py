"""Rerun recordings (kite_exudyn.recording), read back with rerun.chunk.RrdReader and the rerun CLI.

The synthetic run below (``fake_batch``) stands in for the simulator: a kite on a circle-ish path
with plate-like wing meshes; :func:`write_fake_run` is reused by tests/test_figures.py.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from kite_exudyn.channels import CHANNELS, LOAD_POINTS, ChannelWriter, read_channels

RERUN_CLI = Path(sys.executable).with_name("rerun")
NV_SPAN, NV_CHORD = 6, 4


def wing_grid(nx=NV_SPAN, ny=NV_CHORD):
    """Triangles (T,3) of an nx x ny vertex grid and its undeformed body-frame vertices (V,3)."""
    xs, ys = np.meshgrid(np.linspace(0.0, 3.0, nx), np.linspace(0.0, 0.75, ny), indexing="ij")
    tri = []
    for i in range(nx - 1):
        for j in range(ny - 1):
            a, b, c, d = i * ny + j, i * ny + j + 1, (i + 1) * ny + j, (i + 1) * ny + j + 1
            tri += [[a, c, b], [b, c, d]]
    verts = np.column_stack([ys.ravel() - 0.375, xs.ravel() + 0.25, np.zeros(nx * ny)])
    return np.array(tri, dtype=np.int64), verts


def fake_batch(k: int, t0: float, dt: float = 0.02, cycles_s: float = 40.0):
    """k synthetic samples from t0: (channels dict with every registered channel, scene dict)."""
    t = t0 + dt * np.arange(k)
    ph = 2 * np.pi * t / cycles_s
    y, z = -800 + 60 * np.sin(ph), 400 + 40 * np.sin(2 * ph)
    ch = {n: np.zeros(k) for n in CHANNELS}
    ch.update(time_s=t, r_x_m=np.zeros(k), r_y_m=y, r_z_m=z, roll_rad=0.01 * np.sin(3 * ph),
              pitch_rad=0.2 * np.sin(ph), yaw_rad=0.02 * np.cos(ph), wingtip_deflection_m=0.1 * np.sin(ph) ** 2,
              wind_y_m_s=-9 + 0.5 * np.sin(7 * ph), tension_N=250 + 200 * np.sin(ph),
              reel_out_speed_m_s=2 * np.cos(ph))
    ch["p_tether_W"] = ch["tension_N"] * ch["reel_out_speed_m_s"]
    ch["p_attitude_W"] = -5 * np.ones(k)
    ch["p_net_W"] = ch["p_tether_W"] + ch["p_attitude_W"]
    ch["e_net_J"] = np.cumsum(ch["p_net_W"]) * dt
    for i, p in enumerate(LOAD_POINTS):
        ch[f"alpha_{p}_rad"] = 0.05 + 0.01 * i + 0.03 * np.sin(ph + i)
    pos = np.column_stack([np.zeros(k), y, z])
    C = np.tile(np.eye(3), (k, 1, 1))
    _, v0 = wing_grid()
    und_r = pos[:, None, :] + v0[None]
    und_l = pos[:, None, :] + v0[None] * np.array([1, -1, 1])
    bend = (v0[:, 1] ** 2)[None, :, None] * np.array([0, 0, 1.0]) * 0.01 * np.sin(ph)[:, None, None]
    scene = {"fuselage_position": pos, "C_af": C,
             "wing_vertices": {"right": und_r + bend, "left": und_l + bend},
             "wing_vertices_undeformed": {"right": und_r, "left": und_l},
             "load_points": pos[:, None, :] + np.linspace(-1, 1, 10)[None, :, None] * np.array([0, 1, 0]),
             "lift_N": np.tile([0, 0, 10.0], (k, 10, 1)), "drag_N": np.tile([0, -2.0, 0], (k, 10, 1)),
             "wind_at_kite_m_s": np.tile([0, -9.0, 0], (k, 1)), "tether_end": pos}
    return ch, scene


def make_sim_recorder(run_dir, run_id="run-a", enabled=True, exaggeration=1.0):
    from kite_exudyn.recording import SimRecorder
    tri, _ = wing_grid()
    rec = SimRecorder(run_dir, run_id, wing_triangles={"right": tri, "left": tri}, exaggeration=exaggeration,
                      enabled=enabled)
    rec.log_static(fuselage_length_m=4.0, fuselage_radius_m=0.25,
                   stabiliser_outlines={"htail": np.array([[-2, -1, 0], [-2, 1, 0], [-1.6, 1, 0], [-1.6, -1, 0.0]]),
                                        "fin": np.array([[-2, 0, 0], [-2, 0, 0.6], [-1.7, 0, 0.0]])})
    return rec


def write_fake_run(run_dir: Path, run_id="run-a", batches=3, k=50, dt=0.02, record=True, cycles=1):
    """A run folder: channels.parquet (+ recording.rrd), summary.json; returns the channels written."""
    run_dir.mkdir(parents=True, exist_ok=True)
    rec = make_sim_recorder(run_dir, run_id, enabled=record)
    w = ChannelWriter(run_dir / "channels.parquet", metadata={"run_id": run_id})
    try:
        for b in range(batches):
            ch, scene = fake_batch(k, b * k * dt, dt, cycles_s=batches * k * dt / cycles)
            w.append(ch)
            rec.add_samples(ch, scene)
            rec.flush()
    finally:
        w.close()
        rec.close()
    cols = read_channels(run_dir / "channels.parquet")
    duration = float(cols["time_s"][-1] - cols["time_s"][0] + dt)
    summary = {"run_id": run_id, "kind": "simulate", "cycles": cycles, "duration_s": duration,
               "average_net_power_W": float(np.mean(cols["p_net_W"]))}
    (run_dir / "summary.json").write_text(json.dumps(summary))
    return cols


def _rrd_env(tmp_path_factory):
    home = tmp_path_factory.mktemp("rerun-home")
    env = dict(os.environ, RERUN_ANALYTICS="0", HOME=str(home), XDG_CONFIG_HOME=str(home / "config"),
               XDG_DATA_HOME=str(home / "data"))
    subprocess.run([str(RERUN_CLI), "analytics", "disable"], env=env, capture_output=True, timeout=60)
    return env


@pytest.fixture(scope="module")
def rrd_env(tmp_path_factory):
    """Environment for the rerun CLI with analytics off and its config in a temporary home."""
    return _rrd_env(tmp_path_factory)


def _rrd(env, *args):
    return subprocess.run([str(RERUN_CLI), "rrd", *map(str, args)], env=env, capture_output=True, text=True,
                          timeout=120)


def read_scalars(path: Path, entity: str) -> np.ndarray:
    import rerun as rr
    vals = []
    for chunk in rr.chunk.RrdReader(str(path)).stream().filter(content=entity, components="Scalars:scalars"):
        b = chunk.to_record_batch()
        col = b.column(b.schema.get_field_index("Scalars:scalars"))
        t = b.column(b.schema.get_field_index("sim_time")).cast("int64").to_numpy()
        vals.append(np.column_stack([t * 1e-9, np.array([x[0] for x in col.to_pylist()])]))
    if not vals:
        return np.zeros((0, 2))
    out = np.vstack(vals)
    return out[np.argsort(out[:, 0], kind="stable")]


@pytest.fixture(scope="module")
def fake_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("sim") / "run"
    cols = write_fake_run(d, batches=3, k=40)
    return d, cols


def test_entity_paths_exist(fake_run):
    import rerun as rr
    d, _ = fake_run
    paths = set(rr.chunk.RrdReader(str(d / "recording.rrd")).store().schema().entity_paths())
    expected = {"/kite/r_y_m", "/kite/roll_rad", "/kite/wingtip_deflection_m", "/wind/wind_y_m_s",
                "/tether/tension_N", "/tether/reel_out_speed_m_s", "/power/p_net_W", "/power/e_net_J",
                "/aero/wing_r1/alpha_wing_r1_rad", "/aero/fuselage/alpha_fuselage_rad",
                "/world/fuselage", "/world/fuselage/hull", "/world/fuselage/stabilisers/htail",
                "/world/wing/right", "/world/wing/left", "/world/load_points", "/world/aero/lift",
                "/world/aero/drag", "/world/wind", "/world/tether", "/world/winch", "/world/axes",
                "/meta/exaggeration", "/world/trail/00000", "/world/trail/00002"}
    assert expected <= paths, expected - paths
    assert "/kite/time_s" not in paths


def test_scalar_series_matches_parquet(fake_run):
    d, cols = fake_run
    got = read_scalars(d / "recording.rrd", "/power/p_net_W")
    assert got.shape[0] == cols["p_net_W"].shape[0] == 120
    np.testing.assert_allclose(got[:, 0], cols["time_s"], atol=1e-9)
    np.testing.assert_allclose(got[:, 1], cols["p_net_W"], rtol=1e-12)


def test_mesh_vertices_per_sample_and_exaggeration(tmp_path):
    import rerun as rr
    rec = make_sim_recorder(tmp_path, exaggeration=10.0)
    ch, scene = fake_batch(5, 3.0)
    rec.add_samples(ch, scene)
    rec.close()
    rows = []
    for chunk in rr.chunk.RrdReader(str(tmp_path / "recording.rrd")).stream().filter(
            content="/world/wing/right", components="Mesh3D:vertex_positions"):
        b = chunk.to_record_batch()
        rows += b.column(b.schema.get_field_index("Mesh3D:vertex_positions")).to_pylist()
    rows = [r for r in rows if r is not None]
    assert len(rows) == 5 and len(rows[0]) == NV_SPAN * NV_CHORD
    v = np.array(rows[-1])
    u, d = scene["wing_vertices_undeformed"]["right"][-1], scene["wing_vertices"]["right"][-1]
    np.testing.assert_allclose(v, u + 10.0 * (d - u), atol=1e-3)   # stored as float32


def test_completed_recording_verifies(fake_run, rrd_env):
    d, _ = fake_run
    r = _rrd(rrd_env, "verify", d / "recording.rrd")
    assert r.returncode == 0, r.stdout + r.stderr


def test_identical_runs_compare_equal(tmp_path, rrd_env):
    write_fake_run(tmp_path / "a", run_id="same", batches=2, k=20)
    write_fake_run(tmp_path / "b", run_id="same", batches=2, k=20)
    r = _rrd(rrd_env, "compare", tmp_path / "a" / "recording.rrd", tmp_path / "b" / "recording.rrd")
    assert r.returncode == 0, r.stdout + r.stderr
    # and a real difference is caught
    write_fake_run(tmp_path / "c", run_id="same", batches=3, k=20)
    r = _rrd(rrd_env, "compare", tmp_path / "a" / "recording.rrd", tmp_path / "c" / "recording.rrd")
    assert r.returncode != 0


@pytest.mark.filterwarnings("ignore:RRD file has no footer")
def test_killed_process_keeps_flushed_batches(tmp_path, rrd_env):
    here = Path(__file__).resolve().parent
    script = textwrap.dedent(f"""
        import os, signal, sys
        sys.path.insert(0, {str(here)!r})
        from test_recording import fake_batch, make_sim_recorder
        rec = make_sim_recorder({str(tmp_path)!r}, "killed")
        for b in range(3):
            ch, scene = fake_batch(25, b * 0.5)
            rec.add_samples(ch, scene)
            rec.flush()
        ch, scene = fake_batch(25, 1.5)
        rec.add_samples(ch, scene)      # buffered, never flushed: lost
        print("flushed", flush=True)
        os.kill(os.getpid(), signal.SIGKILL)
    """)
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert "flushed" in r.stdout and r.returncode == -9, r.stderr
    got = read_scalars(tmp_path / "recording.rrd", "/power/p_net_W")
    assert got.shape[0] == 75
    np.testing.assert_allclose(got[-1, 0], 1.48, atol=1e-9)
    # no footer: verify complains, optimize repairs it
    assert _rrd(rrd_env, "verify", tmp_path / "recording.rrd").returncode != 0
    fixed = tmp_path / "fixed.rrd"
    assert _rrd(rrd_env, "optimize", tmp_path / "recording.rrd", "-o", fixed).returncode == 0
    assert _rrd(rrd_env, "verify", fixed).returncode == 0


def test_disabled_recorders_write_nothing(tmp_path):
    from kite_exudyn.recording import PlannerRecorder, ValidationRecorder
    code = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(Path(__file__).resolve().parent)!r})
        from test_recording import fake_batch, make_sim_recorder
        rec = make_sim_recorder({str(tmp_path)!r}, enabled=False)
        ch, scene = fake_batch(10, 0.0)
        rec.add_samples(ch, scene); rec.flush(); rec.close()
        print("rerun" in sys.modules)
    """)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.stdout.strip() == "False", r.stderr
    p = PlannerRecorder(tmp_path, "p", enabled=False)
    p.log_iteration({"iteration": 0, "t_s": [0, 1], "y_m": [0, 1], "z_m": [0, 1]})
    p.log_final({"t_s": [0, 1], "y_m": [0, 1], "z_m": [0, 1]})
    p.close()
    v = ValidationRecorder(tmp_path, "v", enabled=False)
    v.log_checks("x")
    v.close()
    assert list(tmp_path.iterdir()) == []


def test_close_is_idempotent_and_flushes_the_rest(tmp_path):
    rec = make_sim_recorder(tmp_path)
    ch, scene = fake_batch(7, 0.0)
    rec.add_samples(ch, scene)
    rec.close()
    rec.close()
    rec.add_samples(ch, scene)  # ignored after close
    assert read_scalars(tmp_path / "recording.rrd", "/tether/tension_N").shape[0] == 7


def test_unregistered_channel_raises(tmp_path):
    rec = make_sim_recorder(tmp_path)
    with pytest.raises(ValueError, match="nope_x"):
        rec.add_samples({"time_s": np.zeros(2), "nope_x": np.zeros(2)})
    rec.close()


def test_planner_and_validation_recordings(tmp_path, rrd_env):
    import rerun as rr
    from kite_exudyn.recording import PlannerRecorder, ValidationRecorder
    t = np.linspace(0, 40, 41)
    p = PlannerRecorder(tmp_path / "plan", "plan-1")
    for i in (0, 1, 0):   # a second continuation stage restarts the count
        p.log_iteration({"iteration": i, "t_s": t, "y_m": -800 + 10 * np.sin(t / 6), "z_m": 400 + 5 * np.cos(t / 6),
                         "theta_rad": 0.1 * np.sin(t / 6), "tension_N": 100 + 50 * np.sin(t / 6),
                         "energy_J": 1000.0 * (i + 1), "violation": 10.0 ** -i, "trust_radius": 1.0 / (i + 1),
                         "subproblem_s": 0.1})
    p.log_final({"t_s": t, "y_m": -800 + 0 * t, "z_m": 400 + 0 * t, "theta_rad": 0 * t, "tension_N": 60 + 0 * t,
                 "ydot_m_s": 0 * t, "zdot_m_s": 0 * t, "energy_J": 19000.0, "average_power_W": 475.0})
    p.close()
    paths = set(rr.chunk.RrdReader(str(tmp_path / "plan" / "recording.rrd")).store().schema().entity_paths())
    assert {"/planner/path", "/planner/energy/energy_J", "/planner/violation", "/planner/trust_radius",
            "/planner/profiles/theta_deg", "/planner/final/path", "/planner/final/summary"} <= paths
    assert _rrd(rrd_env, "verify", tmp_path / "plan" / "recording.rrd").returncode == 0
    seq = []
    for chunk in rr.chunk.RrdReader(str(tmp_path / "plan" / "recording.rrd")).stream().filter(
            content="/planner/energy/energy_J", components="Scalars:scalars"):
        b = chunk.to_record_batch()
        seq += b.column(b.schema.get_field_index("iteration")).to_pylist()
    assert sorted(seq) == [0, 1, 2]
    v = ValidationRecorder(tmp_path / "val", "val-1")
    v.log_checks("| check | ok |\n|---|---|\n| energy | yes |")
    v.log_energy_series(t, {"kinetic_J": t ** 2, "potential_J": -t})
    v.close()
    paths = set(rr.chunk.RrdReader(str(tmp_path / "val" / "recording.rrd")).store().schema().entity_paths())
    assert {"/validation/checks", "/validation/energy/kinetic_J", "/validation/energy/potential_J"} <= paths


def test_transform_and_tether_columns_match_rerun_semantics(tmp_path):
    """The hand-built Arrow columns equal what rerun's own converters make (Mat3x3 column-major)."""
    import rerun as rr
    from scipy.spatial.transform import Rotation
    rec = make_sim_recorder(tmp_path)
    ch, scene = fake_batch(4, 0.0)
    C = Rotation.from_euler("xyz", [[0.1, 0.2, 0.3], [0.4, -0.5, 0.6], [0, 0, 1.0], [1.0, 0, 0]]).as_matrix()
    scene["C_af"] = C
    rec.add_samples(ch, scene)
    rec.close()

    def column(entity, component):
        out = []
        for chunk in rr.chunk.RrdReader(str(tmp_path / "recording.rrd")).stream().filter(
                content=entity, components=component):
            b = chunk.to_record_batch()
            out += [r for r in b.column(b.schema.get_field_index(component)).to_pylist() if r is not None]
        return out

    mats = np.array([r[0] for r in column("/world/fuselage", "Transform3D:mat3x3")])
    expected = np.array(rr.components.TransformMat3x3Batch(list(C)).as_arrow_array().to_pylist())
    np.testing.assert_allclose(mats, expected, atol=1e-6)
    trans = np.array([r[0] for r in column("/world/fuselage", "Transform3D:translation")])
    np.testing.assert_allclose(trans, scene["fuselage_position"], atol=1e-4)
    strips = column("/world/tether", "LineStrips3D:strips")
    assert len(strips) == 4
    np.testing.assert_allclose(np.array(strips[2][0]), [[0, 0, 0], scene["tether_end"][2]], atol=1e-4)
    lift = column("/world/aero/lift", "Arrows3D:vectors")
    assert len(lift) == 4 and len(lift[0]) == 10
