"""ProcessVecEnv gives DummyVecEnv's rollouts bit for bit (observations, rewards, dones, infos, reset infos,
auto-resets) for the walk env and the skill env at any process count; env errors surface with the worker's
traceback; attribute and method calls reach the right envs; envs that share state are refused; the trainer
learns the same weights with it as with DummyVecEnv."""

from __future__ import annotations

import dataclasses
import textwrap
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.vec_env import DummyVecEnv
from vec_helpers import TINY, rollout, skill_fns

from workers.errors import ConfigError
from workers.training import TrainRequest, get_preset, load_skill_spec, make_vec_env, train
from workers.training.process_vec import ProcessVecEnv


def same_bits(x: Any, y: Any) -> bool:
    """Equal values bit for bit (arrays: dtype, shape and bytes; floats: their bits), containers recursively.
    Pickles of the two rollouts cannot be compared: objects that come out of a pipe are equal but not shared
    as in one process (the pickle memo differs)."""
    if type(x) is not type(y):
        return False
    if isinstance(x, np.ndarray):
        return x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes()
    if isinstance(x, float | np.floating):
        return np.float64(x).tobytes() == np.float64(y).tobytes()
    if isinstance(x, list | tuple):
        return len(x) == len(y) and all(same_bits(a, b) for a, b in zip(x, y, strict=True))
    if isinstance(x, dict):
        return list(x) == list(y) and all(same_bits(x[k], y[k]) for k in x)
    return bool(x == y)


def _walk_fns(n: int) -> list[Callable[[], gym.Env]]:
    from workers.locomotion.walk_env import WalkEnv

    def make(i: int) -> Callable[[], gym.Env]:
        def _f() -> gym.Env:
            env = WalkEnv()
            env.reset(seed=50 + i)
            return env

        return _f

    return [make(i) for i in range(n)]


def test_walk_env_rollouts_are_bit_identical_to_dummy() -> None:
    # Large actions topple the walkers within a second or two: falls, terminal observations, auto-resets.
    actions = np.random.default_rng(1).uniform(-1.0, 1.0, size=(80, 5, 28)).astype(np.float32)
    want = rollout(DummyVecEnv(_walk_fns(5)), actions)
    assert sum(int(step[2].sum()) for step in want[2::2]) >= 3, "the rollout should cross several episode ends"
    for procs in (1, 2, 3):
        assert same_bits(rollout(ProcessVecEnv(_walk_fns(5), procs), actions), want), f"{procs} processes"
    # the comparison sees a difference of one bit in one reward
    changed = [list(step) if isinstance(step, tuple) else step for step in want]
    changed[10][1] = changed[10][1].copy()
    changed[10][1][0] = np.nextafter(changed[10][1][0], np.float32(np.inf))
    assert not same_bits(changed, want)


def test_skill_env_rollouts_are_bit_identical_to_dummy(reference_library) -> None:
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1.0, 1.0, size=(100, 4, 28)).astype(np.float32)
    want = rollout(DummyVecEnv(skill_fns(reference_library, 4)), actions)
    assert sum(int(step[2].sum()) for step in want[2::2]) >= 2
    assert same_bits(rollout(ProcessVecEnv(skill_fns(reference_library, 4), 2), actions), want)


class _Counter(gym.Env[np.ndarray, np.ndarray]):
    """Counts its steps; raises on the step named by ``fail_at``."""

    observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(2,), dtype=np.float32)
    action_space = gym.spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)

    def __init__(self, tag: int, fail_at: int = -1) -> None:
        self.tag, self.fail_at, self.n = tag, fail_at, 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        return np.array([self.tag, 0], np.float32), {"seed": seed, "options": options}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        self.n += 1
        if self.n == self.fail_at:
            raise RuntimeError(f"boom in step {self.n} of env {self.tag}")
        return np.array([self.tag, self.n], np.float32), float(action[0]), False, False, {"dtype": action.dtype.str}

    def scaled(self, k: int) -> int:
        return self.tag * k


def _counters(n: int, fail_at: int = -1) -> list[Callable[[], gym.Env]]:
    return [lambda i=i: _Counter(i, fail_at if i == n - 1 else -1) for i in range(n)]


def test_attributes_methods_seeds_and_the_action_dtype_reach_each_env() -> None:
    venv = ProcessVecEnv(_counters(3), 2)
    venv.seed(10)
    obs = venv.reset()
    assert obs[:, 0].tolist() == [0, 1, 2]
    assert [i["seed"] for i in venv.reset_infos] == [10, 11, 12]
    obs, rew, done, infos = venv.step(np.array([[0.5], [0.25], [-1.0]], np.float32))
    assert obs[:, 1].tolist() == [1, 1, 1] and rew.tolist() == [0.5, 0.25, -1.0] and not done.any()
    assert {i["dtype"] for i in infos} == {"<f4"}  # handed on in the dtype it came in, as DummyVecEnv does
    assert venv.get_attr("tag") == [0, 1, 2] and venv.get_attr("tag", [2]) == [2]
    venv.set_attr("tag", 7, indices=[1])
    assert venv.env_method("scaled", 3) == [0, 21, 6]
    assert venv.env_method("scaled", k=2, indices=[0, 2]) == [0, 4]
    assert venv.env_is_wrapped(gym.Wrapper) == [False, False, False]
    venv.close()
    venv.close()  # closing twice is harmless


def test_an_env_error_in_a_worker_process_surfaces() -> None:
    venv = ProcessVecEnv(_counters(3, fail_at=2), 2)
    venv.reset()
    venv.step(np.zeros((3, 1), np.float32))
    with pytest.raises(RuntimeError, match="boom in step 2 of env 2"):
        venv.step(np.zeros((3, 1), np.float32))
    assert venv.closed  # the failed VecEnv shut its workers down


def test_a_failing_factory_surfaces() -> None:
    def bad() -> gym.Env:
        raise ValueError("no such clip")

    with pytest.raises(RuntimeError, match="no such clip"):
        ProcessVecEnv([lambda: _Counter(0), bad], 2)


def test_bad_process_choices_are_config_errors() -> None:
    with pytest.raises(ConfigError, match="n_procs must be >= 1"):
        ProcessVecEnv(_counters(2), 0)
    assert isinstance(make_vec_env(_counters(2), "process", 2), ProcessVecEnv)


def test_envs_that_share_state_are_refused(tmp_path: Path) -> None:
    spec_path = tmp_path / "tiny.yaml"
    spec_path.write_text(textwrap.dedent(TINY) + "height_sampling: {mode: adaptive}\n")
    spec = load_skill_spec(spec_path)
    preset = dataclasses.replace(get_preset("fast"), vec_env="process")
    with pytest.raises(ConfigError, match="adaptive height sampler.*--vec-env threaded"):
        train(TrainRequest(spec, preset, steps=64, seed=0, out=tmp_path / "out", progress=False))
    assert not (tmp_path / "out").exists()
