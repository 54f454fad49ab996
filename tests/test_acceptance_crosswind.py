"""Acceptance tier, ``kite-exudyn run --pattern crosswind`` (README "Crosswind cycles"), in its cheapest honest form:
the command as users run it, with the quick options it has (``--segments 5 --cycles 1 --no-rerun``): both plans on
the planner's explore grid, each flown one 40 s cycle with seed 0's gusts on the high-fidelity kite. Cost: ~50 s of
CPU (two global plans, two 40 s flights, the figures), the tier's largest single test.

The README's figures are of the 40-segment plans (78.1 kJ, 2.42 x planar, +0.020 % re-integrated); on 5 segments the
plans are smaller, so what is checked here is what holds at every size: the crosswind plan is never worse than the
planar one it starts from, its nodal controls re-integrated by ``solve_ivp`` give its energy to the collocation's
error, the flights start in the plan's attitude, their energies are the channels' integrals, the tension above
T_max is the drum's inertia (the drum law in the samples), and the printed table is the stages' figures.
"""

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from kite_exudyn.channels import read_channels
from kite_exudyn.frames import dcm_from_euler
from kite_exudyn.params import load_model

pytestmark = pytest.mark.acceptance

ROOT = Path(__file__).resolve().parents[1]
EPS = np.finfo(float).eps


@pytest.fixture(scope="module")
def crosswind_run(tmp_path_factory):
    logs = tmp_path_factory.mktemp("cw")
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    r = subprocess.run([sys.executable, "-m", "kite_exudyn", "run", "--pattern", "crosswind", "--segments", "5",
                        "--cycles", "1", "--no-rerun", "--json", "--logs", str(logs)],
                       capture_output=True, text=True, timeout=1800, env=env, cwd=logs)
    assert r.returncode == 0, r.stderr[-3000:]
    s = json.loads(r.stdout)                                   # exactly one JSON object on stdout
    d = Path(s["run_dir"])
    return s, (d if d.is_absolute() else logs / d)


def test_crosswind_run_plans_a_cycle_that_reintegrates_and_beats_the_planar_one(crosswind_run):
    s, d = crosswind_run
    assert s["status"] == "completed" and s["pattern"] == "crosswind", s.get("message")
    assert {"plan", "plan_crosswind"} <= set(s["stages"])
    for stage in ("plan", "plan_crosswind", "fly_1cycle", "planar_fly_1cycle"):
        assert (d / stage / "summary.json").is_file(), stage
    planar = json.loads((d / "plan" / "trajectory.json").read_text())
    cw = json.loads((d / "plan_crosswind" / "trajectory.json").read_text())
    assert cw["status"] == "optimal" and cw["pattern"] == "crosswind" and len(cw["t_s"]) == 5 + 1
    # the 3-D plan starts from the planar plan lifted to 3-D (a feasible point of its problem), so it is never worse
    assert cw["energy_J"] >= planar["energy_J"] > 0
    # the independent check: the nodal controls (pitch, bank, tension; linear between nodes) integrated from rest by
    # solve_ivp (Radau, rtol 1e-10; bench/crosswind.py, the README's check) against the collocation's energy. On the
    # 40-segment plan the README measures +0.020 %; on these 5 segments (10 Radau intervals of 4 s) the collocation
    # error is larger: measured -0.46 %. Bound 1 %: a wrong sign or factor in the power (T d|r|/dt) or the bank
    # misses by far more
    spec = importlib.util.spec_from_file_location("bench_crosswind", ROOT / "bench" / "crosswind.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    from optim import PointMassModel
    from optim.pointmass3d import PointMass3D
    U = np.column_stack([cw["controls_theta_rad"], cw["bank_rad"], cw["tension_N"]])
    with np.errstate(over="ignore"):                           # solve_ivp's step-size probe on the stiff start
        re = bench.reintegrate3d(PointMass3D(PointMassModel.from_model(load_model())), cw["t_s"], U)
    rel = re["energy_J"] / cw["energy_J"] - 1
    print(f"crosswind plan {cw['energy_J']:.0f} J, re-integrated {re['energy_J']:.0f} J ({rel:+.3%}); planar "
          f"{planar['energy_J']:.0f} J")
    assert abs(rel) < 1e-2
    # the table: the ratio row is the two plans' energies, its power rows the energies over the 40 s cycle
    rows = {r["quantity"]: r for r in s["comparison"]}
    r = rows["plan: net energy per cycle"]
    assert (r["crosswind"], r["planar"]) == (cw["energy_J"], planar["energy_J"])
    assert rows["plan: average power"]["crosswind"] == pytest.approx(cw["energy_J"] / 40.0, rel=4 * EPS)


def test_crosswind_flights_start_in_the_plans_attitude_and_their_tension_overshoot_is_the_drum(crosswind_run):
    s, d = crosswind_run
    m_t = load_model().tether.mass_kg
    cw = json.loads((d / "plan_crosswind" / "trajectory.json").read_text())
    for stage, f in (("fly_1cycle", s["flights"]["fly_1cycle"]),
                     ("planar_fly_1cycle", s["planar_flights"]["planar_fly_1cycle"])):
        c = read_channels(d / stage / "channels.parquet")
        t, p = c["time_s"], c["p_net_W"]
        assert f["status"] == "completed" and t[-1] == 40.0
        # the energy of the cycle is the sampled net power's integral (numpy's trapezoid against the flight's running
        # sum: the same ~2000 terms in another order, 8 N eps of the integral of |p|)
        tol = 8 * len(t) * EPS * np.trapezoid(np.abs(p), t)
        assert f["energy_per_cycle_J"][0] == pytest.approx(np.trapezoid(p, t), rel=0, abs=tol)
        # the drum (kite_exudyn.tether): the tension at the kite is the winch force plus the drum's inertial force
        # m_t s''; s'' from central differences of the 50 Hz reel-out speed (O(h^2 s'''') error, large
        # only at the command kinks). README: the law holds to 1.6 N for 99 % of the samples
        sdd = np.gradient(c["reel_out_speed_m_s"], t)
        resid = np.abs(c["tension_N"] - c["winch_force_N"] - m_t * sdd)[1:-1]
        assert np.percentile(resid, 99) <= 1.6, np.percentile(resid, 99)
        k = int(np.argmax(c["tension_N"]))
        assert f["peak_tension_N"] == c["tension_N"][k]
        assert c["winch_force_N"][k] <= 500.0 * (1 + 4 * EPS)        # the winch never pulls more than T_max
    # the crosswind flight starts at rest in the plan's first attitude (README: "the crosswind flights start in the
    # plan's initial attitude"); Exudyn's normalised Euler parameters hold it to ~1e-15, 1e-6 rad allowed
    c = read_channels(d / "fly_1cycle" / "channels.parquet")
    C0 = dcm_from_euler(c["roll_rad"][0], c["pitch_rad"][0], c["yaw_rad"][0])
    from optim import read_trajectory
    C_plan = read_trajectory(d / "plan_crosswind" / "trajectory.json").C_fa[0]
    angle = np.arccos(np.clip((np.trace(C0 @ C_plan.T) - 1) / 2, -1, 1))
    assert angle < 1e-6 and np.arccos(np.clip((np.trace(C_plan) - 1) / 2, -1, 1)) > 0.05     # and that is not level
