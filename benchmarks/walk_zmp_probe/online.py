import math
import sys

import mujoco
import numpy as np

sys.path.insert(0, str(__import__("pathlib").Path(__file__).parent))
from plan import (
    JOINT_NAMES,
    BodyIndex,
    G,
    IKConfig,
    IKSolver,
    build,
    gait_tasks,
    load_model,
    posture_target,
    settle,
)


def run(  # noqa: C901 - a probe: one function reads top to bottom
    step_len=0.3,
    t_step=0.5,
    zpel=0.90,
    k_com=1.0,
    k_cp=1.0,
    k_pitch=0.0,
    k_roll=0.0,
    n_steps=12,
    verbose=False,
    lead=1,
    seed=None,
    ff=0.0,
):
    model = load_model()
    dt = 1 / 120
    t, com, zmp, fL, fR = build(step_len=step_len, t_step=t_step, zc=zpel, n_steps=n_steps)
    vcom = np.gradient(com, dt, axis=0)
    omega = math.sqrt(G / zpel)
    idx = BodyIndex.from_model(model)
    kin = mujoco.MjData(model)
    kin.qpos[2] = 0.95
    ik = IKSolver(model, idx, IKConfig(max_iters=15))
    pel = idx.root_body
    post, jw = posture_target()
    J = {n: i for i, n in enumerate(JOINT_NAMES)}

    def solve(i, com_t, footl, footr):
        tasks = gait_tasks(model, idx, com_t, zpel, footl, footr, post, jw)
        ik.solve(kin, tasks)
        return kin.qpos.copy()

    ff_off = None
    if ff:
        from feedforward import feedforward_offsets

        ff_off = ff * feedforward_offsets(model, idx, t, com, zmp, fL, fR, zpel)
    q0 = solve(0, com[0], fL[0], fR[0])
    d = mujoco.MjData(model)
    settle(model, d, idx, q0)
    offset = np.zeros(2)  # accumulated plan shift from step adjustments
    prev_swing = None
    landing_adj = np.zeros(2)
    n_ctrl = len(t) // 4
    c_prev = d.subtree_com[pel][:2].copy()
    for k in range(n_ctrl - lead):
        i = 4 * (k + lead)
        c = d.subtree_com[pel][:2].copy()
        v = (c - c_prev) / (4 * dt) if k > 0 else np.zeros(2)
        c_prev = c
        cp_err = (c - (com[4 * k] + offset)) + (v - vcom[4 * k]) / omega
        # which foot swings now? (foot plan height > 0 or moving)
        swing = None
        if fL[i, 2] > 1e-6:
            swing = 0
        elif fR[i, 2] > 1e-6:
            swing = 1
        if swing is not None and prev_swing != swing:
            landing_adj = np.zeros(2)
        if swing is None and prev_swing is not None:
            offset = offset + landing_adj
            landing_adj = np.zeros(2)
        prev_swing = swing
        if swing is not None:
            landing_adj = k_cp * cp_err
        footl = fL[i].copy()
        footr = fR[i].copy()
        footl[:2] += offset
        footr[:2] += offset
        if swing is not None:
            # blend adjustment in over the swing progress
            # progress: fraction of horizontal travel done
            (footl if swing == 0 else footr)[:2] += landing_adj * 1.0
        com_t = com[i] + offset - k_com * (c - (com[4 * k] + offset))
        q = solve(i, com_t, footl, footr)
        tgt = q[idx.qpos_joints].copy()
        # pelvis orientation feedback on stance hip(s)
        w, x, y, z = d.qpos[3:7]
        roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
        pitch = math.asin(max(-1, min(1, 2 * (w * y - z * x))))
        for side, sfx in ((0, "_l"), (1, "_r")):
            if swing == side:
                continue
            tgt[J["hip_flex" + sfx]] += k_pitch * pitch
            tgt[J["hip_abd" + sfx]] += (k_roll * roll) * (1 if side == 1 else -1)
        if ff_off is not None:
            tgt += ff_off[min(k + lead, len(ff_off) - 1)]
        d.ctrl[idx.ctrl] = tgt
        for _ in range(4):
            mujoco.mj_step(model, d)
        if verbose and k % 6 == 0:
            print(
                f"t {k / 30:.2f} com {c.round(3)} plan {(com[4 * k] + offset).round(3)} cp_err {cp_err.round(3)} pitch {pitch:.3f} roll {roll:.3f} z {d.qpos[2]:.3f}"
            )
        if d.qpos[2] < 0.6:
            return k / 30, d.qpos[:2].copy()
    return None, d.qpos[:2].copy()


if __name__ == "__main__":
    args = dict(a.split("=") for a in sys.argv[1:])
    args = {k: float(v) for k, v in args.items()}
    if "n_steps" in args:
        args["n_steps"] = int(args["n_steps"])
    if "lead" in args:
        args["lead"] = int(args["lead"])
    print(run(verbose=True, **args))
