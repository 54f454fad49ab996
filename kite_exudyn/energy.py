"""The paper's closed-form energies (SPEC §3, §5), evaluated from a state — pure numpy, no Exudyn.

Entry points: :func:`wing_kinetic_energy`, :func:`wing_mass_matrix`, :func:`wing_strain_energy`,
:func:`wing_gravity_potential`, :func:`fuselage_kinetic_energy`, :func:`fuselage_gravity_potential`,
:func:`tether_energies`, and :func:`kite_energies` which takes a :class:`KiteState` and sums them.

These are written from the paper's expressions (SPEC §3: T = 1/2 nu^T M nu with the block matrix of
H, G, F, I_r, c), independently of Exudyn's FFRF formulation, so comparing the two catches errors in
either. Frames: ``C_ar`` maps wing-frame components to F_a (= C_ra^T); ``omega_r`` is the wing frame's
angular velocity resolved in F_r; ``q``, ``q_t`` the elastic coordinates and their rates.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .frames import skew
from .plate import PlateMatrices
from .tether import stretch, tether_energy

__all__ = ["running_trapezoid", "wing_mass_matrix", "wing_kinetic_energy", "wing_strain_energy", "wing_gravity_potential",
           "fuselage_kinetic_energy", "fuselage_gravity_potential", "tether_energies", "WingState",
           "KiteState", "kite_energies"]

_E3 = np.array([0.0, 0.0, 1.0])


def wing_mass_matrix(pm: PlateMatrices, C_ar: np.ndarray, q: np.ndarray) -> np.ndarray:
    """M(q) of SPEC §3 for nu = [r_dot_a; omega_r; q_dot] (3 + 3 + N square, kg / kg m / kg m^2).

    M = [[m 1, -C_ar c^x, C_ar 1_3 H], [., I_r, G], [., ., F]], c = c(q), I_r = I_r(q).
    """
    N = pm.basis.size
    M = np.zeros((6 + N, 6 + N))
    c = pm.first_moment(q)
    M[:3, :3] = pm.mass_kg * np.eye(3)
    M[:3, 3:6] = -C_ar @ skew(c)
    M[:3, 6:] = C_ar @ np.outer(_E3, pm.H)
    M[3:6, 3:6] = pm.second_moment(q)
    M[3:6, 6:] = pm.G
    M[6:, 6:] = pm.F
    M[3:6, :3] = M[:3, 3:6].T
    M[6:, :3] = M[:3, 6:].T
    M[6:, 3:6] = M[3:6, 6:].T
    return M


def wing_kinetic_energy(pm: PlateMatrices, C_ar, v_a, omega_r, q, q_t) -> float:
    """T = 1/2 nu^T M(q) nu (J), SPEC §3."""
    nu = np.concatenate([v_a, omega_r, q_t])
    return 0.5 * nu @ wing_mass_matrix(pm, np.asarray(C_ar), np.asarray(q)) @ nu


def wing_strain_energy(pm: PlateMatrices, q) -> float:
    """V = 1/2 q^T K_e q (J)."""
    return pm.strain_energy(q)


def wing_gravity_potential(pm: PlateMatrices, r_a, C_ar, q, g: float) -> float:
    """U_g = m g 1_3^T (r_ra + C_ar r_cm(q)) with the deformed centre of mass r_cm = c(q)/m (J)."""
    return g * (pm.mass_kg * r_a[2] + (np.asarray(C_ar) @ pm.first_moment(q))[2])


def fuselage_kinetic_energy(mass_kg: float, J_f: np.ndarray, v_a, omega_f) -> float:
    """T = 1/2 (m v^T v + omega^T J omega) (J), centre of mass at the node."""
    v, w = np.asarray(v_a), np.asarray(omega_f)
    return 0.5 * (mass_kg * v @ v + w @ J_f @ w)


def fuselage_gravity_potential(mass_kg: float, r_a, g: float) -> float:
    return mass_kg * g * float(r_a[2])


def tether_energies(r_com_a, v_com_a, s: float, s_t: float, tether) -> dict[str, float]:
    """Stored tether energy: strain 1/2 k e^2 while taut (k e > 0), drum kinetic 1/2 m_t s_t^2 (J)."""
    en = tether_energy(stretch(r_com_a, s), 0.0, s_t, tether)
    return {"tether_strain": en.strain_J, "tether_kinetic": en.drum_kinetic_J}


@dataclass
class WingState:
    r_a: np.ndarray
    C_ar: np.ndarray
    v_a: np.ndarray
    omega_r: np.ndarray
    q: np.ndarray
    q_t: np.ndarray


@dataclass
class KiteState:
    """A mechanical state: fuselage pose/rates, both wings, and the tether drum (optional)."""

    r_f: np.ndarray
    C_af: np.ndarray
    v_f: np.ndarray
    omega_f: np.ndarray
    wings: dict[str, WingState]
    drum: tuple[float, float] | None = None
    r_com: np.ndarray | None = None
    v_com: np.ndarray | None = None


def kite_energies(model, plates: dict[str, PlateMatrices], J_f: np.ndarray, st: KiteState) -> dict[str, float]:
    """Every energy component of the kiteplane (J) and their sum ``total``, from the paper's forms."""
    g = model.environment.gravity_m_s2
    m_f = model.fuselage_mass_kg
    out = {"fuselage_kinetic": fuselage_kinetic_energy(m_f, J_f, st.v_f, st.omega_f),
           "fuselage_gravity": fuselage_gravity_potential(m_f, st.r_f, g)}
    for side, ws in st.wings.items():
        pm = plates[side]
        out[f"wing_{side}_kinetic"] = wing_kinetic_energy(pm, ws.C_ar, ws.v_a, ws.omega_r, ws.q, ws.q_t)
        out[f"wing_{side}_strain"] = wing_strain_energy(pm, ws.q)
        out[f"wing_{side}_gravity"] = wing_gravity_potential(pm, ws.r_a, ws.C_ar, ws.q, g)
    if st.drum is not None:
        out.update(tether_energies(st.r_com, st.v_com, st.drum[0], st.drum[1], model.tether))
    out["total"] = sum(out.values())
    return out


def running_trapezoid(t: np.ndarray, p: np.ndarray, e0: float = 0.0, t0=None, p0=None) -> np.ndarray:
    """Running trapezoidal integral of samples ``p`` at times ``t`` (e.g. W, s -> J), from ``e0``; with ``(t0, p0)``
    the last sample of a previous batch it continues that batch (the first interval is [t0, t[0]], and the
    result has one value per sample of this batch)."""
    if t0 is not None:
        t = np.concatenate([[t0], t])
        p = np.concatenate([[p0], p])
    inc = np.concatenate([[0.0], np.cumsum(0.5 * (p[1:] + p[:-1]) * np.diff(t))]) + e0
    return inc[1:] if t0 is not None else inc
