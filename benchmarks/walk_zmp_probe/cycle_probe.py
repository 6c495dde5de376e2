"""Walk probe, session 9: one steady-state cycle (two steps) of the feed-forward plan, looped open loop.

Builds the plan (feedforward.py), takes the two steps in the middle of it as a cycle (joint targets with
their feed-forward, phase-indexed), starts the body in the cycle's first state (pose and velocity from the
plan) and loops the cycle's PD targets for ``seconds``. Prints when it falls and how far it went.

Run: python benchmarks/walk_zmp_probe/cycle_probe.py [step_m] [step_s] [seconds] [pelvis_z]
"""

from __future__ import annotations

import sys

import mujoco
import numpy as np

sys.path.insert(0, str(__import__("pathlib").Path(__file__).parent))
from feedforward import feedforward_offsets, finite_velocities  # noqa: E402
from plan import BodyIndex, build, ik_frames, load_model  # noqa: E402


def main() -> None:
    step_len = float(sys.argv[1]) if len(sys.argv) > 1 else 0.3
    t_step = float(sys.argv[2]) if len(sys.argv) > 2 else 0.5
    seconds = float(sys.argv[3]) if len(sys.argv) > 3 else 20.0
    zpel = float(sys.argv[4]) if len(sys.argv) > 4 else 0.90
    model = load_model()
    idx = BodyIndex.from_model(model)
    n_steps = 16
    t, com, zmp, fL, fR = build(step_len=step_len, t_step=t_step, zc=zpel, n_steps=n_steps)
    Q = ik_frames(model, t, com, fL, fR, zpel)
    V, _ = finite_velocities(model, Q, 4 / 120)
    ff = feedforward_offsets(model, idx, t, com, zmp, fL, fR, zpel, Q=Q)
    per_step = int(round(t_step * 30))
    k0 = int(round((0.8 + 6 * t_step) * 30))  # the start of step 6: steady state
    cyc = slice(k0, k0 + 2 * per_step)
    targets = Q[cyc][:, idx.qpos_joints] + ff[cyc]
    for lead in (0, 1):
        d = mujoco.MjData(model)
        d.qpos[:] = Q[k0]
        d.qvel[:] = V[k0]
        mujoco.mj_forward(model, d)
        x0 = d.qpos[:2].copy()
        n = len(targets)
        fell = None
        for k in range(int(seconds * 30)):
            d.ctrl[idx.ctrl] = targets[(k + lead) % n]
            for _ in range(4):
                mujoco.mj_step(model, d)
            if d.qpos[2] < 0.6:
                fell = round(k / 30, 2)
                break
        dist = np.linalg.norm(d.qpos[:2] - x0)
        print(f"lead {lead}: falls at {fell} s, {dist:.2f} m from the start, end xy {d.qpos[:2].round(2)}")


if __name__ == "__main__":
    main()
