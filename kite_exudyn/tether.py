"""Lumped-mass elastic tether and winch drum (SPEC §5, paper §IV): tension, drum dynamics, energy.

Entry points: :func:`tension`, :func:`stretch`, :func:`stretch_rate`, :func:`force_on_kite`,
:func:`drum_acceleration`, :func:`tether_energy` (-> :class:`TetherEnergy`), :func:`winch_power`,
:func:`winch_torque`.

Drum coordinate s (reeled-out length, m), kite distance L = |r_kite| (winch at the origin of F_a),
stretch e = L - s (m). The tether is a Kelvin-Voigt spring-damper that never pushes:

    f = max(0, k_t e + c_t de/dt)                       (N, pulls the kite toward the winch)
    m_t d^2s/dt^2 = f - T_w                             (drum, T_w >= 0 the winch force)

With the kite held still (dL/dt = 0, de/dt = -ds/dt) this is SPEC's m_t ë + c_t ė + k_t e = T_w.
Reel-out speed = ds/dt; generator power T_w ds/dt; winch torque T_w r_drum.

Energy (exact identity, tested): the power of the tether force on the kite, f dL/dt =
f (de/dt + ds/dt), splits into generator power T_w ds/dt + d/dt(1/2 m_t (ds/dt)^2) (drum kinetic)
+ f de/dt, and f de/dt = d/dt V + P_diss with the strain energy V = 1/2 k_t max(e, 0)^2 and the
dissipated power P_diss = f de/dt - k_t max(e, 0) de/dt. While taut (e >= 0, f = k_t e + c_t ė)
P_diss = c_t ė^2; when the damper alone would push (e > 0, f = 0) the released strain is
dissipated (P_diss = -k_t e ė > 0); when slack (e < 0) V = 0 and P_diss = f ė >= 0. P_diss >= 0.
"""

from __future__ import annotations

from typing import NamedTuple

import math

import numpy as np

from .compiled import jit

__all__ = ["tension_law", "kite_tether_law", "tension", "stretch", "stretch_rate", "force_on_kite",
           "drum_acceleration", "TetherEnergy", "tether_energy", "dissipated_power", "winch_power", "winch_torque",
           "radial_speed_m_s", "radial_power_W"]


@jit
def tension_law(e_m, edot_m_s, k_N_m, c_N_s_m):
    """tension_law(e, ė, k_t, c_t) -> f = max(0, k_t e + c_t ė) (N): the tether law, written once."""
    f = k_N_m * e_m + c_N_s_m * edot_m_s
    return f if f > 0.0 else 0.0


@jit
def kite_tether_law(r0, r1, r2, v0, v1, v2, s_m, sdot_m_s, k_N_m, c_N_s_m):
    """kite_tether_law(r (3 floats), v (3 floats), s, ṡ, k_t, c_t) -> (f, e, ė, L) for the kite end at r
    with velocity v (F_a, winch at the origin): L = |r|, e = L - s, ė = r.v/L - ṡ, f = :func:`tension_law`."""
    L = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
    e = L - s_m
    edot = (r0 * v0 + r1 * v1 + r2 * v2) / L - sdot_m_s
    return tension_law(e, edot, k_N_m, c_N_s_m), e, edot, L


def tension(e_m, edot_m_s, tether):
    """tension(e_m, edot_m_s, tether) -> f = max(0, k_t e + c_t ė) (N), never negative (elementwise)."""
    e, ed = np.broadcast_arrays(np.asarray(e_m, dtype=float), np.asarray(edot_m_s, dtype=float))
    k, c = float(tether.stiffness_N_m), float(tether.damping_N_s_m)
    f = np.array([tension_law(float(a), float(b), k, c) for a, b in zip(e.ravel(), ed.ravel())]).reshape(e.shape)
    return float(f) if f.ndim == 0 else f


def stretch(r_kite_m, s_m) -> float:
    """stretch(r_kite_m (3,), s_m) -> e = |r_kite| - s (m)."""
    return float(np.linalg.norm(r_kite_m)) - float(s_m)


def stretch_rate(r_kite_m, v_kite_m_s, sdot_m_s) -> float:
    """stretch_rate(r_kite_m, v_kite_m_s, sdot_m_s) -> de/dt = r.v / |r| - ds/dt (m/s)."""
    r = np.asarray(r_kite_m, dtype=float)
    return float(np.dot(r, v_kite_m_s)) / float(np.linalg.norm(r)) - float(sdot_m_s)


def force_on_kite(r_kite_m, v_kite_m_s, s_m, sdot_m_s, tether):
    """force_on_kite(r_kite_m, v_kite_m_s, s_m, sdot_m_s, tether) -> (f_vec (3,) N in F_a, f N).

    f_vec = -f r/|r|: along the tether toward the winch at the origin.
    """
    r = np.asarray(r_kite_m, dtype=float)
    v = np.asarray(v_kite_m_s, dtype=float)
    f, _, _, L = kite_tether_law(*(float(a) for a in r), *(float(a) for a in v), float(s_m), float(sdot_m_s),
                                 float(tether.stiffness_N_m), float(tether.damping_N_s_m))
    return (-f / L) * r, f


def drum_acceleration(tension_N, winch_force_N, tether):
    """drum_acceleration(tension_N, winch_force_N, tether) -> d^2s/dt^2 = (f - T_w) / m_t (m/s^2)."""
    return (tension_N - winch_force_N) / tether.mass_kg


class TetherEnergy(NamedTuple):
    """Energies (J) and the dissipated power (W) of the tether/drum at one instant."""

    strain_J: float        #: 1/2 k_t max(e, 0)^2
    drum_kinetic_J: float  #: 1/2 m_t (ds/dt)^2
    dissipated_W: float    #: P_diss >= 0 (c_t ė^2 while taut)


def dissipated_power(e_m, edot_m_s, tether):
    """dissipated_power(e_m, edot_m_s, tether) -> P_diss = f ė - k_t max(e,0) ė (W), >= 0."""
    e = np.asarray(e_m, dtype=float)
    ed = np.asarray(edot_m_s, dtype=float)
    f = tension(e, ed, tether)
    p = (f - tether.stiffness_N_m * np.maximum(e, 0.0)) * ed
    return float(p) if p.ndim == 0 else p


def tether_energy(e_m, edot_m_s, sdot_m_s, tether) -> TetherEnergy:
    """tether_energy(e_m, edot_m_s, sdot_m_s, tether) -> TetherEnergy(strain_J, drum_kinetic_J, dissipated_W)."""
    ep = max(float(e_m), 0.0)
    return TetherEnergy(0.5 * tether.stiffness_N_m * ep * ep, 0.5 * tether.mass_kg * float(sdot_m_s) ** 2,
                        dissipated_power(float(e_m), float(edot_m_s), tether))


def winch_power(winch_force_N, sdot_m_s):
    """winch_power(T_w, sdot) -> generator power T_w ds/dt (W), positive while reeling out."""
    return winch_force_N * sdot_m_s


def winch_torque(winch_force_N, tether):
    """winch_torque(T_w, tether) -> drum torque T_w r_drum (N m)."""
    return winch_force_N * tether.drum_radius_m


def radial_speed_m_s(r_m, v_m_s):
    """d|r|/dt = r . v / |r| (m/s, reel-out positive) of positions ``r_m`` and velocities ``v_m_s`` (..., n): the
    reel-out speed of a straight tether from the winch at the origin (n = 2 in the paper's plane, 3 in space)."""
    r, v = np.asarray(r_m, dtype=float), np.asarray(v_m_s, dtype=float)
    return np.sum(r * v, axis=-1) / np.sqrt(np.sum(r * r, axis=-1))


def radial_power_W(tension_N, r_m, v_m_s):
    """P = T d|r|/dt (W): the tether power of a point-mass kite, the integrand of the net energy (SPEC §7, paper
    eq. 36 with the tether straight)."""
    return np.asarray(tension_N, dtype=float) * radial_speed_m_s(r_m, v_m_s)

