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
#       segments: 10
#       explore_starts: 2
#       levels: [5]
#       flight_s: 2.0
# ---

# %% [markdown]
# # Plan, fly, compare
#
# Plan the pumping cycle on the point-mass model (the paper's Section IV), fly it on the high-fidelity kiteplane
# open loop (the paper's protocol: the planned pitch and winch force played back) and closed loop (an LQR that
# corrects pitch, roll and winch force from the plan's own linearisation), then compare each flight with the plan
# and both with the paper's numbers.
#
# The planner is the sibling package {mod}`optim`: {func}`optim.plan` returns a typed result whose `.trajectory` is
# what {func}`kite_exudyn.simulate` flies. This page is `docs/tutorials/plan_fly_compare.py`.

# %% tags=["parameters"]
segments = 40           # the plan's segments over the 40 s cycle (the model file's optimisation.segments)
explore_starts = 15     # random starts of the globalised plan on its coarse grid (see below)
levels = (5, 20)        # the grids (segments) before the plan's own: explore, then refine
flight_s = None         # simulated time of each flight, s (None: one whole cycle)
seed = 0                # the gusts

# %% [markdown]
# ## Plan
#
# The problem has many local optima, so {func}`optim.plan` globalises by itself: Sobol starts on a 5-segment grid,
# the best few refined, the best solved on the final grid (`optim.GlobalOptions`). The default is what the main
# job runs (40 segments, 15 starts; {doc}`../results` explains the 32.26 kJ it finds against the paper's 19.6 kJ).

# %%
import numpy as np

import kite_exudyn as kx
from optim import PAPER_ENERGY_J, GlobalOptions, plan

model = kx.load_model()
options = GlobalOptions(levels=tuple(levels), explore_starts=explore_starts, keep=(3, 1)[-len(levels):])
planned = plan(model, segments=segments, global_options=options)
traj = planned.trajectory
print(f"plan: {planned.status}, {planned.energy_J:.0f} J per {traj.duration_s:.0f} s cycle "
      f"({planned.average_power_W:.1f} W) on {segments} segments, {planned.wall_s:.1f} s wall")
print(f"largest constraint violation {planned.max_constraint_violation:.1e}; "
      f"{len(planned.starts)} local runs, energies "
      f"{min(s['energy_J'] for s in planned.starts if s['energy_J'] is not None):.0f}"
      f" .. {max(s['energy_J'] for s in planned.starts if s['energy_J'] is not None):.0f} J")

# %% [markdown]
# The plan is nodal: winch force `tension_N` and pitch `theta_rad` at each node, with the point mass's states
# (`y_m`, `z_m` and their rates). Between nodes the simulator interpolates the inputs linearly and
# {func}`kite_exudyn.trajectory.planned_path` the path as the cubic Hermite of the node states. The plan's power is
# the winch force times the reel-out speed, the rate of the tether length |r|:

# %%
from kite_exudyn.trajectory import planned_path


def plan_power(traj, t):
    """The plan's tether power T(t) d|r|/dt at times t (W), from its nodes."""
    r = planned_path(traj, t, periodic=False)
    length = np.linalg.norm(r, axis=1)
    return np.interp(t, traj.t_s, traj.tension_N) * np.gradient(length, t)


t_plan = np.linspace(traj.t_s[0], traj.t_s[-1], 4001)
e_plan = np.concatenate([[0.0], np.cumsum(0.5 * np.diff(t_plan) * (plan_power(traj, t_plan)[1:]
                                                                    + plan_power(traj, t_plan)[:-1]))])
print(f"the plan's energy re-read from its nodes: {e_plan[-1]:.0f} J "
      f"({e_plan[-1] / planned.energy_J - 1:+.2%} against the planner's own)")

# %% [markdown]
# The re-read energy differs from the planner's own by the interpolation: the planner integrates its point mass
# between nodes, here the winch force is linear and the path a Hermite cubic (the planner's re-integration with
# `solve_ivp` agrees to -0.006 %: {doc}`../benchmarks`).
#
# ## Fly it open loop, and closed loop
#
# Open loop is the paper's protocol: the DCM-PID holds the planned attitude and the winch applies the planned
# force; nothing feeds back the path. Closed loop (`tracking="lqr"`) adds a time-varying LQR on the planner's own
# linearisation along the plan, at 50 Hz ({mod}`kite_exudyn.flight.tracking`).

# %%
flights = {}
for loop in ("none", "lqr"):
    flights[loop] = kx.simulate(model, trajectory=traj, duration_s=flight_s, seed=seed, tracking=loop, record=False)
    s = flights[loop].summary
    print(f"tracking {loop:4s}: {s.status}, {s.duration_s:.1f} s in {s.wall_s:.1f} s wall, "
          f"net energy {s.net_energy_J:.0f} J, peak tension {s.peak_tension_N:.1f} N")

# %% [markdown]
# ## Compare with the plan
#
# The plan's energy and path up to the flown time against each flight's: the net energy `e_net_J` (tether
# energy and the attitude controller's), the tether energy alone `e_tether_J` (what the plan counts), and the
# distance of the fuselage from the planned path. Over the first seconds the start dominates: the kite is released
# at rest with undeformed wings (the paper's initial state) and the wings ring; over a whole cycle the open loop
# harvests about 97 % of the 40-segment plan with seed 0's gusts ({doc}`../results`).

# %%
rows = []
for loop, res in flights.items():
    c = res.channels
    t = c["time_s"]
    e_plan_t = np.interp(t[-1], t_plan, e_plan)
    path = planned_path(traj, t, periodic=True)
    off = np.linalg.norm(np.column_stack([c["r_x_m"], c["r_y_m"], c["r_z_m"]]) - path, axis=1)
    rows.append((loop, t[-1], e_plan_t, c["e_tether_J"][-1], c["e_net_J"][-1], off.max(), off[-1]))
print(f"{'tracking':8s} {'t (s)':>6s} {'plan (J)':>9s} {'tether (J)':>10s} {'net (J)':>9s} {'net / plan':>10s} "
      f"{'max off path (m)':>16s} {'at the end (m)':>14s}")
for loop, t_end, ep, et, en, omax, oend in rows:
    print(f"{loop:8s} {t_end:6.1f} {ep:9.0f} {et:10.0f} {en:9.0f} {en / ep:10.1%} {omax:16.2f} {oend:14.2f}")

# %% [markdown]
# ## Compare with the paper
#
# The paper's numbers (SPEC §10) for its plan and its one-cycle flight, against ours. Ours differ mostly by the
# planner (+65 % on the 40-segment plan; {doc}`../results` says why); a short or coarse plan (the quick mode of
# the suite) is lower.

# %%
PAPER_PLAN_J, PAPER_FLIGHT_J = PAPER_ENERGY_J, 17_880.0     # paper: planned net energy per cycle, flown in one cycle
print(f"plan: ours {planned.energy_J:.0f} J, paper {PAPER_PLAN_J:.0f} J ({planned.energy_J / PAPER_PLAN_J - 1:+.1%})")
whole = flights["none"].summary.duration_s >= traj.duration_s - 1e-9
if whole:
    e = flights["none"].summary.net_energy_J
    print(f"one cycle flown open loop: ours {e:.0f} J, paper {PAPER_FLIGHT_J:.0f} J ({e / PAPER_FLIGHT_J - 1:+.1%}); "
          f"flown / planned: ours {e / planned.energy_J:.1%}, paper {PAPER_FLIGHT_J / PAPER_PLAN_J:.1%}")
else:
    print(f"the flights covered {flights['none'].summary.duration_s:.1f} s of the {traj.duration_s:.0f} s cycle: "
          "the one-cycle comparison needs flight_s = None")

# %% [markdown]
# ## Plot them

# %%
import matplotlib.pyplot as plt

fig, ax = plt.subplots(1, 3, figsize=(13, 4))
ax[0].plot(traj.y_m, traj.z_m, "k--", label="plan")
for loop, res in flights.items():
    c = res.channels
    ax[0].plot(c["r_y_m"], c["r_z_m"], label=f"flown, tracking {loop}")
    ax[1].plot(c["time_s"], c["e_net_J"] / 1e3, label=f"tracking {loop}")
    ax[2].plot(c["time_s"], np.degrees(c["pitch_rad"]), label=f"tracking {loop}")
ax[0].set_xlabel("y (m)")
ax[0].set_ylabel("z (m)")
ax[0].set_aspect("equal", adjustable="datalim")
ax[0].legend()
t_end = max(res.channels["time_s"][-1] for res in flights.values())
keep = t_plan <= t_end
ax[1].plot(t_plan[keep], e_plan[keep] / 1e3, "k--", label="plan")
ax[1].set_ylabel("net energy (kJ)")
ax[2].plot(traj.t_s[traj.t_s <= t_end], np.degrees(traj.theta_rad[traj.t_s <= t_end]), "k--", label="plan")
ax[2].set_ylabel("pitch (deg)")
for a in ax[1:]:
    a.set_xlabel("time (s)")
    a.legend()
fig.tight_layout()

# %% [markdown]
# The same from the command line, with the paper's figures and the comparison table:
# `kite-exudyn optimize -o plan.json`, `kite-exudyn simulate --trajectory plan.json [--tracking lqr]`, or the
# main job `kite-exudyn run`, which also identifies the point mass on the full kite and plans the periodic cycle
# it tracks ({doc}`../results`, "Cycles that close").
