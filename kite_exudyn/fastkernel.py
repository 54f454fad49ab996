"""Fast hot path of :class:`kite_exudyn.assembly.FlightLoads` (issue 3 speed target).

Entry points: :class:`FastFlight` (``FastFlight(flight_loads, compiled=None)``, ``kernel.compute(t, q, qt, x)
-> dict``, the same dict as the numpy reference pass of ``FlightLoads.compute``), and the single laws it is
built from, each checked against the readable pure-law modules in ``tests/test_fastkernel.py`` (1e-12
relative): :func:`aero_point` (= one row of :meth:`kite_exudyn.aero.AeroSurfaces.evaluate`),
:class:`FastWind` (= :meth:`kite_exudyn.wind.Wind.velocity`), :class:`FastPid`
(= :meth:`kite_exudyn.control.DcmPid.torque_and_rate` with ``desired_dcm(theta)``),
:func:`tether_law` (= :func:`kite_exudyn.tether.force_on_kite`), :func:`ep_kinematics`
(= ``assembly._ep_kinematics``).

Why: the numpy pass spends ~500 us per state in ~150 small-array operations (numpy's per-call overhead,
~1 us each) for ~1000 flops of real work. Two variants of the same arithmetic:

- plain Python floats (``compiled=False``): ~180 us per state; always available;
- the same code compiled by numba (``compiled=None`` picks it when ``numba`` is importable and the wind
  is the model's shear + gust field; ``cache=True``: ~7 s to compile once, ~0.6 s to load afterwards):
  ~5 us in the kernel, ~20 us per state with the wrapping into the result dict. The arrays of that dict
  are views of two fresh buffers per state (never reused, so a kept result stays valid).

The pure modules stay the source of truth: nothing here is used outside the solver's hot path.
"""

from __future__ import annotations

import math

import numpy as np

from .aero import JONES_A, JONES_C, AeroResult

__all__ = ["FastFlight", "FastWind", "FastPid", "aero_point", "tether_law", "ep_kinematics"]

_sqrt, _atan2, _asin, _sin, _cos = math.sqrt, math.atan2, math.asin, math.sin, math.cos
_CJ0, _CJ1 = float(JONES_C[0]), float(JONES_C[1])
_A00, _A01 = float(JONES_A[0, 0]), float(JONES_A[0, 1])


def ep_kinematics(e0, e1, e2, e3, d0, d1, d2, d3):
    """Rotation matrix rows (9 floats, row-major, body -> ground) and local angular velocity (3 floats)
    from Euler parameters ``e`` and their rates ``d`` (Exudyn's formulas, not normalised)."""
    A = (e0 * e0 + e1 * e1 - e2 * e2 - e3 * e3, 2 * (e1 * e2 - e0 * e3), 2 * (e1 * e3 + e0 * e2),
         2 * (e1 * e2 + e0 * e3), e0 * e0 - e1 * e1 + e2 * e2 - e3 * e3, 2 * (e2 * e3 - e0 * e1),
         2 * (e1 * e3 - e0 * e2), 2 * (e2 * e3 + e0 * e1), e0 * e0 - e1 * e1 - e2 * e2 + e3 * e3)
    w = (2.0 * (-e1 * d0 + e0 * d1 + e3 * d2 - e2 * d3),
         2.0 * (-e2 * d0 - e3 * d1 + e0 * d2 + e1 * d3),
         2.0 * (-e3 * d0 + e2 * d1 - e1 * d2 + e0 * d3))
    return A, w


def aero_point(vq0, vq1, vq2, vm0, vm1, vm2, s0, s1, s2, c0, c1, c2, x0, x1, x2,
               area, C2, bC1, drag_a, drag_b, side, inv_b, half_rho, omega_f, u_min):
    """One load point of the strip law (see :meth:`AeroSurfaces.evaluate` for the equations).

    Returns (f0, f1, f2, r0, r1, r2, alpha_qc, C_L, l0, l1, l2, d0, d1, d2, C_D, speed):
    force, state rates, angle of attack, lift coefficient, lift, drag, drag coefficient, airspeed.
    ``side`` = side area x sideslip coefficient (0 except the fuselage).
    """
    n0 = s1 * c2 - s2 * c1
    n1 = s2 * c0 - s0 * c2
    n2 = s0 * c1 - s1 * c0
    uc = c0 * vq0 + c1 * vq1 + c2 * vq2
    un = n0 * vq0 + n1 * vq1 + n2 * vq2
    mc = c0 * vm0 + c1 * vm1 + c2 * vm2
    mn = n0 * vm0 + n1 * vm1 + n2 * vm2
    alpha = _atan2(-un, uc)
    aq = _asin(_sin(alpha * 2.0)) * 0.5
    am = _asin(_sin(_atan2(-mn, mc) * 2.0)) * 0.5
    speed = _sqrt(vq0 * vq0 + vq1 * vq1 + vq2 * vq2)
    U = speed if speed > u_min else u_min
    alpha_rate = omega_f * (am - x2)
    C_L = C2 * (x0 * _CJ0 + x1 * _CJ1 + 0.5 * aq) + bC1 * alpha_rate / U
    C_D = drag_a + drag_b * C_L * C_L
    qd = half_rho * area * speed
    k = qd * C_L
    l0 = (uc * n0 - un * c0) * k
    l1 = (uc * n1 - un * c1) * k
    l2 = (uc * n2 - un * c2) * k
    kd = -qd * C_D
    d0, d1, d2 = vq0 * kd, vq1 * kd, vq2 * kd
    if side != 0.0:
        us = s0 * vq0 + s1 * vq1 + s2 * vq2
        ks = half_rho * side * abs(us) * us
        d0 -= ks * s0
        d1 -= ks * s1
        d2 -= ks * s2
    rs = U * inv_b
    return (l0 + d0, l1 + d1, l2 + d2, rs * (x0 * _A00 + x1 * _A01 + aq), rs * x0, alpha_rate,
            alpha, C_L, l0, l1, l2, d0, d1, d2, C_D, speed)


def tether_law(r0, r1, r2, v0, v1, v2, s, st, k, c):
    """(f, e, edot, d): tension max(0, k e + c edot), stretch |r| - s, its rate, and |r| (SPEC §5)."""
    d = _sqrt(r0 * r0 + r1 * r1 + r2 * r2)
    e = d - s
    edot = (r0 * v0 + r1 * v1 + r2 * v2) / d - st
    f = k * e + c * edot
    return (f if f > 0.0 else 0.0), e, edot, d


class FastWind:
    """Plain-float :meth:`Wind.velocity` of a :class:`kite_exudyn.wind.Wind` (shear + spline gusts).

    ``gust(t) -> (g0, g1, g2)``; ``air(t, z, g) -> (w0, w1, w2)`` for a height z and that gust.
    A wind given as a function (``Wind.from_function``) is not handled here: ``supported`` is False.
    """

    def __init__(self, wind):
        self.wind = wind
        self.supported = wind.function is None
        self.shear = wind.shear
        self.coef = wind._coef_speed
        self.p = wind.exponent
        self.U = wind.reference_speed_m_s
        self.gusts = wind.gusts
        if self.gusts:
            self.t0, self.h, self.n_int = wind._t0, wind._h, wind._n_int
            self.c = [tuple(row) for row in np.asarray(wind._c).reshape(wind._n_int, 12).tolist()]

    def gust(self, t):
        if not self.gusts:
            return 0.0, 0.0, 0.0
        u = (t - self.t0) / self.h
        if not (0.0 <= u <= self.n_int):
            self.wind._locate(t)          # raises the pure module's ValueError
        i = min(int(u), self.n_int - 1)
        dt = t - (self.t0 + i * self.h)
        c = self.c[i]
        return (((c[0] * dt + c[3]) * dt + c[6]) * dt + c[9],
                ((c[1] * dt + c[4]) * dt + c[7]) * dt + c[10],
                ((c[2] * dt + c[5]) * dt + c[8]) * dt + c[11])

    def shear_speed(self, z):
        if not self.shear:
            return self.U
        if not z > 0.0:
            self.wind.shear_speed(np.array([z]))   # raises the pure module's ValueError
        return self.coef * z ** self.p


class FastPid:
    """Plain-float DCM PID (:class:`kite_exudyn.control.DcmPid`) with C_da = desired_dcm(theta) = C_1(theta)."""

    def __init__(self, pid):
        def three(v):
            a = np.broadcast_to(np.asarray(v, dtype=float), (3,))
            return tuple(float(e) for e in a)
        self.kp, self.kd, self.ki = three(pid.kp_N_m), three(pid.kd_N_m_s), three(pid.ki_N_m_s)
        self.k = float(pid.k_s)

    def torque_and_rate(self, A, w, xi, theta):
        """A: rotation rows of C_af (body -> ground, 9 floats); w: omega_f; xi: integral; theta: desired pitch.

        C_fa = A^T, C_da = C_1(theta) = [[1,0,0],[0,c,s],[0,-s,c]], C_fd = C_fa C_da^T,
        e = (C_fd - C_fd^T)^v; returns (tau_f, dxi/dt) as 3-tuples.
        """
        c, s = _cos(theta), _sin(theta)
        # C_fa[i][j] = A[3 j + i]; C_da^T columns: col0 = (1,0,0), col1 = (0,c,s), col2 = (0,-s,c)
        # C_fd[i][k] = sum_j C_fa[i][j] C_da[k][j]
        # C_fd[2][1] = C_fa[2].(0,c,s); C_fd[1][2] = C_fa[1].(0,-s,c); ...
        f10 = A[1] * 1.0 + A[4] * 0.0 + A[7] * 0.0
        f01 = A[0] * 0.0 + A[3] * c + A[6] * s
        f21 = A[2] * 0.0 + A[5] * c + A[8] * s
        f12 = A[1] * 0.0 + A[4] * (-s) + A[7] * c
        f02 = A[0] * 0.0 + A[3] * (-s) + A[6] * c
        f20 = A[2] * 1.0 + A[5] * 0.0 + A[8] * 0.0
        e0, e1, e2 = f21 - f12, f02 - f20, f10 - f01
        kp, kd, ki, k = self.kp, self.kd, self.ki, self.k
        return ((kp[0] * e0 - kd[0] * w[0] + ki[0] * xi[0], kp[1] * e1 - kd[1] * w[1] + ki[1] * xi[1],
                 kp[2] * e2 - kd[2] * w[2] + ki[2] * xi[2]),
                (e0 - k * w[0], e1 - k * w[1], e2 - k * w[2]))


class FastFlight:
    """The whole :meth:`FlightLoads.compute` in plain floats, built from a bound FlightLoads' tables."""

    def __init__(self, fl, compiled: bool | None = None):
        """``compiled``: None -> the numba kernel if numba is importable and the wind is the model's
        shear + gust field; True -> require it; False -> plain Python floats."""
        self.fl = fl
        ks, o = fl.ks, fl.ks.options
        self.aero = bool(fl.n_aero)
        self.control = bool(o.control)
        self.twist = bool(fl.twist)
        self.wind = FastWind(o.wind) if self.aero else None
        self.pid = FastPid(fl.pid)
        sf = fl.surfaces
        self.consts = [tuple(float(v) for v in row) for row in
                       zip(sf.area_m2, sf.C2, sf._bC1, sf.drag_a, sf.drag_b, sf._side, sf._inv_b)]
        self.u_min = float(sf.u_min_m_s)
        self.half_rho = 0.5 * fl.rho
        self.omega_filter = float(fl.omega_filter)
        self.wt = {}
        for side, (X0, Phi, Phx, Phy, sgn) in fl.wing_tables.items():
            M = np.ascontiguousarray(np.vstack([Phi, Phx[:3], Phy[:3]]))      # (12, N): w, slope, twist
            self.wt[side] = (X0[:, :2].tolist(), M, np.ascontiguousarray(Phi), float(sgn))
        self.body = (fl.body_qc.tolist(), fl.body_mc.tolist(), fl.body_es.tolist(), fl.body_ec.tolist())
        tp = ks.model.tether
        self.k_t, self.c_t = float(tp.stiffness_N_m), float(tp.damping_N_s_m)
        self.rc = [float(v) for v in ks.r_com_f]
        self.ref_f = np.asarray(fl.ref_f, dtype=float).tolist()
        self.i_w = {s: (int(j), np.asarray(r, dtype=float).tolist()) for s, (j, r) in fl.i_w.items()}
        ok = kernel_nb is not None and (self.wind is None or self.wind.supported)
        if compiled and not ok:
            raise RuntimeError("FastFlight(compiled=True): needs numba and a shear/gust Wind (not Wind.from_function)")
        self.compiled = ok if compiled is None else bool(compiled)
        if self.compiled:
            self._setup_compiled()

    def _setup_compiled(self):
        fl, ks = self.fl, self.fl.ks
        sides = ("right", "left")
        j = {s: fl.i_w[s][0] for s in sides} if self.aero else {s: 0 for s in sides}
        kq = {s: fl.i_q[s] for s in sides} if self.aero else {s: 0 for s in sides}
        self._idx = np.array([fl.i_f, j["right"], kq["right"], j["left"], kq["left"],
                              -1 if fl.i_drum is None else fl.i_drum, fl.n_aero, 1 if self.control else 0], dtype=np.int64)
        refs = np.zeros((3, 7))
        refs[0] = fl.ref_f
        if self.aero:
            refs[1], refs[2] = fl.i_w["right"][1], fl.i_w["left"][1]
        self._refs = refs
        N = fl.N
        XY, M, PHI, sg = np.zeros((2, 6, 2)), np.zeros((2, 12, N)), np.zeros((2, 6, N)), np.ones(2)
        for k, side in enumerate(sides):
            if side in self.wt:
                xy, Mi, Phi, sgn = self.wt[side]
                XY[k], M[k], PHI[k], sg[k] = xy, Mi, Phi, sgn
        self._XY, self._M, self._PHI, self._sgn = XY, M, PHI, sg
        self._body = np.ascontiguousarray(np.array(self.body, dtype=float))
        self._consts = np.array(self.consts, dtype=float)
        fw = self.wind
        sc = np.zeros(27)
        sc[0:4] = self.half_rho, self.omega_filter, self.u_min, 1.0 if self.twist else 0.0
        if fw is not None:
            sc[4:8] = 1.0 if fw.shear else 0.0, fw.coef, fw.p, fw.U
        sc[8:10] = self.k_t, self.c_t
        sc[10:13] = self.rc
        sc[13:16], sc[16:19], sc[19:22], sc[22] = self.pid.kp, self.pid.kd, self.pid.ki, self.pid.k
        if fw is not None and fw.gusts:
            sc[23:27] = 1.0, fw.t0, fw.h, fw.n_int
            self._gc = np.ascontiguousarray(np.asarray(fw.wind._c).reshape(fw.n_int, 12))
        else:
            self._gc = np.zeros((1, 12))
        self._sc = sc
        self._tt = np.zeros(3)

    def compute(self, t, q, qt, x) -> dict:
        if self.compiled:
            return self._compute_compiled(float(t), q, qt, x)
        return self._compute_python(float(t), q, qt, x)

    def _compute_compiled(self, t, q, qt, x) -> dict:
        fl = self.fl
        tt = self._tt
        tt[0] = t
        tt[1] = theta = float(fl.pitch(t)) if self.control else 0.0
        tt[2] = Tw = float(fl.winch(t)) if fl.i_drum is not None else 0.0
        b = np.empty((_ROWS, 3))
        S = np.empty((4, 10))
        bad = kernel_nb(q, qt, x, self._idx, self._refs, self._XY, self._M, self._PHI, self._sgn, self._body,
                        self._consts, self._sc, self._gc, tt, b, S)
        if bad:                                 # raise the pure module's error
            self.wind.wind.gust(t)
            self.wind.wind.shear_speed(b[6:16, 2])
        out = {"r_f": b[0], "A_f": b[1:4], "v_f": b[4], "omega_f": b[5]}
        if self.aero:
            F = b[46:56]
            out.update(points=b[6:16], aero=AeroResult(F, b[56:66], S[0], S[1], b[66:76], b[76:86], S[2], S[3]),
                       wind_points=b[16:26], point_forces=F, point_velocities=b[26:36],
                       body_force=b[36], aero_torque=b[37])
        if self.control:
            out.update(tau_f=b[39], xi_t=b[40], theta_d=theta)
        out["torque"] = b[38]
        if fl.i_drum is not None:
            f, df, e, ed, s, st = b[44:46].ravel().tolist()
            out.update(tension=f, tether_force=b[43], drum_force=df, winch_force=Tw, stretch=e,
                       stretch_rate=ed, s=s, s_t=st, r_com=b[41], v_com=b[42])
        return out

    def _compute_python(self, t, q, qt, x) -> dict:
        fl = self.fl
        ql = q.tolist()
        qtl = qt.tolist()
        i, ref = fl.i_f, self.ref_f
        rf = (ref[0] + ql[i], ref[1] + ql[i + 1], ref[2] + ql[i + 2])
        vf = (qtl[i], qtl[i + 1], qtl[i + 2])
        A, w = ep_kinematics(ref[3] + ql[i + 3], ref[4] + ql[i + 4], ref[5] + ql[i + 5], ref[6] + ql[i + 6],
                             qtl[i + 3], qtl[i + 4], qtl[i + 5], qtl[i + 6])
        a0, a1, a2, a3, a4, a5, a6, a7, a8 = A
        w0, w1, w2 = w
        out = {"r_f": np.array(rf), "A_f": np.array(A).reshape(3, 3), "v_f": np.array(vf), "omega_f": np.array(w)}
        tq0 = tq1 = tq2 = 0.0
        if self.aero:
            xl = x.tolist()
            P, VQ, VM, ES, EC = [], [], [], [], []
            for side in ("right", "left"):
                j, refw = self.i_w[side]
                B, ww = ep_kinematics(refw[3] + ql[j + 3], refw[4] + ql[j + 4], refw[5] + ql[j + 5],
                                      refw[6] + ql[j + 6], qtl[j + 3], qtl[j + 4], qtl[j + 5], qtl[j + 6])
                b0, b1, b2, b3, b4, b5, b6, b7, b8 = B
                o0, o1, o2 = ww
                rw0, rw1, rw2 = refw[0] + ql[j], refw[1] + ql[j + 1], refw[2] + ql[j + 2]
                vw0, vw1, vw2 = qtl[j], qtl[j + 1], qtl[j + 2]
                k = fl.i_q[side]
                XY, M, Phi, sgn = self.wt[side]
                qe = q[k:k + fl.N]
                zz = (M @ qe).tolist()
                zt = (Phi @ qt[k:k + fl.N]).tolist()
                for n in range(6):
                    ux, uy = XY[n]
                    uz = zz[n]
                    # omega x u (+ elastic rate along the wing-frame z)
                    dx = o1 * uz - o2 * uy
                    dy = o2 * ux - o0 * uz
                    dz = o0 * uy - o1 * ux + zt[n]
                    v = (vw0 + b0 * dx + b1 * dy + b2 * dz, vw1 + b3 * dx + b4 * dy + b5 * dz,
                         vw2 + b6 * dx + b7 * dy + b8 * dz)
                    if n < 3:
                        P.append((rw0 + b0 * ux + b1 * uy + b2 * uz, rw1 + b3 * ux + b4 * uy + b5 * uz,
                                  rw2 + b6 * ux + b7 * uy + b8 * uz))
                        VQ.append(v)
                        sl = zz[6 + n]
                        inv = 1.0 / _sqrt(1.0 + sl * sl)
                        es = (inv, 0.0, sl * inv)
                        if self.twist:
                            ec = (0.0, 1.0, zz[9 + n])
                            dd = ec[0] * es[0] + ec[1] * es[1] + ec[2] * es[2]
                            ec = (ec[0] - dd * es[0], ec[1] - dd * es[1], ec[2] - dd * es[2])
                            nn = _sqrt(ec[0] * ec[0] + ec[1] * ec[1] + ec[2] * ec[2])
                            ec = (ec[0] / nn, ec[1] / nn, ec[2] / nn)
                        else:
                            ec = (0.0, 1.0, 0.0)
                        ES.append((sgn * (b0 * es[0] + b1 * es[1] + b2 * es[2]), sgn * (b3 * es[0] + b4 * es[1] + b5 * es[2]),
                                   sgn * (b6 * es[0] + b7 * es[1] + b8 * es[2])))
                        EC.append((sgn * (b0 * ec[0] + b1 * ec[1] + b2 * ec[2]), sgn * (b3 * ec[0] + b4 * ec[1] + b5 * ec[2]),
                                   sgn * (b6 * ec[0] + b7 * ec[1] + b8 * ec[2])))
                    else:
                        VM.append(v)
            bqc, bmc, bes, bec = self.body
            for n in range(4):
                px, py, pz = bqc[n]
                P.append((rf[0] + a0 * px + a1 * py + a2 * pz, rf[1] + a3 * px + a4 * py + a5 * pz,
                          rf[2] + a6 * px + a7 * py + a8 * pz))
                for src, dst in ((bqc[n], VQ), (bmc[n], VM)):
                    px, py, pz = src
                    dx, dy, dz = w1 * pz - w2 * py, w2 * px - w0 * pz, w0 * py - w1 * px
                    dst.append((vf[0] + a0 * dx + a1 * dy + a2 * dz, vf[1] + a3 * dx + a4 * dy + a5 * dz,
                                vf[2] + a6 * dx + a7 * dy + a8 * dz))
                for src, dst in ((bes[n], ES), (bec[n], EC)):
                    px, py, pz = src
                    dst.append((a0 * px + a1 * py + a2 * pz, a3 * px + a4 * py + a5 * pz, a6 * px + a7 * py + a8 * pz))
            fw = self.wind
            if fw.supported:
                g0, g1, g2 = fw.gust(t)
                W = [(g0, g1 - fw.shear_speed(p[2]), g2) for p in P]
            else:
                W = [tuple(r) for r in o_wind_velocity(fl.ks.options.wind, t, P)]
            R = []
            hr, om, um = self.half_rho, self.omega_filter, self.u_min
            for n in range(10):
                vq, vm, es, ec, wn = VQ[n], VM[n], ES[n], EC[n], W[n]
                area, C2, bC1, da, db, side, inv_b = self.consts[n]
                R.append(aero_point(vq[0] - wn[0], vq[1] - wn[1], vq[2] - wn[2], vm[0] - wn[0], vm[1] - wn[1],
                                    vm[2] - wn[2], es[0], es[1], es[2], ec[0], ec[1], ec[2],
                                    xl[3 * n], xl[3 * n + 1], xl[3 * n + 2],
                                    area, C2, bC1, da, db, side, inv_b, hr, om, um))
            Ra = np.array(R)
            F = Ra[:, 0:3]
            res = AeroResult(F, Ra[:, 3:6], Ra[:, 6], Ra[:, 7], Ra[:, 8:11], Ra[:, 11:14], Ra[:, 14], Ra[:, 15])
            bf0 = bf1 = bf2 = 0.0
            for n in range(6, 10):
                f = R[n]
                p = P[n]
                ar0, ar1, ar2 = p[0] - rf[0], p[1] - rf[1], p[2] - rf[2]
                bf0 += f[0]; bf1 += f[1]; bf2 += f[2]
                tq0 += ar1 * f[2] - ar2 * f[1]
                tq1 += ar2 * f[0] - ar0 * f[2]
                tq2 += ar0 * f[1] - ar1 * f[0]
            out.update(points=np.array(P), aero=res, wind_points=np.array(W), point_forces=F,
                       point_velocities=np.array(VQ), body_force=np.array((bf0, bf1, bf2)),
                       aero_torque=np.array((tq0, tq1, tq2)))
        if self.control:
            theta_d = float(fl.pitch(t))
            xi = x[fl.n_aero:fl.n_aero + 3].tolist()
            tau, xi_t = self.pid.torque_and_rate(A, w, xi, theta_d)
            out.update(tau_f=np.array(tau), xi_t=np.array(xi_t), theta_d=theta_d)
            tq0 += a0 * tau[0] + a1 * tau[1] + a2 * tau[2]
            tq1 += a3 * tau[0] + a4 * tau[1] + a5 * tau[2]
            tq2 += a6 * tau[0] + a7 * tau[1] + a8 * tau[2]
        out["torque"] = np.array((tq0, tq1, tq2))
        if fl.i_drum is not None:
            c0, c1, c2 = self.rc
            r = (rf[0] + a0 * c0 + a1 * c1 + a2 * c2, rf[1] + a3 * c0 + a4 * c1 + a5 * c2,
                 rf[2] + a6 * c0 + a7 * c1 + a8 * c2)
            dx, dy, dz = w1 * c2 - w2 * c1, w2 * c0 - w0 * c2, w0 * c1 - w1 * c0
            vv = (vf[0] + a0 * dx + a1 * dy + a2 * dz, vf[1] + a3 * dx + a4 * dy + a5 * dz,
                  vf[2] + a6 * dx + a7 * dy + a8 * dz)
            s, st = ql[fl.i_drum], qtl[fl.i_drum]
            f, e, edot, d = tether_law(r[0], r[1], r[2], vv[0], vv[1], vv[2], s, st, self.k_t, self.c_t)
            Tw = float(fl.winch(t))
            kf = -f / d
            out.update(tension=f, tether_force=np.array((kf * r[0], kf * r[1], kf * r[2])), drum_force=f - Tw,
                       winch_force=Tw, stretch=e, stretch_rate=edot, s=s, s_t=st, r_com=np.array(r),
                       v_com=np.array(vv))
        return out


def o_wind_velocity(wind, t, P):
    """The pure module's wind for a wind given as a function (not on the fast path)."""
    return np.asarray(wind.velocity(t, np.array(P))).tolist()


# -- compiled variant (numba, optional) ----------------------------------------------------------------
# The same arithmetic as FastFlight.compute, as one compiled function writing a flat buffer. Used when
# numba is importable (FastFlight(..., compiled=None) picks it) and the wind is the model's shear + gusts.

#: rows of the (86, 3) output: r_f 0, A_f 1-3, v_f 4, omega_f 5, points 6-15, wind 16-25, point velocities
#: 26-35, body force 36, aero torque 37, torque 38, tau_f 39, xi_t 40, r_com 41, v_com 42, tether force 43,
#: (tension, drum force, stretch) 44, (stretch rate, s, s_t) 45, aero force 46-55, state rate 56-65,
#: lift 66-75, drag 76-85; the (4, 10) output: alpha_qc, C_L, C_D, airspeed.
_ROWS = 86


def _kernel(q, qt, x, idx, refs, XY, M, PHI, sgn, body, consts, sc, gc, tt, out, S):
    """FlightLoads pass into ``out`` (86, 3) and ``S`` (4, 10) (layout: :data:`_ROWS`); returns 0, or 1 if a
    load point is at or below the ground (shear), 2 if t is outside the gust samples."""
    t, theta, Tw = tt[0], tt[1], tt[2]
    i = idx[0]
    i_drum = idx[5]
    n_aero = idx[6]
    control = idx[7]
    N = M.shape[2]
    A, w = _ep_nb(refs[0, 3] + q[i + 3], refs[0, 4] + q[i + 4], refs[0, 5] + q[i + 5], refs[0, 6] + q[i + 6],
                         qt[i + 3], qt[i + 4], qt[i + 5], qt[i + 6])
    a0, a1, a2, a3, a4, a5, a6, a7, a8 = A
    w0, w1, w2 = w
    rf0, rf1, rf2 = refs[0, 0] + q[i], refs[0, 1] + q[i + 1], refs[0, 2] + q[i + 2]
    vf0, vf1, vf2 = qt[i], qt[i + 1], qt[i + 2]
    out[0, 0], out[0, 1], out[0, 2] = rf0, rf1, rf2
    for k in range(9):
        out[1 + k // 3, k % 3] = A[k]
    out[4, 0], out[4, 1], out[4, 2] = vf0, vf1, vf2
    out[5, 0], out[5, 1], out[5, 2] = w0, w1, w2
    tq0 = 0.0
    tq1 = 0.0
    tq2 = 0.0
    bad = 0
    if n_aero > 0:
        P = np.empty((10, 3))
        VQ = np.empty((10, 3))
        VM = np.empty((10, 3))
        ES = np.empty((10, 3))
        EC = np.empty((10, 3))
        zz = np.empty(12)
        zt = np.empty(6)
        twist = sc[3] != 0.0
        for sd in range(2):
            j = idx[1 + 2 * sd]
            kq = idx[2 + 2 * sd]
            B, ww = _ep_nb(refs[1 + sd, 3] + q[j + 3], refs[1 + sd, 4] + q[j + 4], refs[1 + sd, 5] + q[j + 5],
                                  refs[1 + sd, 6] + q[j + 6], qt[j + 3], qt[j + 4], qt[j + 5], qt[j + 6])
            b0, b1, b2, b3, b4, b5, b6, b7, b8 = B
            o0, o1, o2 = ww
            rw0, rw1, rw2 = refs[1 + sd, 0] + q[j], refs[1 + sd, 1] + q[j + 1], refs[1 + sd, 2] + q[j + 2]
            vw0, vw1, vw2 = qt[j], qt[j + 1], qt[j + 2]
            for r in range(12):
                acc = 0.0
                for c in range(N):
                    acc += M[sd, r, c] * q[kq + c]
                zz[r] = acc
            for r in range(6):
                acc = 0.0
                for c in range(N):
                    acc += PHI[sd, r, c] * qt[kq + c]
                zt[r] = acc
            s_ = sgn[sd]
            for n in range(6):
                ux = XY[sd, n, 0]
                uy = XY[sd, n, 1]
                uz = zz[n]
                dx = o1 * uz - o2 * uy
                dy = o2 * ux - o0 * uz
                dz = o0 * uy - o1 * ux + zt[n]
                v0 = vw0 + b0 * dx + b1 * dy + b2 * dz
                v1 = vw1 + b3 * dx + b4 * dy + b5 * dz
                v2 = vw2 + b6 * dx + b7 * dy + b8 * dz
                if n < 3:
                    m = 3 * sd + n
                    P[m, 0] = rw0 + b0 * ux + b1 * uy + b2 * uz
                    P[m, 1] = rw1 + b3 * ux + b4 * uy + b5 * uz
                    P[m, 2] = rw2 + b6 * ux + b7 * uy + b8 * uz
                    VQ[m, 0], VQ[m, 1], VQ[m, 2] = v0, v1, v2
                    sl = zz[6 + n]
                    inv = 1.0 / np.sqrt(1.0 + sl * sl)
                    es0, es1, es2 = inv, 0.0, sl * inv
                    ec0, ec1, ec2 = 0.0, 1.0, 0.0
                    if twist:
                        ec2 = zz[9 + n]
                        dd = ec0 * es0 + ec1 * es1 + ec2 * es2
                        ec0, ec1, ec2 = ec0 - dd * es0, ec1 - dd * es1, ec2 - dd * es2
                        nn = np.sqrt(ec0 * ec0 + ec1 * ec1 + ec2 * ec2)
                        ec0, ec1, ec2 = ec0 / nn, ec1 / nn, ec2 / nn
                    ES[m, 0] = s_ * (b0 * es0 + b1 * es1 + b2 * es2)
                    ES[m, 1] = s_ * (b3 * es0 + b4 * es1 + b5 * es2)
                    ES[m, 2] = s_ * (b6 * es0 + b7 * es1 + b8 * es2)
                    EC[m, 0] = s_ * (b0 * ec0 + b1 * ec1 + b2 * ec2)
                    EC[m, 1] = s_ * (b3 * ec0 + b4 * ec1 + b5 * ec2)
                    EC[m, 2] = s_ * (b6 * ec0 + b7 * ec1 + b8 * ec2)
                else:
                    m = 3 * sd + n - 3
                    VM[m, 0], VM[m, 1], VM[m, 2] = v0, v1, v2
        for n in range(4):
            m = 6 + n
            px, py, pz = body[0, n, 0], body[0, n, 1], body[0, n, 2]
            P[m, 0] = rf0 + a0 * px + a1 * py + a2 * pz
            P[m, 1] = rf1 + a3 * px + a4 * py + a5 * pz
            P[m, 2] = rf2 + a6 * px + a7 * py + a8 * pz
            dx, dy, dz = w1 * pz - w2 * py, w2 * px - w0 * pz, w0 * py - w1 * px
            VQ[m, 0] = vf0 + a0 * dx + a1 * dy + a2 * dz
            VQ[m, 1] = vf1 + a3 * dx + a4 * dy + a5 * dz
            VQ[m, 2] = vf2 + a6 * dx + a7 * dy + a8 * dz
            px, py, pz = body[1, n, 0], body[1, n, 1], body[1, n, 2]
            dx, dy, dz = w1 * pz - w2 * py, w2 * px - w0 * pz, w0 * py - w1 * px
            VM[m, 0] = vf0 + a0 * dx + a1 * dy + a2 * dz
            VM[m, 1] = vf1 + a3 * dx + a4 * dy + a5 * dz
            VM[m, 2] = vf2 + a6 * dx + a7 * dy + a8 * dz
            px, py, pz = body[2, n, 0], body[2, n, 1], body[2, n, 2]
            ES[m, 0], ES[m, 1], ES[m, 2] = a0 * px + a1 * py + a2 * pz, a3 * px + a4 * py + a5 * pz, a6 * px + a7 * py + a8 * pz
            px, py, pz = body[3, n, 0], body[3, n, 1], body[3, n, 2]
            EC[m, 0], EC[m, 1], EC[m, 2] = a0 * px + a1 * py + a2 * pz, a3 * px + a4 * py + a5 * pz, a6 * px + a7 * py + a8 * pz
        hr, om, um = sc[0], sc[1], sc[2]
        g0 = 0.0
        g1 = 0.0
        g2 = 0.0
        if sc[23] != 0.0:                       # gust spline: one interval, Horner in dt
            u = (t - sc[24]) / sc[25]
            n_int = int(sc[26])
            if not (0.0 <= u <= n_int):
                return 2
            ii = min(int(u), n_int - 1)
            dt = t - (sc[24] + ii * sc[25])
            g0 = ((gc[ii, 0] * dt + gc[ii, 3]) * dt + gc[ii, 6]) * dt + gc[ii, 9]
            g1 = ((gc[ii, 1] * dt + gc[ii, 4]) * dt + gc[ii, 7]) * dt + gc[ii, 10]
            g2 = ((gc[ii, 2] * dt + gc[ii, 5]) * dt + gc[ii, 8]) * dt + gc[ii, 11]
        shear, coef, pexp, Uref = sc[4] != 0.0, sc[5], sc[6], sc[7]
        bf0 = 0.0
        bf1 = 0.0
        bf2 = 0.0
        for n in range(10):
            z = P[n, 2]
            if shear:
                if not z > 0.0:
                    bad = 1
                    sp = 0.0
                else:
                    sp = coef * z ** pexp
            else:
                sp = Uref
            wn0, wn1, wn2 = g0, g1 - sp, g2
            out[6 + n, 0], out[6 + n, 1], out[6 + n, 2] = P[n, 0], P[n, 1], P[n, 2]
            out[16 + n, 0], out[16 + n, 1], out[16 + n, 2] = wn0, wn1, wn2
            out[26 + n, 0], out[26 + n, 1], out[26 + n, 2] = VQ[n, 0], VQ[n, 1], VQ[n, 2]
            res = aero_point_nb(VQ[n, 0] - wn0, VQ[n, 1] - wn1, VQ[n, 2] - wn2, VM[n, 0] - wn0, VM[n, 1] - wn1,
                                VM[n, 2] - wn2, ES[n, 0], ES[n, 1], ES[n, 2], EC[n, 0], EC[n, 1], EC[n, 2],
                                x[3 * n], x[3 * n + 1], x[3 * n + 2], consts[n, 0], consts[n, 1], consts[n, 2],
                                consts[n, 3], consts[n, 4], consts[n, 5], consts[n, 6], hr, om, um)
            for k in range(3):
                out[46 + n, k] = res[k]
                out[56 + n, k] = res[3 + k]
                out[66 + n, k] = res[8 + k]
                out[76 + n, k] = res[11 + k]
            S[0, n], S[1, n], S[2, n], S[3, n] = res[6], res[7], res[14], res[15]
            if n >= 6:
                ar0, ar1, ar2 = P[n, 0] - rf0, P[n, 1] - rf1, P[n, 2] - rf2
                f0, f1, f2 = res[0], res[1], res[2]
                bf0 += f0
                bf1 += f1
                bf2 += f2
                tq0 += ar1 * f2 - ar2 * f1
                tq1 += ar2 * f0 - ar0 * f2
                tq2 += ar0 * f1 - ar1 * f0
        out[36, 0], out[36, 1], out[36, 2] = bf0, bf1, bf2
        out[37, 0], out[37, 1], out[37, 2] = tq0, tq1, tq2
    if control != 0:
        c, s = np.cos(theta), np.sin(theta)
        f10 = A[1] * 1.0 + A[4] * 0.0 + A[7] * 0.0
        f01 = A[0] * 0.0 + A[3] * c + A[6] * s
        f21 = A[2] * 0.0 + A[5] * c + A[8] * s
        f12 = A[1] * 0.0 + A[4] * (-s) + A[7] * c
        f02 = A[0] * 0.0 + A[3] * (-s) + A[6] * c
        f20 = A[2] * 1.0 + A[5] * 0.0 + A[8] * 0.0
        e0, e1, e2 = f21 - f12, f02 - f20, f10 - f01
        xi0, xi1, xi2 = x[n_aero], x[n_aero + 1], x[n_aero + 2]
        t0 = sc[13] * e0 - sc[16] * w0 + sc[19] * xi0
        t1 = sc[14] * e1 - sc[17] * w1 + sc[20] * xi1
        t2 = sc[15] * e2 - sc[18] * w2 + sc[21] * xi2
        k = sc[22]
        out[39, 0], out[39, 1], out[39, 2] = t0, t1, t2
        out[40, 0], out[40, 1], out[40, 2] = e0 - k * w0, e1 - k * w1, e2 - k * w2
        tq0 += a0 * t0 + a1 * t1 + a2 * t2
        tq1 += a3 * t0 + a4 * t1 + a5 * t2
        tq2 += a6 * t0 + a7 * t1 + a8 * t2
    out[38, 0], out[38, 1], out[38, 2] = tq0, tq1, tq2
    if i_drum >= 0:
        c0, c1, c2 = sc[10], sc[11], sc[12]
        r0 = rf0 + a0 * c0 + a1 * c1 + a2 * c2
        r1 = rf1 + a3 * c0 + a4 * c1 + a5 * c2
        r2 = rf2 + a6 * c0 + a7 * c1 + a8 * c2
        dx, dy, dz = w1 * c2 - w2 * c1, w2 * c0 - w0 * c2, w0 * c1 - w1 * c0
        vv0 = vf0 + a0 * dx + a1 * dy + a2 * dz
        vv1 = vf1 + a3 * dx + a4 * dy + a5 * dz
        vv2 = vf2 + a6 * dx + a7 * dy + a8 * dz
        s_, st = q[i_drum], qt[i_drum]
        f, e, edot, d = _tether_nb(r0, r1, r2, vv0, vv1, vv2, s_, st, sc[8], sc[9])
        kf = -f / d
        out[41, 0], out[41, 1], out[41, 2] = r0, r1, r2
        out[42, 0], out[42, 1], out[42, 2] = vv0, vv1, vv2
        out[43, 0], out[43, 1], out[43, 2] = kf * r0, kf * r1, kf * r2
        out[44, 0], out[44, 1], out[44, 2] = f, f - Tw, e
        out[45, 0], out[45, 1], out[45, 2] = edot, s_, st
    return bad


try:                                            # optional: compiled kernel
    import numba as _numba
except ImportError:                             # pragma: no cover - numba missing
    _numba = None
    kernel_nb = None
else:
    _ep_nb = _numba.njit(cache=True)(ep_kinematics)
    _tether_nb = _numba.njit(cache=True)(tether_law)
    aero_point_nb = _numba.njit(cache=True)(aero_point)
    kernel_nb = _numba.njit(cache=True)(_kernel)
