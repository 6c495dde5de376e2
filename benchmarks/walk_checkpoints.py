"""Evaluate the checkpoints of a walk training run (running or finished) on the same random courses.

    python benchmarks/walk_checkpoints.py RUN_DIR [--spec workers/skill_specs/walk.yaml] [--courses 16]
        [--every 4] [--zero]

RUN_DIR is a ``site-abs train ... --out RUN_DIR`` folder; its ``ckpt/step_*`` policies are rolled
deterministically (no assistance, standing starts) over courses drawn from seeds 7,000,000 + k (not
training's streams) with the spec's env. ``--zero`` adds the zero-residual reference as the baseline row.
Per checkpoint: reached, falls, median survival [s], median path progress, median speed of the reached.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np
import torch

from workers.locomotion import WalkSkill
from workers.locomotion.course import random_course
from workers.locomotion.walk_env import WalkEnv, walk_obs_dim

SEED0 = 7_000_000


def _policy(ckpt: Path, env: WalkEnv, cycle) -> WalkSkill:
    """The checkpoint's actor as a WalkSkill (its ``act`` is the executor's deterministic forward pass)."""
    layers, mean, std = WalkSkill.load_actor(ckpt, walk_obs_dim(env.cfg))
    return WalkSkill(ckpt, layers, mean, std, env.cfg, cycle)


def rollout(env: WalkEnv, act, courses: int) -> dict[str, float]:
    t, prog, reached, fell, speed = [], [], [], [], []
    for k in range(courses):
        course = random_course(np.random.default_rng(SEED0 + k), env.cfg.course.evaluation())
        obs, _ = env.reset(seed=SEED0 + k, options={"course": course, "rsi": False})
        done, info = False, {}
        while not done:
            obs, _, term, trunc, info = env.step(act(obs))
            done = term or trunc
        t.append(info["t"])
        prog.append(info.get("progress", 0.0))
        reached.append(bool(info.get("is_success")))
        fell.append(bool(info.get("fallen")))
        if reached[-1]:
            speed.append(course.length / info["t"])
    return {"reached": float(np.mean(reached)), "falls": float(np.mean(fell)), "survival_s": float(np.median(t)),
            "survival_max_s": float(np.max(t)), "progress": float(np.median(prog)),
            "speed": float(np.median(speed)) if speed else math.nan}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("--spec", type=Path, default=Path("workers/skill_specs/walk.yaml"))
    ap.add_argument("--courses", type=int, default=16)
    ap.add_argument("--every", type=int, default=1, help="evaluate every k-th checkpoint (the last always)")
    ap.add_argument("--zero", action="store_true", help="add the zero-residual reference")
    a = ap.parse_args(argv)
    torch.set_num_threads(1)
    from workers.training.spec import load_skill_spec

    spec = load_skill_spec(a.spec)
    adapter = spec.make_adapter()
    import dataclasses

    from workers.locomotion.assist import AssistConfig

    env = WalkEnv(dataclasses.replace(spec.env, rsi_prob=0.0, assist=AssistConfig()), adapter.cycle, adapter.starts)
    ckpts = sorted((a.run / "ckpt").glob("step_*"))
    if not ckpts:
        print(f"{a.run}/ckpt: no checkpoints yet", file=sys.stderr)
        return 2
    pick = ckpts[:: a.every]
    if pick[-1] != ckpts[-1]:
        pick.append(ckpts[-1])
    print(f"{'policy':>16s} {'reached':>8s} {'falls':>6s} {'survival_s':>11s} {'max_s':>6s} {'progress':>9s} {'speed':>6s}")
    rows = ([("zero residual", lambda o: np.zeros((len(o), 28)))] if a.zero else []) + \
        [(p.name.replace("step_", "").lstrip("0") or "0", _policy(p, env, adapter.cycle).act) for p in pick]
    for name, act in rows:
        r = rollout(env, lambda o, act=act: act(o[None])[0], a.courses)
        print(f"{name:>16s} {r['reached']:8.2f} {r['falls']:6.2f} {r['survival_s']:11.2f} {r['survival_max_s']:6.1f} "
              f"{r['progress']:9.3f} {r['speed']:6.2f}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
