"""GAIL training throughput next to the raw-physics limit of the same envs, DummyVecEnv against
ThreadedVecEnv, side by side in one process run (issue #17).

    python benchmarks/bench_train.py [--steps 16384] [--preset fast8] [--threads 2] [--repeat 1]
                                     [--torch-threads 1] [--spec workers/skill_specs/rebar_tie.yaml]
                                     [--python-step] [--ppo] [--gil-check] [--profile]

Every row trains GAIL (PPO + the discriminator's reward per step and its update per rollout) with one
VecEnv for ``--steps`` samples; samples/s counts environment samples over the wall time of
``model.learn`` (set-up excluded). Right after it, the same envs (their states at the end of the run)
are stepped with ``mj_step`` only (same nstep, same number of envs, the same threads, one barrier per
control step as the VecEnv needs for the batched policy) for ``--raw-steps`` control steps, restored to
that state every 30 control steps (untimed) so the bodies stay in training poses: the raw-physics
samples/s, the ceiling. ``GAIL / raw`` is the figure of merit. ``cpu/wall`` is the process CPU time over
the wall time of the run: on a shared machine it shows the share of the cores the run got (at most the
thread count); the per-CPU-second columns are what a machine of that many free cores would give one
thread. ``--python-step`` adds the code before #17 (DummyVecEnv, the skill env's Python step). The
configurations take turns within each repeat; ratios are medians of per-repeat ratios. ``--gil-check`` measures that ``mj_step`` releases the GIL; ``--profile`` prints where the CPU
time of one GAIL run goes (each part's calls timed, all envs on the calling thread).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any, NamedTuple

os.environ.setdefault("OMP_NUM_THREADS", "1")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402
from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.callbacks import CallbackList  # noqa: E402
from stable_baselines3.common.vec_env import VecEnv, VecNormalize  # noqa: E402

from workers.training import (  # noqa: E402
    DiscriminatorTrainer,
    DiscriminatorUpdateCallback,
    GAILRewardWrapper,
    ThreadPhaseCallback,
    get_preset,
    load_skill_spec,
    make_vec_env,
    split_envs,
)


class Config(NamedTuple):
    """One row: a VecEnv, its env threads, torch's intra-op threads (rollouts, updates) and the env's step."""

    vec: str  # "dummy" | "threaded" | "batched" | "process"
    threads: int  # threads stepping the envs (1 for dummy)
    torch_threads: int  # during rollouts
    python_step: bool = False  # the skill env's Python reference step (the code before #17) instead of the native one
    update_threads: int = 1  # torch threads of the PPO and discriminator updates


class Row(NamedTuple):
    samples_s: float  # training samples per second of wall time
    cpu_wall: float  # process CPU time / wall time during learn
    raw_s: float  # raw-physics control steps (samples) per second, same envs and threads
    samples_cpu_s: float  # training samples per second of process CPU time
    raw_cpu_s: float  # raw-physics samples per second of process CPU time


def _adapter(spec_path: str) -> Any:
    spec = load_skill_spec(spec_path)
    if hasattr(spec, "synthetic_per_height"):  # the tying skill: fewer demos, quicker set-up, same env
        spec = dataclasses.replace(spec, synthetic_per_height=2)
    return spec.make_adapter()


def _preset(name: str, n_envs: int | None) -> Any:
    preset = get_preset(name)
    if n_envs is not None:  # same samples per rollout, split over more envs
        ppo = dataclasses.replace(preset.ppo, n_envs=n_envs, n_steps=preset.ppo.n_steps * preset.ppo.n_envs // n_envs)
        preset = dataclasses.replace(preset, ppo=ppo)
    return preset


def _model(venv: VecEnv, preset: Any) -> PPO:
    p = preset.ppo
    return PPO("MlpPolicy", venv, n_steps=p.n_steps, batch_size=p.batch_size, n_epochs=p.n_epochs,
               learning_rate=p.learning_rate, gamma=p.gamma,
               policy_kwargs={"net_arch": {"pi": list(p.net_arch), "vf": list(p.net_arch)},
                              "log_std_init": p.log_std_init}, seed=0, device="cpu")


def _python_step(fn: Callable[[], Any]) -> Callable[[], Any]:
    """The env of ``fn`` stepping with its Python reference step (``SkillEnv.step_python``; in tie mode the
    arms' closed loop in numpy, ``ReachFeedback.apply_python``)."""
    def make() -> Any:
        env = fn()
        if env.unwrapped.cfg.ties is None:
            env.step = env.step_python  # same numbers, the per-step Python of before #17
        elif env.unwrapped._feedback is not None:  # tie mode steps in Python; its closed loop was numpy
            env.unwrapped._feedback.apply = env.unwrapped._feedback.apply_python  # same numbers to rounding
        return env

    return make


def build(adapter: Any, preset: Any, cfg: Config, gail: bool = True) -> tuple[PPO, VecEnv, Any]:
    """PPO (+ GAIL) on the configured VecEnv, as the trainer builds it (its thread-phase callback first)."""
    torch.set_num_threads(cfg.torch_threads)
    fns = adapter.env_fns(preset, 0)
    base = make_vec_env([_python_step(f) for f in fns] if cfg.python_step else fns, cfg.vec, cfg.threads)
    callbacks: list[Any] = [ThreadPhaseCallback(cfg.torch_threads, cfg.update_threads)]
    venv: VecEnv = base
    if gail:
        trainer = DiscriminatorTrainer(adapter.disc_rows(), preset.disc, np.random.default_rng(0))
        venv = GAILRewardWrapper(base, trainer, adapter.w_imitation, adapter.feature_slice, adapter.pairing)
        callbacks.append(DiscriminatorUpdateCallback(venv))
    venv = VecNormalize(venv, norm_obs=True, norm_reward=False)
    return _model(venv, preset), base, CallbackList(callbacks)


def raw_physics(envs: Sequence[Any], threads: int, steps: int, restore_every: int = 30) -> tuple[float, float]:
    """Control steps per second of wall and of CPU time of ``mj_step`` alone on ``envs`` (their current
    states), on ``threads`` threads: the physical limit of these bodies on these cores. Each thread runs
    its contiguous share of the envs, one ``mj_step(nstep=substeps * restore_every)`` call per env (GIL
    released, no barrier, no Python per step), and all states are restored every ``restore_every``
    control steps (untimed) so the bodies stay in training poses."""
    sims = [(e.unwrapped.model, e.unwrapped.data, int(e.unwrapped.cfg.substeps)) for e in envs]
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    saved = []
    for m, d, _ in sims:
        s = np.empty(mujoco.mj_stateSize(m, spec))
        mujoco.mj_getState(m, d, s, spec)
        saved.append(s)
    chunks = split_envs(len(sims), threads)

    def run(idx: range, k: int) -> None:
        for i in idx:
            m, d, n = sims[i]
            mujoco.mj_step(m, d, nstep=n * k)

    pool = ThreadPoolExecutor(len(chunks) - 1) if len(chunks) > 1 else None
    elapsed, cpu, done = 0.0, 0.0, 0
    try:
        while done < steps:
            k = min(restore_every, steps - done)
            for (m, d, _), s in zip(sims, saved, strict=True):
                mujoco.mj_setState(m, d, s, spec)
            c0, t0 = time.process_time(), time.perf_counter()
            futures = [pool.submit(run, c, k) for c in chunks[1:]] if pool is not None else []
            run(chunks[0], k)
            for f in futures:
                f.result()
            elapsed, cpu = elapsed + time.perf_counter() - t0, cpu + time.process_time() - c0
            done += k
    finally:
        if pool is not None:
            pool.shutdown()
    return done * len(sims) / elapsed, done * len(sims) / cpu


def measure(adapter: Any, preset: Any, cfg: Config, steps: int, raw_steps: int, raw_threads: int,
            gail: bool = True) -> Row:
    model, base, callback = build(adapter, preset, cfg, gail)
    c0, t0, k0 = time.process_time(), time.perf_counter(), _children_cpu()
    model.learn(total_timesteps=steps, callback=callback)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    if cfg.vec == "process":  # the envs live in the worker processes: their CPU counts once they are reaped,
        base.close()          # and the raw physics steps local copies of the same envs from their reset states
        cpu += _children_cpu() - k0
        local = [fn() for fn in adapter.env_fns(preset, 0)]
        raw, raw_cpu = raw_physics(local, raw_threads, raw_steps)
    else:
        raw, raw_cpu = raw_physics(base.envs, raw_threads, raw_steps)  # type: ignore[attr-defined]
        base.close()
    return Row(model.num_timesteps / wall, cpu / wall, raw, model.num_timesteps / cpu, raw_cpu)


def _children_cpu() -> float:
    t = os.times()
    return t.children_user + t.children_system


def gil_check(adapter: Any, preset: Any, repeat: int = 3) -> None:
    """mj_step releases the GIL: a Python loop runs during one long call on another thread; and two
    threads stepping two MjData against one thread stepping both, wall and CPU time."""
    env = adapter.env_fns(preset, 0)[0]()
    m, d = env.unwrapped.model, env.unwrapped.data
    span: dict[str, float] = {}

    def long_call() -> None:
        span["t0"] = time.perf_counter()
        mujoco.mj_step(m, d, nstep=2000)
        span["t1"] = time.perf_counter()

    stamps = []
    th = threading.Thread(target=long_call)
    th.start()
    while th.is_alive():
        stamps.append(time.perf_counter())
    th.join()
    inside = sum(span["t0"] < s < span["t1"] for s in stamps)
    print(f"GIL: one mj_step(nstep=2000) call of {span['t1'] - span['t0']:.3f} s on a thread; the main thread's "
          f"Python loop ran {inside} of {len(stamps)} iterations during it (0 would mean the GIL is held)")
    datas = [mujoco.MjData(m), mujoco.MjData(m)]
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    s = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, s, spec)

    def steps(dd: mujoco.MjData) -> None:
        for _ in range(300):
            mujoco.mj_step(m, dd, nstep=4)

    pool = ThreadPoolExecutor(2)
    print("| run | wall s | CPU s | CPU / wall |\n|---|---|---|---|")
    for _ in range(repeat):
        for name, fn in (("1 thread, both MjData in turn", lambda: list(map(steps, datas))),
                         ("2 threads, one MjData each", lambda: list(pool.map(steps, datas)))):
            for x in datas:
                mujoco.mj_setState(m, x, s, spec)
                mujoco.mj_forward(m, x)
            c0, t0 = time.process_time(), time.perf_counter()
            fn()
            w, c = time.perf_counter() - t0, time.process_time() - c0
            print(f"| {name} | {w:.3f} | {c:.3f} | {c / w:.2f} |")
    pool.shutdown()


class _Timed:
    """Wraps a callable and adds its CPU time (``time.process_time``) to ``totals[name]``."""

    def __init__(self, fn: Callable[..., Any], name: str, totals: dict[str, float]) -> None:
        self.fn, self.name, self.totals = fn, name, totals
        totals.setdefault(name, 0.0)

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        c0 = time.process_time()
        try:
            return self.fn(*args, **kwargs)
        finally:
            self.totals[self.name] += time.process_time() - c0


class _TimedMujoco:
    """``mujoco`` as an env module sees it, with ``mj_step`` timed."""

    def __init__(self, totals: dict[str, float]) -> None:
        self.mj_step = _Timed(mujoco.mj_step, "mj_step", totals)

    def __getattr__(self, name: str) -> Any:
        return getattr(mujoco, name)


def profile(adapter: Any, preset: Any, steps: int, torch_threads: int, python_step: bool) -> None:
    """Where one GAIL run's CPU time goes, all envs on the calling thread: each part's calls timed with
    ``time.process_time`` (about a microsecond per call; cProfile's per-call cost would inflate the Python
    parts several-fold)."""
    built: tuple[Any, Any, Any] = build(adapter, preset, Config("threaded", 1, torch_threads, python_step))
    model, base, callback = built
    t: dict[str, float] = {}
    venv = model.get_env()
    for env in base.envs:
        env.step = _Timed(env.step, "env step", t)
        env.reset = _Timed(env.reset, "auto-reset", t)
    base.step_wait = _Timed(base.step_wait, "VecEnv step_wait", t)
    venv.venv.step_wait = _Timed(venv.venv.step_wait, "GAIL step_wait", t)
    venv.step_wait = _Timed(venv.step_wait, "VecNormalize step_wait", t)
    trainer = next(c for c in callback.callbacks if isinstance(c, DiscriminatorUpdateCallback)).wrapper.trainer
    trainer.reward_and_prob = _Timed(trainer.reward_and_prob, "D reward", t)
    trainer.update = _Timed(trainer.update, "D update", t)
    model.policy.forward = _Timed(model.policy.forward, "policy forward", t)
    model.collect_rollouts = _Timed(model.collect_rollouts, "rollouts", t)
    model.train = _Timed(model.train, "PPO update", t)
    env_module = sys.modules[type(base.envs[0].unwrapped).__module__]  # the env's `mujoco`, mj_step timed
    env_module.mujoco = _TimedMujoco(t)  # type: ignore[attr-defined]
    try:
        c0 = time.process_time()
        model.learn(total_timesteps=steps, callback=callback)
        total = time.process_time() - c0
    finally:
        env_module.mujoco = mujoco  # type: ignore[attr-defined]
        base.close()
    parts = [
        ("physics (mj_step)", t["mj_step"]),
        ("env step, rest (targets, reward, falls, observation)", t["env step"] - t["mj_step"]),
        ("auto-resets (reference for the new height, RSI pose)", t["auto-reset"]),
        ("VecEnv, rest", t["VecEnv step_wait"] - t["env step"] - t["auto-reset"]),
        ("discriminator reward (one batched forward per step)", t["D reward"]),
        ("GAIL wrapper, rest (transition rows)", t["GAIL step_wait"] - t["VecEnv step_wait"] - t["D reward"]),
        ("VecNormalize (observation statistics)", t["VecNormalize step_wait"] - t["GAIL step_wait"]),
        ("policy forward (one batched forward per step)", t["policy forward"]),
        ("SB3 rollout loop, rest (buffer, tensors, callbacks)",
         t["rollouts"] - t["VecNormalize step_wait"] - t["policy forward"] - t["D update"]),
        ("discriminator update", t["D update"]),
        ("PPO update", t["PPO update"]),
    ]
    print(f"Profile ({'Python' if python_step else 'native'} env step): {steps} samples, CPU {total:.2f} s "
          f"({steps / total:.0f} samples per CPU second)")
    print("| part | CPU s | µs per sample | share |\n|---|---|---|---|")
    for name, v in parts + [("other (learn set-up, logging)", total - sum(v for _, v in parts))]:
        print(f"| {name} | {v:.2f} | {1e6 * v / steps:.0f} | {100 * v / total:.1f} % |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=16384, help="training samples per row")
    ap.add_argument("--preset", default="fast8")
    ap.add_argument("--spec", default="workers/skill_specs/rebar_tie.yaml", help="skill spec (its env is stepped)")
    ap.add_argument("--n-envs", type=int, default=None, help="override the preset's env count")
    ap.add_argument("--threads", type=int, nargs="+", default=[2], help="env threads of the threaded and batched rows")
    ap.add_argument("--vec", nargs="+", default=["threaded", "batched"], choices=["threaded", "batched", "process"],
                    help="VecEnvs of the threaded rows (DummyVecEnv always runs first, as the baseline)")
    ap.add_argument("--update-threads", type=int, nargs="+", default=[1],
                    help="torch threads of the updates, per threaded/batched row")
    ap.add_argument("--torch-threads", type=int, nargs="+", default=[1], help="torch intra-op threads per row")
    ap.add_argument("--raw-steps", type=int, default=600, help="control steps of the raw-physics measurement")
    ap.add_argument("--raw-threads", type=int, default=os.cpu_count() or 1,
                    help="threads of the raw-physics limit (default: every core)")
    ap.add_argument("--repeat", type=int, default=1, help="rounds; the configurations take turns in each")
    ap.add_argument("--ppo", action="store_true", help="also PPO without the discriminator (threaded rows)")
    ap.add_argument("--python-step", action="store_true",
                    help="also DummyVecEnv with the skill env's Python reference step: the code before #17")
    ap.add_argument("--gil-check", action="store_true", help="measure that mj_step releases the GIL, then exit")
    ap.add_argument("--profile", action="store_true",
                    help="profile one GAIL run (threaded, 1 thread; --python-step: the Python env step), then exit")
    args = ap.parse_args()
    adapter, preset = _adapter(args.spec), _preset(args.preset, args.n_envs)
    print(f"load average at start: {' '.join(f'{x:.2f}' for x in os.getloadavg())}; "
          f"{preset.ppo.n_envs} envs, preset {preset.name}, {args.steps} samples per row")
    if args.gil_check:
        gil_check(adapter, preset)
        return
    if args.profile:
        profile(adapter, preset, args.steps, args.torch_threads[0], args.python_step)
        return
    configs = [Config("dummy", 1, tt, True) for tt in args.torch_threads] if args.python_step else []
    configs += [Config("dummy", 1, tt) for tt in args.torch_threads]
    configs += [Config(v, n, tt, False, ut) for v in args.vec for n in args.threads for tt in args.torch_threads
                for ut in args.update_threads]
    rows: dict[tuple[Config, bool], list[Row]] = {}
    for _ in range(args.repeat):
        for cfg in configs:
            for gail in (True, False) if args.ppo and cfg.vec != "dummy" else (True,):
                rows.setdefault((cfg, gail), []).append(measure(adapter, preset, cfg, args.steps, args.raw_steps,
                                                                     args.raw_threads, gail))
    base = rows[(configs[0], True)]
    print("| VecEnv | env step | env threads | torch threads (rollout / update) | run | samples/s | raw physics samples/s | run / raw "
          "| cpu/wall | samples per CPU s | raw per CPU s | run / raw (CPU) | / first row (wall, per-repeat median) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for (cfg, gail), rs in rows.items():
        med = Row(*(float(np.median([getattr(r, f) for r in rs])) for f in Row._fields))
        vs = float(np.median([r.samples_s / b.samples_s for r, b in zip(rs, base, strict=True)]))
        print(f"| {cfg.vec} | {'Python' if cfg.python_step else 'native'} | {cfg.threads} | {cfg.torch_threads} / {cfg.update_threads} "
              f"| {'GAIL' if gail else 'PPO'} | {med.samples_s:.0f} | {med.raw_s:.0f} "
              f"| {100 * med.samples_s / med.raw_s:.1f} % | {med.cpu_wall:.2f} | {med.samples_cpu_s:.0f} "
              f"| {med.raw_cpu_s:.0f} | {100 * med.samples_cpu_s / med.raw_cpu_s:.1f} % | {vs:.2f}× |")
    print(f"load average at end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
