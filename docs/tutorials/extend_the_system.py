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
# # Extend the Exudyn system
#
# A flight builds its own Exudyn system (fuselage, two Rayleigh-Ritz wings, tether drum, the flight-load items;
# {class}`kite_exudyn.KiteSystem` names every item). The `extend=` hook of {func}`kite_exudyn.simulate` (and of
# {class}`kite_exudyn.Flight`) lets you add your own items to it before it flies, and log what they do as
# channels of the flight, in `channels.parquet` and in the recording like the built-in ones
# ({mod}`kite_exudyn.flight.extension`).
#
# Here: a 50 g sensor pod hanging 0.1 m below the fuselage on a soft spring, and its channels. This page is
# `docs/tutorials/extend_the_system.py`.

# %% tags=["parameters"]
duration_s = 5.0        # simulated time, s
pod_kg = 0.05           # the pod's mass, kg
pod_hz = 2.0            # its frequency on the spring, Hz (k = m (2 pi f)^2)
damping_ratio = 0.05    # the spring's damping, as a fraction of critical

# %% [markdown]
# ## The channels first
#
# A channel is registered once per process with its unit, its meaning and the rerun group it is drawn under
# ({func}`kite_exudyn.channels.register_channel`); the name ends in its unit, like every channel of the house.

# %%
from kite_exudyn.channels import register_channel

register_channel("pod_z_m", "m", "sensor pod height in F_a", "kite")
register_channel("pod_drop_m", "m", "sensor pod: distance below the fuselage centre", "kite")
spec = register_channel("pod_spring_N", "N", "sensor pod: force in its spring", "kite")
print(spec)

# %% [markdown]
# ## The hook
#
# `extend(ks)` receives the built {class}`kite_exudyn.KiteSystem` after the build (for a trim start, in its trim
# state) and before the first solve. It adds items with Exudyn's own item interface
# ({func}`kite_exudyn.engine.load_item_interface`, the `exudyn.itemInterface` module) and returns a probe:
# `probe(t_s) -> {channel: value}`, called at every sample (50 Hz) at the converged state of the step. The flight
# then assembles the system again and puts the kite's state back, so the kite starts where it was and the pod
# where you put it.

# %%
import numpy as np

from kite_exudyn.engine import load_exudyn, load_item_interface


def sensor_pod(ks):
    """Hang a point mass from the fuselage centre on a spring-damper, at its static stretch; log it."""
    exu, eii = load_exudyn(), load_item_interface()
    mbs, g = ks.mbs, ks.model.environment.gravity_m_s2
    k = pod_kg * (2 * np.pi * pod_hz) ** 2
    d = 2 * damping_ratio * np.sqrt(k * pod_kg)
    r_fuselage = np.asarray(ks.fuselage_state()[0])
    node = mbs.AddNode(eii.NodePoint(referenceCoordinates=list(r_fuselage - [0, 0, 0.1 + pod_kg * g / k]),
                                     name="pod"))
    pod = mbs.AddObject(eii.MassPoint(nodeNumber=node, mass=pod_kg, name="pod"))
    at_pod = mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=pod, localPosition=[0, 0, 0]))
    at_fuselage = mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=ks.body_fuselage, localPosition=[0, 0, 0]))
    spring = mbs.AddObject(eii.CartesianSpringDamper(markerNumbers=[at_fuselage, at_pod], stiffness=[k] * 3,
                                                     damping=[d] * 3, offset=[0, 0, -0.1], name="pod_spring"))
    mbs.AddLoad(eii.LoadMassProportional(markerNumber=mbs.AddMarker(eii.MarkerBodyMass(bodyNumber=pod)),
                                         loadVector=[0, 0, -g], name="pod_gravity"))
    O = exu.OutputVariableType

    def probe(t):
        z = mbs.GetNodeOutput(node, O.Position)[2]
        return {"pod_z_m": z, "pod_drop_m": ks.fuselage_state()[0][2] - z,
                "pod_spring_N": float(np.linalg.norm(mbs.GetObjectOutput(spring, O.Force)))}
    return probe


# %% [markdown]
# ## Fly it
#
# The hook goes to {func}`kite_exudyn.simulate` as `extend=`. Everything else is as in {doc}`first_flight`: here
# the trim hold without gusts, so that the pod's own motion is what we see.

# %%
import kite_exudyn as kx

model = kx.load_model()
result = kx.simulate(model, duration_s=duration_s, gusts=False, extend=sensor_pod)
print(f"status: {result.summary.status}, {result.summary.duration_s:.2f} s simulated")
c = result.channels
print("the pod's channels:", [n for n in c if n.startswith("pod_")])

# %% [markdown]
# The spring holds the pod's weight: at rest its force is m g = 0.49 N. The kite is not at rest: it was trimmed
# without the pod (the trim is of the kiteplane alone), so the 50 g pull it down a little, and the wings ring after
# the release; the pod follows at its own 2 Hz.

# %%
g = model.environment.gravity_m_s2
print(f"spring force: mean {c['pod_spring_N'].mean():.3f} N (m g = {pod_kg * g:.3f} N), "
      f"range {c['pod_spring_N'].min():.3f} .. {c['pod_spring_N'].max():.3f} N")
print(f"pod below the fuselage centre: {c['pod_drop_m'].min():.4f} .. {c['pod_drop_m'].max():.4f} m "
      f"(0.1 m + the static stretch {pod_kg * g / (pod_kg * (2 * np.pi * pod_hz) ** 2):.4f} m at rest)")
print(f"fuselage height change over the flight: {c['r_z_m'][-1] - c['r_z_m'][0]:+.4f} m")

# %%
import matplotlib.pyplot as plt

t = c["time_s"]
fig, ax = plt.subplots(1, 2, figsize=(11, 3.5), sharex=True)
ax[0].plot(t, c["pod_spring_N"], label="spring force")
ax[0].axhline(pod_kg * g, color="k", ls="--", label="m g")
ax[0].set_ylabel("force (N)")
ax[0].legend()
ax[1].plot(t, 1e3 * (c["pod_drop_m"] - 0.1))
ax[1].set_ylabel("spring stretch (mm)")
for a in ax:
    a.set_xlabel("time (s)")
fig.tight_layout()

# %% [markdown]
# ## In the files
#
# The pod's channels are ordinary channels of the run: in `channels.parquet`, with the unit and the description
# you registered in the Parquet schema, and in the recording, under `/kite/pod_*` (the group you chose), where
# the viewer plots them beside the rest.

# %%
from kite_exudyn.channels import read_channel_metadata

meta = read_channel_metadata(result.run_dir / "channels.parquet")["channels"]
print("channels.parquet:", {n: meta[n]["unit"] for n in meta if n.startswith("pod_")})

import rerun as rr

entities = rr.chunk.RrdReader(str(result.run_dir / "recording.rrd")).store().schema().entity_paths()
print("recording.rrd:", sorted(str(e) for e in entities if "pod_" in str(e)))

# %% [markdown]
# In a notebook, the recording with the pod's channels opens here in rerun's notebook viewer
# ({func}`kite_exudyn.output.notebook.show_recording`, as in {doc}`first_flight`); in the site's build nothing is
# embedded.

# %%
from kite_exudyn.output.notebook import show_recording

if not show_recording(result.run_dir / "recording.rrd"):
    print("not running in a notebook: no viewer embedded")

# %% [markdown]
# ## The back end
#
# {func}`kite_exudyn.simulate` is the front end (a run folder, the summary); {class}`kite_exudyn.Flight` is the
# flight itself, built once and flown into a folder with `Flight.fly`. It takes the same hook: the pod is in its
# system as soon as it is built, before anything flies.

# %%
flight = kx.Flight(model, duration_s=0.1, gusts=False, extend=sensor_pod)
names = [flight.ks.mbs.GetNodeParameter(i, "name") for i in range(flight.ks.mbs.systemData.NumberOfNodes())]
print(f"{flight.n_steps} steps in chunks {flight.chunks()}; nodes: {', '.join(names)}")

# %% [markdown]
# ## What to know
#
# - A name that is not registered, or one the flight writes itself (`tension_N`), is refused in one line before
#   the flight starts; so is an `extend` that is not a function.
# - The added coordinates come after the kite's, so nothing of the kite is renumbered; the flight loads
#   (the one compiled pass per Newton residual) are bound again after the re-assembly. A hook that adds no item
#   (a sensor reading the kite) leaves the flight bit for bit as it was (`tests/test_extension.py`).
# - The summary's energies and `e_mech_J` count the kite's bodies only: an added body's kinetic and potential
#   energy is yours to log.
# - Resuming a stopped flight (`resume=`) needs the same `extend`: its state is in the checkpoint, and a system of
#   another size is refused.
# - A load on the kite (a payload drag, say) is an Exudyn load on one of its markers (`ks.marker_fuselage`), with
#   a user function for what varies in time; Exudyn's Python user functions run inside the Newton residual, so keep
#   them cheap (the house's own loads are one compiled pass, {mod}`kite_exudyn.flight.loads`).
