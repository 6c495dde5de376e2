"""Motion-feature transitions for the style comparison: the learned walk's rollouts and the kinematic gaits.

All rows are the discriminator's ``[x(s_n), x(s_{n+1})]`` at 30 Hz (``workers.skills.style`` scores them).
The procedural gait (the executor's ``walk:kinematic-gait`` today) and the fitted mocap cycle are played
kinematically along the same random courses the policy walks.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from workers.locomotion.course import random_course
from workers.locomotion.walk_env import WalkEnv
from workers.motion import Clip, ClipMeta

try:
    from workers.locomotion.gait import GaitConfig, Polyline, gait_qpos
except ImportError:  # pragma: no cover - before the move of site_abs/walking.py
    from site_abs.walking import GaitConfig, Polyline, gait_qpos  # type: ignore[no-redef]

Policy = Callable[[np.ndarray], np.ndarray]


def policy_transitions(env: WalkEnv, policy: Policy, seeds: list[int]) -> np.ndarray:
    """Transitions of the policy's motion features over the courses of ``seeds``, (M, 2·MOTION_DIM)."""
    from workers.locomotion.command import COMMAND_DIM
    from workers.locomotion.walk_env import WALK_OBS_DIM

    rows = []
    for seed in seeds:
        course = random_course(np.random.default_rng(seed), env.cfg.course.evaluation())
        obs, _ = env.reset(seed=seed, options={"course": course, "rsi": False})
        prev = obs[COMMAND_DIM:WALK_OBS_DIM].astype(np.float64)
        done = False
        while not done:
            obs, _, term, trunc, _ = env.step(policy(obs[None])[0])
            done = term or trunc
            cur = obs[COMMAND_DIM:WALK_OBS_DIM].astype(np.float64)
            if not term:  # a fall's last observation may be the zero vector of an unstable state
                rows.append(np.concatenate([prev, cur]))
            prev = cur
    return np.asarray(rows)


def procedural_gait_clip(points: np.ndarray, yaw0: float, cfg: GaitConfig, fps: float = 30.0) -> Clip:
    """The procedural gait played along ``points`` at ``cfg.speed_mps`` as a clip."""
    path = Polyline.of([tuple(p) for p in points])
    n = max(2, int(path.length / cfg.speed_mps * fps) + 1)
    q = np.array([gait_qpos(path, min(k * cfg.speed_mps / fps, path.length), cfg, yaw0) for k in range(n)])
    return Clip(q[:, :3], q[:, 3:7], q[:, 7:], ClipMeta(skill="walk", work_height=math.nan, fps=fps,
                                                        source="procedural-gait"))


def procedural_transitions(env: WalkEnv, seeds: list[int], cfg: GaitConfig | None = None) -> np.ndarray:
    """Transitions of the procedural gait on the courses of ``seeds``."""
    from workers.skills import clip_transitions

    cfg = cfg or GaitConfig()
    rows = [clip_transitions(procedural_gait_clip(random_course(np.random.default_rng(s), env.cfg.course.evaluation()).points,
                                                  0.0, cfg)) for s in seeds]
    return np.concatenate(rows)
