"""Planned steps chosen one at a time (workers.locomotion.stepping): turning plans, the family, the step
chooser, and the physics with zero residual (the reference itself turns in place and stops)."""

from __future__ import annotations

import copy
import dataclasses
import math

import numpy as np
import pytest

from workers.locomotion import command as cmd
from workers.locomotion import stepping
from workers.locomotion.course import Course, wrap_angle
from workers.locomotion.planned import PlannedGaitConfig, plan_walk, planned_cycle
from workers.locomotion.walk_env import WalkEnv, WalkEnvConfig


@pytest.fixture(scope="module")
def family() -> stepping.StepFamily:
    return stepping.build_family(steps_m=(0.0, 0.3), turns_rad=(-0.3, 0.0, 0.3))


def test_a_turning_plan_turns_its_feet_and_an_in_place_one_stays_put() -> None:
    plan = plan_walk(PlannedGaitConfig(step_m=0.0, turn_rad=0.3))
    assert plan.yaw_l is not None and plan.yaw_r is not None
    assert plan.yaw_l[-1] == pytest.approx(0.3 * 15, abs=1e-9) and plan.yaw_r[-1] == pytest.approx(0.3 * 14.5, abs=1e-9)
    mid = 0.5 * (plan.foot_l[-1, :2] + plan.foot_r[-1, :2])
    assert float(np.hypot(*mid)) < 0.05  # turned in place: the feet stay around the start
    straight = plan_walk(PlannedGaitConfig())
    assert straight.yaw_l is None and straight.foot_l[-1, 0] == pytest.approx(4.5)


def test_family_shares_the_straight_cycles_phase(family: stepping.StepFamily) -> None:
    """The family's straight walk (phase from step timing) matches the planned cycle phased by its own hip
    crossings: the timing offset is the straight walk's."""
    straight, _ = planned_cycle()
    ph = np.linspace(0, 2 * math.pi, 24, endpoint=False)
    a = np.array([family.joints(p, 0.3, 0.0) for p in ph])
    b = np.array([straight.joints(p) for p in ph])
    assert np.max(np.abs(a - b)) < 0.02
    assert family.coeffs.shape[:2] == (2, 3) and family.start.shape[1] == 28 and len(family.stop) > family.per_step


def test_family_round_trips_through_npz(family: stepping.StepFamily, tmp_path) -> None:
    family.save(tmp_path / "f.npz")
    back = stepping.StepFamily.load(tmp_path / "f.npz")
    for f in dataclasses.fields(family):
        np.testing.assert_array_equal(np.asarray(getattr(back, f.name)), np.asarray(getattr(family, f.name)))


def test_the_chooser_turns_in_place_ramps_up_and_stops_on_a_right_step(family: stepping.StepFamily) -> None:
    cfg = stepping.StepperConfig()
    pts = np.array([[0.0, 0.0], [3.0, 0.0]])
    sv = np.array([0.0, 3.0])
    st = stepping.StepperState(k=family.k_init + 2 * family.per_step)
    stepping.choose_step(st, family, cfg, pts, sv, 0.0, np.zeros(2), math.pi - 0.1)  # facing away, path ahead at +x
    assert st.new[0] == 0.0 and abs(st.new[1]) == pytest.approx(cfg.turn_place_rad)
    stepping.choose_step(st, family, cfg, pts, sv, 0.0, np.zeros(2), 0.05)  # now along the path
    assert st.new == pytest.approx((0.15, -0.05))
    stepping.choose_step(st, family, cfg, pts, sv, 0.0, np.array([0.1, 0.0]), 0.0)
    assert st.new[0] == pytest.approx(0.3)
    st.k += family.per_step  # an odd step: not a right-foot step
    stepping.choose_step(st, family, cfg, pts, sv, 2.95, np.array([2.95, 0.0]), 0.0)
    assert st.new == (0.0, 0.0) and not st.stopped
    st.k += family.per_step
    stepping.choose_step(st, family, cfg, pts, sv, 2.95, np.array([2.95, 0.0]), 0.0)
    assert st.stopped


def test_a_closed_course_does_not_stop_at_its_start(family: stepping.StepFamily) -> None:
    pts = np.array([[0.0, 0.0], [1.5, 0.0], [1.5, 1.0], [0.05, 0.05]])
    st = stepping.StepperState(k=family.k_init + 2 * family.per_step)
    stepping.choose_step(st, family, stepping.StepperConfig(), pts, cmd.cumulative(pts), 0.0, np.zeros(2), 0.0)
    assert not st.stopped and st.new[0] > 0.0


def test_zero_residual_turns_in_place_toward_the_path_without_falling(family: stepping.StepFamily) -> None:
    """The physics with the reference alone: started facing away from a straight path, the body turns in
    place (it does not walk off), keeps standing and ends facing the path within the in-place threshold."""
    cfg = dataclasses.replace(WalkEnvConfig(), command=dataclasses.replace(WalkEnvConfig().command,
                                                                          reference="planned_family"))
    env = WalkEnv(cfg, family)
    course = Course(np.array([[0.0, 0.0], [6.0, 0.0]]), math.pi)
    env.reset(seed=0, options={"course": course, "rsi": False})
    turned = False
    for _ in range(int(8.0 / cfg.control_dt)):
        _, _, term, _, info = env.step(np.zeros(28))
        assert not term, f"fell or lost at t={info['t']:.2f} s"
        _, yaw = env.root_xy_yaw()
        turned = turned or abs(wrap_angle(yaw)) < cfg.command.stepper.turn_in_place_rad
    xy, _ = env.root_xy_yaw()
    assert turned and float(np.hypot(*xy)) < 0.5
    assert any(abs(t) > 0 and s == 0.0 for s, t in env.state.stepper.history)


def test_gated_turn_pays_for_turning_as_commanded_not_for_standing() -> None:
    from workers.locomotion.reward import WalkRewardConfig, walk_reward_terms

    cfg = WalkRewardConfig(composition="gated_turn", turn_sigma=0.3, w_task=0.8)
    turning = sum(walk_reward_terms(0.0, 2.5, 0.0, math.inf, 0.0, 0.0, cfg, 0.1, yaw_rate_err=0.0).values())
    standing = sum(walk_reward_terms(0.0, 2.5, 0.0, math.inf, 0.0, 0.0, cfg, 0.1, yaw_rate_err=-0.6).values())
    assert standing < 0.05 * turning
    gated = dataclasses.replace(cfg, composition="gated")
    assert sum(walk_reward_terms(0.0, 2.5, 0.0, math.inf, 0.0, 0.0, gated, 0.1, yaw_rate_err=-0.6).values()) == \
        pytest.approx(turning)  # what run 6's first attempt learned from: standing paid as much as turning


def test_the_turn_floor_keeps_a_share_for_surviving_a_turn() -> None:
    from workers.locomotion.reward import WalkRewardConfig, walk_reward_terms

    cfg = WalkRewardConfig(composition="gated_turn", turn_sigma=0.3, turn_floor=0.3, w_task=0.8)
    turning = sum(walk_reward_terms(0.0, 2.5, 0.0, math.inf, 0.0, 0.0, cfg, 0.1, yaw_rate_err=0.0).values())
    standing = sum(walk_reward_terms(0.0, 2.5, 0.0, math.inf, 0.0, 0.0, cfg, 0.1, yaw_rate_err=-3.0).values())
    assert standing == pytest.approx(0.3 * turning, rel=1e-6)


def test_mid_walk_starts_continue_the_planned_cycle(family: stepping.StepFamily) -> None:
    """Reference-state initialisation from the family's steady states: the step chooser starts past the
    planned start, on the state's cycle and phase, and the zero residual keeps walking for a while."""
    cfg = dataclasses.replace(WalkEnvConfig(), rsi_prob=1.0, command=dataclasses.replace(
        WalkEnvConfig().command, reference="planned_family"))
    env = WalkEnv(cfg, family)
    course = Course(np.array([[0.0, 0.0], [8.0, 0.0]]), 0.0)
    standing = []
    for seed in range(10):
        _, info = env.reset(seed=seed, options={"course": course})
        st = env.state.stepper
        assert info["rsi"] and st is not None
        assert st.k >= family.k_init + cfg.command.stepper.start_steps * family.per_step
        assert st.prev in {tuple(r) for r in family.rsi_step.tolist()}
        done = False
        while not done:
            _, _, term, trunc, info = env.step(np.zeros(28))
            done = term or trunc
        standing.append(info["t"])
    assert float(np.median(standing)) > 1.5


def test_the_observed_reference_is_the_step_the_residual_corrects_in_the_env_and_the_executor(
        family: stepping.StepFamily) -> None:
    """With ``observe_reference`` the observation ends with the reference joints the next action's residual is
    added to (a turn in place and a walk differ there, not in the phase); the executor's controller builds the
    same observation as the env for the same body state, and without the option the observation is as before."""
    from pathlib import Path

    from workers.body import NUM_JOINTS
    from workers.locomotion.policy import WalkController, WalkSkill
    from workers.locomotion.walk_env import WALK_OBS_DIM, walk_obs_dim
    from workers.observation import WorkerBatch, motion_features_batch

    base = dataclasses.replace(WalkEnvConfig(), command=dataclasses.replace(WalkEnvConfig().command,
                                                                           reference="planned_family"))
    cfg = dataclasses.replace(base, observe_reference=True)
    assert walk_obs_dim(base) == WALK_OBS_DIM and walk_obs_dim(cfg) == WALK_OBS_DIM + NUM_JOINTS
    env, plain = WalkEnv(cfg, family), WalkEnv(base, family)
    assert env.observation_space.shape == (WALK_OBS_DIM + NUM_JOINTS,)
    course = Course(np.array([[0.0, 0.0], [6.0, 0.0]]), math.pi)  # facing away: it turns in place first
    obs, _ = env.reset(seed=0, options={"course": course, "rsi": False})
    plain_obs, _ = plain.reset(seed=0, options={"course": course, "rsi": False})
    np.testing.assert_array_equal(obs[:WALK_OBS_DIM], plain_obs)
    np.testing.assert_array_equal(obs[WALK_OBS_DIM:], env.reference().astype(np.float32))
    skill = WalkSkill(Path("."), [], np.zeros(walk_obs_dim(cfg)), np.ones(walk_obs_dim(cfg)), cfg, family)
    ctl = WalkController(skill, 1)
    ctl.start(0, course.points)
    ctl.states[0] = copy.deepcopy(env.state)  # the controller takes over the env's command state
    seen = set()
    for _ in range(60):
        want, _, term, trunc, _ = env.step(np.zeros(28))
        assert not (term or trunc)
        motion = motion_features_batch(env.data, WorkerBatch.of([env.idx]))
        xy, yaw = env.root_xy_yaw()
        got = ctl.observations(motion, xy[None], np.array([yaw]))  # advances its copy as the env advanced its own
        np.testing.assert_array_equal(got[0], want)
        seen.add(round(float(stepping.step_params(env.state.stepper, family)[0]), 3))
    assert 0.0 in seen  # the turn in place was observed
