# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
#   kite_exudyn:
#     quick:
#       n_states: 10
#       conservation_s: 1.0
# ---

# %% [markdown]
# # Cross-validation: the paper's energies against Exudyn
#
# Why trust the simulator? Exudyn builds the kiteplane from its own formulation (a rigid fuselage node, two
# floating-frame reduced-order bodies for the wings, generic joints), while the paper writes the same system's
# energies in closed form: the wing's kinetic energy T = 1/2 nu^T M(q) nu with the block mass matrix of
# H, G, F, I_r and c (SPEC §3), its strain energy 1/2 q^T K_e q, and the gravitational potential
# m g 1_3^T (r + C r_cm). {mod}`kite_exudyn.energy` writes those expressions in numpy, without Exudyn. If the
# two agree at arbitrary states, both the assembly and the closed forms are right; this page makes the comparison
# step by step, then lets the integrator conserve energy. `kite-exudyn validate` runs all of it in one go.

# %% tags=["parameters"]
n_states = 100          # random states for the energy comparison
conservation_s = 10.0   # length of the conservation check at the model's step (scaled to the finer step used)

# %% [markdown]
# ## The system and the paper's mass matrix
#
# {func}`kite_exudyn.build` assembles the Exudyn system of a model and returns a
# {class}`kite_exudyn.KiteSystem` that names every item. Each wing carries its Rayleigh-Ritz matrices
# ({func}`kite_exudyn.plate_matrices`: exact polynomial integrals), from which the paper's mass matrix follows.

# %%
import numpy as np

import kite_exudyn as kx
from kite_exudyn.energy import wing_mass_matrix

model = kx.load_model()
ks = kx.build(model)
pm = ks.wings["right"].plate
N = pm.basis.size
print(f"wings: {list(ks.wings)}; {N} Ritz coordinates each ({model.wing.basis_x} x {model.wing.basis_y})")
print(f"plate mass {pm.mass_kg} kg, D = {pm.D_N_m:.2f} N m")

q = np.full(N, 0.01)                          # some elastic deformation
M = wing_mass_matrix(pm, np.eye(3), q)        # nu = [r_dot (3); omega (3); q_dot (N)]
eig = np.linalg.eigvalsh(M)
print(f"M(q) is {M.shape[0]} x {M.shape[1]}, symmetric: {np.array_equal(M, M.T)}, "
      f"eigenvalues {eig.min():.3g} .. {eig.max():.3g} (positive definite)")
print("translational block = m 1:", np.allclose(M[:3, :3], pm.mass_kg * np.eye(3), rtol=0, atol=0))

# %% [markdown]
# ## One random state, component by component
#
# {func}`kite_exudyn.validation.checks.random_state` draws a state the joints allow: an arbitrary attitude, the wings
# posed and moving with the fuselage, random elastic coordinates and rates, a drum state. Written into Exudyn and
# read back, it gives the two sets of energies: the paper's closed forms from the state
# ({func}`kite_exudyn.energy.kite_energies`) and Exudyn's own outputs
# ({func}`kite_exudyn.flight.system_state.engine_energies`: each body's `KineticEnergy`, 1/2 q^T K q with the stiffness
# Exudyn stores, m g z of its mass-weighted wing marker).

# %%
from kite_exudyn.flight.assembly import fuselage_inertia
from kite_exudyn.flight.system_state import engine_energies, get_state, set_state
from kite_exudyn.energy import kite_energies
from kite_exudyn.validation.checks import random_state

rng = np.random.default_rng(0)
plates = {side: wing.plate for side, wing in ks.wings.items()}
J_f = fuselage_inertia(model.fuselage_mass_kg, model.fuselage.radius_m, model.fuselage.length_m)

set_state(ks, random_state(ks, rng))
state = get_state(ks)
paper, engine = kite_energies(model, plates, J_f, state), engine_energies(ks)
print(f"{'component':20s} {'closed form (J)':>18s} {'Exudyn (J)':>18s} {'relative difference':>20s}")
for key in engine:
    diff = abs(paper[key] - engine[key]) / max(abs(engine[key]), 1e-300)
    print(f"{key:20s} {paper[key]:18.10g} {engine[key]:18.10g} {diff:20.2e}")

# %% [markdown]
# The differences are round-off: each energy is a sum of a few hundred products of numbers of order one, each
# rounded to eps = 2.2e-16, so a relative difference of a few 1e-15 is all two exact implementations can agree to.
# `kite-exudyn validate` allows 1e-9, a million times the round-off and far below any modelling error (a wrong
# sign or a missing term shows as a difference of order one).
#
# ## Many states
#
# The same at `n_states` random states, every tenth within 1e-3 rad of a 180-degree rotation (where a
# parametrisation of the attitude would break):

# %%
worst = 0.0
for k in range(n_states):
    set_state(ks, random_state(ks, rng, near_flip=(k % 10 == 9)))
    st = get_state(ks)
    a, e = kite_energies(model, plates, J_f, st), engine_energies(ks)
    worst = max(worst, max(abs(a[c] - e[c]) / max(abs(a[c]), abs(e[c]), 1e-9) for c in e))
print(f"worst relative difference over {n_states} states and all components: {worst:.2e}")

# %% [markdown]
# ## Frequencies
#
# The same matrices give the wing's natural frequencies two ways: Exudyn's eigensolver on the assembled system
# with every coordinate but one wing's held, and scipy's `eigh(K_e, M_e)` on the Rayleigh-Ritz matrices. For the
# whole kiteplane, free in space, Exudyn's constrained eigenproblem meets an independent numpy linearisation by
# the paper's null-space method (SPEC §4).

# %%
from kite_exudyn.validation.checks import check_clamped_frequencies, check_free_free

clamped, f_wing = check_clamped_frequencies(model)
free, f_free = check_free_free(model)
print("clamped wing (Hz):", ", ".join(f"{f:.4g}" for f in f_wing[:6]), "...")
print(f"  Exudyn against eigh(K_e, M_e): {clamped.value:.1e} relative ({'pass' if clamped.passed else 'FAIL'})")
print("free-free kiteplane, elastic modes (Hz):", ", ".join(f"{f:.4g}" for f in f_free[:6]), "...")
print(f"  Exudyn against the null-space linearisation: {free.value:.1e} relative "
      f"({'pass' if free.passed else 'FAIL'})")

# %% [markdown]
# ## Conservation
#
# Finally the integrator: free flight with gravity and free vibration of the wings (no air, no tether, no
# control), so the total energy must stay constant. The step resolves the excited wing modes
# ({func}`kite_exudyn.validation.checks.conservation_step_s`: omega h <= 0.05), and the run is repeated at half and a quarter
# of the step: the drift of a second-order integrator falls by four each time.

# %%
import matplotlib.pyplot as plt

from kite_exudyn.validation.checks import check_conservation, conservation_step_s

checks, drifts, (t, components) = check_conservation(model, conservation_s)
h = conservation_step_s(model)
for c in checks:
    print(f"{c.name}: {c.value:.3g} ({c.unit}; limit {c.tolerance:g}): {'pass' if c.passed else 'FAIL'}")
print("drift at h, h/2, h/4 (J):", ", ".join(f"{d:.3e}" for d in drifts), f"(h = {1e3 * h:.3g} ms)")

fig, ax = plt.subplots(1, 2, figsize=(11, 4))
for key in ("fuselage_kinetic", "wing_right_kinetic", "wing_right_strain", "wing_left_strain"):
    ax[0].plot(t, [c[key] for c in components], label=key)
ax[0].set_xlabel("time (s)")
ax[0].set_ylabel("energy (J)")
ax[0].legend()
total = np.array([c["total"] for c in components])
ax[1].plot(t, total - total[0])
ax[1].set_xlabel("time (s)")
ax[1].set_ylabel("total energy - initial (J)")
fig.tight_layout()

# %% [markdown]
# Energy flows between the fuselage's motion and the wings' vibration while their sum stays put to the drift
# printed above. The whole set, with the plate-level checks of both clamp readings, is
# {func}`kite_exudyn.run_checks` (`kite-exudyn validate` on the command line, which also writes a recording);
# {doc}`../validation` lists what every other part of the model is checked against.
