"""The flight loads of the kiteplane: one compiled pass per Newton residual and its exact Jacobian.

Entry points: :class:`FlightLoads` (built by :func:`kite_exudyn.flight.assembly.build` as ``ks.flight``):
``flight.evaluate(t, q, q_t, x) -> LoadPass`` (every load and rate at a state, readable),
``flight.apply()`` (evaluate at the system's state and write the loads into their Exudyn items),
``flight.jacobian_triplets(...)``; :class:`LoadPass`.

What is evaluated (paper §III-B, §III-E, §IV; SPEC §5, §6): the strip aerodynamics at the ten load points
(:func:`kite_exudyn.aero.point_load`) with the wind field (:func:`kite_exudyn.wind.air_velocity_law`) at
each point, the Jones and alpha-filter state rates, the DCM PID torque and integral rate
(:func:`kite_exudyn.control.pid_law`) against the scheduled attitude
(:func:`kite_exudyn.schedule.schedule_law`), and the tether (:func:`kite_exudyn.tether.kite_tether_law`)
and drum. Each law is written once in its own module; this module only gathers the kinematics of the
points (position, velocity and the deformed span/chord axes of the Rayleigh-Ritz wing, paper eq. 4) and
composes the laws in one compiled function, :func:`load_pass`.

How it drives Exudyn (EXUDYN_NOTES, "Levers for the flight loads' cost"):

- ``mbs.SetPreNewtonResidualUserFunction``: before every Newton residual, ONE call reads the coordinates,
  runs :func:`load_pass` and writes plain parameters: the ``loadVector`` of the six wing-point
  ``LoadForceVector`` items (on ``MarkerSuperElementPosition`` at the deformed quarter-chord points), the
  fuselage force and torque (``LoadForceVector``/``LoadTorqueVector`` at the fuselage centre: the four body
  points' forces and moments plus the control torque), the tether pull (at the kite's centre of mass), the
  drum's ``forceVector`` (tension - winch force) and the ``rhsVector`` of the ``ObjectGenericODE1`` that
  carries the 30 aerodynamic and 3 integral states. It is not called during Jacobians nor for the initial
  accelerations, so :meth:`FlightLoads.apply` sets the loads before every solve.
- ``mbs.SetSystemJacobianUserFunction``: the loads' Jacobian, from the kernel: central differences of the
  load vectors and rates with respect to every coordinate they depend on (ODE2 coordinates, their rates,
  the ODE1 states), computed in compiled code (:func:`fd_load_jacobian`), mapped through the markers'
  position and rotation Jacobians (:func:`assemble_jacobian`) and scaled by Exudyn's factors. The terms
  of the markers' own dependence on the coordinates (a constant force on a rotating marker) come from
  Exudyn (``computeLoadsJacobian = 1``). ``doSystemWideDifferentiation`` stays off.

Sign and factor conventions (read in Exudyn 1.13.6's CSolverImplicitSecondOrder::ComputeNewtonJacobian and
checked against ``solver.GetSystemJacobian()`` of the system-wide numerical Jacobian in tests/test_loads.py):
the ODE2 rows of the Newton Jacobian are scalODE2 (beta' M - dRHS/dq - gamma' dRHS/dq_t - dRHS/dx); the
user function is called with (factorODE2, factorODE2_t, factorODE1) = (-scalODE2, -gamma' scalODE2,
-scalODE2) for those rows. The ODE1 rows are dRHS1/dq + gamma' dRHS1/dq_t + dRHS1/dx - (2/h) 1 (unscaled),
so their entries use factors (1, gamma' = factorODE2_t / factorODE2, 1).

:meth:`FlightLoads.install_reference` is the slow reference of the same loads (per-item Python user
functions and Exudyn's system-wide numerical Jacobian), used by the tests to check the fast path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..aero import LOAD_POINT_NAMES, AeroResult, AeroSurfaces, point_load
from ..compiled import jit
from ..control import DcmPid, pid_law
from ..control_surfaces import SURFACE_POINTS, SurfaceSet, flap_law
from ..frames import ep_kinematics, euler_dcm
from ..schedule import Schedule, schedule_law
from ..tether import kite_tether_law
from ..wind import WIND_OK, WIND_OUTSIDE_GUSTS, air_velocity_law
from ..engine import load_exudyn

__all__ = ["FlightLoads", "LoadPass", "load_pass", "fd_load_jacobian", "assemble_jacobian", "ROWS",
           "WIND_FROM_TABLE", "WIND_GIVEN", "KINEMATICS_ONLY"]

#: Rows of the (ROWS, 3) output of :func:`load_pass`:
#: 0 r_f, 1-3 C_af rows, 4 v_f, 5 omega_f (body frame), 6-15 load points, 16-25 air velocity at the points,
#: 26-35 quarter-chord point velocities, 36 body force (tail, fin, fuselage), 37 their moment about the
#: fuselage centre, 38 total torque on the fuselage (aero + control, F_a), 39 tau_f (F_f), 40 dxi/dt,
#: 41 r_com, 42 v_com, 43 tether force on the kite, 44 (tension, drum force, stretch), 45 (stretch rate, s,
#: s_t), 46-55 aerodynamic force, 56-65 Jones/filter state rates, 66-75 lift, 76-85 drag,
#: 86 desired (roll, pitch, yaw), 87 (winch force, -, -), 88-90 C_da rows; control surfaces: 91 the attitude
#: controller's demand tau_c (F_f; in torque mode = row 39, in surfaces mode not applied, row 39 is zero),
#: 92 deflections 0-2, 93 (deflections 3-4, mode), 94-98 dF/d delta of each surface (F_a), 99-103 the columns of
#: the control-effectiveness matrix B (moment about the centre of mass per rad of deflection, F_f).
ROWS = 104
#: size of the control-surface table in ``F``: (mode, t0, dt, delta0 (5), delta1 (5), C_La tau (5), integrator gate)
FLAP_TABLE = 19
#: wind modes of :func:`load_pass`
WIND_FROM_TABLE, WIND_GIVEN, KINEMATICS_ONLY = 0, 1, 2
#: load groups of :func:`load_pass` (bit mask)
GROUP_RIGHT_WING, GROUP_LEFT_WING, GROUP_BODY, GROUP_CONTROL, GROUP_TETHER = 1, 2, 4, 8, 16
ALL_GROUPS = 31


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
def _views(ints, F, ws):
    """The tables and work buffers packed in ``F`` and ``ws`` (layout: :meth:`FlightLoads._pack`)."""
    N = ints[9]
    n1 = ints[27]
    nl = ints[11]
    refs = F[ints[12]:ints[12] + 21].reshape(3, 7)
    XY = F[ints[13]:ints[13] + 36].reshape(2, 6, 3)
    PHI = F[ints[14]:ints[14] + 12 * N].reshape(2, 6, N)
    SS = F[ints[15]:ints[15] + 6 * N].reshape(2, 3, N)
    SC = F[ints[16]:ints[16] + 6 * N].reshape(2, 3, N)
    E0 = F[ints[17]:ints[17] + 12].reshape(2, 2, 3)
    body = F[ints[18]:ints[18] + 48].reshape(4, 4, 3)
    consts = F[ints[19]:ints[19] + 70].reshape(10, 7)
    sc = F[ints[20]:ints[20] + 25]
    wp = F[ints[21]:ints[21] + 8]
    inputs = F[ints[22]:ints[22] + 10]
    out = ws[ints[23]:ints[23] + 3 * ROWS].reshape(ROWS, 3)
    S = ws[ints[24]:ints[24] + 40].reshape(4, 10)
    rates = ws[ints[25]:ints[25] + max(n1, 1)]
    gen = ws[ints[26]:ints[26] + nl]
    flaps = F[ints[28]:ints[28] + FLAP_TABLE]
    return refs, XY, PHI, SS, SC, E0, body, consts, sc, wp, inputs, out, S, rates, gen, flaps


@jit
def _add_flaps(t, flaps, res, VQ, ES, EC, consts, half_rho, groups, out):
    """Add each control surface's flap lift and drag (:func:`kite_exudyn.control_surfaces.flap_law`) to its load
    point's results ``res`` (:func:`kite_exudyn.aero.point_load`'s 16 columns); the deflection is interpolated
    linearly over the control step (t0, t0 + dt) between the table's delta0 and delta1. Writes the deflections
    (rows 92-93) and dF/d delta (rows 94-98) into ``out``."""
    s = (t - flaps[1]) / flaps[2]
    s = 0.0 if s < 0.0 else 1.0 if s > 1.0 else s
    for j in range(5):
        d = flaps[3 + j] + s * (flaps[8 + j] - flaps[3 + j])
        out[92 + j // 3, j % 3] = d
        n = SURFACE_POINTS[j]
        if not groups & _point_group(n):
            continue
        k = flaps[13 + j]
        r = flap_law((VQ[n, 0], VQ[n, 1], VQ[n, 2]), (ES[n, 0], ES[n, 1], ES[n, 2]), (EC[n, 0], EC[n, 1], EC[n, 2]),
                     res[n, 7], k * d, consts[n, 0], consts[n, 4], half_rho)
        for c in range(3):
            res[n, c] += r[c] + r[3 + c]
            res[n, 8 + c] += r[c]
            res[n, 11 + c] += r[3 + c]
            out[94 + j, c] = k * r[7 + c]
        res[n, 7] += k * d
        res[n, 14] += r[6]
    out[93, 2] = 1.0


@jit
def _effectiveness(A, rf0, rf1, rf2, sc, out):
    """The columns of B (rows 99-103): the moment about the centre of mass of dF/d delta at each surface's load
    point, in F_f (N m per rad)."""
    p0, p1, p2 = _rotate(A, sc[6], sc[7], sc[8])
    c0, c1, c2 = rf0 + p0, rf1 + p1, rf2 + p2
    for j in range(5):
        n = SURFACE_POINTS[j]
        a0, a1, a2 = out[6 + n, 0] - c0, out[6 + n, 1] - c1, out[6 + n, 2] - c2
        f0, f1, f2 = out[94 + j, 0], out[94 + j, 1], out[94 + j, 2]
        m0, m1, m2 = a1 * f2 - a2 * f1, a2 * f0 - a0 * f2, a0 * f1 - a1 * f0
        out[99 + j, 0] = A[0] * m0 + A[3] * m1 + A[6] * m2
        out[99 + j, 1] = A[1] * m0 + A[4] * m1 + A[7] * m2
        out[99 + j, 2] = A[2] * m0 + A[5] * m1 + A[8] * m2


@jit
def load_pass(t, q, qt, x, ints, F, wc, sched, W, wind_mode, ws, groups=ALL_GROUPS):
    """All flight loads at one state (module docstring); returns a status (0 ok, else the wind's code).

    ``groups`` (bit mask, default all): evaluate only the loads of these groups (GROUP_RIGHT_WING,
    GROUP_LEFT_WING, GROUP_BODY: tail, fin, fuselage aerodynamics; GROUP_CONTROL, GROUP_TETHER); the loads
    are additive over groups, so a finite difference needs only the groups its coordinate acts on.

    q, qt, x: Exudyn's ODE2 coordinates, their rates and the ODE1 coordinates. ``ints`` = (fuselage node,
    right wing node, right modal, left wing node, left modal, drum, first ODE1 index, aero states (30 or 0),
    control (1/0), modal count N, tether (1/0), flight coordinates nl, then offsets into ``F`` and ``ws``,
    ODE1 count); ``F`` packs the constant tables (:meth:`FlightLoads._pack`): reference coordinates of the
    three rigid nodes; per wing side the undeformed wing-frame positions of the 3 quarter-chord and 3
    mid-chord points, their deflection shapes, the slopes of w along the span and chord axes at the
    quarter-chord points and the undeformed span and chord axes (toward the leading edge); quarter-chord
    point, mid-chord point, span and chord axes of tail halves, fin and fuselage in F_f; the aero constants;
    scalars (rho/2, filter bandwidth, airspeed floor, twist, k_t, c_t, r_com_f, kp, kd, ki, k, then the six
    stall parameters of :func:`kite_exudyn.aero.stall_parameters`); the wind parameters; the inputs (mode: 0
    schedule, 1 given, 2 schedule + corrections; roll, pitch, yaw, T, periodic, pitch_min, pitch_max, T_min,
    T_max). ``wc``: gust coefficients, ``sched`` the schedule table, ``W`` (10, 3) the air velocity when
    ``wind_mode`` is WIND_GIVEN.
    Writes into ``ws``: ``out`` (ROWS, 3), ``S`` (4, 10) = alpha_qc, C_L, C_D, airspeed, the ODE1 rates and
    the generalised forces on the nl flight coordinates (fuselage node, wing nodes and modal coordinates,
    drum), mapped as Exudyn's markers map loads.
    """
    refs, XY, PHI, SS, SC, E0, body, consts, sc, wp, inputs, out, S, rates, gen, flaps = _views(ints, F, ws)
    surfaces = flaps[0] != 0.0
    i, iw0, iq0, iw1, iq1, i_drum = ints[0], ints[1], ints[2], ints[3], ints[4], ints[5]
    n_aero, control, N, tether, nl = ints[7], ints[8], ints[9], ints[10], ints[11]
    e0, e1, e2, e3 = refs[0, 3] + q[i + 3], refs[0, 4] + q[i + 4], refs[0, 5] + q[i + 5], refs[0, 6] + q[i + 6]
    A, w = ep_kinematics(e0, e1, e2, e3, qt[i + 3], qt[i + 4], qt[i + 5], qt[i + 6])
    Gl = _glocal(e0, e1, e2, e3)
    w0, w1, w2 = w
    rf0, rf1, rf2 = refs[0, 0] + q[i], refs[0, 1] + q[i + 1], refs[0, 2] + q[i + 2]
    vf0, vf1, vf2 = qt[i], qt[i + 1], qt[i + 2]
    for r in range(6, ROWS):
        out[r, 0] = 0.0
        out[r, 1] = 0.0
        out[r, 2] = 0.0
    for k in range(nl):
        gen[k] = 0.0
    out[0, 0], out[0, 1], out[0, 2] = rf0, rf1, rf2
    for k in range(9):
        out[1 + k // 3, k % 3] = A[k]
    out[4, 0], out[4, 1], out[4, 2] = vf0, vf1, vf2
    out[5, 0], out[5, 1], out[5, 2] = w0, w1, w2
    tq0 = 0.0
    tq1 = 0.0
    tq2 = 0.0
    status = WIND_OK
    if n_aero > 0:
        P = out[6:16]
        VQ = out[26:36]
        VM = np.empty((10, 3))
        ES = np.empty((10, 3))
        EC = np.empty((10, 3))
        U = np.empty((6, 3))                    # deformed local positions of the wing quarter-chord points
        zz = np.empty(12)
        zt = np.empty(6)
        twist = sc[3] != 0.0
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
            out[16 + n, 0], out[16 + n, 1], out[16 + n, 2] = a0, a1, a2
            VQ[n, 0] -= a0                       # relative to the air (restored below)
            VQ[n, 1] -= a1
            VQ[n, 2] -= a2
            VM[n, 0] -= a0                       # the quarter-chord wind also at the mid chord (< 0.2 m apart)
            VM[n, 1] -= a1
            VM[n, 2] -= a2
        res = np.zeros((10, 16))
        xo = ints[6]
        stall = (sc[19], sc[20], sc[21], sc[22], sc[23], sc[24])
        for n in range(10):
            if groups & _point_group(n):
                r = point_load((VQ[n, 0], VQ[n, 1], VQ[n, 2]), (VM[n, 0], VM[n, 1], VM[n, 2]),
                               (ES[n, 0], ES[n, 1], ES[n, 2]), (EC[n, 0], EC[n, 1], EC[n, 2]),
                               (x[xo + 3 * n], x[xo + 3 * n + 1], x[xo + 3 * n + 2]), consts[n, 0], consts[n, 1],
                               consts[n, 2], consts[n, 3], consts[n, 4], consts[n, 5], consts[n, 6], sc[0], sc[1],
                               sc[2], stall)
                for k in range(16):
                    res[n, k] = r[k]
        if surfaces:
            _add_flaps(t, flaps, res, VQ, ES, EC, consts, sc[0], groups, out)
        bf0 = 0.0
        bf1 = 0.0
        bf2 = 0.0
        for n in range(10):
            if not groups & _point_group(n):
                continue
            for k in range(3):
                VQ[n, k] += out[16 + n, k]
                out[46 + n, k] = res[n, k]
                rates[3 * n + k] = res[n, 3 + k]
                out[56 + n, k] = res[n, 3 + k]
                out[66 + n, k] = res[n, 8 + k]
                out[76 + n, k] = res[n, 11 + k]
            S[0, n], S[1, n], S[2, n], S[3, n] = res[n, 6], res[n, 7], res[n, 14], res[n, 15]
            if n >= 6:
                ar0, ar1, ar2 = P[n, 0] - rf0, P[n, 1] - rf1, P[n, 2] - rf2
                f0, f1, f2 = res[n, 0], res[n, 1], res[n, 2]
                bf0 += f0
                bf1 += f1
                bf2 += f2
                tq0 += ar1 * f2 - ar2 * f1
                tq1 += ar2 * f0 - ar0 * f2
                tq2 += ar0 * f1 - ar1 * f0
        out[36, 0], out[36, 1], out[36, 2] = bf0, bf1, bf2
        out[37, 0], out[37, 1], out[37, 2] = tq0, tq1, tq2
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
                f0, f1, f2 = res[m, 0], res[m, 1], res[m, 2]
                _add_point_force(gen, ob, B, Gw, U[m, 0], U[m, 1], U[m, 2], f0, f1, f2)
                fn = B[2] * f0 + B[5] * f1 + B[8] * f2
                for c in range(N):
                    gen[ob + 7 + c] += fn * PHI[sd, n, c]
        gen[0] += bf0
        gen[1] += bf1
        gen[2] += bf2
    if inputs[0] == 1.0:
        roll, pitch, yaw, Tw = inputs[1], inputs[2], inputs[3], inputs[4]
    else:
        roll, pitch, yaw, Tw = schedule_law(t, sched, inputs[5] != 0.0)
        if inputs[0] == 2.0:        # a tracking loop's corrections on the schedule, saturated to the plan's bounds
            roll += inputs[1]
            pitch = min(max(pitch + inputs[2], inputs[6]), inputs[7])
            Tw = min(max(Tw + inputs[4], inputs[8]), inputs[9])
    out[86, 0], out[86, 1], out[86, 2] = roll, pitch, yaw
    out[87, 0] = Tw
    if control != 0 and groups & GROUP_CONTROL:
        D = euler_dcm(roll, pitch, yaw)
        for k in range(9):
            out[88 + k // 3, k % 3] = D[k]
        xo = ints[6] + n_aero
        tau, xi_t = pid_law(A, D, w, (x[xo], x[xo + 1], x[xo + 2]), (sc[9], sc[10], sc[11]),
                            (sc[12], sc[13], sc[14]), (sc[15], sc[16], sc[17]), sc[18])
        out[91, 0], out[91, 1], out[91, 2] = tau
        out[40, 0], out[40, 1], out[40, 2] = xi_t
        if surfaces:                             # anti-windup: the integral holds while the allocation saturates
            g = flaps[18]
            rates[n_aero], rates[n_aero + 1], rates[n_aero + 2] = g * xi_t[0], g * xi_t[1], g * xi_t[2]
        else:
            rates[n_aero], rates[n_aero + 1], rates[n_aero + 2] = xi_t
        if not surfaces:                         # the paper's torque on the fuselage
            out[39, 0], out[39, 1], out[39, 2] = tau
            t0, t1, t2 = _rotate(A, tau[0], tau[1], tau[2])
            tq0 += t0
            tq1 += t1
            tq2 += t2
    out[38, 0], out[38, 1], out[38, 2] = tq0, tq1, tq2
    if surfaces and n_aero > 0:
        _effectiveness(A, rf0, rf1, rf2, sc, out)
    # the torque on the fuselage's Euler parameters: G^T tau (Exudyn's rotation Jacobian of a rigid body)
    G = _gglobal(e0, e1, e2, e3)
    for k in range(4):
        gen[3 + k] += G[0][k] * tq0 + G[1][k] * tq1 + G[2][k] * tq2
    if tether != 0 and groups & GROUP_TETHER:
        c0, c1, c2 = sc[6], sc[7], sc[8]
        p0, p1, p2 = _rotate(A, c0, c1, c2)
        r0, r1, r2 = rf0 + p0, rf1 + p1, rf2 + p2
        v0, v1, v2 = _rotate(A, w1 * c2 - w2 * c1, w2 * c0 - w0 * c2, w0 * c1 - w1 * c0)
        vv0, vv1, vv2 = vf0 + v0, vf1 + v1, vf2 + v2
        s_, st = q[i_drum], qt[i_drum]
        f, e, edot, d = kite_tether_law(r0, r1, r2, vv0, vv1, vv2, s_, st, sc[4], sc[5])
        kf = -f / d
        out[41, 0], out[41, 1], out[41, 2] = r0, r1, r2
        out[42, 0], out[42, 1], out[42, 2] = vv0, vv1, vv2
        out[43, 0], out[43, 1], out[43, 2] = kf * r0, kf * r1, kf * r2
        out[44, 0], out[44, 1], out[44, 2] = f, f - Tw, e
        out[45, 0], out[45, 1], out[45, 2] = edot, s_, st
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
    n1 = ints[27]
    gen = ws[ints[26]:ints[26] + nl]
    rates = ws[ints[25]:ints[25] + max(n1, 1)]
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
            g = ints[6] + j - 2 * nl
        v = arr[g]
        h = 1e-6 * max(1.0, abs(v))
        grp = _coordinate_groups(j, nl, ints[9], ints[7])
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
    system): (1, f2t / f2, 1), see the module docstring."""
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


# -- the Python side -------------------------------------------------------------------------------------

@dataclass
class LoadPass:
    """Every load and rate of one :func:`load_pass` (copies; F_a components unless named ``_f``).

    Fuselage state ``r_f``, ``A_f`` (C_af, body -> ground), ``v_f``, ``omega_f`` (body frame); aerodynamics
    (None without): ``points`` (10, 3) load points, ``wind_points`` air velocity there, ``point_velocities``,
    ``aero`` (:class:`kite_exudyn.aero.AeroResult`), ``point_forces`` (= aero.force_N), ``body_force`` and
    ``aero_torque`` (tail, fin, fuselage: force and moment about the fuselage centre); ``torque`` (aero +
    control on the fuselage); control: ``tau_f`` (F_f), ``xi_t``, ``C_da``; the schedule: ``roll_d``,
    ``theta_d``, ``yaw_d``, ``winch_force``; tether: ``tension``, ``tether_force``, ``drum_force``,
    ``stretch``, ``stretch_rate``, ``s``, ``s_t``, ``r_com``, ``v_com``; ``rates`` the ODE1 right-hand side;
    ``generalised_forces`` on the flight coordinates (:attr:`FlightLoads.coordinates`).
    """

    r_f: np.ndarray
    A_f: np.ndarray
    v_f: np.ndarray
    omega_f: np.ndarray
    torque: np.ndarray
    rates: np.ndarray
    generalised_forces: np.ndarray
    roll_d: float
    theta_d: float
    yaw_d: float
    winch_force: float
    points: np.ndarray | None = None
    wind_points: np.ndarray | None = None
    point_velocities: np.ndarray | None = None
    aero: AeroResult | None = None
    point_forces: np.ndarray | None = None
    body_force: np.ndarray | None = None
    aero_torque: np.ndarray | None = None
    tau_f: np.ndarray | None = None
    xi_t: np.ndarray | None = None
    C_da: np.ndarray | None = None
    tension: float = 0.0
    tether_force: np.ndarray | None = None
    drum_force: float = 0.0
    stretch: float = 0.0
    stretch_rate: float = 0.0
    s: float = 0.0
    s_t: float = 0.0
    r_com: np.ndarray | None = None
    v_com: np.ndarray | None = None
    #: control: the attitude controller's demand tau_c (F_f); equals tau_f in torque mode, tau_f is zero in surfaces
    #: mode (the demand goes to the control allocation)
    tau_demand: np.ndarray | None = None
    #: surfaces mode: the deflections (5,) (rad, kite_exudyn.params.SURFACE_NAMES order) and the
    #: control-effectiveness matrix B (3, 5) (moment about the centre of mass per rad, F_f)
    deflections: np.ndarray | None = None
    effectiveness: np.ndarray | None = None


class FlightLoads:
    """The state-dependent loads of the kiteplane (module docstring), bound to one assembled system.

    ``FlightLoads(ks, wind=..., schedule=..., aero=..., control=..., tether=...)`` is made by
    :func:`kite_exudyn.flight.assembly.build` (``ks.flight``) after it added the ``flight_loads`` object and the
    ODE1 states; :meth:`install` binds it to the coordinates and registers the pre-Newton and Jacobian
    functions (call :meth:`bind` again after any later ``mbs.Assemble``). ``schedule`` is a
    :class:`kite_exudyn.schedule.Schedule` or a pair of Python callables (theta_d(t), T(t)), which are then
    evaluated in Python every residual. A wind given as a function (``Wind.from_function``) is evaluated in
    Python too (between two compiled stages); the model's shear and gust field is compiled.
    """

    def __init__(self, ks, *, wind, schedule, aero: bool, control: bool, tether: bool):
        m = ks.model
        if aero and wind is None:
            raise ValueError("BuildOptions.wind: required when aero=True (a kite_exudyn.wind.Wind)")
        self.ks = ks
        self.wind = wind
        self.aero, self.control, self.tether = bool(aero), bool(control), bool(tether)
        self.names = LOAD_POINT_NAMES
        self.surfaces = AeroSurfaces.from_model(m)
        self.pid = DcmPid.from_model(m)
        #: the control surfaces (kite_exudyn.control_surfaces.SurfaceSet) in surfaces mode, else None
        self.control_surfaces = (SurfaceSet.from_model(m) if control and aero and m.control.actuation == "surfaces"
                                 else None)
        self.n_aero = 30 if aero else 0
        self.n_ode1 = self.n_aero + (3 if control else 0)
        self.twist = bool(m.aerodynamics.elastic_twist_in_alpha)
        self.N = ks.wings["right"].plate.basis.size
        if isinstance(schedule, Schedule) or schedule is None:
            self.schedule = schedule or Schedule.constant(0.0, 0.0)
            self._callables = None
        else:
            pitch, tension = schedule
            self.schedule = Schedule.constant(0.0, 0.0, source="Python callables")
            self._callables = (pitch or (lambda t: 0.0), tension or (lambda t: 0.0))
        if wind is not None and wind.function is None:
            self._wp, self._wc = wind.kernel_table()
            self._python_wind = False
        else:
            self._wp, self._wc = np.zeros(8), np.zeros((1, 12))
            self._python_wind = wind is not None
        self._W = np.zeros((10, 3))
        self.counters = {"residuals": 0, "jacobians": 0}
        self._bound = False
        self._reference = False

    # -- tables -------------------------------------------------------------------------------------------
    def _constant_tables(self) -> dict:
        """The model's tables of :func:`load_pass`, by name (F_f and wing-frame components)."""
        ks, m, N = self.ks, self.ks.model, self.N
        R, hs, vs, f = m.fuselage.radius_m, m.horizontal_stabiliser, m.vertical_stabiliser, m.fuselage
        y_h, y_v = hs.quarter_chord_position_m, vs.quarter_chord_position_m
        body_qc = np.array([[R + hs.span_m / 2, y_h, 0.0], [-(R + hs.span_m / 2), y_h, 0.0],
                            [0.0, y_v, R + vs.span_m / 2], [0.0, f.aero_centre_position_m, 0.0]])
        chords = np.array([hs.chord_m, hs.chord_m, vs.chord_m, f.length_m])
        body_mc = body_qc - np.outer(chords / 4, [0.0, 1.0, 0.0])
        # span / chord axes in F_f: tail and fuselage span ~f1, fin span ~f3; chord toward the nose f2
        body_es = np.array([[1.0, 0, 0], [1.0, 0, 0], [0, 0, 1.0], [1.0, 0, 0]])
        body_ec = np.tile([0.0, 1.0, 0.0], (4, 1))
        XY, PHI = np.zeros((2, 6, 3)), np.zeros((2, 6, N))
        SS, SC, E0 = np.zeros((2, 3, N)), np.zeros((2, 3, N)), np.zeros((2, 2, 3))
        for k, side in enumerate(("right", "left")):
            wb = ks.wings[side]
            xy = wb.mesh_xy[np.concatenate([wb.load_nodes, wb.midchord_nodes])]
            b = wb.plate.basis
            es0, ec0 = wb.span_axis, wb.chord_axis          # undeformed, wing-frame components
            XY[k, :, :2] = xy
            PHI[k] = b.values(xy[:, 0], xy[:, 1])
            dx, dy = b.dx(xy[:3, 0], xy[:3, 1]), b.dy(xy[:3, 0], xy[:3, 1])
            SS[k] = es0[0] * dx + es0[1] * dy               # slope of w along the span axis
            SC[k] = ec0[0] * dx + ec0[1] * dy               # ... along the chord axis (twist)
            E0[k] = np.stack([es0, ec0])
        tp = m.tether
        kp, kd, ki, kk = self.pid.gains()
        sc = np.array([0.5 * m.environment.air_density_kg_m3, m.aerodynamics.alpha_rate_filter_rad_s,
                       self.surfaces.u_min_m_s, 1.0 if self.twist else 0.0, tp.stiffness_N_m, tp.damping_N_s_m,
                       *ks.r_com_f, *kp, *kd, *ki, kk, *self.surfaces.stall])
        inputs = np.zeros(10)
        inputs[0] = 0.0 if self._callables is None else 1.0
        inputs[5] = 1.0 if self.schedule.periodic else 0.0
        flaps = np.zeros(FLAP_TABLE)
        flaps[2] = 1.0
        flaps[18] = 1.0
        if self.control_surfaces is not None:
            flaps[0] = 1.0
            flaps[13:18] = self.control_surfaces.lift_gain_per_rad
        return {"XY": XY, "PHI": PHI, "SS": SS, "SC": SC, "E0": E0,
                "body": np.stack([body_qc, body_mc, body_es, body_ec]),
                "consts": self.surfaces.kernel_constants(), "sc": sc, "wp": self._wp, "inputs": inputs,
                "flaps": flaps}

    def _pack(self, refs: np.ndarray, idx: list[int], nl: int) -> None:
        """Pack the tables into one float array F and the work buffers into ws; ``ints`` holds the indices
        and offsets (read by :func:`_views`)."""
        tabs = {"refs": refs, **self._constant_tables()}
        order = ("refs", "XY", "PHI", "SS", "SC", "E0", "body", "consts", "sc", "wp", "inputs", "flaps")
        offsets, parts, o = [], [], 0
        for name in order:
            a = np.ascontiguousarray(tabs[name], dtype=float).ravel()
            offsets.append(o)
            parts.append(a)
            o += a.size
        self._F = np.concatenate(parts)
        self._inputs = self._F[offsets[10]:offsets[10] + 10]         # a view: the callables write here
        #: a view of the control-surface table (mode, t0, dt, delta0, delta1, C_La tau): the step function writes
        self._flaps = self._F[offsets[11]:offsets[11] + FLAP_TABLE]
        n1 = self.n_ode1
        sizes = (3 * ROWS, 40, max(n1, 1), nl)
        ws_off = list(np.cumsum((0,) + sizes[:-1]))
        self._ws = np.zeros(sum(sizes))
        self._ints = np.array(list(idx) + [nl] + offsets[:11] + ws_off + [n1] + offsets[11:], dtype=np.int64)
        a, b, c, d = ws_off
        self._out = self._ws[a:a + 3 * ROWS].reshape(ROWS, 3)
        self._S = self._ws[b:b + 40].reshape(4, 10)
        self._rates = self._ws[c:c + max(n1, 1)]
        self._gen = self._ws[d:d + nl]

    def bind(self) -> None:
        """Coordinate indices and reference values of the nodes (call after every ``mbs.Assemble``)."""
        ks, mbs = self.ks, self.ks.mbs
        wr, wl = ks.wings["right"], ks.wings["left"]
        i_x = mbs.GetNodeODE1Index(ks.node_ode1) if ks.node_ode1 >= 0 else 0
        i_drum = mbs.GetNodeODE2Index(ks.node_drum) if self.tether else -1
        nodes = [ks.node_fuselage, wr.node_ref, wr.node_modal, wl.node_ref, wl.node_modal]
        idx = [mbs.GetNodeODE2Index(n) for n in nodes] + [i_drum, i_x, self.n_aero, int(self.control), self.N,
                                                          int(self.tether)]
        refs = np.array([np.asarray(mbs.GetNodeParameter(n, "referenceCoordinates"), float)
                         for n in (ks.node_fuselage, wr.node_ref, wl.node_ref)])
        loc = [idx[0] + j for j in range(7)]
        for s in (1, 3):
            loc += [idx[s] + j for j in range(7)] + [idx[s + 1] + j for j in range(self.N)]
        if self.tether:
            loc.append(i_drum)
        #: the global ODE2 indices of the coordinates the flight loads act on (the flight_loads object's)
        self.coordinates = np.array(loc, dtype=np.int64)
        self._pack(refs, idx, len(loc))
        self.n_ode2 = int(mbs.systemData.ODE2Size())
        self.i_ode1 = int(i_x)
        nl = len(loc)
        self._dY = np.zeros((nl + self.n_ode1, 2 * nl + self.n_ode1))
        self._trip = np.zeros(((nl + self.n_ode1) ** 2, 3))
        self._sd = mbs.systemData
        self._bound = True

    # -- one pass ------------------------------------------------------------------------------------------
    def _run(self, t: float, q, qt, x, ws) -> None:
        """The pass into the work buffers ``ws``: compiled throughout, or with the Python parts (callable
        schedule, function wind) evaluated around it."""
        if self._callables is not None:
            pitch, tension = self._callables
            self._inputs[1:5] = 0.0, float(pitch(t)), 0.0, float(tension(t))
        table = self.schedule.table
        if self._python_wind:
            load_pass(t, q, qt, x, self._ints, self._F, self._wc, table, self._W, KINEMATICS_ONLY, ws)
            out = ws[self._ints[23]:self._ints[23] + 3 * ROWS].reshape(ROWS, 3)
            self._W[:] = self.wind.velocity(t, out[6:16].copy())
            status = load_pass(t, q, qt, x, self._ints, self._F, self._wc, table, self._W, WIND_GIVEN, ws)
        else:
            status = load_pass(t, q, qt, x, self._ints, self._F, self._wc, table, self._W, WIND_FROM_TABLE, ws)
        if status != WIND_OK:
            self._raise(status, t, ws)

    def _raise(self, status: int, t: float, ws) -> None:
        if status == WIND_OUTSIDE_GUSTS:
            self.wind.gust(t)                    # raises the wind's own ValueError naming t
        z = ws[self._ints[23]:self._ints[23] + 3 * ROWS].reshape(ROWS, 3)[6:16, 2]
        bad = z[~(z > 0)]
        raise ValueError(f"wind shear: height z = {float(bad[0]) if bad.size else float('nan')!r} m is not above "
                         f"the ground (z must be > 0)")

    def _result(self, ws) -> LoadPass:
        """The LoadPass of a work buffer ``ws`` (L,), or of a stack of them (n, L): then every field has a leading
        sample axis and the scalars are (n,) arrays."""
        i = self._ints
        ws = np.asarray(ws)
        lead = ws.shape[:-1]
        one = not lead
        out = ws[..., i[23]:i[23] + 3 * ROWS].reshape(lead + (ROWS, 3)).copy()
        S = ws[..., i[24]:i[24] + 40].reshape(lead + (4, 10)).copy()
        rates = ws[..., i[25]:i[25] + self.n_ode1].copy()
        gen = ws[..., i[26]:i[26] + i[11]].copy()

        def scalar(a):
            return float(a) if one else a

        o = out.swapaxes(0, -2) if not one else out           # rows first: o[k] is row k of every sample
        Sr = S.swapaxes(0, -2) if not one else S
        lp = LoadPass(r_f=o[0], A_f=out[..., 1:4, :], v_f=o[4], omega_f=o[5], torque=o[38], rates=rates,
                      generalised_forces=gen, roll_d=scalar(o[86][..., 0]), theta_d=scalar(o[86][..., 1]),
                      yaw_d=scalar(o[86][..., 2]), winch_force=scalar(o[87][..., 0]))
        if self.aero:
            F = out[..., 46:56, :]
            lp.points, lp.wind_points, lp.point_velocities = out[..., 6:16, :], out[..., 16:26, :], out[..., 26:36, :]
            lp.aero = AeroResult(F, out[..., 56:66, :], Sr[0], Sr[1], out[..., 66:76, :], out[..., 76:86, :], Sr[2], Sr[3])
            lp.point_forces, lp.body_force, lp.aero_torque = F, o[36], o[37]
        if self.control:
            lp.tau_f, lp.xi_t, lp.C_da = o[39], o[40], out[..., 88:91, :]
            lp.tau_demand = o[91]
        if self.control_surfaces is not None:
            lp.deflections = np.concatenate([o[92], o[93][..., :2]], axis=-1)
            lp.effectiveness = out[..., 99:104, :].swapaxes(-1, -2)
        if self.tether:
            lp.tension, lp.drum_force, lp.stretch = (scalar(o[44][..., k]) for k in range(3))
            lp.stretch_rate, lp.s, lp.s_t = (scalar(o[45][..., k]) for k in range(3))
            lp.tether_force, lp.r_com, lp.v_com = o[43], o[41], o[42]
        return lp

    def control_demand(self) -> tuple[np.ndarray, np.ndarray]:
        """(tau_c (3,), B (3, 5)) of the latest pass (copies): the attitude controller's demand (F_f) and the
        control-effectiveness matrix (surfaces mode), what the control allocation needs each control step."""
        return self._out[91].copy(), self._out[99:104].T.copy()

    def set_deflections(self, t0: float, dt: float, delta0, delta1, integrate: bool = True) -> None:
        """Surfaces mode: the deflections over the control step (t0, t0 + dt), linear from delta0 to delta1 (rad,
        :data:`kite_exudyn.params.SURFACE_NAMES` order); the passes read them from the packed table. ``integrate``
        False holds the PID's integral over the step (conditional-integration anti-windup)."""
        f = self._flaps
        f[1], f[2] = t0, dt
        f[3:8] = delta0
        f[8:13] = delta1
        f[18] = 1.0 if integrate else 0.0

    def set_corrections(self, pitch_rad: float, tension_N: float, bounds, roll_rad: float = 0.0) -> None:
        """A tracking loop's corrections, added to the scheduled roll, pitch and winch force from now on (the kernel
        saturates pitch and force to ``bounds`` = (pitch_min, pitch_max, T_min, T_max); the caller bounds the roll);
        between two calls they are held. Written into the packed inputs (no Python per residual)."""
        if self._callables is not None:
            raise ValueError("set_corrections: the schedule is given as Python callables; correct those instead")
        self._inputs[0] = 2.0
        self._inputs[1] = roll_rad
        self._inputs[2] = pitch_rad
        self._inputs[4] = tension_N
        self._inputs[6:10] = bounds

    def last_tether_length(self) -> float:
        """Paid-out tether length s (m) of the latest pass (the drum coordinate)."""
        return float(self._out[45, 1])

    def last_fuselage(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(r_f, v_f, omega_f) of the latest pass (copies): the cheap part of :meth:`last_pass`."""
        return self._out[0].copy(), self._out[4].copy(), self._out[5].copy()

    def snapshot(self) -> np.ndarray:
        """A copy of the latest pass's work buffer (cheap: one array copy); :meth:`passes` unpacks a stack."""
        return self._ws.copy()

    def passes(self, snapshots) -> LoadPass:
        """passes(snapshots (n, L)) -> LoadPass whose fields carry a leading sample axis (n, ...)."""
        return self._result(np.asarray(snapshots))

    def _x(self, x):
        return np.asarray(x, float) if self.n_ode1 else np.zeros(1)

    def evaluate(self, t: float, q, qt, x) -> LoadPass:
        """evaluate(t, q, q_t, x) -> LoadPass: every load and rate at the coordinates (q, q_t, x) (Exudyn's
        ODE2 coordinates, their rates, the ODE1 coordinates) and time t (s). Does not touch Exudyn."""
        if not self._bound:
            self.bind()
        ws = np.zeros_like(self._ws)
        self._run(float(t), np.asarray(q, float), np.asarray(qt, float), self._x(x), ws)
        return self._result(ws)

    # -- Exudyn side ---------------------------------------------------------------------------------------
    def _state(self, configuration=None):
        sd = self._sd
        if configuration is None:
            return (sd.GetODE2Coordinates(copy=False), sd.GetODE2Coordinates_t(copy=False),
                    sd.GetODE1Coordinates(copy=False) if self.n_ode1 else self._rates)
        return (np.asarray(sd.GetODE2Coordinates(configuration=configuration)),
                np.asarray(sd.GetODE2Coordinates_t(configuration=configuration)),
                np.asarray(sd.GetODE1Coordinates(configuration=configuration)) if self.n_ode1 else np.zeros(1))

    def _write(self) -> None:
        """Write the last pass into the Exudyn items: two plain parameters (none on the reference path,
        whose user functions evaluate the pass themselves)."""
        if self._reference:
            return
        mbs = self.ks.mbs
        mbs.SetObjectParameter(self.ks.obj_flight_loads, "forceVector", self._gen)
        if self.n_ode1:
            mbs.SetObjectParameter(self.ks.obj_ode1, "rhsVector", self._rates)

    def apply(self, t: float | None = None, configuration=None) -> LoadPass:
        """Evaluate at the system's state (``configuration``: Exudyn's ConfigurationType, default Current)
        and time t (default: the system's time) and write the loads into their items; call before every
        solve (the pre-Newton function does not run for the initial accelerations)."""
        if not self._bound:
            self.bind()
        if t is None:
            t = float(self._sd.GetTime())
        q, qt, x = self._state(configuration)
        self._run(float(t), q, qt, x, self._ws)
        self._write()
        return self._result(self._ws)

    def last_pass(self) -> LoadPass:
        """The pass of the latest Newton residual (after a converged step: at the converged state)."""
        return self._result(self._ws)

    def _pre_newton(self, mbs, t, newton_it, discontinuous_it) -> None:
        sd = self._sd
        self._run(t, sd.GetODE2Coordinates(copy=False), sd.GetODE2Coordinates_t(copy=False),
                  sd.GetODE1Coordinates(copy=False) if self.n_ode1 else self._rates, self._ws)
        self._write()
        self.counters["residuals"] += 1

    def jacobian_triplets(self, t: float, q, qt, x, f2: float, f2t: float, f1: float) -> np.ndarray:
        """(nnz, 3) triplets (row, column, value) of the loads' Newton-Jacobian terms at (q, q_t, x), scaled
        by Exudyn's factors (module docstring)."""
        if not self._bound:
            self.bind()
        q, qt, x = np.array(q, float), np.array(qt, float), np.array(self._x(x))
        ws = np.zeros_like(self._ws)
        if self._python_wind or self._callables is not None:
            self._fd_python(float(t), q, qt, x, ws)
        else:
            fd_load_jacobian(float(t), q, qt, x, self._ints, self._F, self._wc, self.schedule.table, self._W, ws,
                             self.coordinates, self._dY)
        k = assemble_jacobian(self._dY, self.coordinates, self.n_ode2 + self.i_ode1, self.n_ode1, float(f2),
                              float(f2t), float(f1), self._trip)
        return self._trip[:k]

    def _fd_python(self, t, q, qt, x, ws) -> None:
        """:func:`fd_load_jacobian` with the Python parts in the pass (same steps, same differences)."""
        loc, nl, n1 = self.coordinates, len(self.coordinates), self.n_ode1
        i = self._ints
        arrs = [q, qt, x]
        for j in range(2 * nl + n1):
            a, g = (0, loc[j]) if j < nl else (1, loc[j - nl]) if j < 2 * nl else (2, self.i_ode1 + j - 2 * nl)
            v = arrs[a][g]
            h = 1e-6 * max(1.0, abs(v))
            ys = []
            for sgn in (1.0, -1.0):
                arrs[a][g] = v + sgn * h
                self._run(t, *arrs, ws)
                ys.append(np.concatenate([ws[i[26]:i[26] + nl], ws[i[25]:i[25] + n1]]))
            arrs[a][g] = v
            self._dY[:, j] = (ys[0] - ys[1]) / (2.0 * h)

    def _jacobian_uf(self, mbs, t, f2, f2t, f1):
        exu = load_exudyn()
        q, qt, x = self._state()
        trip = self.jacobian_triplets(t, q, qt, x, f2, f2t, f1)
        self.counters["jacobians"] += 1
        mc = exu.MatrixContainer()
        n = self.n_ode2 + self._sd.ODE1Size() + self._sd.AEsize()
        mc.SetWithSparseMatrix(trip, n, n, useDenseMatrix=False)
        return mc

    def install(self) -> None:
        """Bind, register the pre-Newton and Jacobian functions and set Exudyn's settings for them."""
        ks = self.ks
        self.bind()
        ks.mbs.SetPreNewtonResidualUserFunction(self._pre_newton)
        ks.mbs.SetSystemJacobianUserFunction(self._jacobian_uf)
        ti = ks.simulation_settings.timeIntegration
        ti.newton.numericalDifferentiation.doSystemWideDifferentiation = False
        ti.computeLoadsJacobian = 0
        self.apply()

    def install_reference(self) -> None:
        """The slow reference of the same loads: Python user functions on the flight-load object and the ODE1
        object (each evaluates the pass at Exudyn's current state, memoised per state) and Exudyn's
        system-wide numerical Jacobian. For tests and checks only."""
        ks, mbs = self.ks, self.ks.mbs
        self.bind()
        self._reference = True
        mbs.SetPreNewtonResidualUserFunction(0)
        mbs.SetSystemJacobianUserFunction(0)
        memo = {"key": None}

        def current(t):
            q, qt, x = (np.array(v) for v in self._state())
            key = (t, q.tobytes(), qt.tobytes(), x.tobytes())
            if key != memo["key"]:
                self._run(t, q, qt, x, self._ws)
                memo["key"] = key

        def forces(mbs_, t, item, q, qt):
            current(t)
            return self._gen.tolist()

        def rates(mbs_, t, item, x):
            current(t)
            return self._rates[:self.n_ode1].tolist()

        #: the reference path's user functions (e.g. for timing them): object -> (parameter, function)
        self.reference_functions = {ks.obj_flight_loads: ("forceUserFunction", forces)}
        mbs.SetObjectParameter(ks.obj_flight_loads, "forceVector", np.zeros(len(self.coordinates)))
        if self.n_ode1:
            self.reference_functions[ks.obj_ode1] = ("rhsUserFunction", rates)
            mbs.SetObjectParameter(ks.obj_ode1, "rhsVector", np.zeros(self.n_ode1))
        for obj, (name, f) in self.reference_functions.items():
            mbs.SetObjectParameter(obj, name, f)
        ti = ks.simulation_settings.timeIntegration
        ti.newton.numericalDifferentiation.doSystemWideDifferentiation = True
        ti.computeLoadsJacobian = 0
        mbs.Assemble()
        self.bind()
