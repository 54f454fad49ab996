"""The rerun recording of a campaign: the samples' results and the statistics per parameter set.

Entry point: :class:`CampaignRecorder`.
"""

from __future__ import annotations



import numpy as np

from ..output.rerun import PALETTE, Recorder

__all__ = ['CampaignRecorder']


class CampaignRecorder(Recorder):
    """Recording of a campaign's statistics (:mod:`kite_exudyn.campaigns.campaign`), on a ``sample`` timeline (samples in
    completion order): ``/campaign/set<i>/power_W`` the average net power of each completed sample,
    ``/campaign/set<i>/mean_W`` and ``ci_low_W`` / ``ci_high_W`` the running mean and its 95 % interval, and a
    bar chart ``/campaign/set<i>/histogram`` of the powers; ``/campaign/summary`` the statistics as text."""

    def _blueprint(self):
        import rerun.blueprint as rrb
        return rrb.Blueprint(rrb.Horizontal(
            rrb.TimeSeriesView(name="average net power per sample [W]", origin="/campaign"),
            rrb.Vertical(rrb.BarChartView(name="power histogram", origin="/campaign/set00/histogram"),
                         rrb.TextDocumentView(name="statistics", origin="/campaign/summary"))),
            collapse_panels=True)

    def log_campaign(self, series: list[dict], table_markdown: str) -> None:
        """``series``: per parameter set ``label``, ``power_W`` (completed samples in completion order),
        ``mean_W``, ``ci_low_W``, ``ci_high_W`` (running, same length; None where undefined) and ``histogram``
        (counts); ``table_markdown``: the statistics table."""
        rec = self.rec
        if rec is None:
            return
        import rerun as rr
        for i, ser in enumerate(series):
            base = f"/campaign/set{i:02d}"
            colour = PALETTE[i % len(PALETTE)]
            label = ser["label"]
            rec.log(f"{base}/power_W", rr.SeriesPoints(names=[f"{label} [W]"], colors=[colour], marker_sizes=[3.0]),
                    static=True)
            rec.log(f"{base}/mean_W", rr.SeriesLines(names=[f"mean, {label} [W]"], colors=[colour], widths=[2.0]),
                    static=True)
            for k, p in enumerate(ser["power_W"]):
                rec.set_time("sample", sequence=k)
                rec.log(f"{base}/power_W", rr.Scalars(p))
                rec.log(f"{base}/mean_W", rr.Scalars(ser["mean_W"][k]))
                if ser["ci_low_W"][k] is not None:
                    rec.log(f"{base}/ci_low_W", rr.Scalars(ser["ci_low_W"][k]))
                    rec.log(f"{base}/ci_high_W", rr.Scalars(ser["ci_high_W"][k]))
            if len(ser["histogram"]):
                rec.log(f"{base}/histogram", rr.BarChart(np.asarray(ser["histogram"], dtype=np.float64)), static=True)
        rec.log("/campaign/summary", rr.TextDocument(table_markdown, media_type="text/markdown"), static=True)
        rec.flush()
