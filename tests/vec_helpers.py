"""Shared by the VecEnv and training tests: a tiny tying spec, a recorded VecEnv rollout, skill-env factories."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import VecEnv

from workers.skill_env import SkillEnv, SkillEnvConfig

#: A two-height tying spec that trains in seconds.
TINY = """
name: tiny_tie
task: tie_area
height_range: [0.5, 0.8]
area_half_size: [0.12, 0.12, 0.10]
work_s: 3.0
start_phase: lower
demonstrations:
  synthetic: {heights: [0.5, 0.8], per_height: 1, seed: 0}
reference: {heights: [0.5, 0.8]}
preset: fast
"""


def rollout(venv: VecEnv, actions: np.ndarray) -> list[Any]:
    """Everything ``venv`` returns over ``actions`` (reset, each step, the reset infos after each), then closed."""
    venv.seed(7)
    out: list[Any] = [venv.reset(), list(venv.reset_infos)]
    for a in actions:
        out.append(venv.step(a))
        out.append(list(venv.reset_infos))
    venv.close()
    return out


def skill_fns(library: Any, n: int, **cfg: Any) -> list[Callable[[], gym.Env]]:
    """``n`` skill-env factories (heights 0.1-1.5 m, seeds 100 + i), ``cfg`` overriding the env config."""
    def make(i: int) -> Callable[[], gym.Env]:
        def _f() -> gym.Env:
            env = SkillEnv(library, SkillEnvConfig(height_range=(0.1, 1.5), **cfg))
            env.reset(seed=100 + i)
            return env

        return _f

    return [make(i) for i in range(n)]
