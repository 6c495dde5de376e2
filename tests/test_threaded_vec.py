"""ThreadedVecEnv gives DummyVecEnv's rollouts bit for bit (observations, rewards, dones, infos, reset
infos, auto-resets) at any thread count, for the skill env and the walk env; errors in a thread surface;
the trainer's two VecEnvs learn the same weights."""

from __future__ import annotations

import dataclasses
import pickle
import textwrap
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3.common.vec_env import DummyVecEnv
from vec_helpers import TINY, rollout, skill_fns

from workers.errors import ConfigError
from workers.training import (
    ThreadedVecEnv,
    TrainRequest,
    get_preset,
    load_skill_spec,
    make_vec_env,
    split_envs,
    train,
)


def test_split_envs_covers_every_env_once() -> None:
    assert split_envs(8, 2) == [range(0, 4), range(4, 8)]
    assert split_envs(5, 3) == [range(0, 2), range(2, 3), range(3, 5)]
    assert split_envs(2, 4) == [range(0, 1), range(1, 2)]  # never more threads than envs
    assert split_envs(3, 1) == [range(0, 3)]


def test_skill_env_rollouts_are_bit_identical_to_dummy(reference_library) -> None:
    n, steps = 5, 120
    rng = np.random.default_rng(0)
    # Large actions topple workers within a few dozen steps: falls, terminal observations, auto-resets.
    actions = rng.uniform(-1.0, 1.0, size=(steps, n, 28)).astype(np.float32)
    want = rollout(DummyVecEnv(skill_fns(reference_library, n)), actions)
    dones = np.array([step[2] for step in want[2::2]])
    assert dones.sum() >= 3, "the rollout should cross several episode ends"
    blob = pickle.dumps(want)
    for threads in (1, 2, 3):
        got = rollout(ThreadedVecEnv(skill_fns(reference_library, n), threads), actions)
        assert pickle.dumps(got) == blob, f"{threads} threads"


def test_walk_env_rollouts_are_bit_identical_to_dummy() -> None:
    from workers.locomotion.walk_env import WalkEnv

    def fns() -> list[Callable[[], gym.Env]]:
        def make(i: int) -> Callable[[], gym.Env]:
            return lambda: WalkEnv()

        return [make(i) for i in range(3)]

    actions = np.random.default_rng(1).uniform(-1.0, 1.0, size=(60, 3, 28)).astype(np.float32)
    want = rollout(DummyVecEnv(fns()), actions)
    assert any(step[2].any() for step in want[2::2])
    assert pickle.dumps(rollout(ThreadedVecEnv(fns(), 2), actions)) == pickle.dumps(want)


class _Boom(gym.Env[np.ndarray, np.ndarray]):
    """Raises on its third step."""

    observation_space = gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
    action_space = gym.spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)

    def __init__(self) -> None:
        self.n = 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        return np.zeros(2, np.float32), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        self.n += 1
        if self.n == 3:
            raise RuntimeError("boom in step 3")
        return np.zeros(2, np.float32), 0.0, False, False, {}


def test_an_env_error_on_a_pool_thread_surfaces() -> None:
    venv = ThreadedVecEnv([_Boom, _Boom], 2)
    venv.reset()
    venv.step(np.zeros((2, 1), np.float32))
    venv.step(np.zeros((2, 1), np.float32))
    with pytest.raises(RuntimeError, match="boom in step 3"):
        venv.step(np.zeros((2, 1), np.float32))
    venv.close()


def test_bad_vec_env_choices_are_config_errors() -> None:
    with pytest.raises(ConfigError, match="unknown VecEnv 'subproc'"):
        make_vec_env([_Boom], "subproc")
    with pytest.raises(ConfigError, match="n_threads must be >= 1"):
        ThreadedVecEnv([_Boom], 0)
    with pytest.raises(ConfigError, match="vec_env 'pipes'"):
        dataclasses.replace(get_preset("fast"), vec_env="pipes")
    with pytest.raises(ConfigError, match="vec_threads must be >= 1"):
        dataclasses.replace(get_preset("fast"), vec_threads=0)


def test_trainer_learns_the_same_weights_with_every_vec_env(tmp_path: Path) -> None:
    """DummyVecEnv with one thread, ThreadedVecEnv, and BatchedVecEnv and ProcessVecEnv with two torch threads in the updates,
    each from another state of torch's global generator (the trainer seeds its own)."""
    spec_path = tmp_path / "tiny.yaml"
    spec_path.write_text(textwrap.dedent(TINY))
    spec = load_skill_spec(spec_path)
    base = get_preset("fast")
    ppo = dataclasses.replace(base.ppo, n_envs=3, n_steps=64, batch_size=192)
    weights = {}
    runs = (("dummy", 1, 1), ("threaded", 2, 1), ("batched", 2, 2), ("process", 2, 2))
    for k, (vec, threads, update) in enumerate(runs):
        preset = dataclasses.replace(base, ppo=ppo, vec_env=vec, vec_threads=threads, update_threads=update)
        out = tmp_path / vec
        torch.manual_seed(1234 + k)
        train(TrainRequest(spec, preset, steps=384, seed=0, out=out, progress=False))
        weights[vec] = [(out / f).read_bytes() for f in ("policy.safetensors", "discriminator.safetensors",
                                                        "obs_norm.safetensors")]
    assert torch.get_num_threads() == base.torch_threads  # the trainer restores the rollout threads
    assert weights["dummy"] == weights["batched"]
    assert weights["dummy"] == weights["threaded"]
    assert weights["dummy"] == weights["process"]
