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
#       seeds: [0, 1]
#       duration_s: 0.5
#       sweep_speeds_m_s: [5.5, 7.0]
#       sweep_seeds: [0]
#       workers: 1
#       processes: false
# ---

# %% [markdown]
# # A campaign: many seeds, a sweep, statistics
#
# One gust realisation says little about a kite's power. {func}`kite_exudyn.campaign` flies the model once per
# gust seed (and per value of swept model parameters) in parallel on [dask.distributed](https://distributed.dask.org),
# one ordinary run folder per sample, and returns a {class}`kite_exudyn.CampaignResult`: the samples as an Arrow
# table, the statistics per parameter set (mean, standard deviation, 95 % confidence interval of the mean power and
# energy per cycle), the summary. The command line is `kite-exudyn campaign` ({doc}`../campaigns`).
#
# This page is `docs/tutorials/campaign.py`; the suite runs it with four half-second flights.

# %% tags=["parameters"]
seeds = list(range(20))          # the gust seeds of the first campaign
duration_s = 40.0                # simulated time per sample, s (40 s: one trim-hold "cycle")
sweep_speeds_m_s = [5.5, 6.15, 7.0]   # wind.reference_speed_m_s values of the sweep (the paper's is 6.15)
sweep_seeds = list(range(5))     # seeds per swept value
workers = 2                      # workers of the local cluster (one per core)
processes = True                 # each worker its own process (False: threads of this process, no start-up cost)

# %% [markdown]
# ## A cluster
#
# `kx.campaign(model, workers=N)` starts a `LocalCluster` of N single-threaded worker processes for the campaign
# and closes it after; `scheduler="tcp://host:8786"` sends the samples to a cluster that is already running
# (`dask scheduler` on one machine, `dask worker tcp://host:8786 --nthreads 1` on the others, each with kite_exudyn
# installed, and `logs_dir` on a file system they all see). Here one local cluster serves both campaigns of the
# page, through its scheduler's address, exactly as an existing cluster would (starting a cluster costs seconds).
# In the suite's quick mode its one worker is a thread of this process, which spares the worker's start-up (its
# imports) on a busy machine.

# %%
from dask.distributed import LocalCluster

cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=processes, protocol="tcp://",
                       dashboard_address=None, scheduler_kwargs={"dashboard_address": "127.0.0.1:0"})
print("scheduler:", cluster.scheduler_address, f"({len(cluster.workers)} workers)")

# %% [markdown]
# ## Seeds
#
# Without a trajectory each sample flies the full model's trim hold (as {func}`kite_exudyn.simulate` does); with
# `plan=True` the campaign plans the pumping cycle once and flies it, with `trajectory=` a given plan.

# %%
import kite_exudyn as kx

model = kx.load_model()
lines = []
seeds_run: kx.CampaignResult = kx.campaign(model, seeds=seeds, duration_s=duration_s,
                                           scheduler=cluster.scheduler_address, progress=lines.append)
print(lines[-1])
print(seeds_run.summary["status"], "-", seeds_run.folder.name)
print(f"{'seed':>4s} {'status':10s} {'power (W)':>10s} {'peak tension (N)':>16s} {'wall (s)':>8s}")
for row in seeds_run.samples.to_pylist():
    print(f"{row['seed']:4d} {row['status']:10s} {row['average_net_power_W']:10.2f} {row['peak_tension_N']:16.2f} "
          f"{row['wall_s']:8.1f}")

# %% [markdown]
# ## The statistics, checked by hand
#
# `statistics` holds, per parameter set, the counts by status and the mean, sample standard deviation and the
# 95 % confidence interval of the mean (Student's t with n - 1 degrees of freedom) of the completed samples.
# The same from the samples table with numpy and scipy:

# %%
import numpy as np
from scipy import stats

power = np.array([r["average_net_power_W"] for r in seeds_run.samples.to_pylist() if r["status"] == "completed"])
n, mean, std = len(power), power.mean(), power.std(ddof=1)
half = stats.t.ppf(0.975, n - 1) * std / np.sqrt(n)
ours = seeds_run.statistics[0]["average_net_power_W"]
print(f"by hand : n = {n}, mean {mean:.3f} W, std {std:.3f} W, 95 % CI {mean - half:.3f} .. {mean + half:.3f} W")
print(f"campaign: n = {ours['n']}, mean {ours['mean']:.3f} W, std {ours['std']:.3f} W, "
      f"95 % CI {ours['ci95'][0]:.3f} .. {ours['ci95'][1]:.3f} W")

# %% [markdown]
# ## A sweep
#
# `sweep={"section.field": [values]}` crosses model parameters with the seeds: every combination is a parameter
# set, each flown with every seed. The swept values reach the flights through the model each sample flies: a model
# changed in code, written to its run folder as `model.json` (every parameter, merged).

# %%
sweep_run = kx.campaign(model, seeds=sweep_seeds, duration_s=duration_s,
                        sweep={"wind.reference_speed_m_s": sweep_speeds_m_s}, scheduler=cluster.scheduler_address)
for s in sweep_run.statistics:
    p = s["average_net_power_W"]
    ci = "" if p["ci95"][0] is None else f", 95 % CI {p['ci95'][0]:.1f} .. {p['ci95'][1]:.1f} W"
    print(f"set {s['set_index']}: {s['parameters']}: {s['completed']}/{s['samples']} completed, "
          f"mean power {p['mean']:.1f} W{ci}")

# %%
import json
from pathlib import Path

one = sweep_run.samples.to_pylist()[-1]
flown = json.loads((Path(one["run_dir"]) / "model.json").read_text())
print(f"sample {one['sample_id']}: its model.json flies wind.reference_speed_m_s = "
      f"{flown['wind']['reference_speed_m_s']} m/s; the samples table says "
      f"{one['wind.reference_speed_m_s']} m/s")

# %%
import matplotlib.pyplot as plt

fig, ax = plt.subplots(figsize=(6, 3.5))
for s in sweep_run.statistics:
    p = s["average_net_power_W"]
    u = s["parameters"]["wind.reference_speed_m_s"]
    if p["ci95"][0] is not None:
        ax.errorbar([u], [p["mean"]], yerr=[[p["mean"] - p["ci95"][0]], [p["ci95"][1] - p["mean"]]], fmt="o",
                    capsize=4, color="C0")
    else:
        ax.plot([u], [p["mean"]], "o", color="C0")
ax.set_xlabel("wind reference speed (m/s)")
ax.set_ylabel("average net power (W)")
ax.set_title("mean and 95 % interval over the seeds")
fig.tight_layout()

# %%
cluster.close()

# %% [markdown]
# The campaign folder `logs/campaign-<hash>/` is named by what defines its samples: running the same campaign
# again resumes it (a complete sample never runs again), and Ctrl-C keeps every finished sample. It also holds
# `samples.parquet`, `summary.json`, a histogram and the sweep figures under `figures/`, and with `record=True` a
# rerun recording of the statistics.
