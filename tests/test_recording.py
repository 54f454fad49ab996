"""Rerun recordings (kite_exudyn.flight.recording), read back with rerun.chunk.RrdReader and the rerun CLI.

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

from kite_exudyn.aero import LOAD_POINT_NAMES
from kite_exudyn.channels import CHANNELS, ChannelWriter, read_channels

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
    for i, p in enumerate(LOAD_POINT_NAMES):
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
    from kite_exudyn.flight.recording import SimRecorder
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
    # rerun stores the timeline in integer nanoseconds (rounding <= 0.5 ns) and scalars as float64 (the same numbers)
    np.testing.assert_allclose(got[:, 0], cols["time_s"], rtol=0, atol=1e-9)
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
    np.testing.assert_allclose(got[-1, 0], 1.48, atol=1e-9)                # integer nanoseconds, as above
    # no footer: verify complains, optimize repairs it
    assert _rrd(rrd_env, "verify", tmp_path / "recording.rrd").returncode != 0
    fixed = tmp_path / "fixed.rrd"
    assert _rrd(rrd_env, "optimize", tmp_path / "recording.rrd", "-o", fixed).returncode == 0
    assert _rrd(rrd_env, "verify", fixed).returncode == 0


def test_disabled_recorders_write_nothing(tmp_path):
    from kite_exudyn.plan.recording import PlannerRecorder
    from kite_exudyn.validation.recording import ValidationRecorder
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
    from kite_exudyn.plan.recording import PlannerRecorder
    from kite_exudyn.validation.recording import ValidationRecorder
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
    # float32 storage: entries <= 1 carry 6e-8, positions of ~900 m 3e-5 m (half an ulp); 1e-6 / 1e-4
    np.testing.assert_allclose(mats, expected, atol=1e-6)
    trans = np.array([r[0] for r in column("/world/fuselage", "Transform3D:translation")])
    np.testing.assert_allclose(trans, scene["fuselage_position"], atol=1e-4)
    strips = column("/world/tether", "LineStrips3D:strips")
    assert len(strips) == 4
    np.testing.assert_allclose(np.array(strips[2][0]), [[0, 0, 0], scene["tether_end"][2]], atol=1e-4)
    lift = column("/world/aero/lift", "Arrows3D:vectors")
    assert len(lift) == 4 and len(lift[0]) == 10


# -- what the viewer is told to show: the stored default blueprint, read back from the file ---------

def read_blueprint_parts(path: Path) -> dict[str, dict]:
    """The recording's stored default blueprint as {blueprint entity: {component: last value}},
    read with ``RrdReader(...).blueprints()`` (no viewer)."""
    import rerun as rr
    reader = rr.chunk.RrdReader(str(path))
    stores = reader.blueprints()
    assert len(stores) == 1, stores
    parts: dict[str, dict] = {}
    for chunk in reader.stream(store=stores[0]):
        b = chunk.to_record_batch()
        d = parts.setdefault(b.schema.metadata[b"rerun:entity_path"].decode(), {})
        for name in b.schema.names:
            if ":" in name:
                rows = [r for r in b.column(name).to_pylist() if r is not None]
                if rows:
                    d[name] = rows[-1]
    return parts


def read_blueprint(path: Path) -> list[dict]:
    """The views of the recording's stored default blueprint: [{id, class, name, origin, contents, props}].

    ``props`` maps a view property archetype (``EyeControls3D``, ``PlotLegend``, ...) to its
    components {component: value}.
    """
    parts = read_blueprint_parts(path)
    views = []
    for ep, d in parts.items():
        if ep.startswith("/view/") and ep.count("/") == 2:
            props = {sub.rsplit("/", 1)[1]: {k.split(":", 1)[1]: v for k, v in comps.items()}
                     for sub, comps in parts.items() if sub.startswith(ep + "/")}
            views.append({"id": ep, "class": d["ViewBlueprint:class_identifier"][0],
                          "name": d["ViewBlueprint:display_name"][0], "origin": d["ViewBlueprint:space_origin"][0],
                          "contents": props.get("ViewContents", {}).get("query", ["$origin/**"]), "props": props})
    return views


def shown_entities(view: dict, paths) -> set[str]:
    """The entities a view's contents select, by rerun's entity path filter rules (an independent
    reading of its documentation): ``+ p`` / ``- p`` (a bare path is ``+``), ``p/**`` is p and its
    subtree, ``$origin`` is the view's origin, and of the rules matching a path the most specific
    wins (the deepest path; at equal depth the exact rule over the subtree rule)."""
    rules = []
    for r in view["contents"]:
        r = r.strip()
        effect = r[0] if r[0] in "+-" else "+"
        p = (r[1:] if r[0] in "+-" else r).strip().replace("$origin", view["origin"]).rstrip("/")
        recursive = p.endswith("/**")
        p = p[:-3] if recursive else p
        rules.append((effect, p or "/", recursive))
    out = set()
    for e in paths:
        best = None
        for effect, p, recursive in rules:
            match = e == p or (recursive and (p == "/" or e.startswith(p + "/")))
            if match:
                key = (len(p), not recursive)
                if best is None or key >= best[0]:
                    best = (key, effect)
        if best is not None and best[1] == "+":
            out.add(e)
    return out


def component_rows(path: Path, entity: str, component: str) -> list:
    """All non-null rows of one component of an entity, in time order (static rows first)."""
    import rerun as rr
    rows = []
    for chunk in rr.chunk.RrdReader(str(path)).stream().filter(content=entity, components=component):
        b = chunk.to_record_batch()
        names = b.schema.names
        t = (b.column(names.index("sim_time")).cast("int64").to_pylist() if "sim_time" in names
             else [None] * b.num_rows)
        rows += [(ti, r) for ti, r in zip(t, b.column(names.index(component)).to_pylist()) if r is not None]
    rows.sort(key=lambda x: -1 if x[0] is None else x[0])
    return [r for _, r in rows]


@pytest.fixture(scope="module")
def model():
    from kite_exudyn.params import load_model
    return load_model()


@pytest.fixture(scope="module")
def flight_rrd(model, tmp_path_factory):
    """A real 0.2 s flight of the paper's model, recorded (about 3 s)."""
    from kite_exudyn.flight.simulate import simulate
    res = simulate(model, duration_s=0.2, logs_dir=tmp_path_factory.mktemp("flight"))
    return res.run_dir / "recording.rrd"


def _entities(path: Path) -> set[str]:
    import rerun as rr
    return set(str(p) for p in rr.chunk.RrdReader(str(path)).store().schema().entity_paths())


def test_close_up_view_rides_with_the_kite_without_the_ground(flight_rrd, model):
    paths = _entities(flight_rrd)
    views = read_blueprint(flight_rrd)
    close = [v for v in views if v["class"] == "3D" and v["origin"] == "/world/fuselage"]
    assert len(close) == 1, [(v["name"], v["origin"]) for v in views]
    close = close[0]
    shown = shown_entities(close, paths)
    ground = {"/world/axes", "/world/winch", "/world/tether", "/world/fuselage/marker"} | \
        {p for p in paths if p.startswith("/world/trail/")}
    assert ground & paths == ground                      # they are in the recording ...
    assert not shown & ground, shown & ground           # ... but not in the close-up
    kite = {"/world/fuselage/hull", "/world/fuselage/nose", "/world/fuselage/stabilisers/htail_r",
            "/world/fuselage/stabilisers/htail_l", "/world/fuselage/stabilisers/fin", "/world/wing/right",
            "/world/wing/left", "/world/load_points", "/world/aero/lift", "/world/aero/drag", "/world/wind",
            "/world/fuselage/force_scale"}
    assert kite <= shown, kite - shown
    # the origin is the kite: its transform carries the fuselage centre of every sample, which is
    # where the flight's tether ends (tether attachment at the fuselage centre of mass: within the
    # wings' share of the c.o.m. offset, < 0.5 m, of the fuselage centre)
    trans = np.array([r[0] for r in component_rows(flight_rrd, "/world/fuselage", "Transform3D:translation")])
    tether = np.array([r[0][1] for r in component_rows(flight_rrd, "/world/tether", "LineStrips3D:strips")])
    assert trans.shape == tether.shape and trans.shape[0] >= 10
    assert np.max(np.linalg.norm(trans - tether, axis=1)) < 0.5
    np.testing.assert_allclose(trans[0], model.initial.position_m, atol=0.05)   # 0.2 s from the start
    # default eye: behind (-f2) and above (+f3) at a few spans, looking at the fuselage centre
    eye = close["props"]["EyeControls3D"]
    d = np.array(eye["position"][0]) - np.array(eye["look_target"][0])
    np.testing.assert_allclose(eye["look_target"][0], [0, 0, 0], atol=1e-6)     # float32 of an O(1) vector
    assert d[1] < 0 < d[2]
    assert 1.0 <= np.linalg.norm(d) / model.kiteplane.span_m <= 4.0
    assert close["props"]["LineGrid3D"]["visible"] == [False]   # no grid through the wing plane


def test_overview_shows_line_trail_and_a_screen_sized_kite_marker(flight_rrd, model):
    paths = _entities(flight_rrd)
    over = [v for v in read_blueprint(flight_rrd) if v["class"] == "3D" and v["origin"] == "/world"]
    assert len(over) == 1
    shown = shown_entities(over[0], paths)
    assert {"/world/tether", "/world/trail/00000", "/world/fuselage/marker", "/world/winch"} <= shown
    assert not {"/world/load_points", "/world/aero/lift", "/world/wind"} & shown   # no clutter at 900 m
    # marker: radius in UI points (negative in rerun), labelled; load-point labels off
    assert component_rows(flight_rrd, "/world/fuselage/marker", "Points3D:radii")[0][0] < 0
    assert component_rows(flight_rrd, "/world/fuselage/marker", "Points3D:show_labels")[0] == [True]
    assert component_rows(flight_rrd, "/world/load_points", "Points3D:show_labels")[0] == [False]
    # the camera looks at a point between the winch and the kite, from the side (+x), with both in
    # front of it
    eye = over[0]["props"]["EyeControls3D"]
    pos, target = np.array(eye["position"][0]), np.array(eye["look_target"][0])
    kite0 = np.asarray(model.initial.position_m)
    s = target @ kite0 / (kite0 @ kite0)
    assert 0.2 < s < 0.8 and pos[0] > 0.5 * np.linalg.norm(kite0)
    view_dir = (target - pos) / np.linalg.norm(target - pos)
    for p in (np.zeros(3), kite0):
        assert (p - pos) @ view_dir > 0


def test_fuselage_along_the_nose_and_tail_surfaces_where_the_loads_act(flight_rrd, model):
    from scipy.spatial.transform import Rotation
    rot = component_rows(flight_rrd, "/world/fuselage/hull", "Cylinders3D:rotation_axis_angles")[0][0]
    # rerun's cylinder axis is +z in its entity frame; after the rotation it must be f2 (the nose).
    # Axis and angle are stored as float32: the rotated axis is exact to ~1e-7
    axis = Rotation.from_rotvec(np.array(rot["axis"]) * rot["angle"]).apply([0.0, 0.0, 1.0])
    np.testing.assert_allclose(axis, [0.0, 1.0, 0.0], atol=1e-6)
    assert component_rows(flight_rrd, "/world/fuselage/hull", "Cylinders3D:lengths")[0] == [model.fuselage.length_m]
    nose = component_rows(flight_rrd, "/world/fuselage/nose", "Ellipsoids3D:centers")[0][0]
    np.testing.assert_allclose(nose, [0.0, model.fuselage.length_m / 2, 0.0], atol=1e-6)   # float32 of 2 m: 1.2e-7
    # the simulator's tail load points (from assembly), brought into F_f with the recorded C_af,
    # lie on the drawn surfaces at the quarter chord and mid-span
    C = np.array(component_rows(flight_rrd, "/world/fuselage", "Transform3D:mat3x3")[0][0]).reshape(3, 3).T
    r = np.array(component_rows(flight_rrd, "/world/fuselage", "Transform3D:translation")[0][0])
    P = np.array(component_rows(flight_rrd, "/world/load_points", "Points3D:positions")[0])
    body = (P - r) @ C          # C is body->ground, row-major after the transpose (column-major storage)
    R = model.fuselage.radius_m
    for k, name in ((6, "htail_r"), (7, "htail_l"), (8, "fin")):
        st = model.vertical_stabiliser if name == "fin" else model.horizontal_stabiliser
        c = st.area_m2 / st.span_m
        quad = np.array(component_rows(flight_rrd, f"/world/fuselage/stabilisers/{name}", "Mesh3D:vertex_positions")[0])
        tri = np.array(component_rows(flight_rrd, f"/world/fuselage/stabilisers/{name}", "Mesh3D:triangle_indices")[0])
        area = sum(0.5 * np.linalg.norm(np.cross(quad[b] - quad[a], quad[cc] - quad[a])) for a, b, cc in tri)
        np.testing.assert_allclose(area, st.area_m2, rtol=1e-5)       # float32 corners of ~2 m: 1e-7 relative
        span_axis = 2 if name == "fin" else 0
        reach = np.abs(quad[:, span_axis])
        # float32 corners of <= 2 m: half an ulp 1.2e-7 m; 1e-6
        np.testing.assert_allclose([reach.min(), reach.max()], [R, R + st.span_m], atol=1e-6)
        np.testing.assert_allclose([quad[:, 1].max(), quad[:, 1].min()],
                                   [st.quarter_chord_position_m + c / 4, st.quarter_chord_position_m - 3 * c / 4],
                                   atol=1e-6)
        # the load point: on the plane of the surface, at its quarter chord, mid-span. Positions are
        # float32 at ~900 m from the winch (ulp 6e-5 m): 1e-3 m covers the round trip through F_a
        normal = np.cross(quad[1] - quad[0], quad[3] - quad[0])
        normal /= np.linalg.norm(normal)
        assert abs((body[k] - quad[0]) @ normal) < 1e-3
        np.testing.assert_allclose(body[k][1], st.quarter_chord_position_m, atol=1e-3)
        np.testing.assert_allclose(abs(body[k][span_axis]), R + st.span_m / 2, atol=1e-3)


def test_force_arrows_on_the_scale_stated_under_meta(tmp_path):
    import re
    rec = make_sim_recorder(tmp_path)
    ch, scene = fake_batch(5, 0.0)
    scene["lift_N"] = scene["lift_N"] * np.linspace(1, 14, 10)[None, :, None]   # 10 ... 140 N
    rec.add_samples(ch, scene)
    rec.close()
    path = tmp_path / "recording.rrd"
    about = component_rows(path, "/meta/about", "TextDocument:text")[0][0]
    m = re.search(r"1 m = ([0-9.]+) N", about)
    assert m, about
    n_per_m = float(m.group(1))
    assert 20.0 <= n_per_m <= 200.0          # 140 N at the wing roots stays within ~one wing span
    lift = np.array(component_rows(path, "/world/aero/lift", "Arrows3D:vectors")[-1])
    np.testing.assert_allclose(lift, scene["lift_N"][-1] / n_per_m, rtol=1e-6, atol=1e-6)   # float32
    bar = component_rows(path, "/world/fuselage/force_scale", "Arrows3D:vectors")[0]
    label = component_rows(path, "/world/fuselage/force_scale", "Arrows3D:labels")[0][0]
    force = float(label.split()[0])
    np.testing.assert_allclose(np.linalg.norm(bar[0]), force / n_per_m, rtol=1e-6)   # float32: 6e-8 relative
    # the wind arrow ends above the kite and is the wind speed on its stated scale
    m = re.search(r"1 m = ([0-9.]+) m/s", about)
    ms_per_m = float(m.group(1))
    o = np.array(component_rows(path, "/world/wind", "Arrows3D:origins")[-1][0])
    v = np.array(component_rows(path, "/world/wind", "Arrows3D:vectors")[-1][0])
    np.testing.assert_allclose(v, scene["wind_at_kite_m_s"][-1] / ms_per_m, rtol=1e-6)   # float32: 6e-8 relative
    above = o + v - scene["fuselage_position"][-1]
    np.testing.assert_allclose(above[:2], 0.0, atol=1e-3)     # float32 at ~900 m
    assert 0.5 < above[2] < 5.0
    # /meta is shown: a text view of /meta/about
    assert any(v["class"] == "TextDocument" and v["origin"] == "/meta/about" for v in read_blueprint(path))


def _colour_distance(a, b) -> float:
    return float(np.linalg.norm(np.asarray(a[:3], float) - np.asarray(b[:3], float)))


def _rgba(packed: int) -> tuple[int, int, int, int]:
    return tuple(int(packed) >> s & 0xFF for s in (24, 16, 8, 0))


def test_every_plot_one_unit_distinct_colours_readable_legend(flight_rrd):
    from kite_exudyn.channels import CHANNELS
    paths = _entities(flight_rrd)
    plots = [v for v in read_blueprint(flight_rrd) if v["class"] == "TimeSeries"]
    assert len(plots) >= 10
    seen_alpha = {}
    for v in plots:
        shown = sorted(shown_entities(v, paths))
        assert shown, f"{v['name']}: shows nothing"
        units = set()
        colours = []
        for e in shown:
            name = e.rsplit("/", 1)[1]
            label = component_rows(flight_rrd, e, "SeriesLines:names")[0][0]
            units.add(CHANNELS[name].unit if name in CHANNELS else label.rsplit("[", 1)[1].rstrip("]"))
            colours.append(_rgba(component_rows(flight_rrd, e, "SeriesLines:colors")[0][0]))
            if name.startswith("alpha_"):
                seen_alpha[name] = v["name"]
        assert len(units) == 1, (v["name"], units)
        assert f"[{units.pop()}]" in v["name"]                  # the plot's name says the unit
        # explicit colours, pairwise far apart: 60 of the 441 of the RGB cube's diagonal is well past
        # what the eye confuses on a thin line (the palette's closest pair, purple and grey, is 74)
        for i in range(len(colours)):
            for j in range(i):
                assert _colour_distance(colours[i], colours[j]) > 60, (v["name"], shown[i], shown[j])
        legend = v["props"]["PlotLegend"]["visible"][0]
        assert legend == (len(shown) > 1), v["name"]          # one series: the name says it all
    # angles of attack: the six wing points in one plot, the four tail/body points in another
    wing = {seen_alpha[f"alpha_{p}_rad"] for p in LOAD_POINT_NAMES if p.startswith("wing_")}
    tail = {seen_alpha[f"alpha_{p}_rad"] for p in LOAD_POINT_NAMES if not p.startswith("wing_")}
    assert len(wing) == 1 and len(tail) == 1 and wing != tail


def test_power_plot_range_is_the_cycle_scale_stated_under_meta(flight_rrd, model):
    """The power plot's visible range is fixed at the scale of a cycle (a one-step control-torque spike no longer
    sets it): its top is the tension bound times the wind at the start height, the shear law's closed form
    U_ref (z0 / z_ref)^p written here, and /meta/about states the range in kW."""
    power = [v for v in read_blueprint(flight_rrd) if v["class"] == "TimeSeries" and v["name"] == "power [W]"]
    assert len(power) == 1
    lo, hi = (float(x) for x in np.ravel(power[0]["props"]["ScalarAxis"]["range"]))
    w = model.wind
    u0 = w.reference_speed_m_s * (model.initial.position_m[2] / w.reference_height_m) ** w.exponent
    # the compiled shear law against its closed form: a few ulps of the power and the 7 kW product
    assert hi == pytest.approx(model.optimisation.tension_max_N * u0, rel=1e-12) and lo == pytest.approx(-0.5 * hi)
    about = component_rows(flight_rrd, "/meta/about", "TextDocument:text")[0][0]
    assert f"{lo / 1e3:.2g} to {hi / 1e3:.2g} kW" in about


def test_attitude_shown_in_degrees_equals_the_radian_channels(flight_rrd):
    for name in ("roll", "pitch", "yaw", "pitch_desired"):
        deg = np.array([r[0] for r in component_rows(flight_rrd, f"/kite/attitude_deg/{name}", "Scalars:scalars")])
        rad = np.array([r[0] for r in component_rows(flight_rrd, f"/kite/{name}_rad", "Scalars:scalars")])
        assert deg.shape == rad.shape and deg.size >= 10
        np.testing.assert_allclose(deg, np.degrees(rad), rtol=1e-12, atol=1e-12)   # one multiplication


def _plan_time_rows(path: Path, entity: str) -> np.ndarray:
    """(t [s], value) of a scalar entity on the plan_time timeline."""
    import rerun as rr
    out = []
    for chunk in rr.chunk.RrdReader(str(path)).stream().filter(content=entity, components="Scalars:scalars"):
        b = chunk.to_record_batch()
        t = b.column(b.schema.get_field_index("plan_time")).cast("int64").to_numpy() * 1e-9
        out.append(np.column_stack([t, [r[0] for r in b.column(b.schema.get_field_index("Scalars:scalars")).to_pylist()]]))
    return np.vstack(out) if out else np.zeros((0, 2))


@pytest.fixture(scope="module")
def plan_rrd(model, tmp_path_factory):
    """A planner recording of a synthetic pumping loop (two iterations and a final plan)."""
    from kite_exudyn.plan.recording import PlannerRecorder
    from optim import PointMassModel
    d = tmp_path_factory.mktemp("plan")
    pm = PointMassModel.from_model(model).to_dict()
    t = np.linspace(0.0, 40.0, 41)
    ph = 2 * np.pi * t / 40
    traj = {"t_s": t, "y_m": -800 + 40 * np.sin(ph), "z_m": 400 + 120 * (1 - np.cos(ph)),
            "ydot_m_s": 40 * np.cos(ph) * 2 * np.pi / 40, "zdot_m_s": 120 * np.sin(ph) * 2 * np.pi / 40,
            "theta_rad": 0.6 * np.cos(ph), "tension_N": 250 + 200 * np.cos(ph), "energy_J": 19000.0,
            "average_power_W": 475.0, "point_mass_model": pm}
    # the planner writes the nodes' angle of attack (the point-mass law); the test below checks it in closed form
    X = np.column_stack([traj[k] for k in ("y_m", "z_m", "ydot_m_s", "zdot_m_s")])
    traj["alpha_rad"] = PointMassModel(**pm).alpha(X, np.column_stack([traj["theta_rad"], traj["tension_N"]]))
    p = PlannerRecorder(d, "plan-2")
    for i, scale in enumerate((0.5, 0.9)):
        p.log_iteration({"iteration": i, "t_s": t, "y_m": -800 + scale * 40 * np.sin(ph),
                         "z_m": 400 + scale * 120 * (1 - np.cos(ph)), "theta_rad": traj["theta_rad"],
                         "tension_N": traj["tension_N"], "energy_J": 1e4 * (i + 1), "violation": 10.0 ** (2 - 4 * i),
                         "trust_radius": 1.0, "subproblem_s": 0.1, "worst_constraint": "alpha", "start": "x"})
    p.log_final(traj)
    p.close()
    return d / "recording.rrd", traj


def test_final_plan_is_scalar_series_on_plan_time(plan_rrd):
    path, traj = plan_rrd
    t = traj["t_s"]
    th = _plan_time_rows(path, "/planner/final/theta_deg")
    np.testing.assert_allclose(th[:, 0], t, atol=1e-9)                           # integer nanoseconds
    np.testing.assert_allclose(th[:, 1], np.degrees(traj["theta_rad"]), rtol=1e-12)   # one product, float64 scalars
    np.testing.assert_allclose(_plan_time_rows(path, "/planner/final/tension_N")[:, 1], traj["tension_N"], rtol=1e-12)
    # angle of attack (SPEC §7) from its geometric meaning, independent of optim's code: pitch minus
    # the direction of the air-relative velocity (y' + U(z), z'), U(z) = U_ref (z / z_ref)^p (SPEC §5)
    pm = traj["point_mass_model"]
    U = pm["wind_reference_m_s"] * (traj["z_m"] / pm["wind_reference_height_m"]) ** pm["wind_exponent"]
    alpha = traj["theta_rad"] - np.arctan2(traj["zdot_m_s"], traj["ydot_m_s"] + U)
    got = _plan_time_rows(path, "/planner/final/alpha_deg")[:, 1]
    np.testing.assert_allclose(got, np.degrees(alpha), atol=1e-9)   # a few float64 roundings of O(1) angles
    P = traj["tension_N"] * (traj["y_m"] * traj["ydot_m_s"] + traj["z_m"] * traj["zdot_m_s"]) / \
        np.hypot(traj["y_m"], traj["z_m"])
    # T (y y' + z z') / |r|: the sum y y' + z z' cancels where the radial speed is small, so the rounding is
    # ~4 eps T |v| (|r| |v| over |r|), not relative to P: atol 1e-12 x max T |v|, plus rtol for the rest
    Tv = np.max(traj["tension_N"] * np.hypot(traj["ydot_m_s"], traj["zdot_m_s"]))
    np.testing.assert_allclose(_plan_time_rows(path, "/planner/final/power_W")[:, 1], P, rtol=1e-12, atol=1e-12 * Tv)
    # the kite marker of the y-z view follows the plan on plan_time
    pts = component_rows(path, "/planner/yz/kite", "Points2D:positions")
    assert len(pts) == t.size


def test_planner_best_feasible_energy_ignores_infeasible_iterates(tmp_path):
    """The convergence plot's 'best feasible so far': the running maximum of the energies of iterates with
    violation <= 1 (the planner's feasibility, tolerance units); an infeasible iterate's larger energy is not
    taken, and nothing is logged before the first feasible iterate. Exact: the values are copied, not computed."""
    import rerun as rr
    from kite_exudyn.plan.recording import PlannerRecorder
    t = np.linspace(0, 40, 41)
    p = PlannerRecorder(tmp_path, "plan-best")
    for i, (e, v) in enumerate([(5e4, 30.0), (1e3, 0.5), (9e4, 2.0), (3e3, 1.0), (2e3, 1e-9)]):
        p.log_iteration({"iteration": i, "t_s": t, "y_m": -800 + 0 * t, "z_m": 400 + 0 * t, "energy_J": e,
                         "violation": v})
    p.close()
    vals, its = [], []
    for chunk in rr.chunk.RrdReader(str(tmp_path / "recording.rrd")).stream().filter(
            content="/planner/energy/best_feasible_J", components="Scalars:scalars"):
        b = chunk.to_record_batch()
        its += b.column(b.schema.get_field_index("iteration")).to_pylist()
        vals += [x[0] for x in b.column(b.schema.get_field_index("Scalars:scalars")).to_pylist()]
    assert [v for _, v in sorted(zip(its, vals))] == [1e3, 1e3, 3e3, 3e3] and sorted(its) == [1, 2, 3, 4]


def test_planner_views_are_2d_plots_and_a_2d_path_with_axes(plan_rrd):
    path, traj = plan_rrd
    parts = read_blueprint_parts(path)
    assert parts["/time_panel"]["TimePanelBlueprint:timeline"] == ["plan_time"]
    views = read_blueprint(path)
    paths = _entities(path)
    series = {e for v in views if v["class"] == "TimeSeries" for e in shown_entities(v, paths)}
    assert {"/planner/final/theta_deg", "/planner/final/tension_N", "/planner/final/alpha_deg",
            "/planner/final/power_W", "/planner/energy/energy_J", "/planner/violation_log10"} <= series
    assert not [v for v in views if v["class"] == "3D" and v["origin"].startswith("/planner/profiles")]
    yz = [v for v in views if v["class"] == "2D"]
    assert len(yz) == 1 and yz[0]["origin"] == "/planner/yz"
    shown = shown_entities(yz[0], paths)
    assert {"/planner/yz/final", "/planner/yz/iteration", "/planner/yz/axes/labels", "/planner/yz/axes/grid",
            "/planner/yz/terminal_box"} <= shown
    # the path as drawn: x = y, screen-down = -z (float32 at ~800 m: ulp 6e-5 m)
    strip = np.array(component_rows(path, "/planner/yz/final", "LineStrips2D:strips")[0][0])
    np.testing.assert_allclose(strip, np.column_stack([traj["y_m"], -traj["z_m"]]), atol=1e-3)
    # tick labels: evenly spaced round numbers that enclose the path on both axes (the axes are
    # logged again, static, with the final plan: the last static row is the one shown)
    pos = np.array(component_rows(path, "/planner/yz/axes/labels", "Points2D:positions")[-1])
    labels = component_rows(path, "/planner/yz/axes/labels", "Points2D:labels")[-1]
    assert "y [m]" in labels and "z [m]" in labels
    ticks = [(p, float(l)) for p, l in zip(pos, labels) if l not in ("y [m]", "z [m]")]
    ys = sorted(v for p, v in ticks if abs(p[0] - v) < 1e-3)          # a y tick sits at x = its value
    zs = sorted(v for p, v in ticks if abs(p[1] + v) < 1e-3)          # a z tick at screen y = -value
    for vals, data in ((ys, traj["y_m"]), (zs, traj["z_m"])):
        steps = np.diff(vals)
        # tick labels are printed round numbers read back: equal steps to the rounding of the label text (~1e-12)
        assert len(vals) >= 3 and np.allclose(steps, steps[0], rtol=1e-9, atol=0)
        mant = steps[0] / 10 ** np.floor(np.log10(steps[0]))
        assert min(abs(mant - m) for m in (1, 2, 5)) < 1e-9
        assert vals[0] <= data.min() and vals[-1] >= data.max()


def test_convergence_on_the_iteration_timeline(plan_rrd):
    import rerun as rr
    path, _ = plan_rrd
    got = []
    for chunk in rr.chunk.RrdReader(str(path)).stream().filter(content="/planner/violation_log10",
                                                                 components="Scalars:scalars"):
        b = chunk.to_record_batch()
        got += list(zip(b.column(b.schema.get_field_index("iteration")).to_pylist(),
                        [r[0] for r in b.column(b.schema.get_field_index("Scalars:scalars")).to_pylist()]))
    # log10 of 1e2 and 1e-2 (the logged violations): libm's log10 is exact or within an ulp at powers of ten
    assert sorted(got) == [(0, pytest.approx(2.0, abs=1e-12)), (1, pytest.approx(-2.0, abs=1e-12))]


def test_validation_energies_one_plot_per_kind_and_checks_as_a_table(tmp_path):
    from kite_exudyn.validation.recording import ValidationRecorder
    v = ValidationRecorder(tmp_path, "val-2")
    v.log_checks("check   value\nenergy  1e-9   pass")
    t = np.linspace(0, 1, 11)
    names = ["fuselage_kinetic", "wing_left_kinetic", "wing_left_strain", "fuselage_gravity", "total"]
    v.log_energy_series(t, {n: (i + 1) * t for i, n in enumerate(names)})
    v.close()
    path = tmp_path / "recording.rrd"
    text = component_rows(path, "/validation/checks", "TextDocument:text")[0][0]
    assert text.startswith("```") and "energy  1e-9   pass" in text          # fixed width kept
    paths = _entities(path)
    plots = {v["name"]: shown_entities(v, paths) for v in read_blueprint(path) if v["class"] == "TimeSeries"}
    by_kind = {kind: {n for n in names if n.endswith(kind)} for kind in ("kinetic", "strain", "gravity", "total")}
    for kind, members in by_kind.items():
        holding = [name for name, shown in plots.items() if {f"/validation/energy/{n}" for n in members} == shown]
        assert len(holding) == 1 and kind in holding[0], (kind, plots)
    # one colour per body part in every plot, so fuselage and wing read the same everywhere
    colour = {n: _rgba(component_rows(path, f"/validation/energy/{n}", "SeriesLines:colors")[0][0]) for n in names}
    assert colour["fuselage_kinetic"] == colour["fuselage_gravity"]
    assert colour["wing_left_kinetic"] == colour["wing_left_strain"]
    assert _colour_distance(colour["fuselage_kinetic"], colour["wing_left_kinetic"]) > 60


def test_recording_plan_full_rate_then_decimated_by_sample_index():
    from kite_exudyn.flight.blueprint import RecordingPlan
    dt = 0.02
    hour = RecordingPlan.for_flight(3600.0, dt)
    assert (hour.full_until_s, hour.stride) == (RecordingPlan.FULL_RATE_S, 5)           # 10 Hz of 50 Hz samples
    t = dt * np.arange(int(3600 / dt) + 1)
    keep = hour.keep(t)
    n_full = int(RecordingPlan.FULL_RATE_S / dt) + 1
    assert keep[:n_full].all()
    idx = np.arange(len(t))
    assert keep.sum() == n_full + np.count_nonzero(idx[n_full:] % 5 == 0)
    # the same mask batch by batch (2 s batches) as over the whole flight: it depends on the sample index only
    assert np.array_equal(np.concatenate([hour.keep(b) for b in np.array_split(t, 1800)]), keep)
    # a day: the decimated part holds about the samples of an hour at 10 Hz
    day = RecordingPlan.for_flight(86_400.0, dt)
    n_day = (86_400.0 - RecordingPlan.FULL_RATE_S) / (day.stride * dt)
    assert 0.8 * 36_000 <= n_day <= 1.2 * 36_000
    assert RecordingPlan.for_flight(3600.0, dt, rate_hz=50.0).stride == 1
    assert "10 Hz" in hour.about() and "120 s" in hour.about()
    assert "every channel sample" in RecordingPlan.for_flight(40.0, dt).about()
    with pytest.raises(ValueError, match="record_rate_hz"):
        RecordingPlan.for_flight(10.0, dt, rate_hz=0.0)


def test_a_flight_records_the_planned_samples_and_states_the_plan(tmp_path, monkeypatch):
    """A 3 s flight with the full-rate start cut to 1 s and --record-rate 10: the recording holds the 51 samples
    of [0, 1] s and every 5th after (t = 1.1, 1.2, ..., 3.0: 20), channels.parquet all 151; /meta/about says so."""
    from kite_exudyn import load_model
    from kite_exudyn.flight.blueprint import RecordingPlan
    from kite_exudyn.flight.simulate import simulate
    monkeypatch.setattr(RecordingPlan, "FULL_RATE_S", 1.0)
    res = simulate(load_model(), duration_s=3.0, seed=1, logs_dir=tmp_path, record_rate_hz=10.0)
    assert res.status == "completed" and len(res.channels["time_s"]) == 151
    got = read_scalars(res.run_dir / "recording.rrd", "/power/p_net_W")
    assert got.shape[0] == 51 + 20
    about = component_rows(res.run_dir / "recording.rrd", "/meta/about", "TextDocument:text")[0][0]
    assert "first 1 s" in about and "10 Hz" in about


def test_view_from_the_winch_is_a_pinhole_camera_along_the_tether():
    """frames.winch_view: the start direction maps to the image centre; a point moved across the line of sight at
    the start's range keeps its offset in metres (right = e x a3, up = right x e: for a kite downwind at -y,
    right is -x); every point on one ray from the winch has one image (a camera); a planar path (x = 0) is a
    vertical line."""
    from kite_exudyn.frames import winch_view
    c = np.array([0.0, -800.0, 400.0])
    R = np.linalg.norm(c)
    e = c / R
    right = np.array([-1.0, 0.0, 0.0])
    up = np.cross(right, e)
    # rounding of a few products of ~1e3 m numbers: 1e-9 m
    assert np.allclose(winch_view(c, c), [0.0, 0.0], atol=1e-9)
    assert np.allclose(winch_view(c + 30.0 * right - 20.0 * up, c), [30.0, -20.0], atol=1e-9)
    p = np.array([[55.0, -700.0, 420.0]])
    assert np.allclose(winch_view(0.6 * p, c), winch_view(p, c), rtol=0, atol=1e-9)
    planar = np.column_stack([np.zeros(5), np.linspace(-900, -700, 5), np.linspace(350, 480, 5)])
    assert np.all(winch_view(planar, c)[:, 0] == 0.0)
