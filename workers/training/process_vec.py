"""A VecEnv that steps its envs in this process and in forked worker processes: DummyVecEnv's results, for
envs whose step is mostly Python.

:class:`~workers.training.threaded_vec.ThreadedVecEnv` overlaps only the part of a step that releases the GIL
(``mj_step``). The walk env spends more of its step in Python (command, footstep choice, reward,
observation) than in physics (``benchmarks/bench_train.py --spec workers/skill_specs/walk.yaml --profile``),
so on threads its two cores mostly take turns. Here the envs are split into ``n_procs`` contiguous shares
(:func:`~workers.training.threaded_vec.split_envs`): this process steps the first share itself, and each
other share lives in a forked worker process that steps it in full, at the same time. Actions,
observations, rewards and dones go through shared memory; one message per worker and step carries the
infos. SB3's ``SubprocVecEnv`` runs one process per env and sends every observation through a pipe.

Hand-offs: waking a process that sleeps in a blocking read costs this 2-vCPU VM a few hundred µs (a step of
four walk envs takes ~1 ms), so a worker polls its pipe for up to ``spin_s`` after each step before it
blocks (the gap between two steps, the policy's forward pass, is ~0.2 ms; the PPO update after a rollout
lasts seconds, and the worker then sleeps), and this process polls for the workers' replies once its own
share is done.

Each env is built by its factory in the process that steps it, and steps and auto-resets in the same order
as in ``DummyVecEnv``, so observations, rewards, dones, infos and reset infos are bit-identical to
``DummyVecEnv``'s for the same seeds and actions (``tests/test_process_vec.py``). Envs must not share mutable
state across the run (a shared curriculum would split into copies; the trainer refuses envs whose adapter
names such state). Observation and action spaces must be ``Box`` spaces. Processes are forked (Linux): the
factories need not be picklable, and the envs must not use torch (a forked child of a process whose torch
thread pool is up can hang in it); ours use MuJoCo and NumPy only.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import time
import traceback
from collections.abc import Callable, Sequence
from multiprocessing.connection import Connection
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import VecEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices, VecEnvObs, VecEnvStepReturn

from workers.errors import ConfigError
from workers.training.vec_chunks import split_envs


class _Shared:
    """Shared-memory arrays of all envs: actions in, observations, rewards and dones out."""

    def __init__(self, n: int, obs_shape: tuple[int, ...], obs_dtype: Any, act_shape: tuple[int, ...],
                 ctx: Any) -> None:
        # Actions are kept as float64 (exact for the float32 actions SB3 sends) and handed to each env in the
        # dtype they came in, as DummyVecEnv hands them on.
        self.specs = {"obs": ((n, *obs_shape), np.dtype(obs_dtype)), "act": ((n, *act_shape), np.dtype(np.float64)),
                      "rew": ((n,), np.dtype(np.float64)), "done": ((n,), np.dtype(np.bool_))}
        self.raw = {k: ctx.RawArray("b", max(1, int(np.prod(shape)) * dt.itemsize))
                    for k, (shape, dt) in self.specs.items()}
        self.views()

    def views(self) -> None:
        for k, (shape, dt) in self.specs.items():
            setattr(self, k, np.frombuffer(self.raw[k], dtype=dt, count=int(np.prod(shape))).reshape(shape))

    obs: np.ndarray
    act: np.ndarray
    rew: np.ndarray
    done: np.ndarray


class _Server:
    """A worker process's envs and the commands it serves (one method per command)."""

    def __init__(self, envs: list[gym.Env], indices: range, shared: Any) -> None:
        self.envs, self.lo, self.shared = envs, indices.start, shared

    def step(self, dtype: str) -> tuple[list[dict[str, Any]], list[dict[str, Any] | None]]:
        sh, infos, resets = self.shared, [], []
        for k, env in enumerate(self.envs):
            i = self.lo + k
            obs, reward, terminated, truncated, info = env.step(sh.act[i].astype(dtype))
            info["TimeLimit.truncated"] = truncated and not terminated
            reset_info = None
            if terminated or truncated:
                info["terminal_observation"] = obs
                obs, reset_info = env.reset()
            sh.obs[i] = obs
            sh.rew[i] = float(reward)
            sh.done[i] = terminated or truncated
            infos.append(info)
            resets.append(reset_info)
        return infos, resets

    def reset(self, arg: tuple[list[int | None], list[dict[str, Any]]]) -> list[dict[str, Any]]:
        seeds, options = arg
        out = []
        for k, env in enumerate(self.envs):
            opt = {"options": options[k]} if options[k] else {}
            obs, info = env.reset(seed=seeds[k], **opt)
            self.shared.obs[self.lo + k] = obs
            out.append(info)
        return out

    def get_attr(self, arg: tuple[str, list[int]]) -> list[Any]:
        name, idx = arg
        return [getattr(self.envs[k - self.lo], name) for k in idx]

    def set_attr(self, arg: tuple[str, Any, list[int]]) -> None:
        name, value, idx = arg
        for k in idx:
            setattr(self.envs[k - self.lo], name, value)

    def env_method(self, arg: tuple[str, tuple[Any, ...], dict[str, Any], list[int]]) -> list[Any]:
        name, args, kwargs, idx = arg
        return [getattr(self.envs[k - self.lo], name)(*args, **kwargs) for k in idx]

    def is_wrapped(self, arg: tuple[type[gym.Wrapper], list[int]]) -> list[bool]:
        from stable_baselines3.common import env_util

        return [env_util.is_wrapped(self.envs[k - self.lo], arg[0]) for k in arg[1]]

    def close(self, _: Any) -> None:
        for env in self.envs:
            env.close()


_COMMANDS = ("step", "reset", "get_attr", "set_attr", "env_method", "is_wrapped", "close")


def _poll(conn: Connection, spin_s: float) -> None:
    """Return once ``conn`` has a message: poll it for up to ``spin_s`` [s], then block."""
    end = time.perf_counter() + spin_s
    while not conn.poll(0):
        if time.perf_counter() > end:
            conn.poll(None)
            return


def _worker(conn: Connection, fns: list[Callable[[], gym.Env]], indices: range, shared: _Shared,
            spin_s: float) -> None:
    """A worker process: builds its envs, then serves the parent's commands until ``close``."""
    try:
        server = _Server([fn() for fn in fns], indices, shared)
    except BaseException:
        conn.send(("error", traceback.format_exc()))
        return
    conn.send(("ok", None))
    while True:
        try:
            _poll(conn, spin_s)
            cmd, arg = conn.recv()
        except (EOFError, OSError):
            return
        if cmd not in _COMMANDS:
            conn.send(("error", f"unknown command {cmd!r}"))
            continue
        try:
            conn.send(("ok", getattr(server, cmd)(arg)))
        except BaseException:
            conn.send(("error", traceback.format_exc()))
        if cmd == "close":
            return


class ProcessVecEnv(VecEnv):
    """The envs of ``env_fns`` in ``n_procs`` shares: the first stepped here, the others in forked processes
    (see the module docstring). ``n_procs=1`` steps all of them here (``DummyVecEnv`` without its deep copy)."""

    def __init__(self, env_fns: list[Callable[[], gym.Env]], n_procs: int = 2, spin_s: float = 0.01) -> None:
        if n_procs < 1:
            raise ConfigError(f"ProcessVecEnv: n_procs must be >= 1, got {n_procs}; fix: pass 1 or more")
        if "fork" not in mp.get_all_start_methods():
            raise ConfigError("ProcessVecEnv needs the 'fork' start method (Linux); use vec_env 'threaded' here")
        self.num_envs = len(env_fns)  # the base class's __init__ asks the envs for their render mode
        chunks = split_envs(self.num_envs, n_procs)
        self._conns: list[Connection] = []
        self._procs: list[Any] = []
        self.closed = False
        self._own = _Server([], chunks[0], None)  # filled below, once the shared arrays exist
        first = env_fns[0]()
        obs_space, act_space = first.observation_space, first.action_space
        if not isinstance(obs_space, gym.spaces.Box) or not isinstance(act_space, gym.spaces.Box):
            first.close()
            raise ConfigError("ProcessVecEnv needs Box observation and action spaces; use vec_env 'threaded'")
        ctx = mp.get_context("fork")
        self._shared = _Shared(self.num_envs, obs_space.shape, obs_space.dtype, act_space.shape, ctx)
        self._chunks = chunks
        for chunk in chunks[1:]:  # forked before this process builds its other envs
            parent, child = ctx.Pipe()
            proc = ctx.Process(target=_worker, args=(child, [env_fns[i] for i in chunk], chunk, self._shared, spin_s),
                               daemon=True, name=f"vec-env-{chunk.start}")
            proc.start()
            child.close()
            self._conns.append(parent)
            self._procs.append(proc)
        try:
            self._own = _Server([first] + [env_fns[i]() for i in chunks[0][1:]], chunks[0], self._shared)
        except BaseException:
            self.close()
            raise
        self._gather()  # the workers' envs are built (or a factory's error surfaces here)
        super().__init__(len(env_fns), obs_space, act_space)

    # --- messages ------------------------------------------------------------------------------
    def _gather(self, conns: Sequence[Connection] | None = None, spin: bool = False) -> list[Any]:
        out, errors = [], []
        for conn in self._conns if conns is None else conns:
            try:
                if spin:
                    _poll(conn, 0.05)
                status, value = conn.recv()
            except (EOFError, OSError):
                status, value = "error", "the worker process exited"
            if status == "ok":
                out.append(value)
            else:
                errors.append(value)
        if errors:
            self.close()
            raise RuntimeError("ProcessVecEnv: an env failed in its worker process:\n" + errors[0])
        return out

    def _call(self, cmd: str, make_arg: Callable[[list[int]], Any], indices: VecEnvIndices) -> list[Any]:
        """``cmd`` on the envs ``indices``, here and in the workers that hold them; results in env order."""
        idx = list(self._get_indices(indices))
        mine = [i for i in idx if i in self._chunks[0]]
        targets = [(conn, [i for i in idx if i in chunk]) for conn, chunk in zip(self._conns, self._chunks[1:],
                                                                                  strict=True)]
        targets = [(c, part) for c, part in targets if part]
        for conn, part in targets:
            conn.send((cmd, make_arg(part)))
        out = list(getattr(self._own, cmd)(make_arg(mine)) or []) if mine else []
        for part in self._gather([c for c, _ in targets]):
            out += part or []
        return out

    # --- VecEnv ----------------------------------------------------------------------------------
    def reset(self) -> VecEnvObs:
        def arg(chunk: range) -> tuple[list[int | None], list[dict[str, Any]]]:
            return [self._seeds[i] for i in chunk], [self._options[i] for i in chunk]

        for conn, chunk in zip(self._conns, self._chunks[1:], strict=True):
            conn.send(("reset", arg(chunk)))
        infos = self._own.reset(arg(self._chunks[0]))
        self.reset_infos = infos + [info for part in self._gather() for info in part]
        self._reset_seeds()
        self._reset_options()
        return self._shared.obs.copy()

    def step_async(self, actions: np.ndarray) -> None:
        a = np.asarray(actions)
        self._shared.act[:] = a.reshape(self._shared.act.shape)
        self._dtype = a.dtype.str
        for conn in self._conns:
            conn.send(("step", self._dtype))

    def step_wait(self) -> VecEnvStepReturn:
        try:
            own = self._own.step(self._dtype)
        except BaseException:
            with contextlib.suppress(RuntimeError):
                self._gather(spin=True)  # the workers' replies to this step, before they are shut down
            self.close()
            raise
        parts = [own, *self._gather(spin=True)]
        infos: list[dict[str, Any]] = []
        for chunk, (chunk_infos, resets) in zip(self._chunks, parts, strict=True):
            infos += chunk_infos
            for i, r in zip(chunk, resets, strict=True):
                if r is not None:
                    self.reset_infos[i] = r
        sh = self._shared
        return sh.obs.copy(), sh.rew.astype(np.float32), sh.done.copy(), infos

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        for conn in self._conns:
            with contextlib.suppress(BrokenPipeError, OSError):
                conn.send(("close", None))
        for conn in self._conns:
            try:
                if conn.poll(5.0):
                    conn.recv()
            except (EOFError, OSError):
                pass
            conn.close()
        for proc in self._procs:
            proc.join(timeout=5.0)
            if proc.is_alive():
                proc.terminate()
        self._own.close(None)

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return self._call("get_attr", lambda idx: (attr_name, idx), indices)

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        self._call("set_attr", lambda idx: (attr_name, value, idx), indices)

    def env_method(self, method_name: str, *method_args: Any, indices: VecEnvIndices = None,
                   **method_kwargs: Any) -> list[Any]:
        return self._call("env_method", lambda idx: (method_name, method_args, method_kwargs, idx), indices)

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return self._call("is_wrapped", lambda idx: (wrapper_class, idx), indices)
