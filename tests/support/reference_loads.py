"""The slow reference of the flight loads: the mechanism of the previous implementation, kept to check the fast
path against (tests/test_loads.py) and to time it (bench/sim_speed.py).

Entry point: :func:`install_reference` ``(ks) -> {object: (parameter, function)}``. The same loads
(:meth:`kite_exudyn.flight.loads.FlightLoads.forces`, one compiled pass) reach Exudyn through per-item Python user
functions: a ``forceUserFunction`` on the ``flight_loads`` object and a ``rhsUserFunction`` on the ODE1
object, each evaluating the pass at Exudyn's current state (memoised per state, so one residual costs one
pass), and the Newton Jacobian is Exudyn's system-wide numerical differentiation of the whole residual.
Only the way the loads enter the solver differs from the fast path, which is what the tests compare.
"""

from __future__ import annotations

import numpy as np

__all__ = ["install_reference"]


def install_reference(ks) -> dict:
    """Switch the flight ``ks`` (:func:`kite_exudyn.flight.assembly.build`) to the reference load path (module
    docstring); returns its user functions, object -> (parameter name, function), e.g. to wrap them with
    timers (set them again with ``mbs.SetObjectParameter`` and call ``mbs.Assemble()`` and
    ``ks.flight.bind()``)."""
    fl, mbs = ks.flight, ks.mbs
    fl.detach()
    sd = mbs.systemData
    memo = {"key": None, "gen": None, "rates": None}

    def current(t):
        q, qt = np.array(sd.GetODE2Coordinates()), np.array(sd.GetODE2Coordinates_t())
        x = np.array(sd.GetODE1Coordinates()) if fl.n_ode1 else np.zeros(1)
        key = (t, q.tobytes(), qt.tobytes(), x.tobytes())
        if key != memo["key"]:
            gen, rates = fl.forces(t, q, qt, x)
            memo["key"], memo["gen"], memo["rates"] = key, gen.tolist(), rates.tolist()

    def forces(mbs_, t, item, q, qt):
        current(t)
        return memo["gen"]

    def rates(mbs_, t, item, x):
        current(t)
        return memo["rates"]

    functions = {ks.obj_flight_loads: ("forceUserFunction", forces)}
    if fl.n_ode1:
        functions[ks.obj_ode1] = ("rhsUserFunction", rates)
    for obj, (name, f) in functions.items():
        mbs.SetObjectParameter(obj, name, f)
    ti = ks.simulation_settings.timeIntegration
    ti.newton.numericalDifferentiation.doSystemWideDifferentiation = True
    ti.computeLoadsJacobian = 0
    mbs.Assemble()
    fl.bind()
    return functions
