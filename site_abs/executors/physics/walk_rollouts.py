"""Walk rollouts of the learned walk skill: how long real (simulated) walks take, for the surrogate.

Each rollout is one random course of the skill's own course distribution (2–12 m, 1–4 waypoints,
turns up to 180°), walked from standing until the skill stands still at the goal — the same
"arrived" rule the physics executor ends a walk with. Courses come from ``seed + k``; calibration
seeds are kept apart from training's and evaluation's (see ``CALIBRATION_SEED``).
"""

from __future__ import annotations

import math

import numpy as np
from tqdm import tqdm

from site_abs.calibration import WalkSample, WalkTiming, fit_walk_timing, path_turning
from workers.locomotion import WalkSkill, random_course

#: First course seed of walk calibration (training uses seed + 1000·env, evaluation 5,000,000 + k).
CALIBRATION_SEED = 7_000_000


def walk_rollouts(skill: WalkSkill, episodes: int, seed: int = CALIBRATION_SEED,
                  progress: bool = True) -> tuple[list[WalkSample], int]:
    """Measured walks (successful ones) and the number of courses that did not arrive."""
    env = skill.make_env()
    samples: list[WalkSample] = []
    failed = 0
    for k in tqdm(range(episodes), desc="walk rollouts", disable=not progress):
        course = random_course(np.random.default_rng(seed + k), env.cfg.course.evaluation())
        obs, _ = env.reset(seed=seed + k, options={"course": course, "rsi": False})
        info: dict = {}
        while True:
            obs, _, terminated, truncated, info = env.step(skill.act(obs)[0])
            if terminated or truncated:
                break
        if info.get("is_success") and math.isfinite(float(info["t"])):
            samples.append(WalkSample(float(course.length), path_turning(course.points), float(info["t"])))
        else:
            failed += 1
    return samples, failed


def calibrate_walk(skill: WalkSkill, episodes: int = 60, seed: int = CALIBRATION_SEED,
                   progress: bool = True) -> WalkTiming:
    """Fit the surrogate's walk timing to ``episodes`` rollouts of ``skill``."""
    samples, failed = walk_rollouts(skill, episodes, seed, progress)
    return fit_walk_timing(samples, source=f"physics rollouts of the walk skill {skill.folder.name}: "
                                           f"{len(samples)} random courses (seeds {seed}..{seed + episodes - 1}), "
                                           f"{failed} did not arrive")
