"""One training run: what was asked (:class:`TrainRequest`) and what it holds (:class:`TrainSession`)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecNormalize

from workers.training.adapter import TrainingAdapter
from workers.training.discriminator import DiscriminatorTrainer
from workers.training.gail import GAILRewardWrapper
from workers.training.presets import Preset


@dataclass(frozen=True)
class TrainRequest:
    """One training run."""

    spec: Any  # a skill spec with name, raw, preset and make_adapter() (SkillSpec or the arm's)
    preset: Preset
    steps: int  # environment samples to train for (PPO); ignored for method 'bc'
    seed: int
    out: Path
    resume: bool = False
    progress: bool = True
    command: str = ""
    init_from: Path | None = None  # model folder to warm-start policy, normaliser and discriminator from
    # Checkpoint selection's validation rollouts, (adapter, candidate folder, preset, SelectionConfig, progress) ->
    # (heights, success, fell); needed when the spec has ``selection`` (site-abs train passes
    # workers.skills.validate_tie_candidate).
    validator: Callable[..., tuple[np.ndarray, np.ndarray, np.ndarray]] | None = None


@dataclass
class TrainSession:
    """Everything a run holds; built fresh or from a checkpoint."""

    model: PPO
    venv: VecNormalize
    disc: DiscriminatorTrainer | None
    wrapper: GAILRewardWrapper | None
    adapter: TrainingAdapter
    history: list[dict[str, Any]]
    elapsed_s: float
    init_from: dict[str, Any] | None = None  # what --init-from loaded (training.json's ``init_from``)
    selection: dict[str, Any] | None = None  # checkpoint selection's record (training.json's ``selection``)
