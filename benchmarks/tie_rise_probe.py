"""Does a slower reference rise stop a tie-by-tie model's fall after the rise? Same weights, reference rebuilt.

    python benchmarks/tie_rise_probe.py MODEL HEIGHTS RISE_S [--episodes 6] [--lower-s 0.5]

Rebuilds MODEL's reference from the demonstrator's canonical clips at the spec's reference heights with the
given lowering and rise times, keeps MODEL's policy and env, and rolls ``--episodes`` deterministic episodes
(seeds 200, 201, ...) per height. Prints successes and falls per height. Session 10 on session 9's weights
(models/rebar_tie_points at commit f1259fb; models/rebar_tie_points/NOTES.md): `0.4 0.6` 0 of 6 episodes;
`0.3,0.4,0.5 0.85` 18 of 18; `0.05,0.1,0.2,0.25,0.55,0.6,0.9,1.2,1.55 0.8` 54 of 54.
"""

from __future__ import annotations

import argparse

import torch

from workers.motion.demonstrator import DemoConfig
from workers.motion.demonstrator.generate import canonical_clip
from workers.motion.reference import ReferenceLibrary
from workers.skill_env import SkillEnv
from workers.skills.evaluate import run_episode
from workers.skills.loader import Skill


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model")
    ap.add_argument("heights", help="comma-separated work heights [m]")
    ap.add_argument("rise_s", type=float)
    ap.add_argument("--lower-s", type=float, default=0.5)
    ap.add_argument("--episodes", type=int, default=6)
    a = ap.parse_args(argv)
    torch.set_num_threads(1)
    sk = Skill.load(a.model)
    ref_heights = [float(c.meta.work_height) for c in sk.library.clips]
    lib = ReferenceLibrary([canonical_clip(h, DemoConfig(lower_s=a.lower_s, rise_s=a.rise_s)) for h in ref_heights])
    env = SkillEnv(lib, sk.env_config)
    for h in (float(x) for x in a.heights.split(",")):
        runs = [run_episode(env, sk.act, h, 200 + k) for k in range(a.episodes)]
        ok, fell = sum(r.success for r in runs), sum(r.fell for r in runs)
        print(f"rise {a.rise_s} s, lower {a.lower_s} s, height {h:.2f} m: success {ok}/{a.episodes}, "
              f"falls {fell}/{a.episodes}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
