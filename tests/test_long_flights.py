"""Long flights: they end by their step count, in chunks (checkpoints), whatever their duration.

References: Exudyn's own behaviour on a one-mass-point toy (the end-time sliver step, EXUDYN_NOTES "End time"),
the integer arithmetic of the chunks, and the closed-form fall of a mass point under a constant force.
"""

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from kite_exudyn.flight.assembly import solve_steps
from kite_exudyn.schedule import flight_chunks

H = 0.002


def _toy():
    """One mass point (1 kg) under a constant force of -1 N along z, generalized-alpha settings as the flight's."""
    import exudyn as exu
    import exudyn.utilities as eu
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    n = mbs.AddNode(eu.NodePoint(referenceCoordinates=[0.0, 0.0, 0.0]))
    mbs.AddObject(eu.MassPoint(mass=1.0, nodeNumber=n))
    m = mbs.AddMarker(eu.MarkerNodePosition(nodeNumber=n))
    mbs.AddLoad(eu.LoadForceVector(markerNumber=m, loadVector=[0.0, 0.0, -1.0]))
    mbs.Assemble()
    s = exu.SimulationSettings()
    s.timeIntegration.verboseMode = 0
    s.solution.file.write = False
    s.solution.sensors.writePeriod = 1e9
    s.timeIntegration.generalizedAlpha.spectralRadius = 0.8
    return sc, mbs, s


def test_exudyn_adds_a_sliver_step_at_600_s_on_its_own():
    """The failure this guards against, on Exudyn itself: asked for 300 000 steps of 2 ms to 600 s it takes
    300 001, the last 3.6e-10 s long (the summed step times end at 599.99999999964 s). If a later Exudyn stops
    doing so, this test says so (and solve_steps is still right)."""
    import exudyn as exu
    sc, mbs, s = _toy()
    ts = []
    mbs.SetPostStepUserFunction(lambda mbs_, t: ts.append(t) or True)
    s.timeIntegration.numberOfSteps = 300_000
    s.timeIntegration.endTime = 600.0
    mbs.SolveDynamic(s, solverType=exu.DynamicSolverType.GeneralizedAlpha)
    assert len(ts) == 300_002                       # the initial call + 300 001 steps
    assert ts[-1] - ts[-2] < 1e-6


@pytest.mark.parametrize("duration_s", [100.0, 120.0, 200.0, 300.0, 333.334, 400.0, 600.0, 1000.0, 3600.0])
def test_solve_steps_takes_exactly_the_steps_asked_for(duration_s):
    """solve_steps (the one solver call of KiteSystem.solve): exactly N = round(T / h) steps, none short, and the
    state at the end is the closed-form fall z = -T^2 / 2 (the toy's force is constant, so generalized-alpha is
    exact up to rounding; over N steps the rounding of z grows like N eps |z|: 1e-10 relative bounds N <= 1.8e6)."""
    sc, mbs, s = _toy()
    n = int(round(duration_s / H))
    ts = []
    done, error = solve_steps(mbs, s, 0.0, H, n, post_step=lambda mbs_, t: ts.append(t) or True)
    assert error is None and done == n == len(ts)
    dt = np.diff(np.r_[0.0, ts])
    assert dt.min() > 0.5 * H and dt.max() < 1.5 * H
    T = n * H
    z = mbs.systemData.GetODE2Coordinates()[2]
    assert z == pytest.approx(-0.5 * T * T, rel=1e-10)


def test_solve_steps_continues_from_a_chunk_boundary_to_the_same_end():
    """Two chunks (from the state the first ended in) end where one solve ends: the fall z = -T^2/2 again."""
    import exudyn as exu
    sc, mbs, s = _toy()
    n1, n2 = 30_000, 20_001
    assert solve_steps(mbs, s, 0.0, H, n1) == (n1, None)
    sd = mbs.systemData
    sd.SetSystemState(sd.GetSystemState(exu.ConfigurationType.Current), exu.ConfigurationType.Initial)
    assert solve_steps(mbs, s, n1 * H, H, n2) == (n2, None)
    T = (n1 + n2) * H
    assert sd.GetODE2Coordinates()[2] == pytest.approx(-0.5 * T * T, rel=1e-10)


def test_a_step_function_that_stops_ends_the_solve_early_without_error():
    sc, mbs, s = _toy()
    done, error = solve_steps(mbs, s, 0.0, H, 100, post_step=lambda mbs_, t: t < 20 * H - 1e-12)
    assert (done, error) == (20, None)


@settings(max_examples=300, deadline=None)
@given(duration_s=st.floats(min_value=1e-3, max_value=86_400.0 * 2, allow_nan=False),
       step_s=st.sampled_from([5e-4, 1e-3, 2e-3, 4e-3]),
       every_s=st.floats(min_value=1e-3, max_value=3600.0))
def test_end_time_arithmetic(duration_s, step_s, every_s):
    """The flight's end-time arithmetic in integers: n = round(T / h) steps (the grid time n h within h/2 of T),
    chunks that cover every step exactly once, each a whole number of steps, boundaries at multiples of the
    checkpoint interval in steps, the last chunk ending at n. Grid times are k h (one product, no sums), so the
    end time n h is exact to 1 ulp at any length."""
    n = max(1, int(round(duration_s / step_s)))
    assert abs(n * step_s - duration_s) <= 0.5 * step_s * (1 + 1e-12) or n == 1
    every_s = max(every_s, step_s, duration_s / 1e4)      # at most ~1e4 chunks (a day of 40 s cycles has 2160)
    chunks = flight_chunks(n, step_s, every_s)
    per = max(1, int(round(every_s / step_s)))
    assert chunks[0][0] == 0 and chunks[-1][1] == n
    assert all(b == a2 for (_, b), (a2, _) in zip(chunks, chunks[1:]))
    assert all(a % per == 0 and 0 < b - a <= per for a, b in chunks)
    assert len(chunks) == math.ceil(n / per)


def _synthetic_channels(n, dt=0.02, seed=0):
    from kite_exudyn.channels import CHANNELS
    rng = np.random.default_rng(seed)
    t = dt * np.arange(n)
    ch = {k: rng.normal(size=n) for k in CHANNELS}
    ch["time_s"] = t
    ch["e_net_J"] = np.cumsum(rng.normal(size=n))
    ch["wing_deflection_ratio"] = np.abs(rng.normal(scale=0.06, size=n))
    return ch


@settings(max_examples=40, deadline=None)
@given(cuts=st.lists(st.integers(min_value=1, max_value=1999), max_size=30), cycle_s=st.sampled_from([3.0, 7.3, 40.0]))
def test_running_totals_equal_the_reductions_over_the_whole_record(cuts, cycle_s):
    """FlightTotals fed batch by batch (any cuts) gives the numbers the reductions over the whole record give:
    maxima, minima, counts exactly; the energy per cycle as numpy.interp of the whole record at the cycle
    boundaries (the same two samples around each boundary, so the same floats)."""
    from kite_exudyn.totals import WING_ALPHA, FlightTotals
    ch = _synthetic_channels(2000)
    tot = FlightTotals(cycle_s, alpha_limit_rad=1.0)
    for a, b in zip([0, *sorted(set(cuts))], [*sorted(set(cuts)), 2000]):
        tot.add({k: v[a:b] for k, v in ch.items()})
    t, e = ch["time_s"], ch["e_net_J"]
    n_c = int(math.ceil(t[-1] / cycle_s - 1e-9))
    want = [float(np.interp(min((c + 1) * cycle_s, t[-1]), t, e) - np.interp(c * cycle_s, t, e)) for c in range(n_c)]
    assert tot.per_cycle_J() == want
    assert tot.samples == 2000 and tot.peak_tension_N == ch["tension_N"].max()
    assert tot.alpha_range_rad == [min(ch[a].min() for a in WING_ALPHA), max(ch[a].max() for a in WING_ALPHA)]
    v = tot.validity
    ratio = ch["wing_deflection_ratio"]
    assert (v.r_max, v.t_r_max, v.above) == (ratio.max(), t[np.argmax(ratio)], np.count_nonzero(ratio > v.threshold))
    assert v.t_first_above == t[np.flatnonzero(ratio > v.threshold)[0]]
    again = FlightTotals.from_state(tot.state())
    assert again.per_cycle_J() == want and again.validity.state() == v.state()
    # the closure of the cycles from the boundary values equals cycle_closure over the whole record, bit for bit
    from kite_exudyn.closure import cycle_closure
    whole = cycle_closure(t, ch["tether_length_m"], np.column_stack([ch["r_x_m"], ch["r_y_m"], ch["r_z_m"]]), e,
                          cycle_s)
    assert tot.closure() == whole and again.closure() == whole


def test_running_validity_totals_give_the_summary_of_the_whole_record():
    from kite_exudyn import load_model
    from kite_exudyn.totals import FlightTotals
    from kite_exudyn.validity import validity_summary
    ch = _synthetic_channels(2000)
    tot = FlightTotals(40.0, alpha_limit_rad=1.0)
    for a in range(0, 2000, 137):
        tot.add({k: v[a:a + 137] for k, v in ch.items()})
    model = load_model()
    assert tot.validity.summary(model) == validity_summary(ch, model)
    # the angle-of-attack monitor's keys: peaks and the first sample exactly; the times beyond the range are sums
    # of the same intervals in another order (~2000 terms of <= 0.02 s: 2000 eps x 40 s bounds the difference)
    from kite_exudyn.attached_flow import attached_flow_summary
    m2 = model.replace(aerodynamics__alpha_attached_max_rad=1.0)        # the synthetic |alpha| ~ N(0, 1) crosses it
    tot2 = FlightTotals(40.0, alpha_limit_rad=1.0)
    for a in range(0, 2000, 137):
        tot2.add({k: v[a:a + 137] for k, v in ch.items()})
    got, want = tot2.attached_flow.summary(m2), attached_flow_summary(ch, m2)
    assert want["attached_flow_valid"] is False and got["attached_flow_note"] == want["attached_flow_note"]
    assert got["max_alpha_rad"] == want["max_alpha_rad"]
    assert got["alpha_beyond_range_s"] == pytest.approx(want["alpha_beyond_range_s"], abs=2000 * 2.3e-16 * 40)
    for g, v in want["alpha_beyond_range_by_group_s"].items():
        assert got["alpha_beyond_range_by_group_s"][g] == pytest.approx(v, abs=2000 * 2.3e-16 * 40)


def test_joined_channel_files_keep_every_row_in_bounded_row_groups(tmp_path, monkeypatch):
    from kite_exudyn import channels as C
    monkeypatch.setattr(C, "MERGED_ROW_GROUP_ROWS", 250)
    ch = _synthetic_channels(1000)
    parts = []
    for i, (a, b) in enumerate([(0, 333), (333, 700), (700, 1000)]):
        with C.ChannelWriter(tmp_path / f"{i}.parquet") as w:
            for j in range(a, b, 50):
                w.append({k: v[j:min(j + 50, b)] for k, v in ch.items()})
        parts.append(tmp_path / f"{i}.parquet")
    assert C.merge_channel_files(parts, tmp_path / "all.parquet") == 1000
    got = C.read_channels(tmp_path / "all.parquet")
    assert all(np.array_equal(got[k], ch[k]) for k in ch)
    assert C.read_channel_metadata(tmp_path / "all.parquet")["row_groups"] == 4          # 1000 rows / 250
    assert C.merge_channel_files([tmp_path / "all.parquet"], tmp_path / "cut.parquet", until_s=ch["time_s"][599]) == 600
    lazy = C.ChannelsOnDisk(tmp_path / "cut.parquet")
    assert len(lazy) == len(ch) and not lazy._cache
    assert np.array_equal(lazy["tension_N"], ch["tension_N"][:600]) and list(lazy._cache) == ["tension_N"]


def _one_second_programme(path):
    """A 1 s pitch and winch-force programme (one sine period, 21 nodes) held at (-800, 400) m."""
    from kite_exudyn.trajectory import read_trajectory, write_trajectory
    n = np.linspace(0.0, 1.0, 21)
    k = len(n)
    return read_trajectory(write_trajectory(path, {
        "t_s": n.tolist(), "theta_rad": (0.0113 + 0.05 * np.sin(2 * np.pi * n)).tolist(),
        "tension_N": (61.0 + 40.0 * np.sin(2 * np.pi * n)).tolist(), "y_m": [-800.0] * k, "z_m": [400.0] * k,
        "ydot_m_s": [0.0] * k, "zdot_m_s": [0.0] * k, "energy_J": 0.0, "average_power_W": 0.0, "method": "test",
        "iterations": 0, "wall_s": 0.0, "max_constraint_violation": 0.0, "status": "optimal",
        "point_mass_model": {}}))


@pytest.mark.parametrize("kind", ["trajectory", "hold"])
def test_gusts_tabled_per_chunk_fly_the_flight_of_the_whole_flights_table(kind, tmp_path, monkeypatch):
    """A gusty flight of three chunks (three 1 s cycles of a programme; a trim hold of 3 s cut every 1 s) whose loads
    get each chunk's gust window gives the channels of the same flight on the whole flight's gust table, bit for
    bit (the windows' coefficients are the whole table's, and the law indexes the flight's grid either way)."""
    from kite_exudyn import load_model
    from kite_exudyn.channels import read_channels
    from kite_exudyn.flight.loads import FlightLoads
    from kite_exudyn.flight.simulate import simulate
    from kite_exudyn.wind import Wind

    model = load_model()
    kw = (dict(trajectory=_one_second_programme(tmp_path / "p.json"), cycles=3) if kind == "trajectory"
          else dict(duration_s=3.0, checkpoint_every_s=1.0))
    rows = []
    table = FlightLoads.set_wind_table
    monkeypatch.setattr(FlightLoads, "set_wind_table", lambda self, p, c: (rows.append((int(p[8]), len(c))),
                                                                          table(self, p, c))[1])

    def fly(name):
        res = simulate(model, seed=3, record=False, logs_dir=tmp_path / name, **kw)
        assert res.status == "completed"
        return read_channels(Path(res.run_dir) / "channels.parquet")

    windowed = fly("windowed")
    whole_intervals = Wind.from_model(model, seed=3, duration_s=4.0).kernel_table()[1].shape[0]
    assert len(rows) == 3 and all(r < whole_intervals for _, r in rows)     # three windows, each a part
    assert rows[0][0] < rows[1][0] < rows[2][0]
    window = Wind.window
    monkeypatch.setattr(Wind, "window", lambda self, a, b: window(self, self.t_min_s, self.t_max_s))
    whole = fly("whole")
    assert set(windowed) == set(whole)
    for key in whole:
        assert np.array_equal(windowed[key], whole[key], equal_nan=True), key
