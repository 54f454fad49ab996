"""The comparison with the paper's reference results (SPEC §10): rows and the printed table.

Entry points: :data:`PAPER` (the paper's figures: Section VI, the planned cycle 19.6 kJ / 490 W, one simulated
cycle 447 W / 17.88 kJ, the repeated cycles 490 W), :func:`comparison_rows` (plan and flight summaries -> rows of
quantity, ours, paper, relative difference, unit), :func:`format_table` (rows + wall times -> text).
"""

from __future__ import annotations

import math

__all__ = ["PAPER", "comparison_rows", "format_table", "protocol_rows", "format_protocols"]

#: the paper's reference results (SPEC §10)
PAPER = {"plan_energy_J": 19600.0, "plan_power_W": 490.0, "fly1_power_W": 447.0, "fly1_energy_J": 17880.0,
         "flyN_power_W": 490.0, "flyN_energy_per_cycle_J": 19600.0}


def comparison_rows(plan: dict | None, fly1: dict | None, flyN: dict | None, cycles: int) -> list[dict]:
    """Rows (quantity, ours, paper, relative difference, unit) of the comparison table; the flights' wing rows
    (peak deflection ratio, linear-validity flag) and angle-of-attack rows (largest |alpha| per surface group, the
    time beyond the attached-flow range, its flag) have no paper value (``paper`` None)."""
    rows = []

    def add(name, ours, paper, unit):
        rel = (ours - paper) / paper if ours is not None and paper is not None else None
        rows.append({"quantity": name, "value": ours, "paper": paper, "relative_difference": rel, "unit": unit})

    def wing(label, fly):
        """The linear-validity monitor of a flight: no paper value."""
        if "max_wing_deflection_ratio" not in fly:
            return
        add(f"{label}, peak wing deflection / clamp-to-free-edge length", fly["max_wing_deflection_ratio"], None, "")
        add(f"{label}, linear wing (peak <= {fly['linear_wing_threshold_ratio']:g} L)", fly["linear_wing_valid"], None,
            "")

    def alpha(label, fly):
        """The angle-of-attack monitor of a flight (kite_exudyn.attached_flow): no paper value."""
        if fly.get("max_alpha_rad") is None:
            return
        for group, a in fly["max_alpha_rad"].items():
            add(f"{label}, largest |alpha|, {group}", math.degrees(a), None, "deg")
        add(f"{label}, time beyond |alpha| = {math.degrees(fly['alpha_attached_max_rad']):.4g} deg",
            fly["alpha_beyond_range_s"], None, "s")
        add(f"{label}, attached flow (|alpha| <= {math.degrees(fly['alpha_attached_max_rad']):.4g} deg, "
            f"stall {fly['stall']})", fly["attached_flow_valid"], None, "")

    if plan:
        add("planner net energy per cycle", plan["energy_J"], PAPER["plan_energy_J"], "J")
        add("planner average power", plan["average_power_W"], PAPER["plan_power_W"], "W")
    if fly1:
        add("1 cycle, average net power", fly1["average_net_power_W"], PAPER["fly1_power_W"], "W")
        add("1 cycle, net energy", fly1["net_energy_J"], PAPER["fly1_energy_J"], "J")
        wing("1 cycle", fly1)
        alpha("1 cycle", fly1)
    if flyN:
        per = flyN["energy_per_cycle_J"]
        add(f"{cycles} cycles, average net power", flyN["average_net_power_W"], PAPER["flyN_power_W"], "W")
        add(f"{cycles} cycles, mean energy per cycle", sum(per) / len(per) if per else None,
            PAPER["flyN_energy_per_cycle_J"], "J")
        wing(f"{cycles} cycles", flyN)
        alpha(f"{cycles} cycles", flyN)
    return rows


def format_table(rows: list[dict], walls: dict[str, float]) -> str:
    head = ("quantity", "ours", "paper", "difference")
    body = []
    for r in rows:
        val = r["value"]
        if val is None:
            v = "n/a"
        elif isinstance(val, bool):
            v = "yes" if val else "no"
        elif r["unit"] == "s":
            v = f"{val:.3g} s"
        elif r["unit"]:
            v = f"{val:.1f} {r['unit']}"
        else:
            v = f"{val:.3g}"
        d = "n/a" if r["relative_difference"] is None else f"{100 * r['relative_difference']:+.1f} %"
        p = "-" if r["paper"] is None else f"{r['paper']:.1f} {r['unit']}"
        body.append((r["quantity"], v, p, d))
    for stage, w in walls.items():
        body.append((f"wall time, {stage}", f"{w:.1f} s", "", ""))
    w = [max(len(x[i]) for x in [head] + body) for i in range(4)]
    lines = ["  ".join(h.ljust(w[i]) for i, h in enumerate(head)), "  ".join("-" * x for x in w)]
    lines += ["  ".join(c.ljust(w[i]) for i, c in enumerate(row)) for row in body]
    return "\n".join(lines)


def _closure(fly: dict | None) -> dict:
    if not fly:
        return {}
    per = fly.get("cycle_energy_J") or fly.get("energy_per_cycle_J") or []
    dl = fly.get("cycle_end_tether_offset_m") or []
    off = fly.get("cycle_end_offset_m") or []
    return {"mean_energy_per_cycle_J": sum(per) / len(per) if per else None,
            "max_end_tether_offset_m": max((abs(v) for v in dl), default=None),
            "max_end_offset_m": max(off, default=None), "closed_cycles": fly.get("closed_cycles"),
            "cycles_flown": len(off), "energy_trend_per_cycle": fly.get("energy_trend_per_cycle")}


def protocol_rows(stages: dict, cycles: int) -> list[dict]:
    """The two protocols side by side, one row each: the paper's (its plan played back open loop) and ours (the
    identified periodic plan tracked by the LQR): plan energy, 1- and N-cycle power, and the N-cycle flight's
    closure (mean energy per cycle, the largest tether-length and position offset of a cycle end from the start,
    how many cycles closed, the per-cycle energy trend). A protocol whose stages are missing is left out."""
    rows = []
    for name, plan_key, pre in (("paper: open loop", "plan", "fly"), ("identified periodic: closed loop (LQR)",
                                                                     "plan_periodic", "closed")):
        plan, f1, fN = stages.get(plan_key), stages.get(f"{pre}_1cycle"), stages.get(f"{pre}_{cycles}cycles")
        if not plan:
            continue
        row = {"protocol": name, "plan_energy_J": plan.get("energy_J"),
               "power_1cycle_W": f1.get("average_net_power_W") if f1 else None,
               "power_N_cycles_W": fN.get("average_net_power_W") if fN else None, "cycles": cycles}
        row.update(_closure(fN))
        e = row.get("mean_energy_per_cycle_J")
        row["energy_per_cycle_over_plan"] = e / row["plan_energy_J"] if e is not None and row["plan_energy_J"] else None
        rows.append(row)
    return rows


def format_protocols(rows: list[dict], cycles: int) -> str:
    """The protocols table as text (one line per protocol)."""
    head = ("protocol", "plan", "1 cycle", f"{cycles} cycles", "per cycle / plan", "max |dL| end", "max offset end",
            "closed", "trend")

    def f(v, fmt):
        return "n/a" if v is None else fmt.format(v)
    body = [(r["protocol"], f(r["plan_energy_J"], "{:.0f} J"), f(r["power_1cycle_W"], "{:.1f} W"),
             f(r["power_N_cycles_W"], "{:.1f} W"), f(r.get("energy_per_cycle_over_plan"), "{:.1%}"),
             f(r.get("max_end_tether_offset_m"), "{:.1f} m"), f(r.get("max_end_offset_m"), "{:.1f} m"),
             f"{r.get('closed_cycles')}/{r.get('cycles_flown')}" if r.get("cycles_flown") else "n/a",
             f(r.get("energy_trend_per_cycle"), "{:+.1%}")) for r in rows]
    w = [max(len(x[i]) for x in [head] + body) for i in range(len(head))]
    lines = ["  ".join(h.ljust(w[i]) for i, h in enumerate(head)), "  ".join("-" * x for x in w)]
    lines += ["  ".join(c.ljust(w[i]) for i, c in enumerate(row)) for row in body]
    return "\n".join(lines) + ("\n(closed: cycle ends with the tether within 5 m of its initial length and the "
                                "fuselage within 10 m of its start)")
