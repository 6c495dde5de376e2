"""A VecEnv that steps every skill env in one native call on several threads: DummyVecEnv's results.

``DummyVecEnv`` and :class:`~workers.training.threaded_vec.ThreadedVecEnv` call each env's ``step``
from Python: per env a method call, the kernel's two calls around ``mj_step`` and, on threads, one
hand-off per share through the GIL. :class:`BatchedVecEnv` gives the whole step of all envs to
``workers._kernel.step_batch``: with the GIL released, ``n_threads`` native threads run each env's PD
targets, ``substeps`` calls of MuJoCo's ``mj_step`` and the reward, fall and observation arithmetic, the
code ``SkillEnv.step`` runs one env at a time. Python then only builds the info dicts and auto-resets
the envs whose episodes ended, in env order, as ``DummyVecEnv`` does.

Observations, rewards, dones, infos and reset infos are bit-identical to ``DummyVecEnv``'s for the same
seeds and actions at any thread count (``tests/test_batched_vec.py``): each env's arithmetic is the same
C code, and envs share no mutable state. Envs must be :class:`workers.skill_env.SkillEnv` (they expose
``batch_step``); the walk and arm envs step through the other VecEnvs.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any, cast

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn

from workers import kernel
from workers.errors import ConfigError

if TYPE_CHECKING:
    from workers.skill_env import SkillEnv


def mj_step_address() -> int:
    """Address of ``mj_step`` in the libmujoco the ``mujoco`` package loaded (checked against the headers
    ``workers._kernel`` was built with)."""
    try:
        return kernel.mujoco_function("mj_step")
    except ConfigError as err:
        raise ConfigError(f"{err} (or use vec_env 'dummy' or 'threaded')") from None


class BatchedVecEnv(DummyVecEnv):
    """``DummyVecEnv`` whose ``step_wait`` steps all envs in one native call on ``n_threads`` threads."""

    def __init__(self, env_fns: list[Callable[[], gym.Env]], n_threads: int = 2) -> None:
        if n_threads < 1:
            raise ConfigError(f"BatchedVecEnv: n_threads must be >= 1, got {n_threads}; fix: pass 1 or more")
        super().__init__(env_fns)
        handles = []
        for i, env in enumerate(self.envs):
            handle = getattr(env.unwrapped, "batch_step", None)
            if handle is None:
                raise ConfigError(
                    f"BatchedVecEnv: env {i} ({type(env.unwrapped).__name__}) has no native batch step; "
                    "fix: use vec_env 'dummy' or 'threaded' for this skill"
                )
            handles.append(handle)
        substeps = {h.substeps for h in handles}
        if len(substeps) != 1:
            raise ConfigError(f"BatchedVecEnv: the envs' substeps differ ({sorted(substeps)}); fix: one env config")
        self.n_threads = n_threads
        self._substeps = substeps.pop()
        self._step_addr = mj_step_address()
        n = self.num_envs
        self._steps = [h.native for h in handles]
        self._sims = np.array([[h.model_address, h.data_address] for h in handles], dtype=np.int64)
        self._obs = np.empty((n, kernel.OBS_DIM), dtype=np.float32)
        self._rew = np.empty(n, dtype=np.float64)
        self._term = np.empty(n, dtype=bool)
        self._trunc = np.empty(n, dtype=bool)
        if self.observation_space.shape != (kernel.OBS_DIM,):
            raise ConfigError(f"BatchedVecEnv: observation shape {self.observation_space.shape}, expected "
                              f"({kernel.OBS_DIM},)")

    def step_wait(self) -> VecEnvStepReturn:
        actions = np.asarray(self.actions)
        if actions.dtype not in (np.float32, np.float64) or not actions.flags.c_contiguous:
            actions = np.ascontiguousarray(actions, dtype=np.float64)
        infos: list[dict[str, Any]] = kernel.step_batch(
            self._steps, self._sims, self._step_addr, self._substeps, actions, self._obs, self._rew, self._term,
            self._trunc, self.n_threads)
        obs = self._obs
        for i in range(self.num_envs):
            terminated, truncated = bool(self._term[i]), bool(self._trunc[i])
            done = terminated or truncated
            self.buf_rews[i] = self._rew[i]
            self.buf_dones[i] = done
            infos[i]["TimeLimit.truncated"] = truncated and not terminated
            if done:
                infos[i]["terminal_observation"] = obs[i].copy()
                cast("SkillEnv", self.envs[i]).episode_end(infos[i])  # every env here is a SkillEnv
                reset_obs, self.reset_infos[i] = self.envs[i].reset()
                self._save_obs(i, reset_obs)
            else:
                self._save_obs(i, obs[i])
        self.buf_infos = infos
        return self._obs_from_buf(), np.copy(self.buf_rews), np.copy(self.buf_dones), list(infos)
