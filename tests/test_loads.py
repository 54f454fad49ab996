"""The flight-load path (kite_exudyn.flight.loads) against Exudyn itself and against the single laws.

References, each independent of the compiled pass under test:

- kinematics: Exudyn's own marker and node outputs (positions, velocities, rotation matrices) at the load
  points, the kite's centre of mass and the fuselage;
- loads: the law modules' front ends fed with those outputs (AeroSurfaces.evaluate with the Wind's air
  velocity, tether.force_on_kite, DcmPid.torque_and_rate with the Schedule's desired attitude);
- the generalised forces: virtual work, Q . dq = sum f_k . dp_k + tau . dtheta + f_drum ds, with dp, dtheta
  from Exudyn's outputs at q +- eps dq;
- the Jacobian: Exudyn's system-wide numerical Jacobian of the reference path (Python user functions on the
  same loads), on random physical states (unit Euler parameters);
- the Python stages (a wind given as a function, a schedule given as callables) against the compiled pass.
"""

import numpy as np
import pytest

import exudyn as exu
import exudyn.itemInterface as eii

from kite_exudyn import load_model
from kite_exudyn.aero import AeroSurfaces
from kite_exudyn.flight.assembly import BuildOptions, build, exudyn_quiet
from kite_exudyn.flight.loads_kernels import INDICES, TABLES, WORK
from kite_exudyn.layout import Layout
from kite_exudyn.schedule import Schedule
from kite_exudyn.tether import force_on_kite
from kite_exudyn.wind import Wind

from support.reference_loads import install_reference

O = exu.OutputVariableType
CFG = exu.ConfigurationType


@pytest.fixture(scope="module")
def model():
    return load_model()


def _schedule(roll_yaw=True):
    """A periodic attitude and tension programme (the pass interpolates it; the law module is the reference)."""
    k = 1.0 if roll_yaw else 0.0
    tab = np.array([[0.0, 0.0, 0.0113, 0.0, 61.0], [4.0, 0.1 * k, 0.3, -0.05 * k, 400.0], [8.0, 0.0, -0.2, 0.0, 50.0]])
    return Schedule(tab, periodic=True)


def _flying(model, wind=None, **kw):
    wind = wind or Wind.from_model(model, seed=1, duration_s=20.0)
    opts = dict(aero=True, control=True, wind=wind, schedule=_schedule(), initial_tether_tension_N=61.0)
    opts.update(kw)
    return build(model, BuildOptions(**opts))


def _random_state(ks, rng, scale=1.0):
    """A random physical state: coordinates perturbed, Euler parameters back on the unit sphere and their rates
    tangent to it (the EP constraint holds in every flight state)."""
    sd, mbs = ks.mbs.systemData, ks.mbs
    q = np.array(sd.GetODE2Coordinates()) + rng.normal(size=sd.ODE2Size()) * 0.03 * scale
    qt = np.array(sd.GetODE2Coordinates_t()) + rng.normal(size=sd.ODE2Size()) * 2.0 * scale
    x = np.array(sd.GetODE1Coordinates()) + rng.normal(size=sd.ODE1Size()) * 0.03 * scale
    for node in [ks.node_fuselage] + [wb.node_ref for wb in ks.wings.values()]:
        i = mbs.GetNodeODE2Index(node)
        ref = np.asarray(mbs.GetNodeParameter(node, "referenceCoordinates"))[3:]
        e = ref + q[i + 3:i + 7]
        e /= np.linalg.norm(e)
        q[i + 3:i + 7] = e - ref
        d = qt[i + 3:i + 7]
        qt[i + 3:i + 7] = d - (d @ e) * e
    return q, qt, x


def _set(ks, q, qt, x):
    sd = ks.mbs.systemData
    for cfg in (CFG.Initial, CFG.Current):
        sd.SetODE2Coordinates(list(q), configuration=cfg)
        sd.SetODE2Coordinates_t(list(qt), configuration=cfg)
        if len(x):
            sd.SetODE1Coordinates(list(x), configuration=cfg)


def _point_markers(ks, chord_fraction=0.25):
    """Exudyn markers at the ten load points (wing mesh nodes and fuselage-fixed points) at the quarter chord,
    or at the mid chord (``chord_fraction=0.5``: the points whose velocity gives the alpha rate)."""
    mbs, m = ks.mbs, ks.model
    marks = []
    for side in ("right", "left"):
        wb = ks.wings[side]
        nodes = wb.load_nodes if chord_fraction == 0.25 else wb.midchord_nodes
        marks += [mbs.AddMarker(eii.MarkerSuperElementPosition(bodyNumber=wb.obj, meshNodeNumbers=[int(n)],
                                                               weightingFactors=[1.0])) for n in nodes]
    R, hs, vs, f = m.fuselage.radius_m, m.horizontal_stabiliser, m.vertical_stabiliser, m.fuselage
    back = chord_fraction - 0.25                    # behind the quarter chord, as a fraction of the chord
    body = [[R + hs.span_m / 2, hs.quarter_chord_position_m - back * hs.chord_m, 0.0],
            [-(R + hs.span_m / 2), hs.quarter_chord_position_m - back * hs.chord_m, 0.0],
            [0.0, vs.quarter_chord_position_m - back * vs.chord_m, R + vs.span_m / 2],
            [0.0, f.aero_centre_position_m - back * f.length_m, 0.0]]
    marks += [mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=ks.body_fuselage, localPosition=p)) for p in body]
    mbs.Assemble()
    ks.flight.bind()
    return marks


def test_point_kinematics_equal_exudyns_own_outputs(model):
    """Positions and velocities of the ten load points, the kite's centre of mass and the fuselage pose.

    Tolerances: positions ~900 m and velocities ~10 m/s are sums of a few products; their rounding in either
    code is ~1e-16 relative per operation, so 1e-12 relative (~1e-9 m, ~1e-11 m/s) bounds both with margin.
    """
    ks = _flying(model)
    marks = _point_markers(ks)
    rng = np.random.default_rng(11)
    for _ in range(3):
        q, qt, x = _random_state(ks, rng)
        _set(ks, q, qt, x)
        lp = ks.flight.evaluate(1.3, q, qt, x)
        P = np.array([ks.mbs.GetMarkerOutput(mk, O.Position) for mk in marks])
        V = np.array([ks.mbs.GetMarkerOutput(mk, O.Velocity) for mk in marks])
        assert np.allclose(lp.points, P, rtol=0, atol=1e-12 * np.abs(P).max())
        assert np.allclose(lp.point_velocities, V, rtol=0, atol=1e-12 * np.abs(V).max())
        r, v = ks.kite_com_state()
        assert np.allclose(lp.r_com, r, rtol=0, atol=1e-12 * np.abs(r).max())
        assert np.allclose(lp.v_com, v, rtol=0, atol=1e-12 * np.abs(v).max())
        r_f, C_af, v_f, w_f = ks.fuselage_state()
        # rotation entries from unit Euler parameters: sums of products of four numbers <= 1, a few eps (measured
        # 1.1e-16); 1e-14
        assert np.allclose(lp.A_f, C_af, rtol=0, atol=1e-14)
        assert np.allclose(lp.omega_f, w_f, rtol=0, atol=1e-12 * np.abs(w_f).max())


def test_loads_equal_the_laws_fed_with_exudyns_state(model):
    """Aerodynamic forces and rates, tether pull, PID torque: the law modules' front ends, fed with Exudyn's
    outputs (points, velocities, axes from the rotation matrices and the plate basis) and the wind and schedule
    objects, reproduce the compiled pass.

    Tolerance 1e-10 relative to each quantity's largest entry: the law is the same function in both; what
    differs is the inputs' rounding (1e-12 relative, previous test) amplified by the laws' condition (|v|^2
    scaling, atan2 of components): well below 1e-10.
    """
    ks = _flying(model)
    marks = _point_markers(ks)
    mid = _point_markers(ks, chord_fraction=0.5)
    fl, wind, sched = ks.flight, ks.options.wind, ks.options.schedule
    rng = np.random.default_rng(12)
    surf = AeroSurfaces.from_model(model)
    for _ in range(3):
        q, qt, x = _random_state(ks, rng)
        _set(ks, q, qt, x)
        t = 2.7
        lp = fl.evaluate(t, q, qt, x)
        P = np.array([ks.mbs.GetMarkerOutput(mk, O.Position) for mk in marks])
        V = np.array([ks.mbs.GetMarkerOutput(mk, O.Velocity) for mk in marks])
        air = wind.velocity(t, P)
        assert np.allclose(lp.wind_points, air, rtol=0, atol=1e-12 * np.abs(air).max())
        r_f, C_af, v_f, w_f = ks.fuselage_state()
        VM = np.array([ks.mbs.GetMarkerOutput(mk, O.Velocity) for mk in mid])
        # span and chord axes: wing frames from Exudyn's rotation output, bending slope from the plate basis
        ES, EC = [], []
        for side in ("right", "left"):
            wb = ks.wings[side]
            _, C_aw, _, _, qe, _ = ks.wing_state(side)
            xy = wb.mesh_xy[wb.load_nodes]
            slope = wb.plate.basis.d_along(xy[:, 0], xy[:, 1], wb.span_axis) @ qe     # dw along the span axis
            for k in range(3):
                es = wb.span_axis + np.array([0.0, 0.0, slope[k]])
                ES.append(C_aw @ (es / np.linalg.norm(es)))
                EC.append(C_aw @ wb.chord_axis)
        ES += [C_af[:, 0], C_af[:, 0], C_af[:, 2], C_af[:, 0]]
        EC += [C_af[:, 1]] * 4
        res = surf.evaluate(V - air, VM - air, np.array(ES), np.array(EC), x[:30].reshape(10, 3),
                            model.environment.air_density_kg_m3, model.aerodynamics.alpha_rate_filter_rad_s)
        F = lp.point_forces
        assert np.allclose(F, res.force_N, rtol=0, atol=1e-10 * np.abs(F).max())
        assert np.allclose(lp.aero.state_rate, res.state_rate, rtol=0, atol=1e-10 * np.abs(res.state_rate).max())
        # tether pull at the kite's centre of mass
        r, v = ks.kite_com_state()
        s, st = ks.drum_state()
        f_vec, f = force_on_kite(r, v, s, st, model.tether)
        assert lp.tension == pytest.approx(f, rel=1e-10, abs=1e-10)
        assert np.allclose(lp.tether_force, f_vec, rtol=0, atol=1e-10 * max(f, 1.0))
        # PID torque against the scheduled attitude
        tau, xi_t = fl.pid.torque_and_rate(C_af.T, sched.desired_dcm(t), w_f, x[30:33])
        assert np.allclose(lp.tau_f, tau, rtol=0, atol=1e-10 * np.abs(tau).max())
        assert np.allclose(lp.xi_t, xi_t, rtol=0, atol=1e-10 * np.abs(xi_t).max())
        _, theta, _, T = sched.at(t)
        assert lp.theta_d == pytest.approx(theta, abs=1e-15) and lp.winch_force == pytest.approx(T, rel=1e-15)


def test_generalised_forces_do_the_virtual_work_of_the_loads(model):
    """Q . dq = sum_k f_k . dp_k + tau_c . dtheta + f_T . dr + (f - T_w) ds for a random tangent motion dq of the flexible
    kiteplane, with dp_k, dtheta, ds from Exudyn's own outputs at q +- eps dq (central differences).

    eps = 1e-5: truncation ~eps^2 |d2p/dq2| ~ 1e-10 m per unit dq; rounding eps_mach |p| / eps ~ 2e-8 m on
    900 m positions: relative to |dW| (~10-100 W) both stay below 1e-7; asserted 1e-6.
    """
    ks = _flying(model)
    marks = _point_markers(ks)
    rng = np.random.default_rng(5)
    q, qt, x = _random_state(ks, rng)
    i = ks.mbs.GetNodeODE2Index(ks.node_drum)
    q[i] -= 0.2                                             # a taut tether, so its pull does work too
    lp = ks.flight.evaluate(0.7, q, qt, x)
    assert lp.tension > 10.0
    Q = np.zeros(len(q))
    Q[ks.flight.coordinates] = lp.generalised_forces
    dq = rng.normal(size=len(q))
    for node in [ks.node_fuselage] + [wb.node_ref for wb in ks.wings.values()]:   # tangent to |ep| = 1
        i = ks.mbs.GetNodeODE2Index(node)
        e = np.asarray(ks.mbs.GetNodeParameter(node, "referenceCoordinates"))[3:] + q[i + 3:i + 7]
        d = dq[i + 3:i + 7]
        dq[i + 3:i + 7] = d - (d @ e) * e
    eps = 1e-5

    def outputs(qq):
        _set(ks, qq, qt, x)
        P = np.array([ks.mbs.GetMarkerOutput(mk, O.Position) for mk in marks])
        r, C_af, _, _ = ks.fuselage_state()
        return P, C_af, ks.kite_com_state()[0], ks.drum_state()[0]

    Pp, Cp, rp, sp = outputs(q + eps * dq)
    Pm, Cm, rm, sm = outputs(q - eps * dq)
    _, C0, _, _ = outputs(q)
    dP, dr, ds = (Pp - Pm) / (2 * eps), (rp - rm) / (2 * eps), (sp - sm) / (2 * eps)
    W = (Cp - Cm) / (2 * eps) @ C0.T                         # skew: dtheta^x in F_a
    dtheta = 0.5 * np.array([W[2, 1] - W[1, 2], W[0, 2] - W[2, 0], W[1, 0] - W[0, 1]])
    # the ten points' forces (the body points' moment is in them) and the control torque tau_c = torque - aero
    dW = (np.sum(lp.point_forces * dP) + (lp.torque - lp.aero_torque) @ dtheta + lp.tether_force @ dr
          + lp.drum_force * ds)
    assert Q @ dq == pytest.approx(dW, rel=1e-6)
    i = ks.mbs.GetNodeODE2Index(ks.wings["right"].node_modal)
    assert np.abs(Q[i:i + 9]).max() > 1e-3                  # the loads act at the deformed points


def _newton_jacobian(ks, h):
    s = ks.simulation_settings
    solver = exu.MainSolverImplicitSecondOrder()
    s.timeIntegration.numberOfSteps, s.timeIntegration.endTime = 10, 10 * h
    solver.InitializeSolver(ks.mbs, s)
    solver.it.currentStepSize = h
    with exudyn_quiet():
        solver.ComputeNewtonJacobian(ks.mbs, s)
    return np.array(solver.GetSystemJacobian())


def test_jacobian_equals_exudyns_system_wide_numerical_jacobian(model):
    """The Newton Jacobian of the fast path (structure per object + the kernel's load Jacobian) against Exudyn's
    system-wide numerical differentiation of the reference path, block by block, on random physical states.

    The reference is a forward difference with Exudyn's relative step 1e-7: its error is ~1e-7 of each entry
    plus the rounding of the residual over the step (1e-16 |r| / 1e-7 ~ 1e-9 of the block's scale); the kernel's
    central differences are ~1e-10. The issue's bound, 1e-5 of each block's largest entry, is two orders above.

    Exudyn's own structure Jacobians differ between its two modes (per object vs system-wide) by up to 1.2e-5 of
    the ODE2 block's scale with the paper's clamp (3.5e-6 with the root clamp), in the wing reference nodes'
    Euler-parameter rows: measured on the structure alone (no flight loads) at the same state and removed, so
    that the comparison is of the loads' part.
    """
    h = model.simulation.step_s
    fast, ref = _flying(model), _flying(model)
    install_reference(ref)
    structure = {mode: build(model, BuildOptions(tether=False)) for mode in ("object", "system")}
    for mode, ks in structure.items():
        ti = ks.simulation_settings.timeIntegration
        ti.newton.numericalDifferentiation.doSystemWideDifferentiation = mode == "system"
        ti.computeLoadsJacobian = fast.simulation_settings.timeIntegration.computeLoadsJacobian
    n2, n1 = fast.mbs.systemData.ODE2Size(), fast.mbs.systemData.ODE1Size()
    i_drum = fast.mbs.GetNodeODE2Index(fast.node_drum)
    keep = np.array([i for i in range(n2) if i != i_drum])         # the structure's coordinates (no drum)
    assert structure["object"].mbs.systemData.ODE2Size() == n2 - 1
    blocks = {"ODE2/ODE2": (slice(0, n2), slice(0, n2)), "ODE2/ODE1": (slice(0, n2), slice(n2, n2 + n1)),
              "ODE1/ODE2": (slice(n2, n2 + n1), slice(0, n2)), "ODE1/ODE1": (slice(n2, n2 + n1), slice(n2, n2 + n1))}
    rng = np.random.default_rng(3)
    for _ in range(3):
        q, qt, x = _random_state(fast, rng)
        for ks in (fast, ref):
            _set(ks, q, qt, x)
        fast.flight.apply(0.0)
        Jf, Jr = _newton_jacobian(fast, h), _newton_jacobian(ref, h)
        for ks in structure.values():
            _set(ks, q[keep], qt[keep], [])
        Js = {mode: _newton_jacobian(ks, h) for mode, ks in structure.items()}
        Jr = Jr.copy()
        Jr[np.ix_(keep, keep)] += (Js["object"] - Js["system"])[:n2 - 1, :n2 - 1]     # ODE2 rows and columns
        for name, (a, b) in blocks.items():
            scale = np.abs(Jr[a, b]).max()
            assert scale > 0, name
            # measured up to 1.1e-6 of the block's scale (the reference's forward-difference truncation): 9x margin
            assert np.abs(Jf[a, b] - Jr[a, b]).max() <= 1e-5 * scale, name


def test_function_wind_and_callable_schedule_take_the_python_stages(model):
    """A wind given as a function and a schedule given as callables run the same pass with their values
    computed in Python: the loads and the load Jacobian equal the compiled path's.

    The wind function is the model's own field, so both paths evaluate identical arithmetic: equal to rounding
    (1e-13 relative); the Jacobians are the same central differences (1e-9 of their scale: rounding over h).
    """
    table_wind = Wind.from_model(model, seed=2, duration_s=20.0)
    sched = _schedule(roll_yaw=False)                            # callables command pitch and tension only
    fast = _flying(model, wind=table_wind, schedule=sched)
    slow = _flying(model, wind=Wind.from_function(table_wind.velocity), schedule=None,
                   pitch_schedule=sched.pitch, winch_force=sched.tension)
    rng = np.random.default_rng(8)
    q, qt, x = _random_state(fast, rng)
    a, b = fast.flight.evaluate(3.3, q, qt, x), slow.flight.evaluate(3.3, q, qt, x)
    for name in ("point_forces", "generalised_forces", "rates", "torque"):
        u, v = getattr(a, name), getattr(b, name)
        assert np.allclose(u, v, rtol=0, atol=1e-13 * np.abs(u).max()), name
    assert a.winch_force == pytest.approx(b.winch_force, rel=1e-15)
    ja = fast.flight.jacobian_triplets(3.3, q, qt, x, -1e-6, -1e-3, -1e-6)
    jb = slow.flight.jacobian_triplets(3.3, q, qt, x, -1e-6, -1e-3, -1e-6)
    n = fast.mbs.systemData.ODE2Size() + fast.mbs.systemData.ODE1Size()
    A, B = np.zeros((n, n)), np.zeros((n, n))
    np.add.at(A, (ja[:, 0].astype(int), ja[:, 1].astype(int)), ja[:, 2])
    np.add.at(B, (jb[:, 0].astype(int), jb[:, 1].astype(int)), jb[:, 2])
    assert np.abs(A - B).max() <= 1e-9 * np.abs(A).max()


def test_fast_path_flies_the_reference_path_with_as_few_newton_iterations(model):
    """0.5 s of gusty pumping flight: the fast path (pre-Newton loads, the kernel's Jacobian) reproduces the
    reference path (per-item Python loads, Exudyn's system-wide numerical Jacobian) and needs no more Newton
    iterations: its Jacobian carries the loads' coupling as completely as the system-wide one.

    Both solve the same equations to Newton's tolerance; the Jacobians differ by ~1e-7 relative, which changes
    the converged states only at the tolerance's level (measured 3e-12 m over 250 steps): asserted 1e-6 m.
    """
    runs = {}
    for mode in ("fast", "reference"):
        ks = _flying(model)
        if mode == "reference":
            install_reference(ks)
        with exudyn_quiet():
            assert ks.solve(0.5)
        it = ks.mbs.sys["dynamicSolver"].it
        runs[mode] = (np.array(ks.mbs.systemData.GetODE2Coordinates()), it.newtonStepsCount / it.numberOfSteps)
    (qf, nf), (qr, nr) = runs["fast"], runs["reference"]
    assert np.abs(qf - qr).max() < 1e-6
    assert nf <= nr + 0.02                      # the same iterations (up to a rare extra Jacobian update)


def test_last_pass_after_a_step_is_the_pass_of_the_converged_state(model):
    """The sampler reads the pass of each step's last Newton residual: it must be the converged state's own
    (Exudyn computes the residual after every Newton update and stops on it). Bitwise: the same function of
    the same numbers. (Exudyn calls the post-step function once with the initial state at t = 0, then after
    every step with the step's end time.)"""
    ks = _flying(model)
    seen = []

    def post(mbs, t):
        sd = mbs.systemData
        fresh = ks.flight.evaluate(t, sd.GetODE2Coordinates(), sd.GetODE2Coordinates_t(), sd.GetODE1Coordinates())
        seen.append(np.array_equal(fresh.generalised_forces, ks.flight.last_pass().generalised_forces)
                    and np.array_equal(fresh.rates, ks.flight.last_pass().rates))
        return True

    ks.mbs.SetPostStepUserFunction(post)
    with exudyn_quiet():
        assert ks.solve(0.1)
    assert len(seen) == 51 and all(seen)


def test_named_layout_packs_views_and_offsets_agree():
    """The one declaration of a buffer gives the kernel's constant offsets, the packing and the views: a field
    packed by name is read back by name (exact: copies), and the constants equal the resolved offsets."""
    lay = Layout("demo", ("a", ()), ("b", (2, 3)), ("c", (4, "n")), ("d", (2,)))
    assert lay.start == (0, 1) and lay.sized == ("c", "d") and lay.fixed_size == 7
    assert lay.offsets(n=5) == {"a": 0, "b": 1, "c": 7, "d": 27} and lay.size(n=5) == 29
    vals = {"a": 1.5, "b": np.arange(6.0).reshape(2, 3), "c": np.arange(20.0).reshape(4, 5), "d": [7.0, 8.0]}
    buf = lay.pack(vals, n=5)
    v = lay.views(buf, n=5)
    for name, val in vals.items():
        assert np.array_equal(v[name], np.asarray(val)), name
    stack = lay.views(np.stack([buf, 2 * buf]), n=5)                  # a stack of buffers: a leading axis
    assert stack["c"].shape == (2, 4, 5) and np.array_equal(stack["c"][1], 2 * vals["c"])
    with pytest.raises(ValueError, match=r"demo\.b: shape must be \(2, 3\)"):
        lay.pack({"b": np.zeros(6)}, n=5)
    with pytest.raises(ValueError, match="no field named"):
        lay.pack({"e": 1.0}, n=5)


def test_kernel_buffers_follow_their_layouts(model):
    """The packed buffers of a flight are the layouts' sizes, the integer table holds the run-time offsets the
    layouts resolve, and a pass's named fields are what LoadPass reports."""
    fl = _flying(model).flight
    N, nl, n1 = fl.N, len(fl.coordinates), fl.n_ode1
    assert fl._F.size == TABLES.size(N=N) and fl._ws.size == WORK.size(n_rates=n1, nl=nl)
    ints = INDICES.views(fl._ints)
    tab, work = TABLES.offsets(N=N), WORK.offsets(n_rates=n1, nl=nl)
    for name in TABLES.sized:
        assert int(ints[name]) == tab[name], name
    for name in WORK.sized:
        assert int(ints[name]) == work[name], name
    lp = fl.last_pass()
    w = WORK.views(fl._ws, n_rates=n1, nl=nl)
    assert np.array_equal(lp.generalised_forces, w["gen"]) and np.array_equal(lp.rates, w["rates"][:n1])
    assert lp.tension == float(w["tension"]) and np.array_equal(lp.aero.C_L, w["C_L"])
