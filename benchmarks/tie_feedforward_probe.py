"""Probe (issue #15, human timing): does an inverse-dynamics feed-forward on the tying reference let the PD body
follow the reference's human-timed lowering (0.5 s) at slab heights?

    OMP_NUM_THREADS=1 python benchmarks/tie_feedforward_probe.py [MODEL] [--heights 0.05 0.1 0.3 0.8 1.2]
        [--episodes 8] [--policy]

For each height the skill env of MODEL (default ``models/rebar_tie_points``) runs the same episodes (seeds
10,000 + i, no mid-reference starts) with residual 0, once on the reference's joints as PD targets (what the
skill trains on) and once with the feed-forward added: each control frame of the reference gets the joint
torques that realise it (``mj_inverse`` with the constraints off, the free root's wrench carried by both feet
with equal weights, ``workers.locomotion.planned.feedforward_torques``), clipped to the actuators' force ranges,
added to the targets as τ / k_p (the walk's planned steps do the same). ``--policy`` adds the shipped policy's
residual on both (it was trained without the feed-forward). Printed per height and variant: median time from
the start to both hands in the work area (``lower_s``; real CMU bends 0.43-0.57 s), falls, finished areas.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402

from workers.body import BodyIndex, load_model  # noqa: E402
from workers.locomotion.planned import feedforward_torques, frame_velocities  # noqa: E402
from workers.motion import Reference, ReferenceLibrary  # noqa: E402
from workers.skills import Skill  # noqa: E402
from workers.skills.evaluate import run_episode, zero_policy  # noqa: E402


class FeedForwardReference(Reference):
    """A reference whose joints (the PD targets' base) carry the inverse-dynamics feed-forward."""

    targets: np.ndarray

    def joints(self, t: float) -> np.ndarray:
        return self.targets[self.index(t)]


def with_feedforward(ref: Reference) -> FeedForwardReference:
    model = load_model()
    idx = BodyIndex.from_model(model)
    inv = load_model()
    inv.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
    data = mujoco.MjData(inv)
    q = ref.qpos
    v, a = frame_velocities(model, q, ref.dt)
    kp = model.actuator_gainprm[idx.ctrl, 0]
    lo, hi = model.actuator_forcerange[idx.ctrl, 0], model.actuator_forcerange[idx.ctrl, 1]
    targets = np.empty((len(q), 28))
    for i in range(len(q)):
        tau = feedforward_torques(inv, data, idx, q[i], v[i], a[i], (0.5, 0.5))
        targets[i] = q[i, 7:] + np.clip(tau, lo, hi) / kp
    out = FeedForwardReference(ref.height, ref.dt, ref.qpos, ref.phase_times, ref.tie_point)
    out.targets = targets
    return out


class _FFLibrary(ReferenceLibrary):
    def reference(self, height: float, dt: float) -> Reference:
        return with_feedforward(super().reference(height, dt))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model", nargs="?", type=Path, default=Path("models/rebar_tie_points"))
    ap.add_argument("--heights", type=float, nargs="+", default=[0.05, 0.1, 0.3, 0.8, 1.2])
    ap.add_argument("--episodes", type=int, default=8)
    ap.add_argument("--policy", action="store_true", help="also the model's policy on both references")
    a = ap.parse_args()
    torch.set_num_threads(1)
    skill = Skill.load(a.model)
    plain = skill.make_env()
    ff = skill.make_env()
    ff.library = _FFLibrary(skill.library.clips)
    policies = {"zero": zero_policy}
    if a.policy:
        policies["policy"] = skill.act
    print("| height [m] | residual | reference | lower_s median [s] | falls | finished |\n|---|---|---|---|---|---|")
    for h in a.heights:
        for pname, pol in policies.items():
            for rname, env in (("plain", plain), ("feed-forward", ff)):
                rs = [run_episode(env, pol, h, 10_000 + i) for i in range(a.episodes)]
                lows = [r.lower_s for r in rs if np.isfinite(r.lower_s)]
                med = f"{np.median(lows):.2f}" if lows else "-"
                print(f"| {h:.2f} | {pname} | {rname} | {med} | {sum(r.fell for r in rs)} / {len(rs)} "
                      f"| {sum(r.finished for r in rs)} / {len(rs)} |", flush=True)


if __name__ == "__main__":
    main()
