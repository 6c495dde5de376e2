"""BatchedVecEnv (all skill envs in one native call, GIL released) gives DummyVecEnv's rollouts bit for
bit at any thread count, across falls and auto-resets; its native call refuses mismatched MuJoCo structs
instead of stepping foreign memory. (The trainer's weights with it: tests/test_threaded_vec.py.)"""

from __future__ import annotations

import dataclasses
import pickle
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.vec_env import DummyVecEnv
from vec_helpers import rollout, skill_fns

from workers import kernel
from workers.errors import ConfigError
from workers.training import (
    BatchedVecEnv,
    get_preset,
    make_vec_env,
    mj_step_address,
)


@pytest.mark.parametrize("action_mode", ["residual", "absolute"])
def test_batched_rollouts_are_bit_identical_to_dummy(reference_library: Any, action_mode: str) -> None:
    n, steps = 5, 120
    rng = np.random.default_rng(0)
    # Large actions topple workers within a few dozen steps: falls, terminal observations, auto-resets.
    actions = rng.uniform(-1.0, 1.0, size=(steps, n, 28)).astype(np.float32)
    want = rollout(DummyVecEnv(skill_fns(reference_library, n, action_mode=action_mode)), actions)
    dones = np.array([step[2] for step in want[2::2]])
    assert dones.sum() >= 3, "the rollout should cross several episode ends"
    blob = pickle.dumps(want)
    for threads in (1, 2, 3, 8):
        got = rollout(BatchedVecEnv(skill_fns(reference_library, n, action_mode=action_mode), threads), actions)
        assert pickle.dumps(got) == blob, f"{threads} threads"


def test_float64_actions_step_as_the_env_does(reference_library: Any) -> None:
    actions = np.random.default_rng(3).uniform(-1.0, 1.0, size=(40, 2, 28))  # float64, as a user may pass
    want = rollout(DummyVecEnv(skill_fns(reference_library, 2)), actions)
    assert pickle.dumps(rollout(BatchedVecEnv(skill_fns(reference_library, 2), 2), actions)) == pickle.dumps(want)


def test_step_batch_refuses_structs_that_are_not_the_envs(reference_library: Any) -> None:
    venv = BatchedVecEnv(skill_fns(reference_library, 2), 2)
    venv.reset()
    h = [e.unwrapped.batch_step for e in venv.envs]
    swapped = np.array([[h[0].model_address, h[1].data_address], [h[1].model_address, h[0].data_address]],
                       dtype=np.int64)
    obs, rew = np.empty((2, kernel.OBS_DIM), np.float32), np.empty(2)
    term, trunc = np.empty(2, bool), np.empty(2, bool)
    acts = np.zeros((2, 28), np.float32)
    qpos = [e.unwrapped.data.qpos.copy() for e in venv.envs]
    with pytest.raises(ValueError, match=r"sims\[0\] is not the \(model, data\) of steps\[0\]"):
        kernel.step_batch([x.native for x in h], swapped, mj_step_address(), 4, acts, obs, rew, term, trunc, 2)
    with pytest.raises(TypeError, match="actions has format 'f' and 28 items; expected kind 'F' and >= 56 items"):
        kernel.step_batch([x.native for x in h], venv._sims, mj_step_address(), 4, acts[:1], obs, rew, term, trunc, 2)
    with pytest.raises(TypeError, match="steps\\[1\\] is not a SkillStep"):
        kernel.step_batch([h[0].native, object()], venv._sims, mj_step_address(), 4, acts, obs, rew, term, trunc, 2)
    for e, q in zip(venv.envs, qpos, strict=True):  # refused before anything was stepped
        assert np.array_equal(e.unwrapped.data.qpos, q)
    venv.close()


class _NotASkill(gym.Env[np.ndarray, np.ndarray]):
    observation_space = gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
    action_space = gym.spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        return np.zeros(2, np.float32), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        return np.zeros(2, np.float32), 0.0, False, False, {}


def test_envs_without_a_native_step_are_config_errors() -> None:
    with pytest.raises(ConfigError, match="has no native batch step; fix: use vec_env 'dummy' or 'threaded'"):
        make_vec_env([_NotASkill], "batched")
    with pytest.raises(ConfigError, match="n_threads must be >= 1"):
        BatchedVecEnv([_NotASkill], 0)
    with pytest.raises(ConfigError, match="update_threads must be >= 1"):
        dataclasses.replace(get_preset("fast"), update_threads=0)
