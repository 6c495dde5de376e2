"""Site-world tying rollouts with and without the physics executor's placement noise, per height.

    python benchmarks/site_start_noise.py MODEL HEIGHTS [--rollouts 16]

HEIGHTS is comma-separated, e.g. ``0.3,0.1``. The rollouts are ``site-abs calibrate``'s
(:func:`site_abs.executors.physics.calibrate.run_rollouts`: one patch per rollout, 16 per world, rng seed 0).
With the noise, ``TieJob.place`` moves the body by the skill env's start noise and leaves the patch's tie
points where they are. Without it, the body stands exactly at its nominal offset from them, the only geometry
a skill trained with ``start_noise: rigid`` ever saw (the skill env's noise moved the body and the points
together). Session 11, shipped model at 0.30 m: 11 of 16 with the noise, 16 of 16 without
(models/rebar_tie_points/NOTES.md).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

import site_abs.executors.physics.calibrate as cal
from workers.skills.loader import Skill


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model", type=Path)
    ap.add_argument("heights", help="comma-separated work heights [m]")
    ap.add_argument("--rollouts", type=int, default=16)
    a = ap.parse_args(argv)
    torch.set_num_threads(1)
    skill = Skill.load(a.model)
    heights = [float(h) for h in a.heights.split(",")]
    print(f"{'height':>6s} {'with noise':>10s} {'without':>8s}")
    rows: dict[float, list[int]] = {}
    for noisy in (True, False):
        for h in heights:
            rs = cal.run_rollouts(skill, [h] * a.rollouts, np.random.default_rng(0), placement_noise=noisy)
            rows.setdefault(h, []).append(sum(r.ok for r in rs))
    for h, (with_noise, without) in rows.items():
        print(f"{h:6.2f} {with_noise:>5d} / {a.rollouts:<2d} {without:>4d} / {a.rollouts}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
