"""What the trainer needs from a task, so one GAIL/BC implementation serves every worker kind.

A :class:`TrainingAdapter` gives the env factories, the discriminator's demonstration rows and how
policy rows are paired, behaviour-cloning pairs, and the task-specific files a model folder carries.
The humanoid's is :class:`HumanoidTieAdapter`; the robot arm's lives in ``workers.arm.training``.
"""

from __future__ import annotations

import dataclasses
from abc import ABC, abstractmethod
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from workers.training.demo_data import BCData
from workers.training.gail import Pairing
from workers.training.presets import Preset


class TrainingAdapter(ABC):
    """Task side of training; everything else (PPO, D, BC, checkpoints) is shared."""

    pairing: Pairing = "transition"

    def shared_state(self, preset: Preset) -> str | None:
        """What the envs of ``preset`` share that changes their numbers (None: nothing). Such envs must step
        in one process: ``vec_env: process`` is refused for them."""
        return None

    @property
    @abstractmethod
    def feature_slice(self) -> slice:
        """Observation columns the discriminator sees."""

    @property
    @abstractmethod
    def w_imitation(self) -> float:
        """ω^I, weight of the imitation reward."""

    @abstractmethod
    def env_fns(self, preset: Preset, seed: int) -> list[Callable[[], gym.Env]]:
        """One factory per parallel env."""

    @abstractmethod
    def disc_rows(self) -> np.ndarray:
        """Demonstration rows for the discriminator, (N, D), float32."""

    @abstractmethod
    def bc_data(self) -> BCData:
        """Behaviour-cloning pairs in the env's observation and action spaces."""

    def env_config(self) -> dict[str, Any]:
        """The env configuration recorded in training.json."""
        return {}

    def save_artifacts(self, out: Path) -> list[str]:
        """Write task-specific files into the model folder; returns their relative names."""
        return []


class HumanoidTieAdapter(TrainingAdapter):
    """Rebar tying (and other ``tie_area`` skills) on the humanoid worker."""

    pairing: Pairing = "transition"

    def __init__(self, spec: Any) -> None:
        from workers.motion import ReferenceLibrary
        from workers.training.demos import build_demonstrations, build_reference_clips

        self.spec = spec
        self.reference_clips = build_reference_clips(spec)
        self.library = ReferenceLibrary(self.reference_clips)
        self.demos = build_demonstrations(spec, np.random.default_rng(spec.synthetic_seed))

    @property
    def feature_slice(self) -> slice:
        from workers.observation import OBS_DIM, TASK_DIM

        return slice(TASK_DIM, OBS_DIM)

    @property
    def w_imitation(self) -> float:
        return float(self.spec.env.reward.w_imitation)

    def shared_state(self, preset: Preset) -> str | None:
        if self.spec.env.height_sampling.mode == "adaptive":
            return "the adaptive height sampler (height_sampling: adaptive), one for all envs"
        return None

    def env_fns(self, preset: Preset, seed: int) -> list[Callable[[], gym.Env]]:
        from workers.height_sampling import AdaptiveHeights
        from workers.skill_env import SkillEnv

        cfg = dataclasses.replace(self.spec.env, rsi_prob=preset.rsi_prob)
        library = self.library
        # Adaptive height sampling: one sampler for the run's envs, so each learns from all their episodes.
        lo, hi = cfg.height_range
        self.heights = (AdaptiveHeights(lo, hi, cfg.height_sampling)
                        if cfg.height_sampling.mode == "adaptive" else None)
        heights = self.heights

        def make(i: int) -> Callable[[], gym.Env]:
            def _f() -> gym.Env:
                env = SkillEnv(library, cfg, heights)
                env.reset(seed=seed + 1000 * i)
                return env

            return _f

        return [make(i) for i in range(preset.ppo.n_envs)]

    def disc_rows(self) -> np.ndarray:
        from workers.training.demo_data import demo_transitions

        return demo_transitions(self.demos)

    def bc_data(self) -> BCData:
        from workers.motion import PHASE_ORDER
        from workers.training.demo_data import bc_pairs

        e = self.spec.env
        # BC needs the reference phase alignment; clips without every phase (e.g. an unsplit BVH take)
        # feed the discriminator only.
        phased = [c for c in self.demos if all(p in c.meta.phases for p in PHASE_ORDER)]
        return bc_pairs(phased, self.library, e.action_mode, e.residual_scales, e.control_dt,
                        e.area_half_size, e.work_s)

    def env_config(self) -> dict[str, Any]:
        return dataclasses.asdict(self.spec.env)

    def save_artifacts(self, out: Path) -> list[str]:
        (out / "reference").mkdir(parents=True, exist_ok=True)
        names = []
        for i, clip in enumerate(self.reference_clips):
            name = f"reference/ref_{i:02d}_{clip.meta.work_height:.2f}.npz"
            clip.save(out / name)
            names.append(name)
        return names
