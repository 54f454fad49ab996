"""Benchmark: cost of recording a run (rerun SimRecorder + channels Parquet) against a bare loop.

Entry points: :func:`run` ``(n_samples=20000, batch=100, nx=6, ny=4) -> dict``; as a script
``python bench/logging_overhead.py [N] [--json]``.

Both loops produce the same N output samples of every registered channel plus the 3-D scene
(two wing meshes of nx x ny vertices, 10 load points with lift/drag, wind, tether) one sample per
step, as the simulator does; the recorded loop also hands each batch of ``batch`` samples
(2 s at 50 Hz) to ``SimRecorder.add_samples`` + ``flush`` and ``ChannelWriter.append``.
Reported: both wall times, the logging time measured directly around the recorder/writer calls,
and that cost scaled to the paper's 120 s run at 50 Hz (6000 samples) as a share of a ~30 s
simulation budget.
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from kite_exudyn.aero import LOAD_POINT_NAMES  # noqa: E402
from kite_exudyn.channels import CHANNELS, ChannelWriter  # noqa: E402

SIM_BUDGET_S = 30.0        # wall time of a 120 s simulation (the brief's estimate)
RUN_SAMPLES = 6000         # 120 s at 50 Hz


def _grid(nx, ny):
    xs, ys = np.meshgrid(np.linspace(0, 3, nx), np.linspace(0, 0.75, ny), indexing="ij")
    tri = [[i * ny + j, (i + 1) * ny + j, i * ny + j + 1] for i in range(nx - 1) for j in range(ny - 1)]
    tri += [[i * ny + j + 1, (i + 1) * ny + j, (i + 1) * ny + j + 1] for i in range(nx - 1) for j in range(ny - 1)]
    return np.array(tri), np.column_stack([ys.ravel(), xs.ravel(), np.zeros(nx * ny)])


def _loop(n, batch, nx, ny, sink):
    """n steps; each fills one sample of every channel and the scene; every ``batch`` steps calls sink."""
    names = list(CHANNELS)
    _, v0 = _grid(nx, ny)
    nv = v0.shape[0]
    ch = {nm: np.empty(batch) for nm in names}
    sc = {"fuselage_position": np.empty((batch, 3)), "C_af": np.empty((batch, 3, 3)),
          "wing_vertices": {"right": np.empty((batch, nv, 3)), "left": np.empty((batch, nv, 3))},
          "wing_vertices_undeformed": {"right": np.empty((batch, nv, 3)), "left": np.empty((batch, nv, 3))},
          "load_points": np.empty((batch, 10, 3)), "lift_N": np.empty((batch, 10, 3)),
          "drag_N": np.empty((batch, 10, 3)), "wind_at_kite_m_s": np.empty((batch, 3)),
          "tether_end": np.empty((batch, 3))}
    row = np.arange(len(names), dtype=float)
    lp_offsets = np.linspace(-1, 1, len(LOAD_POINT_NAMES))[:, None] * np.array([0, 1.0, 0])
    j = 0
    for i in range(n):
        t = 0.02 * i
        pos = np.array([0.0, -800 + 60 * np.sin(t / 6), 400 + 40 * np.sin(t / 3)])
        vals = np.sin(row + t)
        for k, nm in enumerate(names):
            ch[nm][j] = vals[k]
        ch["time_s"][j] = t
        sc["fuselage_position"][j] = pos
        sc["C_af"][j] = np.eye(3)
        for side, s in (("right", 1.0), ("left", -1.0)):
            und = pos + v0 * np.array([1, s, 1])
            sc["wing_vertices_undeformed"][side][j] = und
            sc["wing_vertices"][side][j] = und + 0.01 * np.sin(t) * v0[:, 1:2] ** 2 * np.array([0, 0, 1])
        sc["load_points"][j] = pos + lp_offsets
        sc["lift_N"][j] = (0, 0, 10.0)
        sc["drag_N"][j] = (0, -2.0, 0)
        sc["wind_at_kite_m_s"][j] = (0, -9.0, 0)
        sc["tether_end"][j] = pos
        j += 1
        if j == batch or i == n - 1:
            sink({k: v[:j].copy() for k, v in ch.items()},
                 {k: ({s: a[:j].copy() for s, a in v.items()} if isinstance(v, dict) else v[:j].copy())
                  for k, v in sc.items()})
            j = 0


def run(n_samples: int = 20000, batch: int = 100, nx: int = 6, ny: int = 4) -> dict:
    """Wall times of the bare loop and the recorded loop, and the logging share of a 120 s run."""
    from kite_exudyn.flight.recording import SimRecorder
    import rerun  # noqa: F401  (import cost is paid once per process, not per sample: excluded)

    t0 = time.perf_counter()
    _loop(n_samples, batch, nx, ny, lambda c, s: None)
    baseline = time.perf_counter() - t0

    tri, _ = _grid(nx, ny)
    with tempfile.TemporaryDirectory() as tmp:
        cost = {"rerun": 0.0, "parquet": 0.0}
        t_open = time.perf_counter()
        rec = SimRecorder(tmp, "bench", wing_triangles={"right": tri, "left": tri}, exaggeration=5.0)
        rec.log_static(stabiliser_outlines={"fin": np.array([[-2, 0, 0], [-2, 0, 0.6], [-1.7, 0, 0.0]])})
        writer = ChannelWriter(Path(tmp) / "channels.parquet", metadata={"run_id": "bench"})
        setup = time.perf_counter() - t_open

        def sink(c, s):
            a = time.perf_counter()
            rec.add_samples(c, s)
            rec.flush()
            b = time.perf_counter()
            writer.append(c)
            cost["rerun"] += b - a
            cost["parquet"] += time.perf_counter() - b

        t0 = time.perf_counter()
        try:
            _loop(n_samples, batch, nx, ny, sink)
        finally:
            a = time.perf_counter()
            writer.close()
            rec.close()
            close_s = time.perf_counter() - a
        recorded = time.perf_counter() - t0
        rrd_bytes = (Path(tmp) / "recording.rrd").stat().st_size
        pq_bytes = (Path(tmp) / "channels.parquet").stat().st_size

    logging = cost["rerun"] + cost["parquet"] + close_s
    per_run = logging * RUN_SAMPLES / n_samples + setup
    return {
        "n_samples": n_samples, "batch": batch, "wing_vertices_per_side": nx * ny,
        "baseline_loop_s": round(baseline, 4), "recorded_loop_s": round(recorded, 4),
        "ratio_recorded_to_baseline": round(recorded / baseline, 3),
        "logging_s": round(logging, 4), "rerun_s": round(cost["rerun"], 4), "parquet_s": round(cost["parquet"], 4),
        "close_s": round(close_s, 4), "setup_s": round(setup, 4),
        "logging_us_per_sample": round(1e6 * logging / n_samples, 2),
        "rrd_bytes": rrd_bytes, "parquet_bytes": pq_bytes,
        "per_120s_run_s": round(per_run, 4),
        "share_of_30s_budget_percent": round(100 * per_run / SIM_BUDGET_S, 3),
    }


if __name__ == "__main__":
    argv = [a for a in sys.argv[1:] if a != "--json"]
    res = run(int(argv[0]) if argv else 20000)
    if "--json" in sys.argv:
        print(json.dumps(res))
    else:
        for k, v in res.items():
            print(f"{k:32s} {v}")
