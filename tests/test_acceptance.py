"""Acceptance tier: the README's headline claims, re-measured on the real problem sizes and checked against an
independent reference (``pytest -m acceptance`` selects them; they also run in the default suite).

- The default global plan (40 segments, every start; the main job's ``plan/`` stage, ``main_job_dir`` in
  tests/conftest.py, so that CI plans once): 32.26 kJ, the collocation re-integrated by ``solve_ivp`` to -0.006 %,
  against the paper's 19.6 kJ (written here, SPEC §10).
- The planned cycle flown for 40 s at the 500 N bound: the kite's energy balance closes (Exudyn's energies against
  the work of every load, each from its own force and velocity), the tether power is the work of the tension on
  the drum, and the net energy is what the summary reports; and again at 0.5 ms (the README's step claim).
- Campaigns: swept values reach the flights; ``--plan``, ``--record`` and ``--scheduler`` from the command line;
  Ctrl-C and resume.

The main job's 40 s and 120 s flights are in ``tests/test_acceptance_mainjob.py``, the README's tables in
``tests/test_tables.py``, ``run --pattern crosswind`` in ``tests/test_acceptance_crosswind.py``.
"""

import numpy as np
import pytest

from kite_exudyn.flight.simulate import simulate
from kite_exudyn.params import load_model

pytestmark = pytest.mark.acceptance

PAPER_PLAN_J = 19_600.0          # the paper's planned net energy per cycle (SPEC §10)
README_PLAN_J = 32_263.0         # README "Results": planner net energy per cycle


@pytest.fixture(scope="module")
def model():
    return load_model()


@pytest.fixture(scope="module")
def planned(main_job_dir):
    """The default plan as the main job planned it (``kite-exudyn run``'s ``plan/`` stage: ``optim.plan`` of the
    default model, 40 segments, every start), its trajectory file read back."""
    import json
    from types import SimpleNamespace

    from optim import read_trajectory
    path = main_job_dir / "plan" / "trajectory.json"
    d = json.loads(path.read_text())
    return SimpleNamespace(status=d["status"], energy_J=d["energy_J"], starts=d["starts"], t_s=np.array(d["t_s"]),
                           theta_rad=np.array(d["theta_rad"]), tension_N=np.array(d["tension_N"]),
                           trajectory=read_trajectory(path))


def test_default_plan_is_the_readme_optimum_and_reintegrates(model, planned):
    from optim.pointmass import PointMassModel
    from optim.problem import reintegrate
    assert planned.status == "optimal" and len(planned.t_s) == model.optimisation.segments + 1 == 41
    # README prints 32 261 J and 32.26 kJ: its rounding is 5 J of the 4-digit figure (1.6e-4); the SCP's stopping
    # tolerance and the QP solver's rounding on another CPU move the optimum by ~1e-6 of it
    assert planned.energy_J == pytest.approx(README_PLAN_J, rel=1.6e-4)
    assert planned.energy_J / PAPER_PLAN_J - 1 == pytest.approx(0.646, abs=0.002)       # README: +64.6 %
    # every start of the globalised plan that was refined on the final grid ends at that optimum
    finals = [s for s in planned.starts if s.get("segments", s.get("grid")) == 41 - 1 and s["energy_J"] is not None]
    for s in finals:
        assert s["energy_J"] == pytest.approx(planned.energy_J, rel=1e-3), s
    # the independent check: the nodal controls integrated by solve_ivp (Radau, rtol 1e-10) from rest. README:
    # -0.006 %, the collocation error of the 40-segment grid; the integrator's own error (rtol 1e-10) is far below
    U = np.column_stack([planned.theta_rad, planned.tension_N])
    re = reintegrate(PointMassModel.from_model(model), planned.t_s, U)
    rel = re["energy_J"] / planned.energy_J - 1
    print(f"plan {planned.energy_J:.1f} J, re-integrated {re['energy_J']:.1f} J ({rel:+.4%})")
    assert abs(rel) < 1e-4
    # the terminal box and the path constraints the plan claims, on the re-integrated path: |alpha| <= 20 deg
    assert re["max_abs_alpha_rad"] <= np.radians(20.0) * (1 + 1e-3)


@pytest.fixture(scope="module")
def cycle(model, planned, tmp_path_factory):
    """The planned cycle flown once (40 s, gusts of seed 0), sampled at every step so that the sums below are on
    the integrator's grid."""
    dense = model.replace(simulation__output_step_s=model.simulation.step_s)
    res = simulate(dense, trajectory=planned.trajectory, cycles=1, seed=0, logs_dir=tmp_path_factory.mktemp("c"),
                   record=False)
    assert res.status == "completed", res.summary.message
    return res


def test_the_500_N_cycle_closes_its_energy_balance(model, cycle):
    c = cycle.channels
    t = c["time_s"]
    assert c["tension_N"].max() > 480.0                      # the cycle reaches the 500 N bound
    # from 0.2 s (after the release transient, tests/test_flight.py) to the step before the cycle's end: at t = 40 s
    # the periodic schedule wraps the desired pitch to the next cycle's start (-25.8 -> -20 deg) and the control
    # torque spikes for that one step (README "sampling artefact": 54 kW in the last sample), where the trapezoid of
    # the sampled power is not the integrator's work (that step alone leaves 24 J)
    h = float(t[1] - t[0])
    i, j = int(np.searchsorted(t, 0.2 - 1e-9)), int(np.searchsorted(t, t[-1] - h - 1e-9))
    w = {k: v[i:j + 1] for k, v in c.items()}
    tw = w["time_s"]
    work = {k: np.trapezoid(w[k], tw) for k in ("p_aero_W", "p_tether_kite_W", "p_control_W")}
    dE = w["e_mech_J"][-1] - w["e_mech_J"][0]
    residual = dE - sum(work.values())
    scale = max(abs(v) for v in work.values())
    print(f"balance over {tw[0]:.1f}-{tw[-1]:.3f} s: dE {dE:.2f} J, work {work}, residual {residual:.3g} J "
          f"({residual / scale:.2e} of the largest term)")
    # measured 0.034 J of ~32 kJ (1e-6), nearly all before 10 s: generalized-alpha's numerical damping of the modes the
    # release excites (second order in h, tests/test_flight.py); the reel-out at 500 N and the reel-in close to
    # 1e-5 J per 10 s. Rounding of the sums: 2e4 samples x eps x 3e4 J ~ 1e-7 J. Bound: 1e-5 of the work (0.3 J)
    assert abs(residual) <= 1e-5 * scale
    assert min(abs(v) for v in work.values()) > 100.0           # every term counts (a sign or a factor would show)
    # tether power = the tension's work on the drum (its equation m_t s'' = f - T_w integrated by Exudyn)
    sdot = c["reel_out_speed_m_s"]
    drum = np.trapezoid(c["winch_force_N"] * sdot, t) + 0.5 * model.tether.mass_kg * (sdot[-1] ** 2 - sdot[0] ** 2)
    e_tether = np.trapezoid(c["p_tether_W"], t)
    # measured 1.4e-9 of it (the trapezoid against the integrator's update of the drum speed, second order in h;
    # tests/test_flight.py: 1e-5 J per 2 s); bound 1e-7 (3 mJ)
    assert abs(e_tether - drum) <= 1e-7 * abs(drum), (e_tether, drum)
    # the summary's net energy is the channels' integral (the same sum, in the same order)
    assert cycle.summary.net_energy_J == pytest.approx(c["e_net_J"][-1], rel=1e-12)
    # README "Results" (sampled every step: net 31 752 J, tether 32 102 J, printed to 1.6e-5). Another CPU's rounding
    # enters through 20 000 Newton solves of a controlled flight, whose perturbations decay: the README measures
    # 2.4e-8 relative in net energy from restarting the solver; 1e-4 bounds both
    assert cycle.summary.net_energy_J == pytest.approx(31_752.0, rel=1e-4)
    assert e_tether == pytest.approx(32_102.0, rel=1e-4)


def test_swept_values_reach_the_flights(model, tmp_path):
    """A campaign's sweep changes what the flights fly, not only their labels: each sample's wind at the kite
    (``wind_y_m_s``) is the shear law at its swept reference speed plus the gust of its seed, rebuilt here from the
    model with that value (:class:`kite_exudyn.Wind`)."""
    from pathlib import Path

    from dask.distributed import Client, LocalCluster

    import kite_exudyn as kx
    from kite_exudyn.channels import read_channels
    speeds = [5.0, 7.5]
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None,
                      scheduler_kwargs={"dashboard_address": "127.0.0.1:0"}) as cluster, Client(cluster) as client:
        res = kx.campaign(model, seeds=[3], duration_s=0.2, sweep={"wind.reference_speed_m_s": speeds},
                          client=client, logs_dir=tmp_path)
    rows = res.samples.to_pylist()
    assert sorted(r["wind.reference_speed_m_s"] for r in rows) == speeds and all(r["status"] == "completed"
                                                                                for r in rows)
    for r in rows:
        u = r["wind.reference_speed_m_s"]
        c = read_channels(Path(r["run_dir"]) / "channels.parquet")
        wind = kx.Wind.from_model(model.replace(wind__reference_speed_m_s=u), seed=r["seed"], duration_s=1.2)
        t, z = c["time_s"], c["r_z_m"]
        expected = -np.array([wind.shear_speed(zk) for zk in z]) + wind.gust_many(t)[:, 1]
        # the channel is the wind at the tether attachment (the kite's centre of mass), a few cm from the fuselage
        # centre r_z_m: dU/dz = U / (7 z) ~ 3e-3 /s there, so < 1e-3 m/s; the two sets differ by ~6 m/s
        assert np.abs(c["wind_y_m_s"] - expected).max() < 1e-3, u
        other = kx.Wind.from_model(model.replace(wind__reference_speed_m_s=sum(speeds) - u), seed=r["seed"],
                                   duration_s=1.2)
        assert np.abs(c["wind_y_m_s"] + np.array([other.shear_speed(zk) for zk in z])
                      - other.gust_many(t)[:, 1]).min() > 1.0          # the other set's wind is not what it flew


def test_campaign_cli_plans_records_and_runs_on_an_existing_scheduler(tmp_path):
    """``kite-exudyn campaign MODEL --plan --record --scheduler ADDRESS`` (README "Campaigns"): the samples run on the
    cluster behind that address (here one worker thread of this test's process, listening on TCP), not on a cluster
    of its own: every sample's ``worker`` is that worker's address, and the command exits 0 with one JSON object.
    ``--plan``: the campaign plans the pumping cycle of MODEL once and every sample flies that plan: its winch force is
    the plan's tension, linear between the plan's nodes (the trim hold flown without ``--plan`` holds ~61 N).
    ``--record``: every sample writes its rerun recording, which holds the kite's scene and its channels' values.
    MODEL is the default one planned on 5 segments (the global planner's explore grid: ~14 s of CPU; the default's
    40 segments are the main job's plan, tested above)."""
    import json
    import os
    import subprocess
    import sys
    from pathlib import Path

    import pyarrow.parquet as pq
    import rerun as rr
    from dask.distributed import LocalCluster

    from kite_exudyn.channels import read_channels
    root = Path(__file__).resolve().parents[1]
    env = dict(os.environ, PYTHONPATH=str(root) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    model_file = tmp_path / "short_plan.toml"
    model_file.write_text(f'base = "{root / "models" / "caverly2018.toml"}"\n\n[optimisation]\n'
                          'segments = 5  # [gap] a short plan for a test\n')
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tcp://", dashboard_address=None,
                      scheduler_kwargs={"dashboard_address": "127.0.0.1:0"}) as cluster:
        workers = set(cluster.scheduler_info["workers"])
        r = subprocess.run([sys.executable, "-m", "kite_exudyn", "campaign", str(model_file), "--plan", "--record",
                            "--seeds", "0:2", "--duration", "0.2", "--scheduler", cluster.scheduler_address,
                            "--logs", str(tmp_path), "--json"],
                           capture_output=True, text=True, timeout=600, env=env, cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    summary = json.loads(r.stdout)
    assert summary["completed"] == 2 and summary["status"] == "completed", summary
    folder = tmp_path / Path(summary["run_dir"]).name
    rows = pq.read_table(folder / "samples.parquet").to_pylist()
    assert len(rows) == 2 and {row["worker"] for row in rows} <= workers, (rows, workers)
    plan = json.loads((folder / "trajectory.json").read_text())
    assert plan["status"] == "optimal" and len(plan["t_s"]) == 5 + 1       # the plan of MODEL, not the default's
    for row in rows:
        d = Path(row["run_dir"])
        d = d if d.is_absolute() else tmp_path / d
        flown = json.loads((d / "trajectory.json").read_text())
        assert flown["t_s"] == plan["t_s"] and flown["tension_N"] == plan["tension_N"]
        c = read_channels(d / "channels.parquet")
        expected = np.interp(c["time_s"], plan["t_s"], plan["tension_N"])
        # the schedule interpolates the nodes' tensions linearly: a few roundings of ~500 N (64 eps x 500 N); the
        # plan's tension rises by ~60 N/s from its start, so the trim's constant force misses by > 1 N within 0.2 s
        assert np.abs(c["winch_force_N"] - expected).max() <= 64 * np.finfo(float).eps * 500.0
        assert np.ptp(expected) > 1.0
        rec = d / "recording.rrd"
        paths = {str(p) for p in rr.chunk.RrdReader(str(rec)).store().schema().entity_paths()}
        assert {"/world/fuselage", "/world/tether", "/kite/r_x_m", "/tether/tension_N"} <= paths, sorted(paths)[:20]
        vals = []
        for chunk in rr.chunk.RrdReader(str(rec)).stream().filter(content="/tether/tension_N",
                                                                   components="Scalars:scalars"):
            b = chunk.to_record_batch()
            vals += [x[0] for x in b.column(b.schema.get_field_index("Scalars:scalars")).to_pylist()]
        # the recording carries every sample of the channel (rerun stores the scalars as float64)
        assert sorted(vals) == pytest.approx(sorted(c["tension_N"]), rel=1e-12, abs=1e-9)


def test_campaign_cli_ctrl_c_keeps_finished_samples_and_the_same_command_resumes(tmp_path):
    """README "Campaigns": Ctrl-C keeps every finished sample (exit 130), and running the same command again resumes
    the campaign: the finished samples are not flown again (their summaries untouched), the rest are."""
    import json
    import os
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path
    root = Path(__file__).resolve().parents[1]
    env = dict(os.environ, PYTHONPATH=str(root) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    cmd = [sys.executable, "-m", "kite_exudyn", "campaign", "--seeds", "0:4", "--duration", "0.2", "--workers", "1",
           "--logs", str(tmp_path), "--json"]
    # a process started in the background by a non-interactive shell (nohup ... &, some CI runners) inherits SIGINT
    # ignored, and Python then installs no KeyboardInterrupt handler: the campaign gets SIGINT's default disposition
    # back, as in a terminal, so the test checks the campaign and not how pytest was started
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=tmp_path,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 600
    done = []
    while time.monotonic() < deadline and not done and p.poll() is None:
        time.sleep(0.2)
        done = list(tmp_path.glob("campaign-*/samples/set*/summary.json"))
    assert done and p.poll() is None, "no sample finished before the campaign ended"
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=300)
    assert p.returncode == 130, err[-3000:]
    # the finished samples (a sample the Ctrl-C reached in its worker is kept too, as interrupted, to resume)
    first = {f.parent.name: f.stat().st_mtime_ns for f in tmp_path.glob("campaign-*/samples/set*/summary.json")
             if json.loads(f.read_text())["status"] == "completed"}
    assert 0 < len(first) < 4, first
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=env, cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    summary = json.loads(r.stdout)
    assert summary["completed"] == 4, summary
    for name, mtime in first.items():                         # flown once: not again
        assert next(tmp_path.glob(f"campaign-*/samples/{name}/summary.json")).stat().st_mtime_ns == mtime, name


def test_the_2_ms_step_against_the_0_5_ms_flight(model, planned, cycle, tmp_path_factory):
    """README "Step": at the default 2 ms generalized-alpha step the 40 s cycle's tether energy agrees with the same
    flight at 0.5 ms to 0.007 % and the net energy to 0.54 %; the difference is the attitude-control energy (-350 J at
    2 ms, -523 J at 0.5 ms; the README printed -524 J until this test measured -523.4 J). Both flights sampled every 2 ms (the energies are trapezoids of the sampled powers), the
    0.5 ms one the reference (convergence with refinement: generalized-alpha is second order, so 0.5 ms carries ~1/16
    of the 2 ms error). Cost: one 40 s flight at 0.5 ms, ~18 s CPU."""
    assert model.simulation.step_s == 0.002
    fine = simulate(model.replace(simulation__output_step_s=0.002), trajectory=planned.trajectory, cycles=1, seed=0,
                    step_s=0.0005, logs_dir=tmp_path_factory.mktemp("fine"), record=False)
    assert fine.status == "completed", fine.summary.message

    def energies(res):
        s = res.summary
        return {"tether": s.average_tether_power_W * s.duration_s, "attitude": s.average_attitude_power_W * s.duration_s,
                "net": s.net_energy_J}
    coarse, ref = energies(cycle), energies(fine)
    rel = {k: coarse[k] / ref[k] - 1 for k in ("tether", "net")}
    print(f"2 ms {coarse}, 0.5 ms {ref}, relative {rel}")
    # the README's figures to the digits it prints (0.007 %, 0.54 %, -350 J, -523 J), each with half a unit of its last
    # digit; another CPU's rounding moves these flights by ~1e-8 relative (see above), far inside
    assert abs(rel["tether"]) == pytest.approx(7e-5, abs=0.5e-5)
    assert abs(rel["net"]) == pytest.approx(0.54e-2, abs=0.005e-2)
    assert coarse["attitude"] == pytest.approx(-350.0, abs=0.5) and ref["attitude"] == pytest.approx(-523.0, abs=0.5)
    # and the attribution: the net energy's step error is the attitude-control energy's (the tether's is 1/40 of it)
    d_net, d_att = coarse["net"] - ref["net"], coarse["attitude"] - ref["attitude"]
    assert abs(d_net - d_att) < 0.05 * abs(d_net)
