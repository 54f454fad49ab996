"""The flight's sampler: the converged state of a step -> channel columns and scene arrays.

Entry point: :class:`FlightSampler` (``FlightSampler(ks, ...)``; called after every converged step that is a sample;
its columns are the channels of :mod:`kite_exudyn.channels`, its scene arrays what the recording draws).

Power (paper eq. 36 and the attitude power of Section V): ``p_tether_W`` = tether tension at the kite x
reel-out speed (the paper's |f_T| r theta_dot), ``p_attitude_W`` = -tau_c . omega_f, ``p_net_W`` their sum;
the ``e_*_J`` energies are running trapezoidal integrals of the sampled powers.
"""

from __future__ import annotations



import numpy as np


from ..actuation import AXES, SurfaceActuation
from ..aero import LOAD_POINT_NAMES
from .assembly import KiteSystem
from ..attached_flow import alpha_warning
from ..frames import ep_kinematics, euler_from_dcm
from ..params import SURFACE_NAMES
from .blueprint import control_surface_vertices_m
from ..validity import WingValidityMonitor
from ..wind import Wind
from ..engine import load_exudyn
from optim.pointmass3d import flown_bank_alpha

__all__ = ["FlightSampler", "ENERGIES", "Diverged"]

# runaway limits of the divergence check (far outside any flight of the model: the planned cycle stays below
# 60 m/s and 3 rad/s, the wing's elastic coordinates below 1 m)
MAX_SPEED_M_S = 300.0
MAX_RATE_RAD_S = 200.0
MAX_ELASTIC_M = 50.0


class Diverged(Exception):
    """A sample failed the divergence check (message names the state)."""


#: power channel -> its running energy channel
ENERGIES = {"p_net_W": "e_net_J", "p_tether_W": "e_tether_J", "p_attitude_W": "e_attitude_J"}


class FlightSampler:
    """Gathers channels (and the 3-D scene) at the converged state of a step.

    :meth:`record` keeps what only the live system knows (the flight loads' pass of the step's last Newton
    residual, which is at exactly the converged state; the ODE2 coordinates; Exudyn's kinetic energies);
    :meth:`take` turns a batch of records into channel columns and scene arrays with vectorised numpy.
    """

    def __init__(self, ks: KiteSystem, wind: Wind, actuation: SurfaceActuation | None = None, probe=None):
        exu = load_exudyn()
        self.ks, self.wind = ks, wind
        self.actuation = actuation                       # surfaces mode: its commands, rates and allocation
        self.probe = probe                               # the caller's channels (kite_exudyn.flight.extension)
        self.fl = ks.flight
        self._O = exu.OutputVariableType
        self.g = ks.model.environment.gravity_m_s2
        mbs = ks.mbs
        self.iq = {s: mbs.GetNodeODE2Index(wb.node_modal) for s, wb in ks.wings.items()}
        self.tip = {s: wb.tip_shape for s, wb in ks.wings.items()}      # upward deflection at WingBody.tip_node
        self.K = {s: wb.plate.K_e for s, wb in ks.wings.items()}
        self.wing_ref = {s: (mbs.GetNodeODE2Index(wb.node_ref),
                             np.asarray(mbs.GetNodeParameter(wb.node_ref, "referenceCoordinates"), float))
                         for s, wb in ks.wings.items()}
        self.validity = WingValidityMonitor.of(ks)       # linear-validity monitor (kite_exudyn.validity)
        self.warning: str | None = None                  # its warning line, set once: the first sample out of range
        aero = ks.model.aerodynamics                     # the angle-of-attack monitor (kite_exudyn.attached_flow)
        self.alpha_limit_rad, self.stall = float(aero.alpha_attached_max_rad), aero.stall
        self.alpha_warning: str | None = None            # its warning line, set once
        self.grid = {}
        for side, wb in ks.wings.items():
            xy = wb.mesh_xy[wb.grid_nodes.ravel()]
            self.grid[side] = (np.column_stack([xy, np.zeros(len(xy))]), wb.plate.basis.values(xy[:, 0], xy[:, 1]))
        self._t, self._ws, self._q, self._kin, self._act, self._ext = [], [], [], [], [], []

    def record(self, t: float) -> None:
        """Keep the sample of the converged state at time t (a few microseconds)."""
        fl, mbs, O = self.fl, self.ks.mbs, self._O
        self._t.append(t)
        self._ws.append(fl.snapshot())
        self._q.append(mbs.systemData.GetODE2Coordinates())
        kin = mbs.GetObjectOutputBody(self.ks.body_fuselage, O.KineticEnergy, localPosition=[0.0, 0.0, 0.0])
        pot = 0.0
        for wb in self.ks.wings.values():
            kin += mbs.GetObjectOutputBody(wb.obj, O.KineticEnergy, localPosition=[0.0, 0.0, 0.0])
            pot += wb.plate.mass_kg * mbs.GetMarkerOutput(wb.marker_com, O.Position)[2]
        self._kin.append((kin, pot))
        if self.actuation is not None:
            self._act.append(self.actuation.sample())
        if self.probe is not None:
            self._ext.append(self.probe(t))

    def take(self):
        """Pop the recorded samples: (channels {name: array}, scene dict of arrays), or ({}, None)."""
        if not self._t:
            return {}, None
        t = np.array(self._t)
        lp = self.fl.passes(np.array(self._ws))
        Q = np.array(self._q)
        kin = np.array(self._kin)
        act, ext = self._act, self._ext
        self._t, self._ws, self._q, self._kin, self._act, self._ext = [], [], [], [], [], []
        N, g = self.fl.N, self.g
        qe = {s: Q[:, i:i + N] for s, i in self.iq.items()}
        A_w, r_w = {}, {}                                # wing frames (F_a) and origins at each sample
        for side in ("right", "left"):
            j, refw = self.wing_ref[side]
            A_w[side] = np.array([ep_kinematics(*(refw[3:] + q[j + 3:j + 7]), 0.0, 0.0, 0.0, 0.0)[0]
                                  for q in Q]).reshape(-1, 3, 3)
            r_w[side] = refw[:3] + Q[:, j:j + 3]
        roll, pitch, yaw = euler_from_dcm(lp.A_f.swapaxes(-1, -2))
        ch = {"time_s": t, "r_x_m": lp.r_f[:, 0], "r_y_m": lp.r_f[:, 1], "r_z_m": lp.r_f[:, 2],
              "v_x_m_s": lp.v_f[:, 0], "v_y_m_s": lp.v_f[:, 1], "v_z_m_s": lp.v_f[:, 2],
              "roll_rad": roll, "pitch_rad": pitch, "yaw_rad": yaw, "pitch_desired_rad": lp.theta_d,
              "wingtip_deflection_m": qe["right"] @ self.tip["right"],
              "left_wingtip_deflection_m": qe["left"] @ self.tip["left"]}
        res = lp.aero
        for k, name in enumerate(LOAD_POINT_NAMES):
            ch[f"alpha_{name}_rad"] = res.alpha_qc_rad[:, k]
        ratio, slope = self.validity.deflection_and_slope(qe)
        ch.update(wing_deflection_ratio=ratio, wing_slope_rad=slope,
                  wing_load_N=self.validity.wing_load_N(A_w, res.force_N))
        if self.warning is None:
            self.warning = self.validity.warning(t, ratio, qe)
        if self.alpha_warning is None:
            self.alpha_warning = alpha_warning(t, ch, self.alpha_limit_rad, self.stall)
        wind = np.array([self.wind.velocity(tk, r[None, :])[0] for tk, r in zip(t, lp.r_com)])
        v_rel = lp.v_com - wind
        ch["roll_desired_rad"], ch["yaw_desired_rad"] = lp.roll_d, lp.yaw_d
        ch["bank_rad"] = flown_bank_alpha(lp.A_f.swapaxes(-1, -2), v_rel)[0]
        if lp.C_da is not None:
            ch["bank_desired_rad"] = flown_bank_alpha(lp.C_da, v_rel)[0]
        p_t = lp.tension * lp.s_t
        p_c = np.einsum("ij,ij->i", lp.tau_f, lp.omega_f)
        ch.update(wind_x_m_s=wind[:, 0], wind_y_m_s=wind[:, 1], wind_z_m_s=wind[:, 2],
                  airspeed_m_s=np.linalg.norm(lp.v_com - wind, axis=1),
                  tension_N=lp.tension, winch_force_N=lp.winch_force, reel_out_speed_m_s=lp.s_t,
                  tether_length_m=lp.s, p_tether_W=p_t, p_attitude_W=-p_c, p_net_W=p_t - p_c,
                  # energy balance: power of every load on the kite, and its mechanical energy (kinetic from
                  # Exudyn, wing strain 1/2 q^T K_e q, gravity m g z of the fuselage and the deformed wings)
                  p_aero_W=np.einsum("nij,nij->n", res.force_N, lp.point_velocities),
                  p_tether_kite_W=np.einsum("ij,ij->i", lp.tether_force, lp.v_com), p_control_W=p_c,
                  e_mech_J=kin[:, 0] + g * (kin[:, 1] + self.ks.model.fuselage_mass_kg * lp.r_f[:, 2])
                  + sum(0.5 * np.einsum("ni,ij,nj->n", qe[s], self.K[s], qe[s]) for s in qe))
        # attitude error: the angle of C_fd = C_fa C_da^T, from its trace
        tr = np.einsum("nji,nij->n", lp.A_f, lp.C_da)
        ch["attitude_error_rad"] = np.arccos(np.clip(0.5 * (tr - 1.0), -1.0, 1.0))
        if self.actuation is not None:
            for j, name in enumerate(SURFACE_NAMES):
                ch[f"delta_{name}_rad"] = lp.deflections[:, j]
            for i, ax in enumerate(AXES):
                ch[f"tau_demand_{ax}_N_m"] = lp.tau_demand[:, i]
            for key in act[0]:
                ch[key] = np.array([a[key] for a in act])
        if ext:                                          # the probe's channels, after the flight's own
            ch.update({key: np.array([e[key] for e in ext], float) for key in ext[0] if key not in ch})
        cols = {k: np.asarray(v, dtype=float) for k, v in ch.items()}
        scene = {"fuselage_position": lp.r_f, "C_af": lp.A_f, "load_points": lp.points, "lift_N": res.lift_N,
                 "drag_N": res.drag_N, "wind_at_kite_m_s": wind, "tether_end": lp.r_com,
                 "wing_vertices": {}, "wing_vertices_undeformed": {}}
        if self.actuation is not None:
            scene["surface_vertices"] = control_surface_vertices_m(self.ks.model, lp.deflections)
        for side in ("right", "left"):
            X0, Phi = self.grid[side]
            U = np.broadcast_to(X0, (len(t),) + X0.shape).copy()
            U[:, :, 2] = qe[side] @ Phi.T
            scene["wing_vertices"][side] = r_w[side][:, None, :] + np.einsum("nij,nvj->nvi", A_w[side], U)
            scene["wing_vertices_undeformed"][side] = r_w[side][:, None, :] + np.einsum("nij,vj->nvi", A_w[side], X0)
        return cols, scene

    def check(self, t: float) -> None:
        """Raise :class:`Diverged` on a non-finite or runaway state (every sample; the solver itself fails on
        NaN loads)."""
        ks = self.ks
        sd = ks.mbs.systemData
        for name, vec in (("ODE2 coordinates", sd.GetODE2Coordinates()), ("ODE2 velocities", sd.GetODE2Coordinates_t()),
                          ("aerodynamic/controller states", sd.GetODE1Coordinates())):
            if not np.all(np.isfinite(vec)):
                bad = int(np.flatnonzero(~np.isfinite(vec))[0])
                raise Diverged(f"NaN/inf in {name} (index {bad}) at t = {t:.4f} s")
        r, v, w = self.fl.last_fuselage()
        if not r[2] > 0:
            raise Diverged(f"kiteplane hit the ground (z = {r[2]:.2f} m) at t = {t:.4f} s")
        if np.linalg.norm(v) > MAX_SPEED_M_S:
            raise Diverged(f"fuselage speed {np.linalg.norm(v):.1f} m/s > {MAX_SPEED_M_S:g} m/s at t = {t:.4f} s")
        if np.max(np.abs(w)) > MAX_RATE_RAD_S:
            raise Diverged(f"fuselage angular rate {np.max(np.abs(w)):.1f} rad/s > {MAX_RATE_RAD_S:g} rad/s "
                        f"at t = {t:.4f} s")
        q = sd.GetODE2Coordinates()
        for side, i in self.iq.items():
            qe = np.max(np.abs(q[i:i + self.fl.N]))
            if qe > MAX_ELASTIC_M:
                raise Diverged(f"{side} wing elastic coordinate |q_e| = {qe:.3g} m > {MAX_ELASTIC_M:g} m at t = {t:.4f} s")

    def diagnose(self, t: float) -> str:
        """Name the first non-finite state or load at the failing step (for the divergence message)."""
        fl = self.fl
        sd = self.ks.mbs.systemData
        q, qt, x = (np.asarray(v) for v in (sd.GetODE2Coordinates(), sd.GetODE2Coordinates_t(), sd.GetODE1Coordinates()))
        for name, vec in (("ODE2 coordinates", q), ("ODE2 velocities", qt), ("aerodynamic/controller states", x)):
            if not np.all(np.isfinite(vec)):
                return f"NaN/inf in {name} (index {int(np.flatnonzero(~np.isfinite(vec))[0])})"
        try:
            out = fl.evaluate(t, q, qt, x)
        except Exception as exc:   # a law raised (e.g. the wind outside its range)
            return f"load evaluation raised {type(exc).__name__}: {exc}"
        if out.point_forces is not None:
            bad = ~np.all(np.isfinite(out.point_forces), axis=1)
            if bad.any():
                return f"NaN/inf aerodynamic force at load point {LOAD_POINT_NAMES[int(np.flatnonzero(bad)[0])]}"
        for key in ("torque", "tether_force"):
            val = getattr(out, key)
            if val is not None and not np.all(np.isfinite(val)):
                return f"NaN/inf {key.replace('_', ' ')}"
        return "Newton iteration did not converge (no NaN found in states or loads)"
