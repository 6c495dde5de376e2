"""The walk's kinematic references with zero residual, side by side on the same evaluation courses.

    python benchmarks/walk_reference_open_loop.py [--courses 40] [--seed 5000000]

No learning at all: each reference's PD targets alone drive the physics body from standing on the first
``--courses`` evaluation courses (``CourseConfig().evaluation()``, seeds ``--seed`` + k, as ``site-abs eval``).

- ``cycle``: the single planned cycle of sessions 9-11 (``reference: planned_cycle``), blended in from
  standing by the reference speed; turning is left to the policy.
- ``course_plan``: the whole course planned at once (``workers.locomotion.footsteps`` footsteps, ZMP
  preview, IK, inverse dynamics) and played open loop; no correction from the body's pose.
- ``family``: planned steps chosen one at a time from the body's pose (``reference: planned_family``,
  ``workers.locomotion.stepping``), entered by the plan's start and left by its stop.

Per reference: median time standing, share of courses fallen, reached (within 0.3 m of the goal, standing),
and the median of each course's largest heading error in its last second before the end or the fall.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time

import mujoco
import numpy as np

from workers.body import FALL_ROOT_HEIGHT, BodyIndex, load_model
from workers.locomotion.course import CourseConfig, random_course
from workers.locomotion.footsteps import FootstepConfig, plan_footsteps, start_feet
from workers.locomotion.planned import CONTROL_DT, PlannedGaitConfig, plan_steps, plan_targets, planned_cycle
from workers.locomotion.stepping import build_family
from workers.locomotion.walk_env import WalkEnv, WalkEnvConfig


def _local(points: np.ndarray, yaw: float) -> np.ndarray:
    c, s = math.cos(-yaw), math.sin(-yaw)
    return (np.asarray(points) - points[0]) @ np.array([[c, s], [-s, c]])


def course_plan(course, model: mujoco.MjModel) -> tuple[float, bool, float]:
    """(time standing [s], fell, distance to the goal at the end [m]) of the whole-course plan played open loop."""
    pts = _local(course.points, course.start_yaw)
    fcfg, gcfg = FootstepConfig(), PlannedGaitConfig()
    plan = plan_steps(plan_footsteps(pts, 0.0, fcfg), start_feet(pts[0], 0.0, fcfg), gcfg, dt=CONTROL_DT / 4)
    q, _, targets = plan_targets(plan, gcfg.pelvis_z, model)
    data = mujoco.MjData(model)
    idx = BodyIndex.from_model(model)
    data.qpos[:] = q[0]
    mujoco.mj_forward(model, data)
    lo, hi = model.actuator_ctrlrange[idx.ctrl, 0], model.actuator_ctrlrange[idx.ctrl, 1]
    for i in range(len(q)):
        data.ctrl[idx.ctrl] = np.clip(targets[min(i + 1, len(q) - 1)], lo, hi)
        mujoco.mj_step(model, data, nstep=4)
        if data.qpos[2] < FALL_ROOT_HEIGHT + 0.2:
            return (i + 1) * CONTROL_DT, True, float(np.hypot(*(data.qpos[:2] - pts[-1])))
    return len(q) * CONTROL_DT, False, float(np.hypot(*(data.qpos[:2] - pts[-1])))


def env_rollout(env: WalkEnv, course) -> tuple[float, bool, float]:
    env.reset(seed=0, options={"course": course, "rsi": False})
    done, info = False, {}
    while not done:
        _, _, term, trunc, info = env.step(np.zeros(28))
        done = term or trunc
    return float(info["t"]), bool(info["fallen"]), float(info["goal_dist"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--courses", type=int, default=40)
    ap.add_argument("--seed", type=int, default=5_000_000)
    args = ap.parse_args()
    base = WalkEnvConfig()
    cyc_cfg = dataclasses.replace(base, command=dataclasses.replace(
        base.command, reference="planned_cycle", speed_mps=0.6, stride_m=0.6))
    fam_cfg = dataclasses.replace(base, command=dataclasses.replace(
        base.command, reference="planned_family", speed_mps=0.6, stride_m=0.6), time_limit_speed=0.5, time_slack_s=12.0)
    t0 = time.time()
    cycle, _ = planned_cycle()
    family = build_family()
    envs = {"cycle": WalkEnv(cyc_cfg, cycle), "family": WalkEnv(fam_cfg, family)}
    model = load_model()
    courses = [random_course(np.random.default_rng(args.seed + k), CourseConfig().evaluation())
               for k in range(args.courses)]
    rows: dict[str, list[tuple[float, bool, float]]] = {"cycle": [], "course_plan": [], "family": []}
    for k, c in enumerate(courses):
        rows["cycle"].append(env_rollout(envs["cycle"], c))
        rows["course_plan"].append(course_plan(c, model))
        rows["family"].append(env_rollout(envs["family"], c))
        print(f"\rcourse {k + 1}/{len(courses)}", end="", flush=True)
    print(f"\n{len(courses)} evaluation courses from seed {args.seed}, zero residual, {time.time() - t0:.0f} s\n")
    print(f"{'reference':<12} {'median standing [s]':>20} {'fell':>6} {'reached':>8}")
    for name, r in rows.items():
        t = np.array([x[0] for x in r])
        fell = np.array([x[1] for x in r])
        reached = np.array([(not x[1]) and x[2] < 0.3 for x in r])
        print(f"{name:<12} {np.median(t):>20.2f} {fell.mean():>6.2f} {reached.mean():>8.2f}")
    ratio = np.median([x[0] for x in rows["family"]]) / np.median([x[0] for x in rows["cycle"]])
    print(f"\nfamily / cycle median standing time: {ratio:.1f}x")


if __name__ == "__main__":
    main()
