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
#       duration_s: 1.0
# ---

# %% [markdown]
# # A first flight
#
# Load the kiteplane of Caverly & Forbes (2018), fly it at its trim for a few seconds in gusty wind, read the
# channels the flight wrote, plot them, and find the recording to open in the rerun viewer.
#
# This page is a plain Python script, `docs/tutorials/first_flight.py`: run it with
# `python docs/tutorials/first_flight.py`, or open it as a notebook (`jupytext --to notebook` converts it; with
# the jupytext extension JupyterLab opens it directly). The outputs below come from running it when the site
# was built.

# %% tags=["parameters"]
duration_s = 10.0       # simulated time, s
seed = 0                # the gust realisation (the same seed gives the same gusts, bit for bit)

# %% [markdown]
# ## The model
#
# {func}`kite_exudyn.load_model` reads a TOML model file and validates every value; without an argument it
# loads the built-in `models/caverly2018.toml`, the paper's kiteplane. The result is a frozen dataclass with one
# section per table of the file, and every key carries its unit in its name (the
# {doc}`../reference/model_file` lists them all, with the paper's value or the reason for our choice).

# %%
import kite_exudyn as kx

model = kx.load_model()              # the same as kx.load_model(kx.default_model_path())
print(model.source)
print(f"wing: E = {model.wing.youngs_modulus_Pa:.3g} Pa, {model.wing.thickness_m} m thick, "
      f"span {model.wing.span_m} m, chord {model.wing.chord_m} m, clamp reading {model.wing.clamp!r}")
print(f"kite mass {model.kiteplane.total_mass_kg} kg, of which {2 * model.wing.mass_kg} kg in the wings")
print(f"integrator step {model.simulation.step_s} s, channels sampled every {model.simulation.output_step_s} s")

# %% [markdown]
# The wing is a Rayleigh-Ritz plate (SPEC §3). Its clamped natural frequencies come from the model alone,
# before anything is built in Exudyn:

# %%
frequencies = kx.clamped_frequencies_hz(kx.wing_matrices(model.wing))
print("first wing modes (Hz):", ", ".join(f"{f:.2f}" for f in frequencies[:5]))

# %% [markdown]
# ## Fly the trim
#
# {func}`kite_exudyn.simulate` without a trajectory first solves the trim of the full model (the pitch and the
# winch force that hold the kiteplane still at its initial position in the mean wind), then flies the whole model
# (fuselage, two flexible wings, ten aerodynamic load points, tether, DCM-PID attitude control) through the gusts
# of `seed`, holding those inputs. It writes a run folder `logs/<run-id>/` and returns a
# {class}`kite_exudyn.SimulationResult`.

# %%
result: kx.SimulationResult = kx.simulate(model, duration_s=duration_s, seed=seed)
summary: kx.FlightSummary = result.summary
print(f"status: {summary.status} ({summary.schedule})")
print(f"simulated {summary.duration_s:.2f} s in {summary.wall_s:.1f} s wall, "
      f"{summary.real_time_factor:.1f}x real time")
print(f"average net power {summary.average_net_power_W:.1f} W, peak tension {summary.peak_tension_N:.1f} N")
print(f"wing: largest deflection / clamp-to-free-edge length {summary.max_wing_deflection_ratio:.4f}, "
      f"linear plate theory valid: {summary.linear_wing_valid}")

# %% [markdown]
# A flight that does not complete is not an exception: its `status` says `diverged` or `interrupted` and its
# `message` why. `result.raise_for_status()` turns that into an exception for those who prefer one.
#
# ## Read the channels
#
# `result.channels` holds every channel as a numpy array, sampled every `simulation.output_step_s`. The names
# carry their units; the channel registry describes each (the {doc}`../reference/channels` lists them all).

# %%
from kite_exudyn.channels import CHANNELS

channels = result.channels
print(len(channels), "channels,", len(channels["time_s"]), "samples each")
for name in ("time_s", "pitch_rad", "tension_N", "wingtip_deflection_m", "p_net_W", "e_net_J"):
    spec = CHANNELS[name]
    print(f"{name:22s} [{spec.unit:>3s}]  {spec.description}")

# %% [markdown]
# The same channels are in the run folder's `channels.parquet`, with their units and descriptions in the
# Parquet schema, so any Parquet reader (pandas, polars, pyarrow, MATLAB) reads them without this package:

# %%
from kite_exudyn.channels import read_channel_metadata, read_channels

stored = read_channels(result.run_dir / "channels.parquet")
meta = read_channel_metadata(result.run_dir / "channels.parquet")
print("same arrays as in memory:", all((stored[n] == channels[n]).all() for n in channels))
print("tension_N in the file:", meta["channels"]["tension_N"])

# %% [markdown]
# ## The wind the kite flew through
#
# The wind is {class}`kite_exudyn.Wind`: the paper's shear law U(z) = 6.15 z^(1/7) m/s toward -y plus Gaussian
# gusts on each axis, drawn from `seed`. Built from the model with the same seed, it gives the same gusts the
# flight met: the shear blows along -y only, so the channel `wind_x_m_s` is the gust's x component alone.

# %%
wind = kx.Wind.from_model(model, seed=seed, duration_s=duration_s)
gust = wind.gust_many(channels["time_s"])
print(f"kite height {channels['r_z_m'].mean():.1f} m: mean wind {wind.shear_speed(channels['r_z_m'].mean()):.2f} m/s")
print("largest |gust_x - wind_x_m_s| over the flight:",
      f"{abs(gust[:, 0] - channels['wind_x_m_s']).max():.1e} m/s")

# %% [markdown]
# ## Plot them

# %%
import matplotlib.pyplot as plt
import numpy as np

t = channels["time_s"]
fig, ax = plt.subplots(2, 2, figsize=(10, 6), sharex=True)
ax[0, 0].plot(t, np.degrees(channels["pitch_rad"]), label="pitch")
ax[0, 0].plot(t, np.degrees(channels["pitch_desired_rad"]), "--", label="desired")
ax[0, 0].set_ylabel("pitch (deg)")
ax[0, 0].legend()
ax[0, 1].plot(t, channels["tension_N"], label="at the kite")
ax[0, 1].plot(t, channels["winch_force_N"], "--", label="winch")
ax[0, 1].set_ylabel("tether (N)")
ax[0, 1].legend()
ax[1, 0].plot(t, 1e3 * channels["wingtip_deflection_m"], label="right")
ax[1, 0].plot(t, 1e3 * channels["left_wingtip_deflection_m"], label="left")
ax[1, 0].set_ylabel("wingtip deflection (mm)")
ax[1, 0].legend()
ax[1, 1].plot(t, channels["p_net_W"])
ax[1, 1].set_ylabel("net power (W)")
for a in ax[1]:
    a.set_xlabel("time (s)")
fig.suptitle(f"trim hold, gust seed {seed}")
fig.tight_layout()

# %% [markdown]
# The wings ring in their first modes right after the release (the kite starts at rest with undeformed wings,
# as in the paper), then follow the gusts; the net power of a trim hold is small, since the tether is not
# reeled in and out: {doc}`../results` flies the planned pumping cycle.
#
# ## The run folder and the recording
#
# Every run writes one folder: the summary (`summary.json`, the same fields as `result.summary`, with the seed,
# the model file's SHA-256 and the package versions), the inputs (`model.toml`), the channels and the rerun
# recording:

# %%
for path in sorted(result.run_dir.iterdir()):
    print(f"{path.name:18s} {path.stat().st_size / 1e3:8.1f} kB")
print()
print("open it with:  rerun", result.run_dir / "recording.rrd")

# %% [markdown]
# `rerun` is the viewer that ships with the `rerun-sdk` package. The recording stores its own layout: the whole
# line from the side, a close-up that rides with the fuselage (wings drawn from the flight's deflections,
# lift and drag arrows at the ten load points), and one plot per unit. A pumping flight looks like this
# ({doc}`../viewer` explains every view):
#
# ![a flight in the rerun viewer](../screenshots/flight_t4s.png)
#
# That picture is a screenshot of the real viewer, made by `docs/screenshots.py` (the viewer under a virtual
# display). Opened as a notebook, the next cell embeds this flight's own recording here instead, in rerun's notebook
# viewer ({func}`kite_exudyn.output.notebook.show_recording`; it needs `pip install 'rerun-sdk[notebook]'` and a
# notebook front end with a browser). Run as a script, or in this site's build, which executes the tutorials without
# a notebook, it shows nothing and says so.

# %%
from kite_exudyn.output.notebook import show_recording

if not show_recording(result.run_dir / "recording.rrd"):
    print("not running in a notebook: no viewer embedded (open the file above with `rerun`)")
