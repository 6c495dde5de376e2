"""The trainer's view of the walking skill (a :class:`workers.training.adapter.TrainingAdapter`)."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from workers.body import NUM_JOINTS
from workers.training import BCData, Preset, TrainingAdapter


class WalkAdapter(TrainingAdapter):
    """Walking on the humanoid: WalkEnv factories, CMU walking clips for the discriminator."""

    pairing = "transition"

    def __init__(self, spec: Any) -> None:
        from workers.locomotion.cycle import fit_cycle
        from workers.locomotion.rsi import start_states
        from workers.training import _load_clips

        self.spec = spec
        self.clips = [c for p in spec.clip_paths for c in _load_clips(p)]
        command = spec.env.command
        self.cycle: Any
        if command.reference == "planned_family":  # planned steps chosen one at a time; every start is standing
            from workers.locomotion.stepping import build_family

            self.cycle = build_family(command.planned_step_m, command.planned_step_s, command.planned_pelvis_z,
                                      start_steps=command.stepper.start_steps)
            self.starts = None
        elif command.reference == "planned_cycle":  # the reference and its start states from the planned walk
            from workers.locomotion.planned import PlannedGaitConfig, planned_cycle

            self.cycle, self.starts = planned_cycle(PlannedGaitConfig(
                step_m=command.planned_step_m, step_s=command.planned_step_s, pelvis_z=command.planned_pelvis_z))
        else:
            self.cycle = fit_cycle(self.clips)
            self.starts = start_states(self.clips)

    @property
    def feature_slice(self) -> slice:
        from workers.locomotion.command import COMMAND_DIM
        from workers.locomotion.walk_env import WALK_OBS_DIM

        return slice(COMMAND_DIM, WALK_OBS_DIM)

    @property
    def w_imitation(self) -> float:
        return float(self.spec.env.reward.w_imitation)

    def shared_state(self, preset: Preset) -> str | None:
        if self.spec.env.assist.schedule == "adaptive":
            return "the adaptive assistance curriculum (assist.schedule: adaptive), one strength for all envs"
        return None

    def env_fns(self, preset: Preset, seed: int) -> list[Callable[[], gym.Env]]:
        from workers.locomotion.assist import AssistCurriculum
        from workers.locomotion.walk_env import WalkEnv

        cfg = dataclasses.replace(self.spec.env, rsi_prob=preset.rsi_prob)
        cycle, starts = self.cycle, self.starts
        # One adaptive assistance schedule for all of the run's envs (they step in one process).
        curriculum = AssistCurriculum(cfg.assist) if cfg.assist.schedule == "adaptive" else None

        def make(i: int) -> Callable[[], gym.Env]:
            def _f() -> gym.Env:
                env = WalkEnv(cfg, cycle, starts, curriculum)
                env.reset(seed=seed + 1000 * i)
                return env

            return _f

        return [make(i) for i in range(preset.ppo.n_envs)]

    def disc_rows(self) -> np.ndarray:
        from workers.training import demo_transitions

        return demo_transitions(self.clips)

    def bc_data(self) -> BCData:
        """Observations of reference-only (zero-residual) rollouts on random courses and zero actions.

        The trainer starts its observation normaliser from these; behaviour cloning on them (method
        ``bc``) would clone the kinematic reference itself, so train this skill with method ``gail``.
        """
        from workers.locomotion.walk_env import WalkEnv

        env = WalkEnv(dataclasses.replace(self.spec.env, rsi_prob=0.5), self.cycle, self.starts)
        rows = []
        for ep in range(20):
            obs, _ = env.reset(seed=900_000 + ep)
            rows.append(obs)
            done = False
            while not done:
                obs, _, te, tr, _ = env.step(np.zeros(NUM_JOINTS))
                rows.append(obs)
                done = te or tr
        obs_arr = np.asarray(rows, np.float32)
        return BCData(obs_arr, np.zeros((len(obs_arr), NUM_JOINTS), np.float32))

    def env_config(self) -> dict[str, Any]:
        d = dataclasses.asdict(self.spec.env)
        return d

    def save_artifacts(self, out: Path) -> list[str]:
        """The fitted gait cycle (the residual policy's kinematic reference) as ``gait_cycle.npz``, or the
        planned step family as ``step_family.npz``."""
        from workers.atomic import save_npz
        from workers.locomotion.stepping import StepFamily

        if isinstance(self.cycle, StepFamily):
            self.cycle.save(out / "step_family.npz")
            return ["step_family.npz"]

        extra = {} if self.cycle.stand is None else {"stand": self.cycle.stand}
        save_npz(out / "gait_cycle.npz", coeffs=self.cycle.coeffs,
                 period_s=np.array(self.cycle.period_s), speed_mps=np.array(self.cycle.speed_mps), **extra)
        return ["gait_cycle.npz"]
