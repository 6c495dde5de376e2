"""Tie by tie: the layout of an area's tie points, the tie rule, the rewards and the skill env's tie mode."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from tests.vec_helpers import TINY
from workers.errors import ConfigError
from workers.skill_env import SkillEnv, SkillEnvConfig
from workers.skills.loader import env_config_from_dict
from workers.tasks import TaskRewardConfig
from workers.tie_points import (
    TiePointsConfig,
    TieSequence,
    grid_shape,
    holding_in_box,
    layout,
    tie_reward_terms,
)
from workers.training.spec import load_skill_spec


@pytest.mark.parametrize("count", range(1, 10))
@pytest.mark.parametrize("vertical", [False, True])
def test_layout_is_a_centred_serpentine_grid(count: int, vertical: bool) -> None:
    c = np.array([0.4, -0.1, 0.8])
    pts = layout(c, count, 0.15, vertical)
    assert pts.shape == (count, 3)
    rows, cols = grid_shape(count)
    assert rows * cols >= count and cols <= 3
    # Consecutive points are grid neighbours: exactly one spacing apart.
    if count > 1:
        np.testing.assert_allclose(np.linalg.norm(np.diff(pts, axis=0), axis=1), 0.15, atol=1e-12)
    # The patch spans the plane it says: a horizontal mat keeps the height, a wall face the depth.
    fixed = 2 if not vertical else 0
    np.testing.assert_allclose(pts[:, fixed], c[fixed])
    if count in (1, 2, 3, 4, 6, 9):  # full grids are centred on the area centre
        np.testing.assert_allclose(pts.mean(axis=0), c, atol=1e-12)
    assert len({tuple(p.round(9)) for p in pts}) == count


def test_tie_needs_the_cycle_time_of_working_steps() -> None:
    seq = TieSequence(np.zeros((2, 3)), cycle_s=1.0)
    dt = 1.0 / 30.0
    finished = [seq.advance(True, dt, elapsed=k * dt) for k in range(1, 30)]
    assert not any(finished) and seq.index == 0
    assert seq.advance(False, dt, 1.0) is False and seq.index == 0  # not working: no progress
    assert seq.advance(True, dt, 1.1) is True and seq.index == 1 and seq.progress == 0.0
    assert seq.done_at == [1.1]
    assert seq.fraction == pytest.approx(0.5)
    for k in range(30):
        seq.advance(True, dt, 2.0 + k * dt)
    assert seq.all_done and seq.fraction == 1.0
    assert seq.advance(True, dt, 9.0) is False  # nothing left to tie
    np.testing.assert_array_equal(seq.current, seq.points[-1])


def test_holding_box_is_in_the_area_frame() -> None:
    p = np.array([1.0, 2.0, 0.5])
    half = (0.12, 0.05, 0.10)
    assert holding_in_box(p + [0.1, 0.0, 0.0], p, half, 0.0)
    assert not holding_in_box(p + [0.0, 0.1, 0.0], p, half, 0.0)
    assert holding_in_box(p + [0.0, 0.1, 0.0], p, half, math.pi / 2)  # turned: y is the long axis
    assert not holding_in_box(p + [0.0, 0.0, 0.11], p, half, 0.0)


def test_tie_reward_terms_sum_and_use_the_tool_hand_only() -> None:
    cfg = TaskRewardConfig(w_task=0.5, w_root=0.25, w_hands=0.25, w_precision=0.5, precision_baseline_m=0.06)
    point = np.array([0.5, 0.0, 0.8])
    root = np.array([0.0, 0.0, 0.9])
    hands = np.array([[0.5, 0.1, 0.8], [0.5, 0.0, 0.8]])  # right (tool) hand on the point
    t = tie_reward_terms(root, hands, 1, point, finished=False, completed=False, cfg=cfg, w_tie=2.0)
    assert t["task_precision"] == pytest.approx(0.5 * 0.5)  # exp(0) on the tool hand
    moved = hands.copy()
    moved[0] += [0.0, 0.2, 0.0]  # the holding hand moves: precision unchanged, the hands term drops
    t2 = tie_reward_terms(root, moved, 1, point, False, False, cfg, 2.0)
    assert t2["task_precision"] == t["task_precision"] and t2["task_hands"] < t["task_hands"]
    d2 = 0.5**2 + 0.1**2
    assert t["task_root"] == pytest.approx(0.5 * 0.25 * math.exp(-cfg.a_root * d2) / 2)
    done = tie_reward_terms(root, hands, 1, point, finished=True, completed=True, cfg=cfg, w_tie=2.0)
    assert done == {"task_root": 0.0, "task_hands": 0.0, "task_precision": 0.0, "task_tie": 1.0, "task_done": 0.5}
    # Before the last tie the shaped terms stay below what finishing pays per step.
    best = tie_reward_terms(point, np.array([point, point]), 1, point, False, False, cfg, 2.0)
    assert sum(best.values()) < cfg.w_task


def test_config_checks() -> None:
    with pytest.raises(ValueError, match="count"):
        TiePointsConfig(count=(0, 2))
    with pytest.raises(ValueError, match="spacing"):
        TiePointsConfig(spacing_m=(0.2, 0.1))
    assert TiePointsConfig(tool_hand="left").tool_index == 0


def test_spec_reads_ties_and_names_the_file_on_errors(tmp_path) -> None:
    good = tmp_path / "tie.yaml"
    good.write_text(TINY + "ties: {count: [2, 3], cycle_s: [1.0, 1.5]}\n")
    spec = load_skill_spec(good)
    assert spec.env.ties == TiePointsConfig(count=(2, 3), cycle_s=(1.0, 1.5))
    bad = tmp_path / "bad.yaml"
    bad.write_text(TINY + "ties: {count: [0, 3]}\n")
    with pytest.raises(ConfigError, match=r"bad\.yaml: field 'ties'.*count"):
        load_skill_spec(bad)
    typo = tmp_path / "typo.yaml"
    typo.write_text(TINY + "ties: {cont: [1, 3]}\n")
    with pytest.raises(ConfigError, match=r"typo\.yaml: field 'ties\.cont'"):
        load_skill_spec(typo)


def test_saved_env_config_round_trips_with_and_without_ties() -> None:
    for cfg in (SkillEnvConfig(), SkillEnvConfig(ties=TiePointsConfig(count=(2, 2), tool_hand="left"))):
        assert env_config_from_dict(dataclasses.asdict(cfg)) == cfg


@pytest.fixture(scope="module")
def tie_env(reference_library) -> SkillEnv:
    return SkillEnv(reference_library, SkillEnvConfig(height_range=(0.1, 1.5), start_phase="lower",
                                                      ties=TiePointsConfig()))


def test_tie_mode_episode(tie_env: SkillEnv) -> None:
    env = tie_env
    assert env.batch_step is None  # tie mode steps in Python
    obs, info = env.reset(seed=3, options={"height": 0.8, "rsi": False, "ties": 3, "spacing": 0.12, "cycle_s": 0.5})
    assert (info["ties"], info["spacing_m"], info["cycle_s"]) == (3, 0.12, 0.5)
    assert env.ties is not None and env.ties.count == 3
    np.testing.assert_allclose(env.area.center, env.ties.points[0])
    assert env.reference is not None
    tie0, _ = env.reference.tie_interval
    done, n, info = False, 0, {}
    while not done:
        obs, reward, term, trunc, info = env.step(np.zeros(28, dtype=np.float32))
        n += 1
        assert reward == pytest.approx(sum(info["reward_terms"].values()))
        assert 0.0 <= info["progress"] <= 1.0
        if info["ties_done"] < info["ties"]:
            assert info["t"] <= tie0 + 1e-9  # the reference holds the tie posture while ties remain
        done = term or trunc
    assert info["elapsed"] == pytest.approx(n * env.cfg.control_dt)
    assert "is_success" in info and "tie_done_at" in info
    assert len(info["tie_done_at"]) == info["ties_done"]


def test_tie_mode_is_refused_by_the_batched_vec_env(reference_library) -> None:
    from workers.training.batched_vec import BatchedVecEnv

    def make() -> SkillEnv:
        return SkillEnv(reference_library, SkillEnvConfig(ties=TiePointsConfig()))

    with pytest.raises(ConfigError, match="no native batch step"):
        BatchedVecEnv([make], n_threads=1)


def test_one_point_episodes_keep_their_random_stream(reference_library) -> None:
    """Tie mode draws its layout after everything a one-point episode draws: same start state."""
    a = SkillEnv(reference_library, SkillEnvConfig())
    b = SkillEnv(reference_library, SkillEnvConfig(ties=TiePointsConfig()))
    for seed in range(5):
        a.reset(seed=seed, options={"rsi": False})
        b.reset(seed=seed, options={"rsi": False})
        np.testing.assert_array_equal(a.data.qpos, b.data.qpos)


def test_evaluation_reports_the_tie_points(tie_env: SkillEnv) -> None:
    from workers.skills.evaluate import run_episode, summarise, zero_policy

    results = [run_episode(tie_env, zero_policy, 0.8, seed) for seed in (1, 2)]
    for r in results:
        assert r.ties >= 1 and 0 <= r.ties_done <= r.ties
        assert 1 <= len(r.tool_min_dist_m) <= r.ties  # a closest approach for every point worked on
        assert len(r.tie_s) == max(0, r.ties_done - 1)
        assert all(x > 0 for x in r.tool_min_dist_m)
    row = summarise(results, tie_env)["0.80"]
    assert row["ties"] == sum(r.ties for r in results)
    assert 0.0 <= row["ties_done_rate"] <= 1.0 and 0.0 <= row["tool_within_3cm_rate"] <= 1.0


def test_reach_offsets_put_the_tool_hand_on_each_point(tie_env: SkillEnv) -> None:
    import mujoco

    from workers.body import JOINT_NAMES
    from workers.tie_points import HOLD_OFFSET_M, reach_offsets

    env = tie_env
    m, d = env.model, mujoco.MjData(env.model)
    legs = [i for i, n in enumerate(JOINT_NAMES) if n.startswith(("hip", "knee", "ankle"))]
    for height, vertical in ((0.3, False), (1.3, True)):
        ref = env._get_reference(height)
        hold = ref.qpos[ref.index(ref.tie_interval[0])]
        pts = layout(ref.tie_point, 4, 0.15, vertical)
        off = reach_offsets(m, d, hold, pts, tool=1)
        assert off.shape == (4, 28) and np.all(off[:, legs] == 0.0)  # the stance is the reference's
        for k, p in enumerate(pts):
            d.qpos[:] = hold
            d.qpos[7:] += off[k]
            mujoco.mj_kinematics(m, d)
            assert np.linalg.norm(d.site_xpos[env.idx.sites["hand_r"]] - p) < 2e-3
            left = d.site_xpos[env.idx.sites["hand_l"]] - p
            assert abs(np.linalg.norm(left) - HOLD_OFFSET_M) < 5e-3 and left[1] > 0  # on its own (left) side


def test_reach_reference_fades_in_follows_and_fades_out(tie_env: SkillEnv) -> None:
    env = tie_env
    env.reset(seed=5, options={"height": 0.8, "rsi": False, "ties": 2, "spacing": 0.15, "cycle_s": 0.3})
    assert env.reference is not None and env._reach is not None and env.ties is not None
    base = env.reference.joints(env.t)
    np.testing.assert_array_equal(env.reach_reference(), base)  # the lowering starts from the reference
    env.t = env.reference.tie_interval[0]  # the tie posture: the delta converges to the point's
    for _ in range(60):
        out = env.reach_reference()
    np.testing.assert_allclose(out - env.reference.joints(env.t), env._reach[0], atol=1e-4)
    env.ties.index = env.ties.count  # all done: back to the reference
    for _ in range(60):
        out = env.reach_reference()
    np.testing.assert_allclose(out, env.reference.joints(env.t), atol=1e-4)


def test_reach_gravity_adds_the_upper_body_hold_torque_over_kp(tie_env: SkillEnv) -> None:
    import mujoco

    from workers.body import JOINT_NAMES
    from workers.tie_points import reach_offsets

    env = tie_env
    m, d = env.model, mujoco.MjData(env.model)
    ref = env._get_reference(0.8)
    hold = ref.qpos[ref.index(ref.tie_interval[0])]
    pts = layout(ref.tie_point, 2, 0.15, False)
    plain = reach_offsets(m, d, hold, pts, tool=1)
    held = reach_offsets(m, d, hold, pts, tool=1, gravity=True)
    legs = [i for i, n in enumerate(JOINT_NAMES) if n.startswith(("hip", "knee", "ankle"))]
    assert np.all(held[:, legs] == 0.0)
    shoulder = JOINT_NAMES.index("shoulder_flex_r")
    d.qpos[:] = hold
    d.qpos[7:] += plain[0]
    d.qvel[:] = 0.0
    mujoco.mj_forward(m, d)
    kp = m.actuator_gainprm[env.idx.ctrl[shoulder], 0]
    expect = d.qfrc_bias[env.idx.qvel_joints[shoulder]] / kp
    assert held[0, shoulder] - plain[0, shoulder] == pytest.approx(expect, rel=1e-5)
    assert abs(expect) > 1e-3  # the arm's weight is not negligible at the shoulder


def test_tie_bands_summarise_by_height(tie_env: SkillEnv) -> None:
    from workers.skills.evaluate import EpisodeResult
    from workers.skills.tie_card import tie_bands

    def ep(h: float, ties: int, done: int, tie_s: tuple[float, ...], dists: tuple[float, ...]) -> EpisodeResult:
        return EpisodeResult(h, 0, done == ties, False, done == ties, 1.0, 0.01, 10, ties=ties, ties_done=done,
                             tie_s=tie_s, reach_s=tuple(x - 1.0 for x in tie_s), tool_min_dist_m=dists)

    b = tie_bands([ep(0.1, 2, 2, (2.0,), (0.01, 0.02)), ep(0.3, 2, 1, (), (0.02, 0.05)), ep(1.2, 1, 1, (), (0.01,))])
    assert set(b) == {"slab 0.05-0.40", "wall 1.00-1.60"}
    slab = b["slab 0.05-0.40"]
    assert slab["ties"] == 4 and slab["ties_done_rate"] == 0.75 and slab["tool_within_3cm_rate"] == 0.75
    assert slab["median_tie_s"] == 2.0 and slab["median_reach_s"] == 1.0
    assert b["wall 1.00-1.60"]["median_tie_s"] is None


def test_rsi_starts_in_the_tie_posture_or_rising_with_the_ties_done(tie_env: SkillEnv) -> None:
    env = tie_env
    env.reset(seed=0, options={"height": 0.8, "rsi": False})
    assert env.reference is not None
    tie0, tie1 = env.reference.tie_interval
    env.reset(seed=0, options={"height": 0.8, "rsi": True, "start_time": 0.5 * (tie0 + tie1)})
    assert env.t == pytest.approx(tie0) and env.ties is not None and env.ties.index == 0
    env.reset(seed=0, options={"height": 0.8, "rsi": True, "start_time": tie1 + 0.2})
    assert env.ties is not None and env.ties.all_done and env.progress == 1.0


def test_hand_targets_put_the_holding_hand_beside_the_point_on_its_side() -> None:
    from workers.tie_points import HOLD_OFFSET_M, hand_targets

    p = np.array([0.5, 0.2, 0.8])
    for yaw in (0.0, 1.0, -2.5):
        right_tool = hand_targets(p, yaw, tool=1)
        np.testing.assert_array_equal(right_tool[1], p)
        left = right_tool[0] - p  # the holding (left) hand on the worker's left
        assert abs(np.linalg.norm(left) - HOLD_OFFSET_M) < 1e-12 and left[2] == 0.0
        assert left @ np.array([-math.sin(yaw), math.cos(yaw), 0.0]) > 0
        left_tool = hand_targets(p, yaw, tool=0)
        np.testing.assert_array_equal(left_tool[0], p)
        np.testing.assert_allclose(left_tool[1] - p, -left)


def test_reach_feedback_servos_the_hands_keeps_the_targets_in_range_and_decays(tie_env: SkillEnv) -> None:
    import mujoco

    from workers.body import JOINT_NAMES
    from workers.tie_points import ARM_JOINTS, ReachFeedback, hand_targets

    env = tie_env
    m, d = env.model, mujoco.MjData(env.model)
    ref = env._get_reference(1.2)
    hold = ref.qpos[ref.index(ref.tie_interval[0])].copy()
    d.qpos[:] = hold
    mujoco.mj_fwdPosition(m, d)
    sites = np.array([env.idx.sites["hand_l"], env.idx.sites["hand_r"]])
    goal = d.site_xpos[sites[1]] + np.array([0.03, -0.04, 0.05])  # 7 cm from where the tool hand is
    targets = hand_targets(goal, 0.0, tool=1)
    fb, dt, ranges = ReachFeedback(gain=8.0, damping=0.05), 1 / 30, env._ranges
    joints = hold[7:].copy()
    for _ in range(120):  # a perfect servo: the body takes the PD targets at once (kinematics, the Jacobians' cdof)
        d.qpos[7:] = fb.apply(m, d, sites, env.idx.qvel_joints, targets, joints, ranges, dt, 0.2)
        mujoco.mj_fwdPosition(m, d)
    assert np.linalg.norm(d.site_xpos[sites[1]] - goal) < 1e-3
    assert np.linalg.norm(d.site_xpos[sites[0]] - targets[0]) < 1e-3
    arms = sorted(ARM_JOINTS[0] + ARM_JOINTS[1])
    others = [i for i in range(len(JOINT_NAMES)) if i not in arms]
    assert np.all(fb.offset[others] == 0.0) and np.any(fb.offset[arms] != 0.0)  # the arms only
    # A point out of reach: the offset winds up no further than the joint ranges allow.
    far = hand_targets(d.site_xpos[sites[1]] + np.array([2.0, 0.0, 0.0]), 0.0, tool=1)
    for _ in range(300):
        q = fb.apply(m, d, sites, env.idx.qvel_joints, far, joints, ranges, dt, 0.2)
        assert np.all(q >= ranges[:, 0] - 1e-12) and np.all(q <= ranges[:, 1] + 1e-12)
        d.qpos[7:] = q
        mujoco.mj_fwdPosition(m, d)
    # No target (lowering, rising): the offset decays with the time constant.
    before = fb.offset.copy()
    fb.apply(m, d, sites, env.idx.qvel_joints, None, joints, ranges, dt, 0.2)
    np.testing.assert_allclose(fb.offset, before * (1 - dt / 0.2))
    fb.reset()
    assert not fb.offset.any()


def test_closed_loop_reach_holds_the_tool_hand_closer_in_the_physics(reference_library) -> None:
    """The kinematic reference alone (residual 0) in the physics: the open-loop reach sags off the point, the
    closed loop holds the tool hand on it."""
    dists = {}
    for gain in (0.0, 8.0):
        cfg = SkillEnvConfig(height_range=(0.1, 1.5), start_phase="lower",
                             ties=TiePointsConfig(reach_gravity=True, reach_feedback_per_s=gain, cycle_s=(50.0, 50.0)))
        env = SkillEnv(reference_library, cfg)
        env.reset(seed=11, options={"height": 1.2, "rsi": False, "ties": 1, "cycle_s": 50.0})
        assert env.reference is not None
        tie0 = env.reference.tie_interval[0]
        d = []
        for _ in range(150):
            _, _, term, _, info = env.step(np.zeros(28))
            assert not term
            if env.t >= tie0 - 1e-9:
                d.append(info["tool_dist"])
        dists[gain] = float(np.median(d[-30:]))  # the last second of the held tie posture
    assert dists[8.0] < 0.005 and dists[8.0] < 0.5 * dists[0.0], dists


def test_reach_feedback_twists_the_trunk_only_when_the_tool_arm_is_at_its_limits(tie_env: SkillEnv) -> None:
    import mujoco

    from workers.tie_points import TWIST_JOINT, ReachFeedback

    env = tie_env
    m, d = env.model, mujoco.MjData(env.model)
    ref = env._get_reference(1.3)
    hold = ref.qpos[ref.index(ref.tie_interval[0])].copy()
    sites = np.array([env.idx.sites["hand_l"], env.idx.sites["hand_r"]])

    def servo(goal: np.ndarray, tool: int = 1) -> tuple[ReachFeedback, float]:
        fb = ReachFeedback(gain=8.0, damping=0.05, tool=tool)  # tool -1: neither arm takes the twist
        return fb, _servo_tool_hand(env, d, fb, hold, goal)

    d.qpos[:] = hold
    mujoco.mj_fwdPosition(m, d)
    start = d.site_xpos[sites[1]].copy()
    near, err = servo(start + np.array([0.02, -0.02, 0.0]))  # in the arm's own range: no twist
    assert err < 1e-3 and near.offset[TWIST_JOINT] == 0.0
    across = start + np.array([0.0, 0.35, 0.05])  # the right hand far across to the left, beyond the arm's range
    far, err_far = servo(across)
    arms_only, err_arms = servo(across, tool=-1)
    assert arms_only.offset[TWIST_JOINT] == 0.0 and far.offset[TWIST_JOINT] != 0.0
    assert err_far < err_arms - 0.02  # the trunk turned to bring the tool hand closer


def _servo_tool_hand(env: SkillEnv, d, fb, hold: np.ndarray, goal: np.ndarray, steps: int = 150) -> float:
    """Run ``fb`` kinematically (no dynamics) from the pose ``hold`` toward the right (tool) hand at ``goal``
    for ``steps`` control steps of 1/30 s; the tool hand's remaining distance to the goal [m]."""
    import mujoco

    from workers.tie_points import hand_targets

    m = env.model
    sites = np.array([env.idx.sites["hand_l"], env.idx.sites["hand_r"]])
    joints = hold[7:].copy()
    d.qpos[:] = hold
    mujoco.mj_fwdPosition(m, d)
    for _ in range(steps):
        d.qpos[7:] = fb.apply(m, d, sites, env.idx.qvel_joints, hand_targets(goal, 0.0, 1), joints, env._ranges,
                              1 / 30, 0.2)
        mujoco.mj_fwdPosition(m, d)
    return float(np.linalg.norm(d.site_xpos[sites[1]] - goal))


def test_reach_retracts_with_its_own_time_constant_once_every_tie_is_done() -> None:
    from workers.tie_points import reach_step

    legacy = TiePointsConfig()
    fast = TiePointsConfig(reach_retract_tau_s=0.05)
    assert legacy.retract_tau_s(True) == legacy.retract_tau_s(False) == legacy.reach_tau_s
    assert fast.retract_tau_s(False) == fast.reach_tau_s and fast.retract_tau_s(True) == 0.05
    with pytest.raises(ValueError, match="reach_retract_tau_s"):
        TiePointsConfig(reach_retract_tau_s=0.0)
    offset = np.full(28, 0.3)
    left = {}
    for name, cfg in (("legacy", legacy), ("fast", fast)):
        delta = offset.copy()  # fully reached; the last tie just finished
        for _ in range(3):  # 0.1 s of retraction
            reach_step(delta, offset, True, 5.0, 0.0, 1.0, 1 / 30, cfg.retract_tau_s(True))
        left[name] = float(delta[0])
    assert left["fast"] < 0.02 < 0.1 < left["legacy"] < 0.3
    spec = load_skill_spec("workers/skill_specs/rebar_tie_points.yaml")
    assert spec.env.ties is not None and spec.env.ties.reach_retract_tau_s == 0.05


def test_reach_feedback_bends_the_trunk_when_the_straight_tool_arm_falls_short(tie_env: SkillEnv) -> None:
    import mujoco

    from workers.tie_points import BEND_JOINT, TWIST_JOINT, ReachFeedback

    env = tie_env
    m, d = env.model, mujoco.MjData(env.model)
    sites = np.array([env.idx.sites["hand_l"], env.idx.sites["hand_r"]])

    def servo(height: float, move: np.ndarray, trunk: str) -> tuple[ReachFeedback, float]:
        ref = env._get_reference(height)
        hold = ref.qpos[ref.index(ref.tie_interval[0])].copy()
        d.qpos[:] = hold
        mujoco.mj_fwdPosition(m, d)
        goal = d.site_xpos[sites[1]] + move
        fb = ReachFeedback(gain=8.0, damping=0.05, tool=1, trunk=trunk)  # type: ignore[arg-type]
        return fb, _servo_tool_hand(env, d, fb, hold, goal)

    near, err = servo(1.3, np.array([0.02, -0.02, -0.02]), "twist_bend")  # a bent arm, in its reach: arms only
    assert err < 1e-3 and near.offset[BEND_JOINT] == 0.0 and near.offset[TWIST_JOINT] == 0.0
    low = np.array([0.15, 0.0, -0.15])  # at a slab, forward and down beyond the arm's reach
    bent, err_bent = servo(0.3, low, "twist_bend")
    twist, err_twist = servo(0.3, low, "twist")
    assert twist.offset[BEND_JOINT] == 0.0 and bent.offset[BEND_JOINT] > 0.05  # bent forward (positive = flexion)
    assert err_bent < err_twist - 0.02, (err_bent, err_twist)
    with pytest.raises(ValueError, match="reach_feedback_trunk"):
        TiePointsConfig(reach_feedback_trunk="hips")  # type: ignore[arg-type]


@pytest.mark.parametrize("trunk", ["twist", "twist_bend"])
@pytest.mark.parametrize("tool", [1, 0, -1])
def test_native_reach_feedback_is_the_numpy_algorithm(tie_env: SkillEnv, trunk: str, tool: int) -> None:
    """workers._kernel.reach_feedback (ReachFeedback.apply) against apply_python on random poses and targets,
    hands near and far (joints at their limits), with and without targets."""
    import mujoco

    from workers.tie_points import ReachFeedback

    env = tie_env
    m, d = env.model, mujoco.MjData(env.model)
    rng = np.random.default_rng(3)
    sites = np.array([env.idx.sites["hand_l"], env.idx.sites["hand_r"]])
    ranges = env._ranges
    ref = env._get_reference(0.6)
    worst = 0.0
    for trial in range(40):
        d.qpos[:] = ref.qpos[rng.integers(len(ref.qpos))]
        d.qpos[7:] = np.clip(d.qpos[7:] + rng.normal(0.0, 0.3, 28), ranges[:, 0], ranges[:, 1])
        mujoco.mj_fwdPosition(m, d)
        joints = d.qpos[7:].copy()
        hands = np.array([d.site_xpos[s] for s in sites])
        targets = None if trial % 5 == 4 else hands + rng.normal(0.0, 0.05 if trial % 2 else 0.4, (2, 3))
        a = ReachFeedback(gain=8.0, damping=0.05, tool=tool, trunk=trunk)  # type: ignore[arg-type]
        b = ReachFeedback(gain=8.0, damping=0.05, tool=tool, trunk=trunk)  # type: ignore[arg-type]
        a.offset[:] = b.offset[:] = rng.normal(0.0, 0.2, 28)
        for _ in range(3):
            ra = a.apply(m, d, sites, env.idx.qvel_joints, targets, joints, ranges, 1 / 30, 0.2)
            rb = b.apply_python(m, d, sites, env.idx.qvel_joints, targets, joints, ranges, 1 / 30, 0.2)
            worst = max(worst, float(np.abs(ra - rb).max()), float(np.abs(a.offset - b.offset).max()))
    assert worst < 1e-12, worst


def test_body_start_noise_moves_the_body_and_leaves_the_tie_points(reference_library) -> None:
    """start_noise "rigid" moves body and area together (the policy never meets an offset); "body" leaves the
    area and its points where the reference puts them, as the physics executor places a worker."""
    rel = {}
    for mode in ("rigid", "body"):
        cfg = SkillEnvConfig(start_phase="lower", ties=TiePointsConfig(), start_noise=mode, start_noise_m=0.05,
                             start_yaw_noise=0.1)
        env = SkillEnv(reference_library, cfg)
        rows = []
        for seed in range(3):
            env.reset(seed=seed, options={"height": 0.3, "rsi": False, "ties": 4, "spacing": 0.15, "cycle_s": 1.0})
            c, s = np.cos(-env._frame_yaw), np.sin(-env._frame_yaw)
            d = env.ties.points[:, :2] - env.data.qpos[:2]
            rows.append(np.column_stack([c * d[:, 0] - s * d[:, 1], s * d[:, 0] + c * d[:, 1]]))  # body frame
            if mode == "body":  # the points where the reference puts them, the body off by the noise
                from workers.tie_points import layout

                np.testing.assert_allclose(env.ties.points, layout(env.reference.tie_point, 4, 0.15, False), atol=1e-12)
                assert env.area.yaw == 0.0
        rel[mode] = rows
    assert all(np.allclose(r, rel["rigid"][0], atol=1e-9) for r in rel["rigid"])  # the same geometry every time
    assert not all(np.allclose(r, rel["body"][0], atol=1e-3) for r in rel["body"])  # offsets the policy must absorb
