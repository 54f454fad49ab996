"""The compiled flight-load kernels: one pass of every load at a state, and its finite-difference Jacobian.

Entry points: :func:`load_pass`, :func:`fd_load_jacobian`, :func:`assemble_jacobian` (driven by
:class:`kite_exudyn.flight.loads.FlightLoads`); the buffer layouts :data:`INDICES`, :data:`TABLES`,
:data:`SCALARS`, :data:`INPUTS`, :data:`FLAPS`, :data:`WORK`.

What is evaluated (paper §III-B, §III-E, §IV; SPEC §5, §6): the strip aerodynamics at the ten load points
(:func:`kite_exudyn.aero.point_load`) with the wind field (:func:`kite_exudyn.wind.air_velocity_law`) at
each point, the Jones and alpha-filter state rates, the DCM PID torque and integral rate
(:func:`kite_exudyn.control.pid_law`) against the scheduled attitude
(:func:`kite_exudyn.schedule.schedule_law`), the control surfaces' flap loads
(:func:`kite_exudyn.control_surfaces.flap_law`), and the tether (:func:`kite_exudyn.tether.kite_tether_law`)
and drum. Each law is written once in its own module; this module only gathers the kinematics of the
points (position, velocity and the deformed span/chord axes of the Rayleigh-Ritz wing, paper eq. 4) and
composes the laws in one compiled function.

The kernels read and write flat buffers whose fields are declared once below as
:class:`kite_exudyn.layout.Layout` s: ``ints`` (:data:`INDICES`: coordinate indices, counts and the
run-time offsets of the sized fields), ``F`` (:data:`TABLES`: the constant tables, with the scalars
:data:`SCALARS`, the inputs :data:`INPUTS` and the control-surface table :data:`FLAPS` as sub-buffers) and
``ws`` (:data:`WORK`: every result of a pass, the ODE1 rates and the generalised forces). The kernels
address fields by name through the layouts' ``start`` namedtuples, which numba freezes into the machine
code as constant offsets; :class:`kite_exudyn.flight.loads.FlightLoads` packs and unpacks by the same layouts.
A new load adds fields to a layout, not offsets.
"""

from __future__ import annotations

import math

import numpy as np

from ..aero import point_load
from ..compiled import jit
from ..control import pid_law
from ..control_surfaces import SURFACE_POINTS, flap_law
from ..frames import ep_kinematics, euler_dcm
from ..layout import Layout
from ..schedule import schedule_law
from ..tether import kite_tether_law
from ..wind import WIND_OK, air_velocity_law

__all__ = ["load_pass", "fd_load_jacobian", "assemble_jacobian", "INDICES", "TABLES", "SCALARS", "INPUTS",
           "FLAPS", "WORK", "WIND_FROM_TABLE", "WIND_GIVEN", "KINEMATICS_ONLY", "ALL_GROUPS"]

#: the scalars of the pass (a sub-buffer of ``F``): rho/2 (kg/m^3), alpha-rate filter bandwidth (rad/s),
#: airspeed floor (m/s), elastic twist in alpha (1/0), tether k_t (N/m) and c_t (N s/m), r_com in F_f (m),
#: PID gains kp, kd, ki and k, the six stall parameters of :func:`kite_exudyn.aero.stall_parameters`
SCALARS = Layout("scalars", ("half_rho", ()), ("filter_bandwidth", ()), ("u_min", ()), ("twist", ()), ("k_t", ()),
                 ("c_t", ()), ("r_com_f", (3,)), ("kp", (3,)), ("kd", (3,)), ("ki", (3,)), ("k", ()),
                 ("stall", (6,)))
#: the inputs (a sub-buffer of ``F``, written between passes): mode (0 schedule, 1 given, 2 schedule +
#: corrections), roll, pitch, yaw (rad), winch force (N) (given, or the corrections in mode 2), periodic
#: schedule (1/0), and the bounds that saturate the corrected pitch (rad) and winch force (N)
INPUTS = Layout("inputs", ("mode", ()), ("roll", ()), ("pitch", ()), ("yaw", ()), ("tension", ()), ("periodic", ()),
                ("pitch_min", ()), ("pitch_max", ()), ("tension_min", ()), ("tension_max", ()))
#: the control-surface table (a sub-buffer of ``F``): surfaces mode (1/0), the control step (t0, dt) (s), the
#: deflections at its ends (rad, 5 each), C_La tau of each surface (1/rad), the integrator gate (1/0)
FLAPS = Layout("flaps", ("mode", ()), ("t0", ()), ("dt", ()), ("delta0", (5,)), ("delta1", (5,)),
               ("lift_gain", (5,)), ("gate", ()))
#: the constant tables ``F``: reference coordinates of the three rigid nodes; per wing side the undeformed
#: wing-frame positions of the 3 quarter-chord and 3 mid-chord points and the undeformed span and chord axes
#: (toward the leading edge); quarter-chord point, mid-chord point, span and chord axes of tail halves, fin and
#: fuselage in F_f; the aero constants (:meth:`kite_exudyn.aero.AeroSurfaces.kernel_constants`); the scalars;
#: the wind parameters; the inputs; the control-surface table; then (sized by the modal count N) the points'
#: deflection shapes and the slopes of w along the span and chord axes at the quarter-chord points
TABLES = Layout("F", ("refs", (3, 7)), ("XY", (2, 6, 3)), ("E0", (2, 2, 3)), ("body", (4, 4, 3)),
                ("consts", (10, 7)), ("scalars", (SCALARS.fixed_size,)), ("wind", (9,)),
                ("inputs", (INPUTS.fixed_size,)), ("flaps", (FLAPS.fixed_size,)),
                ("PHI", (2, 6, "N")), ("SS", (2, 3, "N")), ("SC", (2, 3, "N")))
#: the work buffer ``ws`` of one pass (F_a components unless named ``_f``): fuselage position, C_af (rows),
#: velocity and angular velocity (body frame); the load points, the air velocity there and the quarter-chord
#: point velocities; tail, fin and fuselage force and moment about the fuselage centre; total torque on the
#: fuselage (aero + control); tau_f (F_f, applied); dxi/dt; centre of mass position and velocity; the
#: tether's force on the kite, tension, drum force (tension - winch force), stretch, stretch rate, paid-out
#: length s and its rate; per point the aerodynamic force, the Jones/filter state rates, lift, drag, alpha_qc,
#: C_L, C_D and airspeed; the desired (roll, pitch, yaw) and the winch force; C_da (rows); the attitude
#: controller's demand tau_c (F_f; = tau_f in torque mode, not applied in surfaces mode); surfaces mode: the
#: deflections, dF/d delta of each surface (F_a) and the columns of the control-effectiveness matrix B (moment
#: about the centre of mass per rad of deflection, F_f); then the ODE1 rates and the generalised forces on the
#: nl flight coordinates
WORK = Layout("ws", ("r_f", (3,)), ("A_f", (3, 3)), ("v_f", (3,)), ("omega_f", (3,)),
              ("points", (10, 3)), ("wind_points", (10, 3)), ("point_velocities", (10, 3)),
              ("body_force", (3,)), ("aero_torque", (3,)), ("torque", (3,)), ("tau_f", (3,)), ("xi_t", (3,)),
              ("r_com", (3,)), ("v_com", (3,)), ("tether_force", (3,)), ("tension", ()), ("drum_force", ()),
              ("stretch", ()), ("stretch_rate", ()), ("s", ()), ("s_t", ()),
              ("force", (10, 3)), ("state_rate", (10, 3)), ("lift", (10, 3)), ("drag", (10, 3)),
              ("alpha_qc", (10,)), ("C_L", (10,)), ("C_D", (10,)), ("airspeed", (10,)),
              ("attitude_d", (3,)), ("winch_force", ()), ("C_da", (3, 3)), ("tau_demand", (3,)),
              ("deflections", (5,)), ("flap_force_rate", (5, 3)), ("B_columns", (5, 3)),
              ("rates", ("n_rates",)), ("gen", ("nl",)))
#: the integer table ``ints``: ODE2 indices of the fuselage node, right wing node and modal coordinates, left
#: wing node and modal coordinates, drum (-1 without), first ODE1 index, aero states (30 or 0), control (1/0),
#: modal count N, tether (1/0), flight coordinates nl, ODE1 count, and the offsets of the sized fields of
#: ``F`` and ``ws``
INDICES = Layout("ints", *((name, ()) for name in ("fuselage", "wing_right", "modal_right", "wing_left", "modal_left",
                                                   "drum", "ode1", "n_aero", "control", "N", "tether", "nl", "n1")),
                 *((name, ()) for name in TABLES.sized + WORK.sized))
#: the 16 results of :func:`kite_exudyn.aero.point_load` at one point (its return order)
POINT = Layout("point", ("force", (3,)), ("rate", (3,)), ("alpha_qc", ()), ("C_L", ()), ("lift", (3,)),
               ("drag", (3,)), ("C_D", ()), ("airspeed", ()))

#: the offsets (and shapes) the kernels address the buffers by (constants in the machine code)
IDX, TAB, TAB_SHAPE, SCA, INP, FLP = (INDICES.start, TABLES.start, TABLES.shape, SCALARS.start, INPUTS.start,
                                      FLAPS.start)
OUT, OUT_SHAPE, PT = WORK.start, WORK.shape, POINT.start
OUT_SIZE, PT_SIZE = WORK.fixed_size, POINT.fixed_size

#: wind modes of :func:`load_pass`
WIND_FROM_TABLE, WIND_GIVEN, KINEMATICS_ONLY = 0, 1, 2
#: load groups of :func:`load_pass` (bit mask)
GROUP_RIGHT_WING, GROUP_LEFT_WING, GROUP_BODY, GROUP_CONTROL, GROUP_TETHER = 1, 2, 4, 8, 16
ALL_GROUPS = 31


@jit
def _view(buf, start, shape):
    """The field of ``shape`` at ``start`` of a flat buffer (a view)."""
    n = 1
    for d in shape:
        n *= d
    return buf[start:start + n].reshape(shape)


@jit
def _put(buf, o, v0, v1, v2):
    """buf[o:o + 3] = (v0, v1, v2)."""
    buf[o], buf[o + 1], buf[o + 2] = v0, v1, v2


@jit
def _rotate(A, u0, u1, u2):
    return (A[0] * u0 + A[1] * u1 + A[2] * u2, A[3] * u0 + A[4] * u1 + A[5] * u2,
            A[6] * u0 + A[7] * u1 + A[8] * u2)


@jit
def _glocal(e0, e1, e2, e3):
    """Exudyn's local G of Euler parameters (EP2Glocal): omega_local = G_local de/dt."""
    return ((-2.0 * e1, 2.0 * e0, 2.0 * e3, -2.0 * e2),
            (-2.0 * e2, -2.0 * e3, 2.0 * e0, 2.0 * e1),
            (-2.0 * e3, 2.0 * e2, -2.0 * e1, 2.0 * e0))


@jit
def _gglobal(e0, e1, e2, e3):
    """Exudyn's global G of Euler parameters (EP2G): omega = G de/dt."""
    return ((-2.0 * e1, 2.0 * e0, -2.0 * e3, 2.0 * e2),
            (-2.0 * e2, 2.0 * e3, 2.0 * e0, -2.0 * e1),
            (-2.0 * e3, -2.0 * e2, 2.0 * e1, 2.0 * e0))


@jit
def _add_point_force(gen, o, A, G, u0, u1, u2, f0, f1, f2):
    """Generalised force of a force f at body point u (body coordinates) on a rigid node whose coordinates
    start at gen[o]: f on the position, (-A u^x G_local)^T f on the Euler parameters (Exudyn's marker
    Jacobian, CObjectRigidBody / CObjectFFRFreducedOrder)."""
    gen[o] += f0
    gen[o + 1] += f1
    gen[o + 2] += f2
    # b = A^T f;  -(A u^x G)^T f = -G^T (u^x)^T b = G^T (u x b)
    b0 = A[0] * f0 + A[3] * f1 + A[6] * f2
    b1 = A[1] * f0 + A[4] * f1 + A[7] * f2
    b2 = A[2] * f0 + A[5] * f1 + A[8] * f2
    c0, c1, c2 = u1 * b2 - u2 * b1, u2 * b0 - u0 * b2, u0 * b1 - u1 * b0
    for k in range(4):
        gen[o + 3 + k] += G[0][k] * c0 + G[1][k] * c1 + G[2][k] * c2


@jit
def _point_group(n):
    """The load group of aerodynamic point n (0-2 right wing, 3-5 left wing, 6-9 tail, fin, fuselage)."""
    return GROUP_RIGHT_WING if n < 3 else GROUP_LEFT_WING if n < 6 else GROUP_BODY


@jit
def _coordinate_groups(j, nl, N, n_aero):
    """The load groups that depend on flight coordinate j of :func:`fd_load_jacobian`'s ordering
    (q 0..nl-1, q_t nl..2nl-1, then the ODE1 states)."""
    if j >= 2 * nl:
        k = j - 2 * nl
        return _point_group(k // 3) if k < n_aero else GROUP_CONTROL
    c = j % nl
    if c < 7:
        return GROUP_BODY | GROUP_CONTROL | GROUP_TETHER
    if c < 14 + N:
        return GROUP_RIGHT_WING
    if c < 21 + 2 * N:
        return GROUP_LEFT_WING
    return GROUP_TETHER


@jit
def _views(ints, F):
    """The tables packed in ``F`` (:data:`TABLES`)."""
    N = ints[IDX.N]
    refs = _view(F, TAB.refs, TAB_SHAPE.refs)
    XY = _view(F, TAB.XY, TAB_SHAPE.XY)
    PHI = _view(F, ints[IDX.PHI], TAB_SHAPE.PHI + (N,))
    SS = _view(F, ints[IDX.SS], TAB_SHAPE.SS + (N,))
    SC = _view(F, ints[IDX.SC], TAB_SHAPE.SC + (N,))
    E0 = _view(F, TAB.E0, TAB_SHAPE.E0)
    body = _view(F, TAB.body, TAB_SHAPE.body)
    consts = _view(F, TAB.consts, TAB_SHAPE.consts)
    sc = _view(F, TAB.scalars, TAB_SHAPE.scalars)
    wp = _view(F, TAB.wind, TAB_SHAPE.wind)
    inputs = _view(F, TAB.inputs, TAB_SHAPE.inputs)
    flaps = _view(F, TAB.flaps, TAB_SHAPE.flaps)
    return refs, XY, PHI, SS, SC, E0, body, consts, sc, wp, inputs, flaps


@jit
def _outputs(ints, ws):
    """The ODE1 rates and the generalised forces in ``ws`` (:data:`WORK`, sized fields)."""
    n1 = ints[IDX.n1]
    return _view(ws, ints[IDX.rates], (max(n1, 1),)), _view(ws, ints[IDX.gen], (ints[IDX.nl],))


@jit
def _add_flaps(t, flaps, res, VQ, ES, EC, consts, half_rho, groups, out):
    """Add each control surface's flap lift and drag (:func:`kite_exudyn.control_surfaces.flap_law`) to its load
    point's results ``res`` (:data:`POINT` columns); the deflection is interpolated linearly over the control
    step (t0, t0 + dt) between the table's delta0 and delta1. Writes the deflections and dF/d delta into
    ``out`` (:data:`WORK`)."""
    s = (t - flaps[FLP.t0]) / flaps[FLP.dt]
    s = 0.0 if s < 0.0 else 1.0 if s > 1.0 else s
    for j in range(5):
        d = flaps[FLP.delta0 + j] + s * (flaps[FLP.delta1 + j] - flaps[FLP.delta0 + j])
        out[OUT.deflections + j] = d
        n = SURFACE_POINTS[j]
        if not groups & _point_group(n):
            continue
        k = flaps[FLP.lift_gain + j]
        r = flap_law((VQ[n, 0], VQ[n, 1], VQ[n, 2]), (ES[n, 0], ES[n, 1], ES[n, 2]), (EC[n, 0], EC[n, 1], EC[n, 2]),
                     res[n, PT.C_L], k * d, consts[n, 0], consts[n, 4], half_rho)
        for c in range(3):
            res[n, PT.force + c] += r[c] + r[3 + c]
            res[n, PT.lift + c] += r[c]
            res[n, PT.drag + c] += r[3 + c]
            out[OUT.flap_force_rate + 3 * j + c] = k * r[7 + c]
        res[n, PT.C_L] += k * d
        res[n, PT.C_D] += r[6]


@jit
def _effectiveness(A, rf0, rf1, rf2, sc, out):
    """The columns of B: the moment about the centre of mass of dF/d delta at each surface's load point, in F_f
    (N m per rad)."""
    p0, p1, p2 = _rotate(A, sc[SCA.r_com_f], sc[SCA.r_com_f + 1], sc[SCA.r_com_f + 2])
    c0, c1, c2 = rf0 + p0, rf1 + p1, rf2 + p2
    for j in range(5):
        o = OUT.points + 3 * SURFACE_POINTS[j]
        a0, a1, a2 = out[o] - c0, out[o + 1] - c1, out[o + 2] - c2
        o = OUT.flap_force_rate + 3 * j
        f0, f1, f2 = out[o], out[o + 1], out[o + 2]
        m0, m1, m2 = a1 * f2 - a2 * f1, a2 * f0 - a0 * f2, a0 * f1 - a1 * f0
        _put(out, OUT.B_columns + 3 * j, A[0] * m0 + A[3] * m1 + A[6] * m2, A[1] * m0 + A[4] * m1 + A[7] * m2,
             A[2] * m0 + A[5] * m1 + A[8] * m2)


@jit
def load_pass(t, q, qt, x, ints, F, wc, sched, W, wind_mode, ws, groups=ALL_GROUPS):
    """All flight loads at one state (module docstring); returns a status (0 ok, else the wind's code).

    ``groups`` (bit mask, default all): evaluate only the loads of these groups (GROUP_RIGHT_WING,
    GROUP_LEFT_WING, GROUP_BODY: tail, fin, fuselage aerodynamics; GROUP_CONTROL, GROUP_TETHER); the loads
    are additive over groups, so a finite difference needs only the groups its coordinate acts on.

    q, qt, x: Exudyn's ODE2 coordinates, their rates and the ODE1 coordinates; ``ints`` (:data:`INDICES`) and
    ``F`` (:data:`TABLES`) the packed indices and tables; ``wc`` the gust coefficients, ``sched`` the schedule
    table, ``W`` (10, 3) the air velocity when ``wind_mode`` is WIND_GIVEN. Writes every result into ``ws``
    (:data:`WORK`), with the ODE1 rates and the generalised forces on the nl flight coordinates (fuselage node,
    wing nodes and modal coordinates, drum), mapped as Exudyn's markers map loads.
    """
    refs, XY, PHI, SS, SC, E0, body, consts, sc, wp, inputs, flaps = _views(ints, F)
    rates, gen = _outputs(ints, ws)
    out = ws
    surfaces = flaps[FLP.mode] != 0.0
    i, iw0, iq0 = ints[IDX.fuselage], ints[IDX.wing_right], ints[IDX.modal_right]
    iw1, iq1 = ints[IDX.wing_left], ints[IDX.modal_left]
    i_drum, n_aero, control, N = ints[IDX.drum], ints[IDX.n_aero], ints[IDX.control], ints[IDX.N]
    tether, nl = ints[IDX.tether], ints[IDX.nl]
    e0, e1, e2, e3 = refs[0, 3] + q[i + 3], refs[0, 4] + q[i + 4], refs[0, 5] + q[i + 5], refs[0, 6] + q[i + 6]
    A, w = ep_kinematics(e0, e1, e2, e3, qt[i + 3], qt[i + 4], qt[i + 5], qt[i + 6])
    Gl = _glocal(e0, e1, e2, e3)
    w0, w1, w2 = w
    rf0, rf1, rf2 = refs[0, 0] + q[i], refs[0, 1] + q[i + 1], refs[0, 2] + q[i + 2]
    vf0, vf1, vf2 = qt[i], qt[i + 1], qt[i + 2]
    for k in range(OUT.points, OUT_SIZE):        # every result but the fuselage state written next
        out[k] = 0.0
    for k in range(nl):
        gen[k] = 0.0
    _put(out, OUT.r_f, rf0, rf1, rf2)
    for k in range(9):
        out[OUT.A_f + k] = A[k]
    _put(out, OUT.v_f, vf0, vf1, vf2)
    _put(out, OUT.omega_f, w0, w1, w2)
    tq0 = 0.0
    tq1 = 0.0
    tq2 = 0.0
    status = WIND_OK
    if n_aero > 0:
        P = _view(out, OUT.points, OUT_SHAPE.points)
        VQ = _view(out, OUT.point_velocities, OUT_SHAPE.point_velocities)
        WP = _view(out, OUT.wind_points, OUT_SHAPE.wind_points)
        VM = np.empty((10, 3))
        ES = np.empty((10, 3))
        EC = np.empty((10, 3))
        U = np.empty((6, 3))                    # deformed local positions of the wing quarter-chord points
        zz = np.empty(12)
        zt = np.empty(6)
        twist = sc[SCA.twist] != 0.0
        for sd in range(2):
            if not groups & (GROUP_RIGHT_WING if sd == 0 else GROUP_LEFT_WING):
                continue
            j = iw0 if sd == 0 else iw1
            kq = iq0 if sd == 0 else iq1
            B, ww = ep_kinematics(refs[1 + sd, 3] + q[j + 3], refs[1 + sd, 4] + q[j + 4], refs[1 + sd, 5] + q[j + 5],
                                  refs[1 + sd, 6] + q[j + 6], qt[j + 3], qt[j + 4], qt[j + 5], qt[j + 6])
            o0, o1, o2 = ww
            rw0, rw1, rw2 = refs[1 + sd, 0] + q[j], refs[1 + sd, 1] + q[j + 1], refs[1 + sd, 2] + q[j + 2]
            vw0, vw1, vw2 = qt[j], qt[j + 1], qt[j + 2]
            for r in range(6):
                a = 0.0
                b = 0.0
                for c in range(N):
                    a += PHI[sd, r, c] * q[kq + c]
                    b += PHI[sd, r, c] * qt[kq + c]
                zz[r] = a
                zt[r] = b
            for r in range(3):
                a = 0.0
                b = 0.0
                for c in range(N):
                    a += SS[sd, r, c] * q[kq + c]
                    b += SC[sd, r, c] * q[kq + c]
                zz[6 + r] = a
                zz[9 + r] = b
            for n in range(6):
                ux, uy, uz = XY[sd, n, 0], XY[sd, n, 1], XY[sd, n, 2] + zz[n]
                # velocity of the deformed point: v_w + A (omega x u + (0, 0, w_t))
                v0, v1, v2 = _rotate(B, o1 * uz - o2 * uy, o2 * ux - o0 * uz, o0 * uy - o1 * ux + zt[n])
                if n < 3:
                    m = 3 * sd + n
                    U[m, 0], U[m, 1], U[m, 2] = ux, uy, uz
                    p0, p1, p2 = _rotate(B, ux, uy, uz)
                    P[m, 0], P[m, 1], P[m, 2] = rw0 + p0, rw1 + p1, rw2 + p2
                    VQ[m, 0], VQ[m, 1], VQ[m, 2] = vw0 + v0, vw1 + v1, vw2 + v2
                    # span axis tilted by the bending slope along it; chord axis by the twist (optional)
                    s0, s1 = E0[sd, 0, 0], E0[sd, 0, 1]
                    s2 = E0[sd, 0, 2] + zz[6 + n]
                    inv = 1.0 / math.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
                    s0, s1, s2 = s0 * inv, s1 * inv, s2 * inv
                    c0, c1, c2 = E0[sd, 1, 0], E0[sd, 1, 1], E0[sd, 1, 2]
                    if twist:
                        c2 = c2 + zz[9 + n]
                        dd = c0 * s0 + c1 * s1 + c2 * s2
                        c0, c1, c2 = c0 - dd * s0, c1 - dd * s1, c2 - dd * s2
                        nn = 1.0 / math.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
                        c0, c1, c2 = c0 * nn, c1 * nn, c2 * nn
                    ES[m, 0], ES[m, 1], ES[m, 2] = _rotate(B, s0, s1, s2)
                    EC[m, 0], EC[m, 1], EC[m, 2] = _rotate(B, c0, c1, c2)
                else:
                    m = 3 * sd + n - 3
                    VM[m, 0], VM[m, 1], VM[m, 2] = vw0 + v0, vw1 + v1, vw2 + v2
        for n in range(4 if groups & GROUP_BODY else 0):
            m = 6 + n
            p0, p1, p2 = _rotate(A, body[0, n, 0], body[0, n, 1], body[0, n, 2])
            P[m, 0], P[m, 1], P[m, 2] = rf0 + p0, rf1 + p1, rf2 + p2
            for which in range(2):
                px, py, pz = body[which, n, 0], body[which, n, 1], body[which, n, 2]
                v0, v1, v2 = _rotate(A, w1 * pz - w2 * py, w2 * px - w0 * pz, w0 * py - w1 * px)
                if which == 0:
                    VQ[m, 0], VQ[m, 1], VQ[m, 2] = vf0 + v0, vf1 + v1, vf2 + v2
                else:
                    VM[m, 0], VM[m, 1], VM[m, 2] = vf0 + v0, vf1 + v1, vf2 + v2
            ES[m, 0], ES[m, 1], ES[m, 2] = _rotate(A, body[2, n, 0], body[2, n, 1], body[2, n, 2])
            EC[m, 0], EC[m, 1], EC[m, 2] = _rotate(A, body[3, n, 0], body[3, n, 1], body[3, n, 2])
        if wind_mode == KINEMATICS_ONLY:
            return WIND_OK
        for n in range(10):
            if not groups & _point_group(n):
                continue
            if wind_mode == WIND_GIVEN:
                a0, a1, a2 = W[n, 0], W[n, 1], W[n, 2]
            else:
                a0, a1, a2, st = air_velocity_law(t, P[n, 2], wp, wc)
                if st != WIND_OK and status == WIND_OK:
                    status = st
            WP[n, 0], WP[n, 1], WP[n, 2] = a0, a1, a2
            VQ[n, 0] -= a0                       # relative to the air (restored below)
            VQ[n, 1] -= a1
            VQ[n, 2] -= a2
            VM[n, 0] -= a0                       # the quarter-chord wind also at the mid chord (< 0.2 m apart)
            VM[n, 1] -= a1
            VM[n, 2] -= a2
        res = np.zeros((10, PT_SIZE))
        xo = ints[IDX.ode1]
        o = SCA.stall
        stall = (sc[o], sc[o + 1], sc[o + 2], sc[o + 3], sc[o + 4], sc[o + 5])
        for n in range(10):
            if groups & _point_group(n):
                r = point_load((VQ[n, 0], VQ[n, 1], VQ[n, 2]), (VM[n, 0], VM[n, 1], VM[n, 2]),
                               (ES[n, 0], ES[n, 1], ES[n, 2]), (EC[n, 0], EC[n, 1], EC[n, 2]),
                               (x[xo + 3 * n], x[xo + 3 * n + 1], x[xo + 3 * n + 2]), consts[n, 0], consts[n, 1],
                               consts[n, 2], consts[n, 3], consts[n, 4], consts[n, 5], consts[n, 6], sc[SCA.half_rho],
                               sc[SCA.filter_bandwidth], sc[SCA.u_min], stall)
                for k in range(PT_SIZE):
                    res[n, k] = r[k]
        if surfaces:
            _add_flaps(t, flaps, res, VQ, ES, EC, consts, sc[SCA.half_rho], groups, out)
        bf0 = 0.0
        bf1 = 0.0
        bf2 = 0.0
        for n in range(10):
            if not groups & _point_group(n):
                continue
            for k in range(3):
                VQ[n, k] += WP[n, k]
                out[OUT.force + 3 * n + k] = res[n, PT.force + k]
                rates[3 * n + k] = res[n, PT.rate + k]
                out[OUT.state_rate + 3 * n + k] = res[n, PT.rate + k]
                out[OUT.lift + 3 * n + k] = res[n, PT.lift + k]
                out[OUT.drag + 3 * n + k] = res[n, PT.drag + k]
            out[OUT.alpha_qc + n], out[OUT.C_L + n] = res[n, PT.alpha_qc], res[n, PT.C_L]
            out[OUT.C_D + n], out[OUT.airspeed + n] = res[n, PT.C_D], res[n, PT.airspeed]
            if n >= 6:
                ar0, ar1, ar2 = P[n, 0] - rf0, P[n, 1] - rf1, P[n, 2] - rf2
                f0, f1, f2 = res[n, PT.force], res[n, PT.force + 1], res[n, PT.force + 2]
                bf0 += f0
                bf1 += f1
                bf2 += f2
                tq0 += ar1 * f2 - ar2 * f1
                tq1 += ar2 * f0 - ar0 * f2
                tq2 += ar0 * f1 - ar1 * f0
        _put(out, OUT.body_force, bf0, bf1, bf2)
        _put(out, OUT.aero_torque, tq0, tq1, tq2)
        # generalised forces of the wing points (mesh nodes of the wings' FFRF bodies): reference node
        # position and Euler parameters, and the modal coordinates (A e_3 . f) Phi
        for sd in range(2):
            if not groups & (GROUP_RIGHT_WING if sd == 0 else GROUP_LEFT_WING):
                continue
            j = iw0 if sd == 0 else iw1
            ew0, ew1, ew2, ew3 = (refs[1 + sd, 3] + q[j + 3], refs[1 + sd, 4] + q[j + 4], refs[1 + sd, 5] + q[j + 5],
                                  refs[1 + sd, 6] + q[j + 6])
            B, _ = ep_kinematics(ew0, ew1, ew2, ew3, 0.0, 0.0, 0.0, 0.0)
            Gw = _glocal(ew0, ew1, ew2, ew3)
            ob = 7 + sd * (7 + N)
            for n in range(3):
                m = 3 * sd + n
                f0, f1, f2 = res[m, PT.force], res[m, PT.force + 1], res[m, PT.force + 2]
                _add_point_force(gen, ob, B, Gw, U[m, 0], U[m, 1], U[m, 2], f0, f1, f2)
                fn = B[2] * f0 + B[5] * f1 + B[8] * f2
                for c in range(N):
                    gen[ob + 7 + c] += fn * PHI[sd, n, c]
        gen[0] += bf0
        gen[1] += bf1
        gen[2] += bf2
    if inputs[INP.mode] == 1.0:
        roll, pitch, yaw, Tw = inputs[INP.roll], inputs[INP.pitch], inputs[INP.yaw], inputs[INP.tension]
    else:
        roll, pitch, yaw, Tw = schedule_law(t, sched, inputs[INP.periodic] != 0.0)
        if inputs[INP.mode] == 2.0:   # a tracking loop's corrections on the schedule, saturated to the plan's bounds
            roll += inputs[INP.roll]
            pitch = min(max(pitch + inputs[INP.pitch], inputs[INP.pitch_min]), inputs[INP.pitch_max])
            Tw = min(max(Tw + inputs[INP.tension], inputs[INP.tension_min]), inputs[INP.tension_max])
    _put(out, OUT.attitude_d, roll, pitch, yaw)
    out[OUT.winch_force] = Tw
    if control != 0 and groups & GROUP_CONTROL:
        D = euler_dcm(roll, pitch, yaw)
        for k in range(9):
            out[OUT.C_da + k] = D[k]
        xo = ints[IDX.ode1] + n_aero
        kp, kd, ki = SCA.kp, SCA.kd, SCA.ki
        tau, xi_t = pid_law(A, D, w, (x[xo], x[xo + 1], x[xo + 2]), (sc[kp], sc[kp + 1], sc[kp + 2]),
                            (sc[kd], sc[kd + 1], sc[kd + 2]), (sc[ki], sc[ki + 1], sc[ki + 2]), sc[SCA.k])
        _put(out, OUT.tau_demand, tau[0], tau[1], tau[2])
        _put(out, OUT.xi_t, xi_t[0], xi_t[1], xi_t[2])
        if surfaces:                             # anti-windup: the integral holds while the allocation saturates
            g = flaps[FLP.gate]
            rates[n_aero], rates[n_aero + 1], rates[n_aero + 2] = g * xi_t[0], g * xi_t[1], g * xi_t[2]
        else:
            rates[n_aero], rates[n_aero + 1], rates[n_aero + 2] = xi_t
        if not surfaces:                         # the paper's torque on the fuselage
            _put(out, OUT.tau_f, tau[0], tau[1], tau[2])
            t0, t1, t2 = _rotate(A, tau[0], tau[1], tau[2])
            tq0 += t0
            tq1 += t1
            tq2 += t2
    _put(out, OUT.torque, tq0, tq1, tq2)
    if surfaces and n_aero > 0:
        _effectiveness(A, rf0, rf1, rf2, sc, out)
    # the torque on the fuselage's Euler parameters: G^T tau (Exudyn's rotation Jacobian of a rigid body)
    G = _gglobal(e0, e1, e2, e3)
    for k in range(4):
        gen[3 + k] += G[0][k] * tq0 + G[1][k] * tq1 + G[2][k] * tq2
    if tether != 0 and groups & GROUP_TETHER:
        c0, c1, c2 = sc[SCA.r_com_f], sc[SCA.r_com_f + 1], sc[SCA.r_com_f + 2]
        p0, p1, p2 = _rotate(A, c0, c1, c2)
        r0, r1, r2 = rf0 + p0, rf1 + p1, rf2 + p2
        v0, v1, v2 = _rotate(A, w1 * c2 - w2 * c1, w2 * c0 - w0 * c2, w0 * c1 - w1 * c0)
        vv0, vv1, vv2 = vf0 + v0, vf1 + v1, vf2 + v2
        s_, st = q[i_drum], qt[i_drum]
        f, e, edot, d = kite_tether_law(r0, r1, r2, vv0, vv1, vv2, s_, st, sc[SCA.k_t], sc[SCA.c_t])
        kf = -f / d
        _put(out, OUT.r_com, r0, r1, r2)
        _put(out, OUT.v_com, vv0, vv1, vv2)
        _put(out, OUT.tether_force, kf * r0, kf * r1, kf * r2)
        out[OUT.tension], out[OUT.drum_force], out[OUT.stretch] = f, f - Tw, e
        out[OUT.stretch_rate], out[OUT.s], out[OUT.s_t] = edot, s_, st
        _add_point_force(gen, 0, A, Gl, c0, c1, c2, kf * r0, kf * r1, kf * r2)
        gen[nl - 1] += f - Tw
    return status


@jit
def fd_load_jacobian(t, q, qt, x, ints, F, wc, sched, W, ws, loc, dY):
    """dY (nl + n1, 2 nl + n1): central differences of the generalised forces (nl) and the ODE1 rates (n1)
    with respect to the flight coordinates ``loc`` (global ODE2 indices), their rates and the ODE1 states
    (table wind only), each evaluated for the load groups that depend on it. Step h = 1e-6 max(1, |z|): the truncation error (h^2/6 times the third derivative)
    and the rounding error (eps |y| / h) both stay near 1e-10 relative for these smooth laws."""
    nl = loc.shape[0]
    n1 = ints[IDX.n1]
    rates, gen = _outputs(ints, ws)
    yp = np.empty(nl + n1)
    qq = q.copy()
    qtt = qt.copy()
    xx = x.copy()
    for j in range(2 * nl + n1):
        if j < nl:
            arr = qq
            g = loc[j]
        elif j < 2 * nl:
            arr = qtt
            g = loc[j - nl]
        else:
            arr = xx
            g = ints[IDX.ode1] + j - 2 * nl
        v = arr[g]
        h = 1e-6 * max(1.0, abs(v))
        grp = _coordinate_groups(j, nl, ints[IDX.N], ints[IDX.n_aero])
        arr[g] = v + h
        load_pass(t, qq, qtt, xx, ints, F, wc, sched, W, WIND_FROM_TABLE, ws, grp)
        for r in range(nl):
            yp[r] = gen[r]
        for r in range(n1):
            yp[nl + r] = rates[r]
        arr[g] = v - h
        load_pass(t, qq, qtt, xx, ints, F, wc, sched, W, WIND_FROM_TABLE, ws, grp)
        arr[g] = v
        for r in range(nl):
            dY[r, j] = (yp[r] - gen[r]) / (2.0 * h)
        for r in range(n1):
            dY[nl + r, j] = (yp[nl + r] - rates[r]) / (2.0 * h)
    return 0


@jit
def assemble_jacobian(dY, loc, x0, n1, f2, f2t, f1, trip):
    """Newton-Jacobian triplets (row, column, value) of dY (:func:`fd_load_jacobian`) into ``trip``; returns
    their number. ODE2 rows: (f2, f2t, f1) on the (q, q_t, x) derivatives; ODE1 rows (from x0 on in the
    system): (1, f2t / f2, 1), see :mod:`kite_exudyn.flight.loads`."""
    nl = loc.shape[0]
    gp = f2t / f2
    k = 0
    for a in range(nl + n1):
        ode2 = a < nl
        row = loc[a] if ode2 else x0 + a - nl
        for c in range(nl):
            v = f2 * dY[a, c] + f2t * dY[a, nl + c] if ode2 else dY[a, c] + gp * dY[a, nl + c]
            if v != 0.0:
                trip[k, 0], trip[k, 1], trip[k, 2] = row, loc[c], v
                k += 1
        for c in range(n1):
            v = f1 * dY[a, 2 * nl + c] if ode2 else dY[a, 2 * nl + c]
            if v != 0.0:
                trip[k, 0], trip[k, 1], trip[k, 2] = row, x0 + c, v
                k += 1
    return k
