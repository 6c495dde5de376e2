"""Lowering and rise of tying skills against real motion-capture bends, measured the same way (issue #15's
timing bar: within 30 % of the real clips' at matching heights).

    OMP_NUM_THREADS=1 python benchmarks/tie_timing.py [MODEL ...] [--clips models/rebar_tie_mocap/demos]
        [--heights 0.15] [--episodes 16]

The real clips' phases come from their import (``site-abs import-bvh --bends``: ``bend_phases`` on the root
height: the lowering from the last standing frame, within 10 % of the drop below the top, to the first frame
within 15 % of the drop above the lowest point; the rise from the end of that low stretch back to standing).
Each model's episodes (``site-abs eval``'s default start, deterministic policy, seeds 10,000 + i) are measured
with the same function on the body's root height (``EpisodeResult.lower_posture_s`` / ``rise_posture_s``);
episodes with a fall are left out. Printed per model and height: median lowering and rise, and their ratio to
the clips' medians (the bar: 0.7-1.3). The default heights are the clips' own work heights.

Also per model: its kinematic reference clips (``reference/``) measured the same way against their phase spans
(``meta.phases``, what ``demonstrator: {lower_s, rise_s}`` sets), and the demonstrator timing whose clips would
measure as the real bends do (span × real median / measured): the timing fitted to the real clips.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import torch  # noqa: E402

from workers.motion import load_clip  # noqa: E402
from workers.motion.retarget import bend_phases  # noqa: E402
from workers.skills import Skill  # noqa: E402
from workers.skills.evaluate import run_episode  # noqa: E402


def clip_timing(folder: Path) -> tuple[list[float], list[float], list[float]]:
    """Work heights, lowering and rise [s] of the bend clips in ``folder`` (their ``lower`` / ``rise`` phases)."""
    hs, lows, rises = [], [], []
    for f in sorted(folder.glob("*.npz")):
        c = load_clip(f)
        ph = c.meta.phases
        if "lower" not in ph or "rise" not in ph:
            continue
        hs.append(float(c.meta.work_height))
        lows.append((ph["lower"][1] - ph["lower"][0]) / c.meta.fps)
        rises.append((ph["rise"][1] - ph["rise"][0]) / c.meta.fps)
    return hs, lows, rises


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("models", nargs="*", type=Path, default=[Path("models/rebar_tie_points")])
    ap.add_argument("--clips", type=Path, default=Path("models/rebar_tie_mocap/demos"))
    ap.add_argument("--heights", type=float, nargs="+", default=None, help="default: the clips' work heights")
    ap.add_argument("--episodes", type=int, default=16)
    a = ap.parse_args()
    torch.set_num_threads(1)
    hs, lows, rises = clip_timing(a.clips)
    if not hs:
        raise SystemExit(f"{a.clips}: no bend clips with lower and rise phases; import some with "
                         "`site-abs import-bvh FILE --map cmu --bends --out DIR`")
    real_low, real_rise = float(np.median(lows)), float(np.median(rises))
    print(f"real bends ({a.clips}, {len(hs)} clips at {sorted(set(hs))} m): lowering {min(lows):.2f}-{max(lows):.2f} s "
          f"(median {real_low:.2f}), rise {min(rises):.2f}-{max(rises):.2f} s (median {real_rise:.2f})")
    heights = a.heights if a.heights is not None else sorted(set(hs))
    for model in a.models:
        spans, measured = [], []
        for f in sorted((model / "reference").glob("*.npz")):
            c = load_clip(f)
            ph, mp = bend_phases(c.root_pos[:, 2]), c.meta.phases
            if ph and "lower" in mp and "rise" in mp:
                spans.append([(mp[k][1] - mp[k][0]) / c.meta.fps for k in ("lower", "rise")])
                measured.append([(ph[k][1] - ph[k][0]) / c.meta.fps for k in ("lower", "rise")])
        if spans:
            s, m = np.median(spans, axis=0), np.median(measured, axis=0)
            print(f"{model}: reference clips ({len(spans)} that bend down) lower / rise span {s[0]:.2f} / {s[1]:.2f} s, "
                  f"measured {m[0]:.2f} / {m[1]:.2f} s; fitted to the real bends: demonstrator lower_s "
                  f"{s[0] * real_low / m[0]:.2f}, rise_s {s[1] * real_rise / m[1]:.2f}")
    print("| model | height [m] | episodes without a fall | lowering [s] | / real | rise [s] | / real |\n"
          "|---|---|---|---|---|---|---|")
    for model in a.models:
        skill = Skill.load(model)
        env = skill.make_env()
        for h in heights:
            rs = [run_episode(env, skill.act, h, 10_000 + i) for i in range(a.episodes)]
            lo = [r.lower_posture_s for r in rs if np.isfinite(r.lower_posture_s)]
            ri = [r.rise_posture_s for r in rs if np.isfinite(r.rise_posture_s)]
            ml = float(np.median(lo)) if lo else float("nan")
            mr = float(np.median(ri)) if ri else float("nan")
            print(f"| {model} | {h:.2f} | {sum(not r.fell for r in rs)} / {len(rs)} | {ml:.2f} | {ml / real_low:.2f} "
                  f"| {mr:.2f} | {mr / real_rise:.2f} |", flush=True)


if __name__ == "__main__":
    main()
