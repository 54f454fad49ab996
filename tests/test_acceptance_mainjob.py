"""Acceptance tier, the main job: the real ``kite-exudyn run`` (40-segment plan, 40 s and 120 s flights with seed 0's
gusts, both protocols) that CI's install step runs before the tests (README quick start), read from its run folder
(``main_job_dir``, tests/conftest.py: found, or run once). Each figure the README prints from that job is re-derived
here from the flights' channels (an integral the test computes itself, the closure from the sampled tether length
and position), and the comparison against the paper uses the paper's numbers written below (SPEC §10), not the
code's ``PAPER`` dict."""

import json
from pathlib import Path

import numpy as np
import pytest

from kite_exudyn.channels import read_channels

pytestmark = pytest.mark.acceptance

EPS = np.finfo(float).eps
PAPER_FLY1_POWER_W = 447.0            # SPEC §10: one simulated cycle, average net power
PAPER_FLY1_ENERGY_J = 17_880.0        # SPEC §10: one simulated cycle, net energy
PAPER_FLYN_POWER_W = 490.0            # SPEC §10: the repeated cycles, average net power
PAPER_PLAN_J = 19_600.0               # SPEC §10: the planned cycle's net energy
CLOSED_TETHER_M, CLOSED_POSITION_M = 5.0, 10.0      # README "Cycles that close": what a closed cycle end is


@pytest.fixture(scope="module")
def job(main_job_dir):
    return json.loads((main_job_dir / "summary.json").read_text())


def _flight(job, stage):
    s = job["stages"][stage]
    d = Path(s["run_dir"])
    if not d.is_absolute():                  # the CLI records run folders relative to where it ran (the repo root)
        d = Path(__file__).resolve().parents[1] / d
    period = json.loads((d / "trajectory.json").read_text())["t_s"][-1]
    return s, read_channels(d / "channels.parquet"), float(period)


@pytest.mark.parametrize("stage", ["fly_3cycles", "closed_3cycles"])
def test_the_120_s_flight_splits_into_cycles_that_sum_to_it(job, stage):
    """Per cycle: the energy is the integral of the sampled net power over the cycle (numpy's trapezoid here, against
    the flight's running sum), the cycles sum to the flight's net energy, their averages are the energy channel's
    slope over the cycle, and the closure columns are the sampled tether length and position at the cycle ends."""
    s, c, period = _flight(job, stage)
    t, p, e = c["time_s"], c["p_net_W"], c["e_net_J"]
    assert s["status"] == "completed" and s["duration_s"] == 3 * period == 120.0 and t[-1] == 120.0
    ends = [np.flatnonzero(t == k * period) for k in range(4)]
    assert all(len(i) == 1 for i in ends), "the cycle ends are sample times (50 Hz, 40 s cycles)"
    ends = [int(i[0]) for i in ends]
    per = s["cycle_energy_J"]
    assert per == s["energy_per_cycle_J"] and len(per) == 3
    # the sampler's running trapezoid against numpy's over the same samples: the same ~2000 terms in another order,
    # <= N eps x the integral of |p| apart (8 N eps)
    for k in range(3):
        a, b = ends[k], ends[k + 1]
        integral = np.trapezoid(p[a:b + 1], t[a:b + 1])
        tol = 8 * (b - a) * EPS * np.trapezoid(np.abs(p[a:b + 1]), t[a:b + 1])
        assert per[k] == pytest.approx(integral, rel=0, abs=tol), (k, per[k], integral)
        # the average of the cycle (README fig. 8) is the energy channel's rise over it / the period: two samples
        # of a running sum of ~1e5 J subtracted, 4 eps of that
        assert per[k] / period == pytest.approx((e[b] - e[a]) / period, rel=0, abs=4 * EPS * np.abs(e).max() / period)
    # the cycles add up to the flight (a telescoping sum of three differences: 8 eps of the largest running value)
    assert sum(per) == pytest.approx(s["net_energy_J"], rel=0, abs=8 * EPS * np.abs(e).max())
    assert s["average_net_power_W"] == pytest.approx(s["net_energy_J"] / 120.0, rel=4 * EPS)
    # closure: tether length and fuselage position at each cycle end against the start, from the samples (lengths
    # ~1e3 m: a subtraction rounds to eps x 1e3; the distance's norm adds a few: 16 eps x 1e3)
    L = c["tether_length_m"]
    r = np.column_stack([c["r_x_m"], c["r_y_m"], c["r_z_m"]])
    dL = [L[i] - L[0] for i in ends[1:]]
    off = [float(np.linalg.norm(r[i] - r[0])) for i in ends[1:]]
    assert s["cycle_end_tether_offset_m"] == pytest.approx(dL, rel=0, abs=4 * EPS * 1e3)
    assert s["cycle_end_offset_m"] == pytest.approx(off, rel=0, abs=16 * EPS * 1e3)
    assert s["cycle_tether_change_m"] == pytest.approx(np.diff([L[i] for i in ends]), rel=0, abs=4 * EPS * 1e3)
    closed = sum(abs(a) <= CLOSED_TETHER_M and b <= CLOSED_POSITION_M for a, b in zip(dL, off))
    assert s["closed_cycles"] == closed
    # the energy trend: a least-squares line through the three cycles, its slope over their mean (numpy's polyfit
    # here; a 3-point fit of values ~4e4 J is well conditioned: 1e-12 of the slope)
    slope = np.polyfit([1.0, 2.0, 3.0], per, 1)[0] / np.mean(per)
    assert s["energy_trend_per_cycle"] == pytest.approx(slope, rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("short, long", [("fly_1cycle", "fly_3cycles"), ("closed_1cycle", "closed_3cycles")])
def test_the_40_s_flight_is_the_first_cycle_of_the_120_s_one(job, short, long):
    """README: "1 cycle, net energy 31 256 J" and the 3-cycle flight's first cycle "31.3 kJ" are one flight: the two
    flights start from the same state with the same gusts and schedule, so their first 40 s agree bit for bit (the
    same computation on one machine)."""
    s1, c1, _ = _flight(job, short)
    s3, c3, _ = _flight(job, long)
    n = len(c1["time_s"])
    for k in ("time_s", "r_x_m", "r_y_m", "r_z_m", "tether_length_m", "p_net_W", "e_net_J", "tension_N"):
        assert np.array_equal(c1[k], c3[k][:n]), k
    assert s1["net_energy_J"] == s3["cycle_energy_J"][0]


def test_the_comparison_with_the_paper_uses_the_papers_numbers(job):
    """The comparison table's paper column is SPEC §10's (written above), its differences (ours - paper) / paper, and
    its "ours" column the stages' own figures."""
    rows = {r["quantity"]: r for r in job["comparison"]}
    st = job["stages"]
    expected = {"planner net energy per cycle": (st["plan"]["energy_J"], PAPER_PLAN_J),
                "1 cycle, average net power": (st["fly_1cycle"]["average_net_power_W"], PAPER_FLY1_POWER_W),
                "1 cycle, net energy": (st["fly_1cycle"]["net_energy_J"], PAPER_FLY1_ENERGY_J),
                "3 cycles, average net power": (st["fly_3cycles"]["average_net_power_W"], PAPER_FLYN_POWER_W),
                "3 cycles, mean energy per cycle": (np.mean(st["fly_3cycles"]["cycle_energy_J"]), PAPER_PLAN_J)}
    for q, (ours, paper) in expected.items():
        r = rows[q]
        assert r["paper"] == paper, q
        # one mean of three values (4 eps) and one division (2 eps)
        assert r["value"] == pytest.approx(ours, rel=4 * EPS), q
        assert r["relative_difference"] == pytest.approx(ours / paper - 1, rel=1e-12, abs=8 * EPS), q
    # the planner's average power is its energy over the 40 s cycle
    assert rows["planner average power"]["value"] == pytest.approx(st["plan"]["energy_J"] / 40.0, rel=4 * EPS)
    # the protocols: our closed-loop plan closes its cycles better than the paper's open-loop one (README
    # "Cycles that close": the paper's plan drifts 41-180 m, the tracked one stays within metres of the tether length)
    paper, ours = job["protocols"]
    assert paper["protocol"].startswith("paper") and ours["protocol"].startswith("identified")
    assert ours["max_end_tether_offset_m"] < CLOSED_TETHER_M < paper["max_end_tether_offset_m"]
