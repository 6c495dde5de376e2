"""What a second core gives the walk env on this machine: env steps per second of one process alone, then of
two processes side by side (no hand-offs, nothing shared), repeated in turns.

    OMP_NUM_THREADS=1 python benchmarks/bench_cores.py [--steps 2000] [--repeat 3] [--envs 4]

Each process builds ``--envs`` walk envs (``workers/skill_specs/walk.yaml``, the walk preset's factories) and
steps them ``--steps`` times each with small random actions (auto-reset at episode ends). ``2 procs / 1 proc``
is the combined rate of the pair over the rate of one process alone: 2.0 on two free cores. This is the
ceiling of any two-way split of the walk's envs (``vec_env: process``, ``threaded``), see README section (g).
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import statistics
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402


def _steps_per_s(steps: int, n_envs: int, out: mp.Queue | None = None) -> float:
    from workers.training.presets import get_preset
    from workers.training.spec import load_skill_spec

    adapter = load_skill_spec("workers/skill_specs/walk.yaml").make_adapter()
    envs = [fn() for fn in adapter.env_fns(get_preset("walk"), 0)[:n_envs]]
    rng = np.random.default_rng(os.getpid())
    t0 = time.perf_counter()
    for _ in range(steps):
        for env in envs:
            _, _, terminated, truncated, _ = env.step(rng.normal(0.0, 0.3, 28).astype(np.float32))
            if terminated or truncated:
                env.reset()
    rate = steps * n_envs / (time.perf_counter() - t0)
    if out is not None:
        out.put(rate)
    return rate


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--envs", type=int, default=4)
    a = ap.parse_args()
    ctx = mp.get_context("fork")
    print(f"load average at start: {os.getloadavg()[0]:.2f}; {os.cpu_count()} cores")
    print("| repeat | 1 proc [env steps/s] | 2 procs, each | 2 procs / 1 proc |\n|---|---|---|---|")
    ratios = []
    for r in range(a.repeat):
        one = _steps_per_s(a.steps, a.envs)
        q: mp.Queue = ctx.Queue()
        procs = [ctx.Process(target=_steps_per_s, args=(a.steps, a.envs, q)) for _ in range(2)]
        for p in procs:
            p.start()
        pair = [q.get() for _ in procs]
        for p in procs:
            p.join()
        ratios.append(sum(pair) / one)
        print(f"| {r + 1} | {one:.0f} | {pair[0]:.0f}, {pair[1]:.0f} | {ratios[-1]:.2f} |")
    print(f"median 2 procs / 1 proc: {statistics.median(ratios):.2f}")


if __name__ == "__main__":
    main()
