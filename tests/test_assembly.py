"""Exudyn assembly vs the paper's analytic model (issue 2 items 4-6).

References: the closed-form energies of SPEC §3 (kite_exudyn.energy, written without Exudyn), energy
conservation of the free, undamped system, scipy eigh(K_e, M_e), and an independent numpy null-space
linearisation of the jointed kiteplane (SPEC §4).
"""

import json
import subprocess
import sys

import numpy as np
import pytest

from kite_exudyn import load_model
from kite_exudyn.assembly import BuildOptions, build, get_state, wing_geometry
from kite_exudyn import validate as V


@pytest.fixture(scope="module")
def model():
    return load_model()


def test_geometry_matches_the_paper(model):
    ks = build(model)
    # wings meet the fuselage surface, span 6.5 m tip to tip, left wing is the right one turned about f3
    C_r, r_r = wing_geometry(model, "right")
    C_l, r_l = wing_geometry(model, "left")
    tip_r = r_r + C_r @ [model.wing.span_m, 0, 0]
    tip_l = r_l + C_l @ [model.wing.span_m, 0, 0]
    assert tip_r[0] - tip_l[0] == pytest.approx(6.5)
    assert np.allclose(C_l, np.diag([-1, -1, 1])) and np.linalg.det(C_l) == pytest.approx(1)
    # whole-kite mass equals the paper's 1 kg (fuselage body + two Exudyn wing bodies)
    import exudyn as exu
    m = ks.mbs.GetObjectParameter(ks.body_fuselage, "mass")
    m += sum(ks.mbs.GetObjectParameter(wb.obj, "mass") for wb in ks.wings.values())
    assert m == pytest.approx(1.0, rel=1e-12)


def test_energies_equal_paper_closed_forms_at_random_states(model):
    c = V.check_energies(model, n_states=100, seed=3)
    assert c.passed, c
    assert c.value < 1e-9


def test_free_fall_is_exact(model):
    """1 s of free fall of the undeformed kite: z drops g t^2 / 2, the wings stay undeformed."""
    ks = build(model, BuildOptions(tether=False))
    ks.solve(1.0)
    st = get_state(ks)
    assert st.r_f[2] == pytest.approx(400 - 0.5 * model.environment.gravity_m_s2, abs=1e-9)
    assert np.abs(st.wings["right"].q).max() < 1e-9


def test_clamped_and_free_free_frequencies(model):
    c, f = V.check_clamped_frequencies(model)
    assert c.passed, c
    c, f_ff = V.check_free_free(model)
    assert c.passed, c
    assert len(f_ff) == 18     # 9 elastic coordinates per wing, Table I


def test_energy_conservation_and_order(model):
    checks, drifts, _ = V.check_conservation(model, duration_s=10.0)
    for c in checks:
        assert c.passed, c
    assert drifts[0] > drifts[1] > drifts[2]


def test_tether_pulls_but_never_pushes(model):
    """A drum paid out beyond the kite's distance gives no force; a stretched tether pulls toward the winch.

    The tension is k_t e with e = |r| - s; |r| ~ 894 m carries a rounding error ~ 2.2e-16 x 894 = 2e-13 m, so
    for e = 0.1 m the relative error of k_t e is ~2e-12: asserted to 1e-9. The direction comes from Exudyn's own
    marker output (independent of the flight-load pass) and agrees to rounding (1e-12).
    """
    ks = build(model, BuildOptions(initial_tether_tension_N=0.0))
    sd = ks.mbs.systemData
    q, qt = np.array(sd.GetODE2Coordinates()), np.array(sd.GetODE2Coordinates_t())
    i = ks.mbs.GetNodeODE2Index(ks.node_drum)
    s0 = q[i]
    q[i] = s0 + 0.5                                             # drum paid out 0.5 m: slack
    slack = ks.flight.evaluate(0.0, q, qt, [])
    assert slack.tension == 0.0 and np.all(slack.tether_force == 0.0)
    q[i] = s0 - 0.1                                             # 0.1 m stretch
    taut = ks.flight.evaluate(0.0, q, qt, [])
    assert taut.tension == pytest.approx(model.tether.stiffness_N_m * 0.1, rel=1e-9)
    r, _ = ks.kite_com_state()
    assert np.allclose(taut.tether_force, -taut.tension * r / np.linalg.norm(r), rtol=0, atol=1e-12 * taut.tension)


def test_validate_cli_json(tmp_path):
    r = subprocess.run([sys.executable, "-m", "kite_exudyn", "validate", "--json", "--logs", str(tmp_path),
                        "--no-rerun"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["passed"] is True
    assert {"name", "passed", "value", "tolerance", "unit"} <= set(d["checks"][0])
    assert set(d["wing"]) == {"span_m", "chord_m", "thickness_m", "youngs_modulus_Pa", "poisson_ratio",
                              "mass_kg", "basis"}
    assert d["wing"]["basis"] == [3, 3]
    f = d["wing_frequencies_hz"]
    assert f == sorted(f) and len(f) == 9
    assert (tmp_path / d["run_id"] / "summary.json").is_file()
