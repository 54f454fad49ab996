"""A campaign's figures: the distribution of the samples' results per parameter set.

Entry point: :func:`campaign_figures`.
"""

from __future__ import annotations


from pathlib import Path



from ..output.plots import new_figure, pyplot, save_figure

__all__ = ['campaign_figures']


def campaign_figures(folder: str | Path, rows, stats, sets) -> list[Path]:
    """Campaign figures into ``<folder>/figures/``: the average net power histogram of each parameter set, and
    for every swept parameter the mean power with its 95 % confidence interval against the parameter."""
    pyplot()                                      # the Agg backend, before any figure
    out = Path(folder) / "figures"
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    done = [r for r in rows if r["status"] == "completed"]
    fig, axes = new_figure("campaign_power_histogram")
    ax = axes[0, 0]
    for i, ps in enumerate(sets):
        p = [r["average_net_power_W"] for r in done if r["set_index"] == i]
        if p:
            label = ", ".join(f"{k} = {v:g}" for k, v in ps.items()) or "model"
            ax.hist(p, bins=min(20, max(3, len(p) // 2)), alpha=0.6, label=f"{label} (n = {len(p)})")
    ax.set_xlabel("average net power [W]")
    ax.set_ylabel("samples")
    ax.set_title("average net power per flight")
    if sets and any(r["set_index"] == 0 for r in done):
        ax.legend(fontsize=8)
    fig.tight_layout()
    paths.append(save_figure(fig, out, "campaign_power_histogram"))
    for key in sorted({k for ps in sets for k in ps}):
        fig, axes = new_figure("campaign_power_vs_parameter")
        ax = axes[0, 0]
        xs, ms, lo, hi = [], [], [], []
        for s in stats:
            p = s["average_net_power_W"]
            if p["mean"] is None or key not in s["parameters"]:
                continue
            xs.append(float(s["parameters"][key]))
            ms.append(p["mean"])
            lo.append(p["mean"] - (p["ci95"][0] if p["ci95"][0] is not None else p["mean"]))
            hi.append((p["ci95"][1] if p["ci95"][1] is not None else p["mean"]) - p["mean"])
        ax.errorbar(xs, ms, yerr=[lo, hi], fmt="o", capsize=4)
        ax.set_xlabel(key)
        ax.set_ylabel("mean average net power [W] (95 % CI)")
        ax.set_title(f"power against {key}")
        fig.tight_layout()
        paths.append(save_figure(fig, out, f"campaign_power_vs_{key.replace('.', '_')}"))
    return paths
