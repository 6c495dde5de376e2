"""A walk model (or checkpoint) on three hand-made courses, from standing and from a mid-walk state.

    python benchmarks/walk_hand_courses.py RUN_OR_CHECKPOINT [--spec workers/skill_specs/walk.yaml]

Courses: 8 m straight started facing along the path; 4 m then a 90° left turn and 4 m; 6 m straight started
facing the opposite way. Per course and start: time, path progress, fall, reached, and the medians of the
body's planar speed and of the command's reference speed ``v_ref`` and path speed ``v_path``. This is what
showed that run 4 walked only while its reference speed sat at the facing-away floor (models/walk/NOTES.md).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from pathlib import Path

import numpy as np
import torch

from workers.locomotion import WalkSkill
from workers.locomotion.assist import AssistConfig
from workers.locomotion.course import Course
from workers.locomotion.walk_env import WalkEnv, walk_obs_dim
from workers.training.spec import load_skill_spec

COURSES = {
    "straight_8m": Course(np.array([[0.0, 0.0], [8.0, 0.0]]), 0.0),
    "turn_90": Course(np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 4.0]]), 0.0),
    "facing_away": Course(np.array([[0.0, 0.0], [6.0, 0.0]]), math.pi),
}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model", type=Path, help="a walk run or model folder, or one of its ckpt/step_* folders")
    ap.add_argument("--spec", type=Path, default=Path("workers/skill_specs/walk.yaml"))
    a = ap.parse_args(argv)
    torch.set_num_threads(1)
    spec = load_skill_spec(a.spec)
    adapter = spec.make_adapter()
    env = WalkEnv(dataclasses.replace(spec.env, rsi_prob=0.0, assist=AssistConfig()), adapter.cycle, adapter.starts)
    layers, mean, std = WalkSkill.load_actor(a.model, walk_obs_dim(spec.env))
    skill = WalkSkill(a.model, layers, mean, std, env.cfg, adapter.cycle)
    print(f"{'course':12s} {'start':9s} {'t_s':>5s} {'progress':>8s} {'fell':>5s} {'reached':>7s} "
          f"{'speed':>6s} {'v_ref':>6s} {'v_path':>6s}")
    for name, course in COURSES.items():
        for rsi in (False, True):
            obs, _ = env.reset(seed=1, options={"course": course, "rsi": rsi})
            done, info, speed, v_ref, v_path = False, {}, [], [], []
            while not done:
                obs, _, term, trunc, info = env.step(skill.act(obs))
                done = term or trunc
                speed.append(info["speed"])
                v_ref.append(env.state.v_ref)
                v_path.append(env.state.v_path)
            print(f"{name:12s} {'mid-walk' if rsi else 'standing':9s} {info['t']:5.1f} {info.get('progress', 0):8.2f} "
                  f"{str(bool(info['fallen'])):>5s} {str(bool(info.get('is_success'))):>7s} {np.median(speed):6.2f} "
                  f"{np.median(v_ref):6.2f} {np.median(v_path):6.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
