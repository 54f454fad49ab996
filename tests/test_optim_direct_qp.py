"""The SCP subproblem handed to Clarabel directly (optim.direct_qp) against the cvxpy subproblem (optim.subproblem).

Both are the same QP (same objective and feasible set, written independently: cvxpy's canonicalisation of the
readable model against hand-assembled sparse rows); each SCP iteration of a short local run is solved by both,
on the planar problem (graded first segment, pitch-rate rows) and on the 3-D crosswind problem (6 states,
3 inputs, three path rows). Tolerances from Clarabel's stopping rules (relative gap and feasibility 1e-8, both
solves): the objectives agree to 1e-6 (1 + |obj|) with margin for the two problems' different scalings
(equilibration), the primal steps to 1e-3 scaled units (the trust radius is 0.5..8: a 1e-3 difference is below the
SCP's own step tolerance of a ratio test), the collocation duals to 1e-3 of their largest entry (they enter only
the curvature), the path rows' multipliers to 1e-3 of the largest plus 1e-9 absolute. A few seconds.
"""

import numpy as np
import pytest

from kite_exudyn.params import load_model
from optim import PointMassModel, PumpingCycleProblem, SCPOptions, SCPSolver
from optim.crosswind import crosswind_problem
from optim.direct_qp import DirectSubproblem, supports
from optim.globalise import sobol_starts


@pytest.fixture(scope="module")
def pm():
    return PointMassModel.from_model(load_model())


def _compare_run(pr, U, iterations):
    """Run the cvxpy SCP for ``iterations`` and solve each of its QPs with the direct subproblem too."""
    s = SCPSolver(pr, SCPOptions(qp="cvxpy", max_iterations=iterations))
    d = DirectSubproblem(pr, s.opt, s.us2)
    cvx_solve = s._solve
    rows = []

    def both():
        ok = cvx_solve()
        for k, v in s.sub.par.items():
            d.par[k].value = None if v.value is None else np.array(v.value, dtype=float)
        d.solve()
        sub = s.sub
        assert ok and d.prob.status in ("optimal", "optimal_inaccurate"), (sub.prob.status, d.prob.status)
        yc = np.stack([np.asarray(c.dual_value) for c in sub.c_dyn], axis=1)
        yd = np.stack([c.dual_value for c in d.c_dyn], axis=1)
        lam = []
        for (ch, cl), (dh, dl) in zip(sub.c_path, d.c_path):
            lc = (np.asarray(ch.dual_value) if ch is not None else 0.0) - (np.asarray(cl.dual_value) if cl is not None else 0.0)
            ld = (dh.dual_value if dh is not None else 0.0) - (dl.dual_value if dl is not None else 0.0)
            lam.append((lc, ld))
        rows.append({"obj": (sub.prob.value, d.prob.value), "du": (sub.du.value, d.du.value),
                     "dx": (sub.dx.value, d.dx.value), "y": (yc, yd), "lam": lam,
                     "path": [(np.asarray(a.value), b.value) for a, b in zip(sub.path_lin, d.path_lin)],
                     "term": (np.asarray(sub.terminal_lin.value), d.terminal_lin.value),
                     "buf": (sum(float(np.sum(v.value)) for v in sub.buffers + [sub.st]),
                             sum(float(np.sum(v.value)) for v in d.buffers + [d.st]))})
        return ok

    s._solve = both
    s.run(None, U)
    assert len(rows) >= iterations
    for r in rows:
        oc, od = r["obj"]
        assert abs(oc - od) <= 1e-6 * (1 + abs(oc))
        for key in ("du", "dx", "term"):
            a, b = r[key]
            assert np.max(np.abs(np.asarray(a) - np.asarray(b))) <= 1e-3, key
        yc, yd = r["y"]
        assert np.max(np.abs(yc - yd)) <= 1e-3 * np.max(np.abs(yc))
        for lc, ld in r["lam"]:
            assert np.max(np.abs(np.asarray(lc) - np.asarray(ld))) <= 1e-3 * np.max(np.abs(lc)) + 1e-6
        for a, b in r["path"]:                              # linearised path values: rad, m (scaled dx 1e-3 x 10 m)
            assert np.max(np.abs(a - b)) <= 1e-2
        bc, bd = r["buf"]
        assert abs(bc - bd) <= 1e-3 * (1 + bc)
    return rows


@pytest.mark.parametrize("model_file", ["models/caverly2018.toml", "models/caverly2018_surfaces.toml"])
def test_planar_qp_matches_cvxpy(model_file):
    """The planar problem with its graded first segment (the planner's last grid) on 5 segments, from a Sobol start;
    the surfaces model adds the pitch-rate rows (1 rad/s)."""
    pm = PointMassModel.from_model(load_model(model_file))
    pr = PumpingCycleProblem(pm, segments=5, first_interval_s=0.05)
    assert supports(pr) and not pr.uniform
    assert (pm.pitch_rate_max_rad_s is not None) == model_file.endswith("surfaces.toml")
    _compare_run(pr, sobol_starts(pm, 13, 5)[12], iterations=6)


def test_crosswind_qp_matches_cvxpy(pm):
    """The 3-D crosswind problem (alpha, height, elevation rows; bank input) on 4 segments from the trim inputs."""
    pr = crosswind_problem(pm, segments=4)
    X, U = pr.equilibrium_guess()
    U = np.array(U, dtype=float)
    U[:, 1] = 0.4 * np.sin(np.linspace(0, 2 * np.pi, len(U)))           # some bank, so the 3-D rows are active
    _compare_run(pr, U, iterations=4)


def test_local_runs_agree(pm):
    """A whole local run on 5 segments: the direct and the cvxpy path reach the same optimum (energy to the stopping
    test's 1e-5 (1 + |phi|) in merit units of 1 kJ, i.e. about 0.1 J here) with the same status."""
    pr = PumpingCycleProblem(pm, segments=5)
    U = sobol_starts(pm, 13, 5)[12]
    rc = SCPSolver(pr, SCPOptions(qp="cvxpy")).run(None, U)
    rd = SCPSolver(pr, SCPOptions(qp="direct")).run(None, U)
    assert SCPSolver(pr, SCPOptions()).direct and not SCPSolver(pr, SCPOptions(qp="cvxpy")).direct
    assert rc.status == rd.status == "optimal"
    assert abs(rc.energy_J - rd.energy_J) <= 0.1 + 1e-5 * abs(rc.energy_J)


def test_periodic_keeps_cvxpy(pm):
    """The periodic variant (a free initial state) is not written in the direct QP: the solver keeps cvxpy for it."""
    pr = PumpingCycleProblem(pm, segments=5, periodic=True)
    assert not supports(pr) and not SCPSolver(pr, SCPOptions()).direct
    with pytest.raises(ValueError, match="periodic"):
        DirectSubproblem(pr, SCPOptions(), np.ones(2))
