"""Cross-validation of the Exudyn assembly against the paper's analytic model (SPEC §3, §4).

Entry points: :func:`run_checks` (model -> :class:`ValidationReport`), :func:`run_validation` (checks +
run folder; the ``kite-exudyn validate`` command is :mod:`kite_exudyn.commands.validate`). The checks:

- ``energy_random_states``: at >= 100 random states (positions, arbitrary attitudes, near-180-deg
  rotations included, velocities, elastic coordinates and rates) the paper's closed-form energies
  (:mod:`kite_exudyn.energy`) equal Exudyn's own (KineticEnergy output, its stored stiffness, its
  mass-weighted wing markers) — worst relative difference over all components.
- ``conservation_drift``: free flight + free vibration with gravity, no aerodynamics/damping/control/
  tether: |E(t) - E(0)| max over the run relative to the initial kinetic + strain energy, at a step that
  resolves the excited wing modes (:func:`conservation_step_s`: the model's step / 10 for the paper's clamp,
  / 3 for the root clamp; 5000 steps); ``conservation_order``: the observed convergence order of the drift when
  the step is halved twice (generalized-alpha is second order).
- ``clamped_wing_frequencies``: Exudyn's eigen-solver on each wing with every other coordinate held vs
  scipy ``eigh(K_e, M_e)``, for the model's ``wing.clamp`` reading.
- ``free_free_frequencies``: the assembled, jointed kiteplane's free-free frequencies from Exudyn
  (constraint null-space projection) vs an independent numpy linearisation by the paper's null-space
  method (SPEC §4: nu = Upsilon nu_hat; mass S^T M S from the closed-form M blocks).
- plate level, for both clamp readings (SPEC "Wing clamp: two readings"; no Exudyn):
  ``plate_same_space_<reading>``: :mod:`kite_exudyn.plate`'s frequencies vs :func:`cfff_plate_frequencies_hz`
  in the same Ritz space (an independent Legendre basis and Gauss quadrature: equal up to round-off);
  ``plate_converged_<reading>``: the model's basis's first frequency vs a converged independent solve
  (the paper's 3 x 3 basis: +0.31 % for the paper's clamp, +1.4 % for the root's). The report's
  ``wing_clamp`` and ``wing_readings`` entries carry, per reading, the frequencies, the clamp-to-free-edge
  length and the load per wing at which the linear strip is 10 % off (:mod:`kite_exudyn.elastica`); ``linear_range``
  repeats the latter for the model's own reading next to a reference load per wing (half the tension bound).
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import scipy.linalg

from ..flight.assembly import BuildOptions, build, fuselage_inertia

from ..flight.system_state import engine_energies, get_state, set_state
from ..elastica import linear_limit_load_N, wing_strip
from ..energy import KiteState, WingState, kite_energies, wing_mass_matrix
from ..errors import ChecksFailed
from ..frames import skew
from ..params import Model
from ..plate import clamped_frequencies_hz, wing_layout, wing_matrices
from .recording import ValidationRecorder
from ..runs import RunResult, new_run, provenance
from ..engine import exudyn_quiet, load_exudyn

__all__ = ["Check", "ValidationReport", "ValidationRun", "run_checks", "run_validation", "free_free_reference_hz",
           "cfff_plate_frequencies_hz", "conservation_step_s", "CONSERVATION_OMEGA_H",
           "check_plate_readings"]


@dataclass
class Check:
    name: str
    passed: bool
    value: float
    tolerance: float
    unit: str
    detail: str = ""


@dataclass
class ValidationReport:
    """The outcome of :func:`run_checks`: one :class:`Check` per cross-validation (module docstring), the wing's
    parameters and clamped frequencies (Hz), and ``extra`` (both clamp readings, linear range, free-free
    frequencies, conservation drifts). ``passed`` only when every check passed; ``table()`` is what
    ``kite-exudyn validate`` prints; ``to_json()`` its ``validation.json``.

    >>> ok = Check("energy_random_states", True, 1.4e-15, 1e-9, "relative")
    >>> bad = Check("conservation_order", False, 1.2, 1.8, "observed order (>=)")
    >>> report = ValidationReport([ok], wing={}, wing_frequencies_hz=[21.59, 25.41])
    >>> report.passed, ValidationReport([ok, bad], {}, []).passed
    (True, False)
    >>> print(report.table())
    check                 value      tolerance  unit      result
    --------------------  ---------  ---------  --------  ------
    energy_random_states  1.400e-15  1.0e-09    relative  pass
    <BLANKLINE>
    wing clamp: '?'; clamped wing frequencies (Hz): 21.59, 25.41
    all checks passed
    """

    checks: list[Check]
    wing: dict
    wing_frequencies_hz: list[float]
    extra: dict = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.checks)

    def to_json(self) -> dict:
        return {"passed": self.passed, "checks": [asdict(c) for c in self.checks], "wing": self.wing,
                "wing_frequencies_hz": self.wing_frequencies_hz, **self.extra}

    def table(self) -> str:
        rows = [("check", "value", "tolerance", "unit", "result")]
        for c in self.checks:
            rows.append((c.name, f"{c.value:.3e}", f"{c.tolerance:.1e}", c.unit, "pass" if c.passed else "FAIL"))
        w = [max(len(r[i]) for r in rows) for i in range(5)]
        lines = ["  ".join(r[i].ljust(w[i]) for i in range(5)) for r in rows]
        lines.insert(1, "  ".join("-" * x for x in w))
        lines.append("")
        lines.append(f"wing clamp: {self.extra.get('wing_clamp', '?')!r}; clamped wing frequencies (Hz): "
                     + ", ".join(f"{f:.4g}" for f in self.wing_frequencies_hz))
        lr = self.extra.get("linear_range")
        if lr:
            lim = ", ".join(f"{s} {v:.4g} N" for s, v in lr["linear_limit_load_N"].items())
            lines.append(f"linear plate 10 % off above a wing load of {lim} (reference load per wing "
                         f"{lr['reference_wing_load_N']:.4g} N; clamp to free edge {lr['clamp_to_free_edge_m']:g} m)")
        lines.append("all checks passed" if self.passed else "SOME CHECKS FAILED")
        return "\n".join(lines)


def _random_rotation(rng) -> np.ndarray:
    from scipy.spatial.transform import Rotation
    return Rotation.random(random_state=rng).as_matrix()


def random_state(ks, rng, near_flip: bool = False) -> KiteState:
    """A random, clamp-consistent state: wings posed and moving with the fuselage, random q and q_t."""
    C_af = _random_rotation(rng)
    if near_flip:                         # rotations within 1e-3 rad of 180 deg
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        from scipy.spatial.transform import Rotation
        C_af = Rotation.from_rotvec(axis * (np.pi - 1e-3 * rng.random())).as_matrix()
    r_f = rng.uniform([-100, -900, 50], [100, -100, 500])
    v_f = rng.normal(size=3) * 15
    omega_f = rng.normal(size=3) * 2
    omega_a = C_af @ omega_f
    wings = {}
    for side, wb in ks.wings.items():
        C_aw = C_af @ wb.C_fw
        r_w = r_f + C_af @ wb.r_fw_f
        v_w = v_f + np.cross(omega_a, C_af @ wb.r_fw_f)
        N = wb.plate.basis.size
        wings[side] = WingState(r_w, C_aw, v_w, wb.C_fw.T @ omega_f, rng.normal(size=N) * 0.05,
                                rng.normal(size=N) * 0.5)
    drum = None
    if ks.node_drum >= 0:
        r_com = r_f + C_af @ ks.r_com_f
        drum = (float(np.linalg.norm(r_com)) - rng.uniform(-0.5, 0.5), float(rng.normal()))
    return KiteState(r_f, C_af, v_f, omega_f, wings, drum)


def check_energies(model: Model, n_states: int = 100, seed: int = 0) -> Check:
    ks = build(model, BuildOptions())
    plates = {s: wb.plate for s, wb in ks.wings.items()}
    J_f = fuselage_inertia(model.fuselage_mass_kg, model.fuselage.radius_m, model.fuselage.length_m)
    rng = np.random.default_rng(seed)
    worst, where = 0.0, ""
    for k in range(n_states):
        set_state(ks, random_state(ks, rng, near_flip=(k % 10 == 9)))
        st = get_state(ks)
        a, e = kite_energies(model, plates, J_f, st), engine_energies(ks)
        for key, ev in e.items():
            scale = max(abs(ev), abs(a[key]), 1e-9)
            rel = abs(a[key] - ev) / scale
            if rel > worst:
                worst, where = rel, f"state {k}, {key}"
    return Check("energy_random_states", worst <= 1e-9, worst, 1e-9, "relative",
                 f"{n_states} random states incl. near-180-deg rotations; worst at {where}")


#: Largest omega h of the excited wing modes in the conservation run. Generalized-alpha (spectral radius 0.8)
#: dissipates a mode by design; per step its amplitude shrinks by 1 - r(omega h), r ~ 1 - 7e-7 (omega h)^4 at
#: small omega h (Chung-Hulbert amplification matrix): at omega h = 0.05 that is 4.4e-9 per step, 4.4e-5 of the
#: elastic energy over 5000 steps, within the 1e-4 drift tolerance. The paper's clamp (third mode 37 Hz) needs
#: h = 0.2 ms for it, the root clamp (10.8 Hz) 0.67 ms: the model's 2 ms step dissipates 3.6 % of the paper
#: wing's first-mode energy in 10 s (a damping ratio of 1.4e-5: harmless in flight, see the step study of
#: bench/step_check.py, but no test of conservation).
CONSERVATION_OMEGA_H = 0.05


def conservation_step_s(model: Model) -> float:
    """The conservation run's step: the model's step divided by the smallest integer that brings omega h of the
    highest excited clamped mode (the third) to :data:`CONSERVATION_OMEGA_H` or below."""
    f3 = clamped_frequencies_hz(wing_matrices(model.wing))[2]
    h0 = model.simulation.step_s
    return h0 / max(1, int(np.ceil(2 * np.pi * f3 * h0 / CONSERVATION_OMEGA_H - 1e-9)))


def _conservation_run(model: Model, step_s: float, duration_s: float):
    """Energy history of free flight + free vibration (gravity only) from an elastic initial state."""
    ks = build(model, BuildOptions(tether=False, initial_velocity_m_s=(1.0, 12.0, 4.0),
                                   initial_angular_velocity_rad_s=(0.4, -0.3, 0.2)))
    st = get_state(ks)
    for side, ws in st.wings.items():
        pm = ks.wings[side].plate
        lam, modes = scipy.linalg.eigh(pm.K_e, pm.F)
        tip = pm.basis.values([pm.basis.length_x_m], [pm.basis.length_y_m])[0]
        # free vibration in the three lowest clamped modes, resolved by the step (conservation_step_s): first
        # bending with a free-corner deflection of 0.1 (right) / 0.067 (left) of the clamp-to-free-edge length L
        # (0.3 / 0.2 m root clamp, 0.075 / 0.05 m paper clamp), second mode L / 150, and a third-mode rate. Higher
        # modes (omega h > 1 at the model's step) are left unexcited: generalized-alpha damps them by design
        # (spectral radius < 1), which is dissipation, not a conservation error.
        L = pm.basis.length_x_m
        amp = L / 10 if side == "right" else L / 15
        ws.q = modes[:, 0] * amp / abs(tip @ modes[:, 0]) + modes[:, 1] * (L / 150) / abs(tip @ modes[:, 1])
        ws.q_t = modes[:, 2] * 0.01
    exu = load_exudyn()
    set_state(ks, st, configuration=exu.ConfigurationType.Initial)
    set_state(ks, st)
    plates = {s: wb.plate for s, wb in ks.wings.items()}
    J_f = fuselage_inertia(model.fuselage_mass_kg, model.fuselage.radius_m, model.fuselage.length_m)
    times, energies, comps = [], [], []
    h = step_s
    n = int(round(duration_s / h))

    def record(mbs, t):
        e = kite_energies(model, plates, J_f, get_state(ks))
        times.append(t)
        energies.append(e["total"])
        comps.append(e)
        return True

    e0 = kite_energies(model, plates, J_f, get_state(ks))
    stride = max(1, int(round(duration_s / 1000 / h)))      # ~1000 samples of the energy
    counter = {"k": 0}

    def pre(mbs, t):
        counter["k"] += 1
        if counter["k"] % stride == 0:
            record(mbs, t)
        return True

    ok = ks.solve(n * h, step_s=h, pre_step=pre)
    record(ks.mbs, n * h)
    E = np.array(energies)
    scale = sum(v for k, v in e0.items() if k.endswith("kinetic") or k.endswith("strain"))
    drift = float(np.max(np.abs(E - e0["total"])))
    return ok, drift, scale, np.array(times), comps


def check_conservation(model: Model, duration_s: float = 10.0):
    """Energy conservation of free flight + free vibration at the step :func:`conservation_step_s` and at its
    halves; ``duration_s`` is scaled by that step over the model's (the same 5000 steps at the model's 2 ms and
    10 s): 10 s x 1/3 for the root clamp, x 1/10 for the paper's."""
    h0 = conservation_step_s(model)
    T = duration_s * h0 / model.simulation.step_s
    drifts = []
    series = None
    for i, h in enumerate((h0, h0 / 2, h0 / 4)):
        ok, drift, scale, t, comps = _conservation_run(model, h, T)
        drifts.append(drift)
        if i == 0:
            series = (t, comps)
            rel = drift / scale
    order = float(np.log2(drifts[0] / drifts[1]) + np.log2(drifts[1] / drifts[2])) / 2
    checks = [Check("conservation_drift", rel <= 1e-4, rel, 1e-4, "relative to kinetic+strain",
                    f"{T:.4g} s free flight + vibration, h = {h0:.4g} s (omega h <= {CONSERVATION_OMEGA_H:g} for the "
                    f"excited wing modes; model step {model.simulation.step_s:g} s); E0(kin+strain) = {scale:.4g} J; "
                    f"drift {drifts[0]:.3e}, {drifts[1]:.3e}, {drifts[2]:.3e} J at h, h/2, h/4"),
              Check("conservation_order", order >= 1.8, order, 1.8, "observed order (>=)",
                    "log2 of successive drift ratios when halving the step twice; generalized-alpha is 2nd order")]
    return checks, drifts, series


def check_clamped_frequencies(model: Model):
    """Each wing alone (every other coordinate held) in Exudyn's eigensolver vs scipy eigh(K_e, M_e) (Hz)."""
    ks = build(model, BuildOptions(gravity=False, tether=False))
    nq = len(ks.mbs.systemData.GetODE2Coordinates())
    rel = 0.0
    for wb in ks.wings.values():
        i0 = ks.mbs.GetNodeODE2Index(wb.node_modal)
        N = wb.plate.basis.size
        fixed = [i for i in range(nq) if not i0 <= i < i0 + N]
        lam, _ = ks.mbs.ComputeODE2Eigenvalues(constrainedCoordinates=fixed, ignoreAlgebraicEquations=True)
        f_exu = np.sqrt(np.abs(np.sort(np.asarray(lam)))) / (2 * np.pi)
        f_ref = clamped_frequencies_hz(wb.plate)
        rel = max(rel, float(np.max(np.abs(f_exu - f_ref) / f_ref)))
    return Check("clamped_wing_frequencies", rel <= 1e-9, rel, 1e-9, "relative",
                 f"Exudyn ComputeODE2Eigenvalues (each wing's modal coordinates free, all else held) vs scipy "
                 f"eigh(K_e, M_e); wing clamp {model.wing.clamp!r}"), f_ref


def free_free_reference_hz(ks) -> np.ndarray:
    """Free-free frequencies (Hz) by the paper's null-space method, numpy only (SPEC §4).

    Generalised speeds nu_hat = [r_dot_f; omega_f; q_dot_r; q_dot_l]; each wing's nu = S nu_hat with
    r_dot_w = r_dot_f - C_af r_fw^x omega_f, omega_w = C_wf omega_f; M_hat = sum S^T M S, K_hat = diag(0, K_e, K_e).
    """
    model = ks.model
    m_f = model.fuselage_mass_kg
    J_f = fuselage_inertia(m_f, model.fuselage.radius_m, model.fuselage.length_m)
    sides = list(ks.wings)
    N = ks.wings[sides[0]].plate.basis.size
    n = 6 + N * len(sides)
    M = np.zeros((n, n))
    K = np.zeros((n, n))
    M[:3, :3] = m_f * np.eye(3)
    M[3:6, 3:6] = J_f
    C_af = np.eye(3)
    for k, side in enumerate(sides):
        wb = ks.wings[side]
        S = np.zeros((6 + N, n))
        S[:3, :3] = np.eye(3)
        S[:3, 3:6] = -C_af @ skew(wb.r_fw_f)
        S[3:6, 3:6] = wb.C_fw.T
        S[6:, 6 + k * N:6 + (k + 1) * N] = np.eye(N)
        Mw = wing_mass_matrix(wb.plate, C_af @ wb.C_fw, np.zeros(N))
        M += S.T @ Mw @ S
        K[6 + k * N:6 + (k + 1) * N, 6 + k * N:6 + (k + 1) * N] = wb.plate.K_e
    lam = scipy.linalg.eigh(K, M, eigvals_only=True)
    return np.sqrt(np.clip(lam, 0, None)) / (2 * np.pi)


def check_free_free(model: Model):
    ks = build(model.replace(initial__roll_rad=0.0, initial__pitch_rad=0.0, initial__yaw_rad=0.0),
               BuildOptions(gravity=False, tether=False))
    lam, _ = ks.mbs.ComputeODE2Eigenvalues()
    f_exu = np.sort(np.sqrt(np.abs(np.asarray(lam))) / (2 * np.pi))
    f_ref = np.sort(free_free_reference_hz(ks))
    # compare the elastic ones (the 6 rigid-body zeros are compared absolutely)
    f_exu_el, f_ref_el = f_exu[-(len(f_ref) - 6):], f_ref[6:]
    rel = float(np.max(np.abs(f_exu_el - f_ref_el) / f_ref_el))
    zeros = float(np.max(np.abs(f_exu[:len(f_exu) - len(f_ref_el)])))
    ok = rel <= 1e-6 and zeros < 1e-3 and len(f_exu) >= len(f_ref)
    return Check("free_free_frequencies", ok, rel, 1e-6, "relative",
                 f"assembled jointed kiteplane (Exudyn, constraint projection) vs numpy null-space linearisation; "
                 f"{len(f_ref_el)} elastic modes, largest rigid-body |f| {zeros:.1e} Hz"), f_ref_el


# -- plate level (no Exudyn): both clamp readings ------------------------------------------------

def cfff_plate_frequencies_hz(length_x_m: float, length_y_m: float, D_N_m: float, poisson_ratio: float,
                              areal_density_kg_m2: float, n: int = 14, m: int = 12) -> np.ndarray:
    """cfff_plate_frequencies_hz(a, b, D, nu, mu, n=14, m=12) -> Hz: a C-F-F-F Kirchhoff plate, independently.

    Rayleigh-Ritz on 0 <= x <= a (clamped at x = 0: w = w_x = 0), 0 <= y <= b, free elsewhere, written apart
    from :mod:`kite_exudyn.plate`: basis xi^2 P_i(2 xi - 1) (i < n) times P_j(2 eta - 1) (j < m), P the Legendre
    polynomials (numpy.polynomial.Legendre), every integral by Gauss-Legendre quadrature exact for its degree,
    energy density D [w_xx^2 + w_yy^2 + 2 nu w_xx w_yy + 2 (1 - nu) w_xy^2] (SPEC §3), mass mu w^2.
    At (n, m) = (3, 3) it spans the paper's basis; 14 x 12 is converged for the lowest modes: 20 x 16 moves the
    first five by < 3e-4 relative (the first by < 1e-4) on the 0.75 m x 3 m wing, either way round.
    """
    from numpy.polynomial import Legendre, Polynomial
    a, b = float(length_x_m), float(length_y_m)
    xi2 = Polynomial([0.0, 0.0, 1.0]).convert(kind=Legendre, domain=[0.0, 1.0])
    X = [xi2 * Legendre.basis(i, domain=[0.0, 1.0]) for i in range(n)]
    Y = [Legendre.basis(j, domain=[0.0, 1.0]) for j in range(m)]
    g, wg = np.polynomial.legendre.leggauss(max(n + 2, m) + 2)     # exact for products of degree <= 2(n+1)
    t, w = 0.5 * (g + 1.0), 0.5 * wg

    def table(B, d, L):            # d-th derivative in the physical coordinate at the quadrature nodes
        return np.array([(p.deriv(d) if d else p)(t) for p in B]) / L ** d

    Xd = [table(X, d, a) for d in range(3)]
    Yd = [table(Y, d, b) for d in range(3)]

    def I(A, B):                   # int_0^1 A B dt over the unit interval
        return (A * w) @ B.T

    k = np.kron
    K = D_N_m * a * b * (k(I(Xd[2], Xd[2]), I(Yd[0], Yd[0])) + k(I(Xd[0], Xd[0]), I(Yd[2], Yd[2]))
                         + poisson_ratio * (k(I(Xd[2], Xd[0]), I(Yd[0], Yd[2])) + k(I(Xd[0], Xd[2]), I(Yd[2], Yd[0])))
                         + 2.0 * (1.0 - poisson_ratio) * k(I(Xd[1], Xd[1]), I(Yd[1], Yd[1])))
    M = areal_density_kg_m2 * a * b * k(I(Xd[0], Xd[0]), I(Yd[0], Yd[0]))
    lam = scipy.linalg.eigh(0.5 * (K + K.T), 0.5 * (M + M.T), eigvals_only=True)
    return np.sqrt(np.clip(lam, 0.0, None)) / (2 * np.pi)


#: converged-basis tolerance per reading: the paper's 3 x 3 basis is +0.31 % (paper's clamp) and +1.41 %
#: (root clamp) above the converged first frequency of the default wing; the issue asks 1 % for the paper's
#: reading; the root reading's known excess (3 x 3 cannot take the anticlastic bending near the clamped root)
#: gets 2 %.
PLATE_CONVERGED_TOLERANCE = {"paper": 0.01, "root": 0.02}


def check_plate_readings(model: Model, *, linear_limits: bool = True) -> tuple[list[Check], dict]:
    """check_plate_readings(model) -> (checks, facts): plate-level checks for both clamp readings (no Exudyn).

    facts[reading]: clamp_to_free_edge_m, frequencies_hz (model's basis), converged_frequencies_hz (first five),
    strip_EI_N_m2 and, with ``linear_limits``, linear_limit_load_N per side (N per wing; ~0.35 s each).
    """
    checks, info = [], {}
    for reading in ("paper", "root"):
        wing = model.replace(wing__clamp=reading).wing if reading != model.wing.clamp else model.wing
        pm = wing_matrices(wing)
        a, b = pm.basis.length_x_m, pm.basis.length_y_m
        mu = pm.mass_kg / (a * b)
        f = clamped_frequencies_hz(pm)
        f_same = cfff_plate_frequencies_hz(a, b, pm.D_N_m, pm.poisson_ratio, mu, pm.basis.n, pm.basis.m)
        # Same Ritz space, two bases: equal eigenvalues; round-off ~ cond(F) eps relative in lambda (F the
        # Jacobi-scaled monomial mass matrix, cond ~2e6 at 3 x 3): tolerance 100 cond eps on f, at least 1e-10.
        s = 1.0 / np.sqrt(np.diag(pm.F))
        cond = float(np.linalg.cond(pm.F * s[:, None] * s[None, :]))
        tol_same = max(1e-10, 100.0 * cond * np.finfo(float).eps)
        rel_same = float(np.max(np.abs(f - f_same) / f_same))
        checks.append(Check(f"plate_same_space_{reading}", bool(rel_same <= tol_same), rel_same, float(tol_same), "relative",
                            f"{pm.basis.n} x {pm.basis.m} plate module vs independent Legendre basis, all modes"))
        f_conv = cfff_plate_frequencies_hz(a, b, pm.D_N_m, pm.poisson_ratio, mu)
        rel = float(f[0] / f_conv[0] - 1.0)
        tol = PLATE_CONVERGED_TOLERANCE[reading]
        checks.append(Check(f"plate_converged_{reading}", bool(0.0 <= rel + 1e-12 and rel <= tol), rel, tol,
                            "relative (Ritz upper bound: >= 0)",
                            f"first frequency {f[0]:.5g} Hz vs converged 14 x 12 Legendre {f_conv[0]:.5g} Hz, "
                            f"{a:g} m x {b:g} m C-F-F-F plate clamped along its {b:g} m edge"))
        info[reading] = {
            "clamp_to_free_edge_m": float(wing_layout(model, "right", reading).clamp_to_free_edge_m),
            "frequencies_hz": [float(x) for x in f],
            "converged_frequencies_hz": [float(x) for x in f_conv[:5]],
            "strip_EI_N_m2": wing_strip(model, "right", reading).EI_N_m2,
        }
        if linear_limits:
            info[reading]["linear_limit_load_N"] = {side: linear_limit_load_N(model, side, reading)
                                                    for side in ("right", "left")}
    return checks, info


def run_checks(model: Model, *, n_states: int = 100, conservation_s: float = 10.0, log=None) -> ValidationReport:
    """run_checks(model) -> ValidationReport: every cross-validation check of the issue-2 list.

    ``n_states`` random states for the energies, ``conservation_s`` of free flight per step size (``kite-exudyn
    validate`` uses 100 and 10 s). A quick set on the default model (3 states, 0.2 s: a few seconds) passes every
    check, the closed-form energies equal to rounding:

    >>> from kite_exudyn.params import load_model
    >>> report = run_checks(load_model(), n_states=3, conservation_s=0.2)
    >>> report.passed, len(report.checks)
    (True, 9)
    >>> [c.name for c in report.checks][:5]       # then the plate-level checks of both clamp readings
    ['energy_random_states', 'clamped_wing_frequencies', 'free_free_frequencies', 'conservation_drift',
     'conservation_order']
    >>> bool(report.checks[0].value < 1e-12)
    True
    """
    log = log or (lambda msg: None)
    checks, extra = [], {}
    t0 = time.perf_counter()
    log("validate: energies at random states ...")
    checks.append(check_energies(model, n_states))
    log("validate: clamped-wing and free-free frequencies ...")
    c, f_wing = check_clamped_frequencies(model)
    checks.append(c)
    c, f_ff = check_free_free(model)
    checks.append(c)
    log("validate: energy conservation at three step sizes ...")
    cc, drifts, series = check_conservation(model, conservation_s)
    checks += cc
    log("validate: plate frequencies and linear range, both clamp readings ...")
    pc, readings = check_plate_readings(model)
    checks += pc
    extra["wing_clamp"] = model.wing.clamp
    extra["wing_readings"] = readings
    # the linear range of the model's wing and clamp: the load per wing at which the linear answer is
    # 10 % off, next to a reference flight load (each flight summary has its own peak_wing_load_N next to it)
    lim = readings[model.wing.clamp]["linear_limit_load_N"]
    extra["linear_range"] = {
        "wing_clamp": model.wing.clamp, "clamp_to_free_edge_m": readings[model.wing.clamp]["clamp_to_free_edge_m"],
        "linear_limit_load_N": lim,
        "reference_wing_load_N": 0.5 * model.optimisation.tension_max_N,
        "reference": "half the planner's tension bound: the lift each wing carries at the peak tether tension; "
                     "every flight's summary.json has its own peak_wing_load_N next to linear_limit_load_N"}
    extra["free_free_frequencies_hz"] = [float(x) for x in f_ff]
    extra["conservation_drift_J"] = drifts
    extra["wall_s"] = time.perf_counter() - t0
    w = model.wing
    wing = {"span_m": w.span_m, "chord_m": w.chord_m, "thickness_m": w.thickness_m,
            "youngs_modulus_Pa": w.youngs_modulus_Pa, "poisson_ratio": w.poisson_ratio, "mass_kg": w.mass_kg,
            "basis": [w.basis_x, w.basis_y]}
    rep = ValidationReport(checks, wing, [float(x) for x in f_wing], extra)
    rep._series = series
    return rep


@dataclass
class ValidationRun(RunResult):
    """A validation run: the report, the summary written to the run folder, the folder."""

    report: ValidationReport
    summary: dict
    run_dir: Path

    FAILURE = ChecksFailed

    @property
    def status(self) -> str:
        """``completed`` when every check passed, else ``failed``."""
        return "completed" if self.report.passed else "failed"

    @property
    def message(self) -> str:
        """The failed checks, named (``raise_for_status`` raises :class:`ChecksFailed` with it)."""
        return "checks failed: " + ", ".join(c.name for c in self.report.checks if not c.passed)


def run_validation(model: Model, *, logs_dir: str | Path = "logs", record: bool = True, log=None) -> ValidationRun:
    """run_validation(model, logs_dir="logs", record=True, log=None) -> ValidationRun

    :func:`run_checks` as a run: ``<logs_dir>/<run-id>/`` with the model copy, ``summary.json`` and the rerun
    recording of the check table and the conservation run's energies (``record``). ``log``: progress lines.
    """
    run = new_run(logs_dir, kind="validate")
    run.copy_model(model)
    if log is not None:
        log(f"validate: run folder {run.path}")
    rec = ValidationRecorder(run.path, run.run_id) if record else None
    try:
        with exudyn_quiet():
            rep = run_checks(model, log=log or (lambda msg: None))
        summary = {"run_id": run.run_id, "run_dir": str(run.path), "status": "completed", **rep.to_json(),
                   **provenance(model)}
        run.write_summary(summary)
        if rec is not None:
            rec.log_checks(rep.table())
            t, comps = rep._series
            rec.log_energy_series(np.asarray(t), {k: np.array([c[k] for c in comps]) for k in comps[0]})
    finally:
        if rec is not None:
            rec.close()
    return ValidationRun(rep, summary, run.path)


