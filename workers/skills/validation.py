"""Validation episodes of a training candidate (checkpoint selection, :mod:`workers.training.selection`).

Here rather than in the trainer: a candidate is rolled out as the executor runs a skill (:class:`Skill`), and the
skills layer sits above training. ``site-abs train`` hands :func:`validate_tie_candidate` to the trainer.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from workers.skill_env import SkillEnv
from workers.skills.evaluate import run_episode
from workers.skills.loader import Skill, build_policy, load_weights


def validate_tie_candidate(adapter: Any, folder: Path, preset: Any, cfg: Any,
                           progress: Callable[[int], None] | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Roll out the candidate in ``folder`` (policy and normaliser) deterministically on ``cfg``'s validation
    episodes in the tying env of ``adapter``'s spec (no RSI, the evaluation's start): (heights, success, fell),
    the last two shaped (heights, episodes)."""
    policy = build_policy(list(preset.ppo.net_arch), float(preset.ppo.log_std_init))
    mean, std = load_weights(folder, policy)
    env_cfg = adapter.spec.env
    skill = Skill(folder, policy, mean, std, env_cfg, adapter.library, {})
    env = SkillEnv(adapter.library, env_cfg)
    heights = cfg.heights(*env_cfg.height_range)
    success = np.zeros((len(heights), cfg.episodes), dtype=bool)
    fell = np.zeros_like(success)
    for i, h in enumerate(heights):
        for j in range(cfg.episodes):
            r = run_episode(env, skill.act, float(h), cfg.seed + j)
            success[i, j], fell[i, j] = r.success, r.fell
            if progress is not None:
                progress(1)
    env.close()
    return heights, success, fell
