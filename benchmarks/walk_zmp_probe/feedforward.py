"""Walk probe, session 9: the ZMP-planned gait with an inverse-dynamics feed-forward on the PD targets.

The PD body tracks a kinematic plan with joint errors of 0.02-0.03 rad (gravity sag), as large as the
corrections a balance controller needs (models/walk/NOTES.md, session 7). Here each control frame's joint
torques are solved from the plan itself: floating-base inverse dynamics (M q̈ + c + d q̇ from MuJoCo's
mj_inverse with the contacts off), with the stance foot's (feet's) contact wrench chosen so that the free
root's six rows need no force (single support: one 6×6 solve; double support: the least-norm split weighted
by how far the ZMP has moved onto each foot); the PD targets then become q_plan + τ / k_p (position actuators).

Run: python benchmarks/walk_zmp_probe/feedforward.py [step_m] [step_s] [n_steps] [pelvis_z]
Prints, per variant (plain / feed-forward, lead 0 / 1), when the body falls (pelvis below 0.6 m) or None.
"""

from __future__ import annotations

import sys

import mujoco
import numpy as np

sys.path.insert(0, str(__import__("pathlib").Path(__file__).parent))
from plan import BodyIndex, build, ik_frames, load_model, settle  # noqa: E402

from workers.locomotion.planned import feedforward_torques, support_shares  # noqa: E402
from workers.locomotion.planned import frame_velocities as finite_velocities  # noqa: E402


def feedforward_offsets(model, idx, t, com, zmp, fL, fR, zpel, Q=None):
    """PD-target offsets τ / k_p (n_frames, 28) [rad] of the plan's control frames (every 4th physics step)."""
    if Q is None:
        Q = ik_frames(model, t, com, fL, fR, zpel)
    V, A = finite_velocities(model, Q, 4 / 120)
    id_model = load_model()
    id_model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
    id_data = mujoco.MjData(id_model)
    kp = model.actuator_gainprm[idx.ctrl, 0]
    lo, hi = model.actuator_forcerange[idx.ctrl, 0], model.actuator_forcerange[idx.ctrl, 1]
    out = np.empty((len(Q), len(idx.ctrl)))
    for i in range(len(Q)):
        j = 4 * i
        shares = support_shares(fL[j, 2], fR[j, 2], zmp[j], fL[j, :2], fR[j, :2])
        tau = feedforward_torques(id_model, id_data, idx, Q[i], V[i], A[i], shares)
        out[i] = np.clip(tau, lo, hi) / kp
    return out


def play(model, idx, Q, ctrl_frames, lead):
    data = mujoco.MjData(model)
    settle(model, data, idx, Q[0])
    n = len(Q)
    for k in range(n - lead + 30):
        data.ctrl[idx.ctrl] = ctrl_frames[min(k + lead, n - 1)]
        for _ in range(4):
            mujoco.mj_step(model, data)
        if data.qpos[2] < 0.6:
            return round(k / 30, 2), data.qpos[:2].round(2)
    return None, data.qpos[:2].round(2)


def main() -> None:
    step_len = float(sys.argv[1]) if len(sys.argv) > 1 else 0.3
    t_step = float(sys.argv[2]) if len(sys.argv) > 2 else 0.5
    n_steps = int(sys.argv[3]) if len(sys.argv) > 3 else 12
    model = load_model()
    idx = BodyIndex.from_model(model)
    zpel = float(sys.argv[4]) if len(sys.argv) > 4 else 0.90
    t, com, zmp, fL, fR = build(step_len=step_len, t_step=t_step, zc=zpel, n_steps=n_steps)
    Q = ik_frames(model, t, com, fL, fR, zpel)
    dt = 4 / 120
    V, A = finite_velocities(model, Q, dt)
    id_model = load_model()
    id_model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
    id_data = mujoco.MjData(id_model)
    kp = model.actuator_gainprm[idx.ctrl, 0]
    lo, hi = model.actuator_forcerange[idx.ctrl, 0], model.actuator_forcerange[idx.ctrl, 1]
    plain = Q[:, idx.qpos_joints]
    ff = np.empty_like(plain)
    peak = 0.0
    for i in range(len(Q)):
        j = 4 * i
        shares = support_shares(fL[j, 2], fR[j, 2], zmp[j], fL[j, :2], fR[j, :2])
        tau = feedforward_torques(id_model, id_data, idx, Q[i], V[i], A[i], shares)
        peak = max(peak, float(np.max(np.abs(tau) / hi)))
        ff[i] = plain[i] + np.clip(tau, lo, hi) / kp
    print(f"{len(Q)} frames, peak feed-forward torque {peak:.2f} of the actuator limit")
    for name, frames in (("plain", plain), ("feed-forward", ff)):
        for lead in (0, 1):
            print(name, "lead", lead, "falls at", *play(model, idx, Q, frames, lead))


if __name__ == "__main__":
    main()
