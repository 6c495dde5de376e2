"""The learned walk (workers/locomotion): courses, path tracking, command, env reward terms, cycle fit,
spec loading, the batched policy API against the env, and the CMU fixture import."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import torch

from workers.body import JOINT_NAMES, NUM_JOINTS, joint_ranges
from workers.errors import ConfigError
from workers.locomotion import command as cmd
from workers.locomotion.command import COMMAND_DIM, CommandConfig, CommandState
from workers.locomotion.course import Course, CourseConfig, random_course
from workers.locomotion.cycle import clip_phases, fit_cycle
from workers.locomotion.path_track import polyline_distance, project
from workers.locomotion.walk_env import WALK_OBS_DIM, WalkEnv, WalkEnvConfig, pd_targets
from workers.motion.clip import load_clip

ROOT = Path(__file__).resolve().parents[1]
FIXTURES = Path(__file__).parent / "fixtures"
TRAIN_CLIPS = sorted((ROOT / "models/walk/demos/train").glob("*.npz"))
SPEC = ROOT / "workers/skill_specs/walk.yaml"
JOINT_HL, JOINT_HR = JOINT_NAMES.index("hip_flex_l"), JOINT_NAMES.index("hip_flex_r")


def _turns(points: np.ndarray) -> list[float]:
    d = np.diff(points, axis=0)
    h = np.arctan2(d[:, 1], d[:, 0])
    return [abs((b - a + math.pi) % (2 * math.pi) - math.pi) for a, b in zip(h[:-1], h[1:], strict=True)]


def test_random_courses_respect_the_config_and_the_seed() -> None:
    cfg = CourseConfig()
    lengths, counts, turns = [], set(), []
    for k in range(300):
        c = random_course(np.random.default_rng(k), cfg)
        lengths.append(c.length)
        counts.add(len(c.points) - 1)
        turns += _turns(c.points)
        assert np.allclose(c.points[0], 0.0)
        assert -math.pi <= c.start_yaw < math.pi
    assert min(lengths) >= 2.0 - 1e-9 and max(lengths) <= 12.0 + 1e-9
    assert counts == {1, 2, 3, 4}
    assert max(turns) <= math.pi + 1e-9 and max(turns) > 2.5  # sharp turns are drawn
    a, b = random_course(np.random.default_rng(7)), random_course(np.random.default_rng(7))
    assert np.array_equal(a.points, b.points) and a.start_yaw == b.start_yaw


def test_projection_follows_a_path_that_doubles_back() -> None:
    pts = np.array([[0.0, 0.0], [4.0, 0.0], [0.0, 0.05]])  # a 180° turn: the return leg lies on the first
    st = CommandState.start(pts)
    s_prev = 0.0
    for x in np.linspace(0.0, 4.0, 41):  # walk out along the first leg
        p = project(st.points, st.s_vertex, np.array([x, 0.0]), s_prev, 1.5)
        assert p.s >= s_prev - 1e-9 and p.s < 4.0 + 1e-6  # never jumps to the return leg
        s_prev = p.s
    assert s_prev == pytest.approx(4.0, abs=1e-6)
    assert polyline_distance(pts, np.array([2.0, 0.3])) == pytest.approx(0.275, abs=0.001)  # return leg at y=0.025
    assert polyline_distance(pts, np.array([2.0, -0.3])) == pytest.approx(0.3, abs=1e-9)


def test_command_features_are_in_the_heading_frame_and_the_speed_stops_at_the_goal() -> None:
    cfg = CommandConfig()
    st = CommandState.start(np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 3.0]]))
    f = cmd.features(st, np.zeros(2), math.pi / 2, cfg)  # facing +y: the waypoint at +x is to the right
    assert f.shape == (COMMAND_DIM,)
    assert f[0] == pytest.approx(0.0, abs=1e-9) and f[1] == pytest.approx(-3.0)
    assert f[4] == 0.0  # the next waypoint is not the goal
    for _ in range(120):  # ramp up facing along the path
        cmd.advance(st, np.array([0.5, 0.0]), 0.0, 1 / 30, cfg)
    assert st.v_ref == pytest.approx(cfg.speed_mps, abs=1e-6)
    for _ in range(120):  # at the goal the reference speed comes to zero and the reference is standing
        cmd.advance(st, np.array([3.0, 3.0]), math.pi / 2, 1 / 30, cfg)
    assert st.v_ref == 0.0
    assert np.allclose(cmd.reference_joints(st, cfg), 0.0)


def test_walk_env_reward_terms_sum_to_the_reward_and_terms_are_named() -> None:
    env = WalkEnv(WalkEnvConfig())
    obs, _ = env.reset(seed=3)
    assert obs.shape == (WALK_OBS_DIM,)
    rng = np.random.default_rng(0)
    for _ in range(60):
        obs, r, term, trunc, info = env.step(rng.uniform(-0.3, 0.3, NUM_JOINTS))
        terms = info["reward_terms"]
        assert set(terms) == {"velocity", "heading", "lateral", "goal", "upright"}
        assert r == pytest.approx(sum(terms.values()), abs=1e-12)
        assert np.all(np.isfinite(obs))
        if term or trunc:
            assert "is_success" in info
            obs, _ = env.reset(seed=4)


def test_gail_wrapper_adds_imitation_and_the_terms_still_sum() -> None:
    from stable_baselines3.common.vec_env import DummyVecEnv

    from workers.training.demo_data import demo_transitions
    from workers.training.discriminator import DiscriminatorConfig, DiscriminatorTrainer
    from workers.training.gail import GAILRewardWrapper

    clips = [load_clip(p) for p in TRAIN_CLIPS]
    cfg = WalkEnvConfig()
    disc = DiscriminatorTrainer(demo_transitions(clips), DiscriminatorConfig(hidden=(32,)), np.random.default_rng(0))
    venv = GAILRewardWrapper(DummyVecEnv([lambda: WalkEnv(cfg)]), disc, cfg.reward.w_imitation,
                             slice(COMMAND_DIM, WALK_OBS_DIM))
    venv.reset()
    for _ in range(20):
        _, rew, _, infos = venv.step(np.zeros((1, NUM_JOINTS), np.float32))
        terms = infos[0]["reward_terms"]
        assert "imitation" in terms and 0.0 <= terms["imitation"] <= cfg.reward.w_imitation
        assert float(rew[0]) == pytest.approx(sum(terms.values()), rel=1e-5, abs=1e-6)


def test_gait_cycle_fits_the_training_clips() -> None:
    clips = [load_clip(p) for p in TRAIN_CLIPS]
    cycle = fit_cycle(clips)
    assert 0.8 < cycle.period_s < 1.3 and 1.0 < cycle.speed_mps < 1.8
    phase, _ = clip_phases(clips[0])
    assert np.all(np.diff(phase) > 0)
    fitted = np.array([cycle.joints(p) for p in phase])
    hips = [16, 22]  # hip_flex_l, hip_flex_r follow the cycle closely
    assert np.sqrt(np.mean((fitted[:, hips] - clips[0].joints[:, hips]) ** 2)) < 0.15


def test_walk_spec_loads_through_the_training_spec_loader() -> None:
    from workers.training.spec import load_skill_spec

    spec = load_skill_spec(SPEC)
    assert spec.task == "walk" and spec.env.command.reference == "planned_family"
    c = spec.env.command
    assert c.stepper.turn_place_rad == pytest.approx(0.3, abs=1e-3) and c.stepper.turn_walk_rad == pytest.approx(0.15, abs=1e-3)
    r = spec.env.reward
    assert r.composition == "sum" and r.speed_target == "reference" and spec.env.observe_reference
    assert r.w_pose == pytest.approx(0.3) and r.w_turn == pytest.approx(0.1) and spec.preset == "walk_quiet"
    assert spec.env.time_limit_speed == pytest.approx(0.5) and spec.env.time_slack_s == pytest.approx(12.0)
    assert c.stride_m == pytest.approx(2 * c.planned_step_m) and c.speed_mps == pytest.approx(c.planned_step_m / c.planned_step_s)
    assert spec.clip_paths and spec.held_out_paths
    assert not set(spec.clip_paths) & set(spec.held_out_paths)
    assert spec.env.reward.velocity_sigma == pytest.approx(0.35)


def test_walk_spec_errors_name_the_field(tmp_path: Path) -> None:
    import yaml

    from workers.training.spec import load_skill_spec

    raw = yaml.safe_load(SPEC.read_text())
    raw["course"]["max_turn_deg"] = 270
    bad = tmp_path / "walk.yaml"
    bad.write_text(yaml.safe_dump(raw))
    with pytest.raises(ConfigError, match="course.max_turn_deg"):
        load_skill_spec(bad)
    raw = yaml.safe_load(SPEC.read_text())
    raw["reward"]["velocity_sigma"] = 0.0
    bad.write_text(yaml.safe_dump(raw))
    with pytest.raises(ConfigError, match="reward.velocity_sigma"):
        load_skill_spec(bad)


def test_batched_controller_gives_the_env_targets_for_every_worker() -> None:
    """WalkController (the executor's API) computes, per worker, the same command, observation and PD
    targets as the training env does for the same body state."""
    import gymnasium as gym
    from stable_baselines3.common.policies import ActorCriticPolicy

    from workers.locomotion.policy import WalkController, WalkSkill
    from workers.observation import WorkerBatch, motion_features_batch

    cfg = WalkEnvConfig()
    torch.manual_seed(0)
    pol = ActorCriticPolicy(gym.spaces.Box(-np.inf, np.inf, (WALK_OBS_DIM,)), gym.spaces.Box(-1, 1, (NUM_JOINTS,)),
                            lambda _: 0.0, net_arch={"pi": [32, 32], "vf": [32]})
    state = pol.state_dict()
    for k in state:  # a non-trivial action net so the test can tell actions apart
        if k.startswith("action_net"):
            state[k] = torch.randn_like(state[k]) * 0.3
    layers = [(state[f"mlp_extractor.policy_net.{i}.weight"], state[f"mlp_extractor.policy_net.{i}.bias"]) for i in (0, 2)]
    layers.append((state["action_net.weight"], state["action_net.bias"]))
    rng = np.random.default_rng(1)
    skill = WalkSkill(Path("."), layers, rng.normal(0, 0.1, WALK_OBS_DIM), np.ones(WALK_OBS_DIM), cfg,
                      fit_cycle([load_clip(p) for p in TRAIN_CLIPS]))
    envs = [WalkEnv(cfg, skill.cycle) for _ in range(3)]
    ctl = WalkController(skill, 3)
    for i, env in enumerate(envs):
        env.reset(seed=10 + i)
        ctl.start(i, env.course.points)
    for _ in range(5):
        motion = np.stack([motion_features_batch(e.data, WorkerBatch.of([e.idx]))[0] for e in envs])
        xy = np.stack([e.root_xy_yaw()[0] for e in envs])
        yaw = np.array([e.root_xy_yaw()[1] for e in envs])
        targets, status = ctl.step(motion, xy, yaw)
        assert targets.shape == (3, NUM_JOINTS) and status.arrived.shape == (3,)
        for i, env in enumerate(envs):
            # the env advanced its own command state in its last step; advance a copy like the controller
            st = CommandState(env.state.points, env.state.s_vertex, env.state.s, env.state.lateral,
                              env.state.v_ref, env.state.phase)
            cmd.advance(st, xy[i], float(yaw[i]), cfg.control_dt, cfg.command)
            obs = np.concatenate([cmd.features(st, xy[i], float(yaw[i]), cfg.command), motion[i]]).astype(np.float32)
            want = pd_targets(skill.act(obs[None])[0], cmd.reference_joints(st, cfg.command, skill.cycle), cfg,
                              joint_ranges())
            assert np.allclose(targets[i], want, atol=1e-6)
        for i, env in enumerate(envs):
            env.data.ctrl[env.idx.ctrl] = targets[i]
            env.step(np.zeros(NUM_JOINTS))  # advances physics and the env's command state alike


def test_cmu_walk_fixture_parses_and_retargets() -> None:
    from workers.motion.bvh import read_bvh
    from workers.motion.retarget import RetargetConfig, load_mapping, retarget

    bvh = read_bvh(FIXTURES / "cmu_35_01_walk_10f.bvh")
    assert bvh.num_frames == 10 and bvh.frames.shape[1] == 96
    clip = retarget(bvh, load_mapping("cmu"), RetargetConfig(fps=30.0, skill="walk")).clip
    assert clip.num_frames >= 8
    step = np.linalg.norm(np.diff(clip.root_pos[:, :2], axis=0), axis=1) * 30.0
    assert 0.8 < float(np.median(step)) < 1.8  # a walk: about 1.2 m/s


def test_course_option_is_used_as_given() -> None:
    env = WalkEnv()
    course = Course(np.array([[0.0, 0.0], [2.0, 0.0]]), 0.0)
    env.reset(seed=0, options={"course": course})
    assert env.course is course


def test_root_assistance_fades_out_is_penalised_and_is_off_for_evaluation() -> None:
    from workers.locomotion.assist import AssistConfig

    a = AssistConfig(anneal_steps=100)
    assert a.strength(0) == 1.0 and a.strength(50) == pytest.approx(0.5) and a.strength(100) == 0.0
    assert AssistConfig().strength(0) == 0.0  # no assistance unless asked for
    env = WalkEnv(WalkEnvConfig(assist=AssistConfig(anneal_steps=40)))
    env.reset(seed=2)
    fracs = []
    for _ in range(45):
        _, r, term, trunc, info = env.step(np.zeros(NUM_JOINTS))
        fracs.append(info["assist_frac_bw"])
        assert info["reward_terms"]["assist"] == pytest.approx(-0.75 * 0.5 * info["assist_frac_bw"])
        assert r == pytest.approx(sum(info["reward_terms"].values()), abs=1e-12)
        if term or trunc:
            env.reset(seed=3)
    assert max(fracs[:10]) > 0.0 and fracs[-1] == 0.0
    assert np.all(env.data.xfrc_applied == 0.0)  # nothing left applied after a step


def test_skill_env_for_evaluation_has_no_assistance_and_no_mid_walk_starts() -> None:
    from workers.locomotion.assist import AssistConfig
    from workers.locomotion.policy import WalkSkill

    cfg = WalkEnvConfig(rsi_prob=0.5, assist=AssistConfig(anneal_steps=1000))
    skill = WalkSkill(Path("."), [], np.zeros(WALK_OBS_DIM), np.ones(WALK_OBS_DIM), cfg,
                      fit_cycle([load_clip(p) for p in TRAIN_CLIPS]))
    env = skill.make_env()
    assert env.cfg.assist.anneal_steps == 0 and env.cfg.rsi_prob == 0.0


def test_adaptive_assistance_moves_with_the_fall_rate_and_fades_the_torque_first() -> None:
    from workers.locomotion.assist import AssistConfig, AssistCurriculum

    cur = AssistCurriculum(AssistConfig(schedule="adaptive", window=4, lower_at=0.25, raise_at=0.5, step=0.1))
    for fell in (False, False, False, True):  # 1 of 4 fell: at lower_at -> lowered
        cur.episode_end(fell)
    assert cur.strength == pytest.approx(0.9) and cur.decisions == 1
    for fell in (True, True, False, False):  # half fell -> raised again
        cur.episode_end(fell)
    assert cur.strength == pytest.approx(1.0)
    for fell in (True, False, False):  # window not full: no decision
        cur.episode_end(fell)
    assert cur.strength == pytest.approx(1.0) and cur.decisions == 2
    assert cur.split(1.0) == (1.0, 1.0) and cur.split(0.75) == (1.0, 0.5)
    assert cur.split(0.5) == (1.0, 0.0) and cur.split(0.25) == (0.5, 0.0) and cur.split(0.0) == (0.0, 0.0)
    with pytest.raises(ValueError, match="schedule"):
        AssistConfig(schedule="cosine")


def test_adaptive_assistance_is_shared_and_free_episodes_get_none() -> None:
    from workers.locomotion.assist import AssistConfig, AssistCurriculum

    a = AssistConfig(schedule="adaptive", window=2, free_share=0.5)
    cur = AssistCurriculum(a)
    envs = [WalkEnv(WalkEnvConfig(assist=a), curriculum=cur) for _ in range(2)]
    seen = {True: [], False: []}
    ends = 0
    for k, env in enumerate(envs):
        for ep in range(6):
            env.reset(seed=100 * k + ep)
            for _ in range(400):
                _, r, term, trunc, info = env.step(np.zeros(NUM_JOINTS))
                seen[env._assisted].append(info["assist_frac_bw"])
                assert r == pytest.approx(sum(info["reward_terms"].values()), abs=1e-12)
                if term or trunc:
                    assert info["assisted"] is env._assisted and "assist_strength" in info
                    ends += 1
                    break
    assert seen[True] and seen[False], "free_share 0.5 over 12 episodes gives both kinds"
    assert max(seen[False]) == 0.0 and max(seen[True]) > 0.0
    assert envs[0].curriculum is envs[1].curriculum and cur.decisions >= 1  # one schedule for the run's envs


def test_pose_term_rewards_tracking_the_reference() -> None:
    from workers.locomotion.reward import WalkRewardConfig, walk_reward_terms

    cfg = WalkRewardConfig(w_pose=0.2)
    near = walk_reward_terms(0.0, 0.0, 0.0, math.inf, 1.0, 0.0, cfg, pose_rms=0.0)["pose"]
    far = walk_reward_terms(0.0, 0.0, 0.0, math.inf, 1.0, 0.0, cfg, pose_rms=0.25)["pose"]
    assert near == pytest.approx(0.75 * 0.2) and far == pytest.approx(near / math.e)
    assert "pose" not in walk_reward_terms(0.0, 0.0, 0.0, math.inf, 1.0, 0.0, WalkRewardConfig())


def test_gated_composition_pays_little_for_standing_still_mid_path() -> None:
    from workers.locomotion.reward import WalkRewardConfig, walk_reward_terms

    def total(cfg: WalkRewardConfig, v_err: float) -> float:
        return sum(walk_reward_terms(v_err, 0.0, 0.0, math.inf, 0.6 - v_err, 0.0, cfg, pose_rms=0.0).values())

    summed = WalkRewardConfig(w_upright=0.15, w_pose=0.1)
    gated = WalkRewardConfig(w_upright=0.15, w_pose=0.1, composition="gated")
    assert total(gated, 0.0) == pytest.approx(total(summed, 0.0))  # walking as commanded: the same reward
    # Standing still while 0.6 m/s is commanded: the sum keeps heading, lateral, upright and pose.
    assert total(summed, 0.6) > 0.6 * total(summed, 0.0)
    assert total(gated, 0.6) < 0.1 * total(gated, 0.0)


@pytest.fixture(scope="module")
def planned():
    from workers.locomotion.planned import planned_cycle

    return planned_cycle()


def test_planned_cycle_fits_its_plan_and_its_start_states(planned) -> None:
    from workers.locomotion.planned import PlannedGaitConfig, planned_frames

    cycle, starts = planned
    cfg = PlannedGaitConfig()
    assert cycle.period_s == pytest.approx(2 * cfg.step_s, abs=1 / 30) and cycle.speed_mps == pytest.approx(0.6)
    assert cycle.stand is not None and cycle.stand.shape == (NUM_JOINTS,)
    assert len(starts) == 30 * 2 * cfg.step_s * cfg.cycles and np.all((starts.phase >= 0) & (starts.phase < 2 * math.pi))
    # The Fourier cycle reproduces the plan's PD targets one control frame ahead of each start state.
    plan, q, _, targets = planned_frames(cfg)
    k0 = int(round((plan.t_init + cfg.first_cycle_step * cfg.step_s) * 30))
    np.testing.assert_allclose(starts.qpos, q[k0:k0 + len(starts)])
    fitted = np.array([cycle.joints(ph) for ph in starts.phase])
    err = np.abs(fitted - targets[k0 + 1:k0 + 1 + len(starts)])
    assert float(np.median(err)) < 0.01 and float(err.max()) < 0.15
    # Left-hip-passes-right convention: in the body states the hips' difference rises through zero at phase 0.
    diff = starts.qpos[:, 7 + JOINT_HL] - starts.qpos[:, 7 + JOINT_HR]
    before, after = starts.phase > 2 * math.pi - 0.3, starts.phase < 0.3
    assert before.any() and after.any() and np.all(diff[before] < 0) and np.all(diff[after] > 0)


def test_planned_cycle_stands_longer_than_the_mocap_cycle_with_zero_residual(planned) -> None:
    """The reason for the planned reference (models/walk/NOTES.md): on a straight course from mid-walk states,
    zero residual, the planned cycle walks several times longer before the fall than the CMU-fitted one."""
    from workers.locomotion.rsi import start_states
    from workers.training import _load_clips

    cycle, starts = planned
    clips = [c for c in _load_clips(ROOT / "models/walk/demos/train")]
    course = Course(np.array([[0.0, 0.0], [12.0, 0.0]]), 0.0)
    lasted = {}
    for name, cyc, st, speed in (("planned", cycle, starts, 0.6), ("mocap", fit_cycle(clips), start_states(clips), 1.3)):
        env = WalkEnv(WalkEnvConfig(command=CommandConfig(speed_mps=speed, stride_m=cyc.stride_m,
                                                          reference="planned_cycle" if name == "planned" else "mocap_cycle"),
                                    time_slack_s=20.0), cyc, st)
        t = []
        for seed in range(3):
            env.reset(seed=seed, options={"course": course, "rsi": True})
            done, info = False, {}
            while not done:
                _, _, te, tr, info = env.step(np.zeros(NUM_JOINTS))
                done = te or tr
            t.append(info["t"])
        lasted[name] = float(np.mean(t))
    assert lasted["planned"] > 2.0 * lasted["mocap"], lasted


def test_path_speed_target_is_not_slowed_by_facing_away() -> None:
    """The reference slows while the body faces away from the path; the path's own speed does not, so a
    policy cannot lower its velocity target by keeping its back to the path (run 4, models/walk/NOTES.md)."""
    cfg = CommandConfig(speed_mps=0.6)
    pts = np.array([[0.0, 0.0], [8.0, 0.0]])
    facing, away = CommandState.start(pts), CommandState.start(pts)
    for k in range(60):
        x = 0.01 * k
        cmd.advance(facing, np.array([x, 0.0]), 0.0, 1 / 30, cfg)
        cmd.advance(away, np.array([x, 0.0]), math.pi, 1 / 30, cfg)
    assert facing.v_ref == pytest.approx(0.6) and facing.v_path == pytest.approx(0.6)
    assert away.v_ref == pytest.approx(cfg.facing_min_frac * 0.6)
    assert away.v_path == pytest.approx(0.6)
    # Near the goal both come down to zero.
    st = CommandState.start(np.array([[0.0, 0.0], [1.0, 0.0]]))
    for _ in range(90):
        cmd.advance(st, np.array([0.95, 0.0]), 0.0, 1 / 30, cfg)
    assert st.v_path == 0.0 and st.v_ref == 0.0


def test_walk_env_velocity_target_follows_the_configured_speed() -> None:
    from workers.locomotion.reward import WalkRewardConfig

    course = Course(np.array([[0.0, 0.0], [6.0, 0.0]]), math.pi)  # standing with its back to the path
    out = {}
    for target in ("reference", "path"):
        env = WalkEnv(WalkEnvConfig(reward=WalkRewardConfig(speed_target=target)))
        env.reset(seed=0, options={"course": course, "rsi": False})
        for _ in range(20):
            _, _, _, _, info = env.step(np.zeros(NUM_JOINTS, dtype=np.float32))
        out[target] = info["reward_terms"]["velocity"]
    # Standing still facing away: the reference target is ~0.3 x speed (cheap to match), the path's is not.
    assert out["path"] < 0.5 * out["reference"]


def test_easy_courses_are_a_training_share_and_evaluation_draws_none() -> None:
    cfg = CourseConfig(easy_share=0.5)
    easy = 0
    for k in range(400):
        c = random_course(np.random.default_rng(k), cfg)
        first = math.atan2(c.points[1][1], c.points[1][0])
        heading = abs((c.start_yaw - first + math.pi) % (2 * math.pi) - math.pi)
        turns = _turns(c.points)
        if heading <= cfg.easy_heading_rad + 1e-9 and all(t <= cfg.easy_turn_rad + 1e-9 for t in turns):
            easy += 1
    assert 0.45 * 400 < easy < 0.65 * 400  # half drawn easy, plus the few full-distribution courses that are
    assert cfg.evaluation() == CourseConfig()
