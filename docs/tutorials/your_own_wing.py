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
#       duration_s: 0.5
# ---

# %% [markdown]
# # Your own wing
#
# Make a variant of the paper's kiteplane in a model file of a few lines that inherits the rest, change values
# from code with `Model.replace`, compare the two readings of the wing's clamp, and let the linear-validity
# monitor tell you whether a flight stayed where the linear plate model holds.

# %% tags=["parameters"]
duration_s = 3.0        # simulated time of each flight, s

# %% [markdown]
# ## A model file that inherits
#
# A model file may start with `base = "caverly2018"` (a built-in model; or a path, relative to the file) and then
# list only the tables and keys it changes. Every key keeps its unit in its name, and by the house rule every value
# the paper does not give carries a `[gap]` comment with its reason. Here: a skin four times stiffer and 50 %
# thicker.

# %%
from pathlib import Path

import kite_exudyn as kx

Path("stiff_wing.toml").write_text('''\
# A stiffer, thicker wing skin on the paper's kiteplane.
base = "caverly2018"

[wing]
youngs_modulus_Pa = 4.0e8   # [gap] a stiffer skin: 4 x the paper's 100 MPa
thickness_m = 0.03          # [gap] 50 % thicker than the paper's 20 mm
''')
stiff = kx.load_model("stiff_wing.toml")
print("source:", stiff.source)
print("inherits from:", [Path(p).name for p, sha in stiff.bases])
print(f"E = {stiff.wing.youngs_modulus_Pa:.3g} Pa, h = {stiff.wing.thickness_m} m, "
      f"the rest as the paper's: chord {stiff.wing.chord_m} m, mass {stiff.wing.mass_kg} kg")

# %% [markdown]
# Every value is checked when the file is loaded; a wrong one is one line naming the key, the expected and the
# given value (the command line exits with status 2 on it):

# %%
Path("broken.toml").write_text('base = "caverly2018"\n\n[wing]\nthickness_m = -0.02\n')
try:
    kx.load_model("broken.toml")
except kx.ModelError as error:
    print("ModelError:", error)

# %% [markdown]
# ## Changing values from code
#
# `Model.replace` takes `section__key=value` (or whole sections) and validates the copy the same way. The wing's
# natural frequencies scale with the square root of its bending stiffness D = E h^3 / (12 (1 - nu^2)), so four
# times E doubles every frequency: a check of the round trip that needs nothing but the model.

# %%
paper = kx.load_model()
rows = []
for factor in (1, 4, 16):
    m = paper.replace(wing__youngs_modulus_Pa=factor * paper.wing.youngs_modulus_Pa)
    f = kx.clamped_frequencies_hz(kx.wing_matrices(m.wing))
    rows.append((factor, m.wing.flexural_rigidity_N_m, f[0], f[1]))
print(f"{'E / E_paper':>11s} {'D (N m)':>9s} {'f1 (Hz)':>8s} {'f2 (Hz)':>8s} {'f1 / f1_paper':>13s}")
for factor, D, f1, f2 in rows:
    print(f"{factor:11d} {D:9.2f} {f1:8.2f} {f2:8.2f} {f1 / rows[0][2]:13.4f}")

# %% [markdown]
# ## The two readings of the clamp
#
# Read literally, the paper's equations clamp each wing along its whole span (the right wing's trailing edge, the
# left wing's leading edge): a 0.75 m chordwise cantilever. The other reading, which this project used before,
# clamps the root chord: a 3 m spanwise cantilever, far softer (SPEC "Wing clamp: two readings"). `wing.clamp`
# chooses; `models/caverly2018_root_clamp.toml` is the root clamp at the paper's stiffness. The load at which the
# linear strip is 10 % off the exact elastica ({func}`kite_exudyn.elastica.linear_limit_load_N`) says how much
# load each wing can take before the linear plate model stops being accurate.

# %%
from kite_exudyn.elastica import linear_limit_load_N
from kite_exudyn.params import builtin_model_path

root = kx.load_model(builtin_model_path("caverly2018_root_clamp"))
wings = {"paper's clamp": paper, "root clamp": root, "stiff_wing.toml": stiff}
print(f"{'wing':16s} {'clamp':6s} {'L (m)':>6s} {'f1 (Hz)':>8s} {'10 %-off load (N)':>18s}")
for label, m in wings.items():
    f1 = kx.clamped_frequencies_hz(kx.wing_matrices(m.wing))[0]
    print(f"{label:16s} {m.wing.clamp:6s} {m.wing.clamp_to_free_edge_m:6.2f} {f1:8.3f} "
          f"{linear_limit_load_N(m):18.1f}")

# %% [markdown]
# ## The validity monitor
#
# Every flight watches its wings: the channel `wing_deflection_ratio` is the largest elastic deflection over both
# plates divided by the clamp-to-free-edge length L, and the summary says whether it stayed at or below 0.1, where
# the linear answer is at most about 1 % high, with the linear error at the peak and the peak wing load next to the
# 10 %-off load. A flight that leaves the range also says so once through its `warning` callback. Fly the three
# wings at their trim, in the same gusts:

# %%
flights = {}
for label, m in wings.items():
    notes = []
    flights[label] = kx.simulate(m, duration_s=duration_s, seed=0, record=False,
                                 callbacks=kx.FlightCallbacks(warning=notes.append))
    s = flights[label].summary
    print(f"{label}: {s.status}, peak ratio {s.max_wing_deflection_ratio:.4f} (valid: {s.linear_wing_valid}), "
          f"linear error at the peak {100 * s.linear_error_at_peak:.2f} %, "
          f"peak wing load {s.peak_wing_load_N:.1f} N of {s.linear_limit_load_N:.1f} N")
    for note in notes:
        print("  ", note)

# %%
import matplotlib.pyplot as plt

fig, ax = plt.subplots(1, 2, figsize=(11, 4))
for label, res in flights.items():
    ch = res.channels
    ax[0].plot(ch["time_s"], ch["wing_deflection_ratio"], label=label)
    ax[1].plot(ch["time_s"], ch["wing_load_N"], label=label)
ax[0].axhline(0.1, color="k", ls=":", label="linear range (0.1 L)")
ax[0].set_yscale("log")
ax[0].set_ylabel("largest |w| / L")
ax[1].set_ylabel("load across the plate, larger wing (N)")
for a in ax:
    a.set_xlabel("time (s)")
    a.legend()
fig.tight_layout()

# %% [markdown]
# The paper's wing stays far inside the linear range at its trim (it leaves it only for the first tenth of a
# second of a pumping flight, and during reel-out at 500 N it comes to 0.12 L: {doc}`../results`); the root-clamped
# wing of the same material leaves it at its trim already, and bends metres under the 500 N of a reel-out. Try your own: change `stiff_wing.toml`
# above, or pass it to the command line (`kite-exudyn simulate stiff_wing.toml`, `kite-exudyn run stiff_wing.toml`).
