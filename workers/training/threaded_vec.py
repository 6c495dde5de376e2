"""A VecEnv that steps its envs on several threads of one process: DummyVecEnv's results, for two cores.

MuJoCo's Python ``mj_step`` releases the GIL (``benchmarks/bench_train.py --gil-check`` measures it), so
envs stepped on two threads overlap one env's physics with another env's Python (targets, reward,
observation) and with the other thread's physics. No pipes, no copies of the state: each env lives in
this process, as in ``DummyVecEnv``. The threads only pay where a second core is free: on a machine whose
cores are taken by other processes they share the process's slice and add hand-offs (see
``benchmarks/README.md``, section (g)), so ``DummyVecEnv`` stays the trainer's default.

Each env's step and auto-reset run in the same order as in ``DummyVecEnv`` (step, then reset when it is
done), on one thread. Envs must share no mutable state that changes their numbers (the skill, walk and
arm envs share only read-only references and clips), so observations, rewards, dones, infos and reset
infos are bit-identical to ``DummyVecEnv``'s for the same seeds and actions, at any thread count
(``tests/test_threaded_vec.py``). Envs must return a fresh info dict each step (ours do): the infos are
handed on without ``DummyVecEnv``'s deep copy (its saving is within the benchmark's noise).
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any, NamedTuple, SupportsFloat

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn

from workers.errors import ConfigError
from workers.training.vec_chunks import split_envs

VEC_ENVS = ("dummy", "threaded", "batched", "process")  # the VecEnvs a preset can name


def make_vec_env(env_fns: list[Callable[[], gym.Env]], kind: str, n_threads: int = 2) -> VecEnv:
    """``DummyVecEnv`` (``kind="dummy"``), :class:`ThreadedVecEnv` or
    :class:`~workers.training.batched_vec.BatchedVecEnv` on ``n_threads`` threads, or
    :class:`~workers.training.process_vec.ProcessVecEnv` in ``n_threads`` processes."""
    if kind == "dummy":
        return DummyVecEnv(env_fns)
    if kind == "threaded":
        return ThreadedVecEnv(env_fns, n_threads)
    if kind == "batched":
        from workers.training.batched_vec import BatchedVecEnv

        return BatchedVecEnv(env_fns, n_threads)
    if kind == "process":
        from workers.training.process_vec import ProcessVecEnv

        return ProcessVecEnv(env_fns, n_threads)
    raise ConfigError(f"unknown VecEnv {kind!r}; valid: {list(VEC_ENVS)}")


class _EnvStep(NamedTuple):
    """One env's step as ``DummyVecEnv.step_wait`` sees it, auto-reset done."""

    obs: Any  # the next observation: the reset observation when the episode ended
    reward: SupportsFloat
    terminated: bool
    truncated: bool
    info: dict[str, Any]  # with ``TimeLimit.truncated`` and, at an episode end, ``terminal_observation``
    reset_info: dict[str, Any] | None  # the reset's info when the episode ended, else None


class ThreadedVecEnv(DummyVecEnv):
    """``DummyVecEnv`` whose ``step_wait`` runs the envs' steps on ``n_threads`` threads.

    ``n_threads`` counts the calling thread, which steps the first share of the envs itself; the other
    shares go to ``n_threads - 1`` pool threads. ``n_threads=1`` steps all envs on the calling thread
    (``DummyVecEnv`` less the info deep copy). Reset, attributes and methods are ``DummyVecEnv``'s.
    """

    def __init__(self, env_fns: list[Callable[[], gym.Env]], n_threads: int = 2) -> None:
        if n_threads < 1:
            raise ConfigError(f"ThreadedVecEnv: n_threads must be >= 1, got {n_threads}; fix: pass 1 or more")
        super().__init__(env_fns)
        self.n_threads = n_threads
        self._chunks = split_envs(self.num_envs, n_threads)
        self._pool = ThreadPoolExecutor(len(self._chunks) - 1, "vec-env") if len(self._chunks) > 1 else None

    def _step_range(self, indices: range) -> list[_EnvStep]:
        """Step (and auto-reset) envs ``indices`` as ``DummyVecEnv`` does each one."""
        out = []
        for i in indices:
            env = self.envs[i]
            obs, reward, terminated, truncated, info = env.step(self.actions[i])
            info["TimeLimit.truncated"] = truncated and not terminated
            reset_info = None
            if terminated or truncated:
                info["terminal_observation"] = obs
                obs, reset_info = env.reset()
            out.append(_EnvStep(obs, reward, terminated, truncated, info, reset_info))
        return out

    def step_wait(self) -> VecEnvStepReturn:
        futures: list[Future[list[_EnvStep]]] = []
        if self._pool is not None:
            futures = [self._pool.submit(self._step_range, c) for c in self._chunks[1:]]
        try:
            results = self._step_range(self._chunks[0])
        finally:
            rest = [f.result() for f in futures]  # waits; re-raises an env's exception from its thread
        for part in rest:
            results += part
        for i, r in enumerate(results):
            self.buf_rews[i] = r.reward
            self.buf_dones[i] = r.terminated or r.truncated
            self.buf_infos[i] = r.info
            if r.reset_info is not None:
                self.reset_infos[i] = r.reset_info
            self._save_obs(i, r.obs)
        return self._obs_from_buf(), np.copy(self.buf_rews), np.copy(self.buf_dones), list(self.buf_infos)

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None
        super().close()
