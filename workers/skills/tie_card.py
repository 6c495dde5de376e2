"""The tie-by-tie part of a skill card: tie points per height and per height band."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from workers.skills.evaluate import EpisodeResult, _nanmedian
from workers.skills.loader import Skill


def fmt(v: Any, nd: int = 2) -> str:
    """A number with ``nd`` decimals, "–" for None (a card cell)."""
    return "–" if v is None else f"{v:.{nd}f}"


#: Height bands of the tie-by-tie summary [m]: slabs and mats, tables, walls (lower bound inclusive).
TIE_BANDS: tuple[tuple[str, float, float], ...] = (("slab 0.05-0.40", 0.0, 0.4), ("table 0.40-1.00", 0.4, 1.0),
                                                   ("wall 1.00-1.60", 1.0, 1.6 + 1e-9))


def tie_bands(results: Sequence[EpisodeResult]) -> dict[str, dict[str, float | None]]:
    """Tie mode: per height band, the share of points tied, within 3 cm, and median time per tie and reach."""
    out: dict[str, dict[str, float | None]] = {}
    for name, lo, hi in TIE_BANDS:
        rs = [r for r in results if r.ties and lo <= r.height < hi]
        if not rs:
            continue
        n = sum(r.ties for r in rs)
        near = sum(d <= 0.03 for r in rs for d in r.tool_min_dist_m)
        ts, rc = [x for r in rs for x in r.tie_s], [x for r in rs for x in r.reach_s]
        out[name] = {"ties": n, "ties_done_rate": sum(r.ties_done for r in rs) / n, "tool_within_3cm_rate": near / n,
                     "median_tie_s": float(np.median(ts)) if ts else None,
                     "median_reach_s": float(np.median(rc)) if rc else None,
                     "lower_s": _nanmedian([r.lower_s for r in rs]),
                     "lower_posture_s": _nanmedian([r.lower_posture_s for r in rs]),
                     "rise_posture_s": _nanmedian([r.rise_posture_s for r in rs])}
    return out



def tie_lines(m: dict[str, Any], skill: Skill) -> list[str]:
    """Tie mode: the tie points per height (reached by the tool hand, time per tie, reach time)."""
    rows = {h: r for h, r in m["heights"].items() if "ties" in r}
    tc = skill.env_config.ties
    if not rows or tc is None:
        return []
    out = ["", "## Tie by tie (same episodes)", "",
           f"Each episode holds {tc.count[0]}–{tc.count[1]} tie points {tc.spacing_m[0]:.2f}–{tc.spacing_m[1]:.2f} m "
           f"apart and a tool cycle of {tc.cycle_s[0]:.1f}–{tc.cycle_s[1]:.1f} s (drawn per episode seed). A tie "
           f"advances only while the {tc.tool_hand} (tool) hand is within {tc.reach_tol_m * 100:.0f} cm of the point "
           "and the other hand is in the work-area box around it. Per tie = from one finished tie to the next "
           "(reach + cycle); reach = that minus the cycle.", "",
           "| height [m] | tie points | tied | tool hand ≤ 3 cm | median per tie [s] | median reach [s] | "
           "median closest tool dist [m] |", "|---|---|---|---|---|---|---|"]
    for h, r in rows.items():
        out.append(f"| {h} | {r['ties']} | {r['ties_done_rate']:.2f} | {r['tool_within_3cm_rate']:.2f} | "
                   f"{fmt(r['median_tie_s'])} | {fmt(r['median_reach_s'])} | {fmt(r['median_tool_min_dist_m'], 3)} |")
    bands = m.get("tie_bands") or {}
    if bands:
        out += ["", "By height band (all grid episodes in the band):", "",
                "| band [m] | tie points | tied | tool hand ≤ 3 cm | median per tie [s] | median reach [s] |",
                "|---|---|---|---|---|---|"]
        for name, b in bands.items():
            out.append(f"| {name} | {b['ties']} | {b['ties_done_rate']:.2f} | {b['tool_within_3cm_rate']:.2f} | "
                       f"{fmt(b['median_tie_s'])} | {fmt(b['median_reach_s'])} |")
        if any(b.get("lower_posture_s") is not None for b in bands.values()):
            out += ["", "Lowering and rise by band, median over the episodes without a fall. *Posture* is measured as the "
                    "real bends' phases are (the root height: lowering from the last standing frame to within 15 % of "
                    "the drop above the lowest point, rise back to standing; `workers.motion.retarget.bends`); "
                    "*hands* is from the start to both hands in the work area. Real CMU bends: "
                    "`python benchmarks/tie_timing.py`.", "",
                    "| band [m] | lowering, posture [s] | rise, posture [s] | lowering, hands [s] |", "|---|---|---|---|"]
            for name, b in bands.items():
                out.append(f"| {name} | {fmt(b.get('lower_posture_s'))} | {fmt(b.get('rise_posture_s'))} | "
                           f"{fmt(b.get('lower_s'))} |")
    return out
