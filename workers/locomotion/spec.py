"""The walking skill's spec file (``task: walk``): env, command, course and reward settings, demonstrations."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from workers.errors import ConfigError
from workers.locomotion.assist import AssistConfig
from workers.locomotion.command import CommandConfig
from workers.locomotion.course import CourseConfig
from workers.locomotion.reward import WalkRewardConfig
from workers.locomotion.stepping import StepperConfig
from workers.locomotion.walk_env import WalkEnvConfig


class _Residual(BaseModel):
    model_config = ConfigDict(extra="forbid")
    arms: float = Field(default=0.3, gt=0)
    trunk: float = Field(default=0.2, gt=0)
    legs: float = Field(default=0.35, gt=0)
    ankles: float = Field(default=0.3, gt=0)


class _Course(BaseModel):
    model_config = ConfigDict(extra="forbid")
    length_m: tuple[float, float] = (2.0, 12.0)
    waypoints: tuple[int, int] = (1, 4)
    max_turn_deg: float = Field(default=180.0, ge=0, le=180)
    start_heading_deg: float = Field(default=180.0, ge=0, le=180)
    easy_share: float = Field(default=0.0, ge=0, lt=1)  # training only: share of easy courses (limits below)
    easy_turn_deg: float = Field(default=30.0, ge=0, le=180)
    easy_heading_deg: float = Field(default=20.0, ge=0, le=180)


class _Planned(BaseModel):
    model_config = ConfigDict(extra="forbid")
    step_m: float = Field(default=0.3, gt=0, le=0.8)
    step_s: float = Field(default=0.5, ge=0.2, le=1.5)
    pelvis_z: float = Field(default=0.90, ge=0.7, le=1.0)


class _Stepper(BaseModel):
    model_config = ConfigDict(extra="forbid")
    turn_walk_deg: float = Field(default=math.degrees(0.15), gt=0, le=45)
    turn_place_deg: float = Field(default=math.degrees(0.3), gt=0, le=45)
    turn_in_place_deg: float = Field(default=math.degrees(0.6), ge=0, le=180)
    lookahead_m: float = Field(default=0.45, gt=0, le=5)
    stop_m: float = Field(default=0.2, gt=0, le=2)
    start_steps: int = Field(default=2, ge=1, le=8)


class _Command(BaseModel):
    model_config = ConfigDict(extra="forbid")
    speed_mps: float = Field(default=1.3, gt=0, le=2.5)
    accel_mps2: float = Field(default=1.2, gt=0)
    decel_mps2: float = Field(default=0.8, gt=0)
    stride_m: float = Field(default=1.3, gt=0)
    reference: Literal["procedural", "mocap_cycle", "planned_cycle", "planned_family"] = "procedural"
    planned: _Planned = _Planned()  # planned_cycle / planned_family: the planned walk (workers.locomotion.planned)
    stepper: _Stepper = _Stepper()  # planned_family: how the next step is chosen (workers.locomotion.stepping)


class _Reward(BaseModel):
    model_config = ConfigDict(extra="forbid")
    w_task: float = Field(default=0.75, ge=0, le=1)
    w_velocity: float = Field(default=0.45, ge=0)
    w_heading: float = Field(default=0.2, ge=0)
    w_lateral: float = Field(default=0.2, ge=0)
    w_goal: float = Field(default=0.15, ge=0)
    w_upright: float = Field(default=0.0, ge=0)
    w_pose: float = Field(default=0.0, ge=0)
    composition: Literal["sum", "gated", "gated_turn"] = "sum"
    velocity_sigma: float = Field(default=0.35, gt=0, le=2)  # velocity error at which its kernel is e^-1 [m/s]
    speed_target: Literal["reference", "path"] = "reference"  # the velocity target's speed (WalkRewardConfig)
    w_turn: float = Field(default=0.0, ge=0)  # turning at the reference's yaw rate (WalkRewardConfig)
    turn_sigma: float = Field(default=0.5, gt=0, le=5)  # [rad/s]
    turn_floor: float = Field(default=0.0, ge=0, le=1)  # gated_turn: the gate's share kept without turning


class _TimeLimit(BaseModel):
    """An episode ends after path length / speed_mps + slack_s."""

    model_config = ConfigDict(extra="forbid")
    speed_mps: float = Field(default=0.6, gt=0, le=3)
    slack_s: float = Field(default=8.0, ge=0, le=120)


class _Assist(BaseModel):
    model_config = ConfigDict(extra="forbid")
    anneal_steps: int = Field(default=0, ge=0)  # control steps per env; 0 = no assistance
    w_penalty: float = Field(default=0.5, ge=0)
    schedule: Literal["linear", "adaptive"] = "linear"  # adaptive: lowered while training episodes succeed
    window: int = Field(default=48, ge=1)
    lower_at: float = Field(default=0.2, ge=0, le=1)
    raise_at: float = Field(default=0.5, ge=0, le=1)
    step: float = Field(default=0.05, gt=0, le=1)
    free_share: float = Field(default=0.0, ge=0, lt=1)


class _Demos(BaseModel):
    model_config = ConfigDict(extra="forbid")
    clips: list[str] = Field(min_length=1)
    held_out: list[str] = []
    sources: list[dict[str, Any]] = []  # provenance of each clip (repository, path, commit, credit)


class _WalkSpec(BaseModel):
    model_config = ConfigDict(extra="forbid")
    name: str = Field(pattern=r"^[a-z][a-z0-9_]*$")
    task: Literal["walk"]
    action_mode: Literal["absolute", "residual"] = "residual"
    residual: _Residual = _Residual()
    course: _Course = _Course()
    command: _Command = _Command()
    reward: _Reward = _Reward()
    assist: _Assist = _Assist()
    time_limit: _TimeLimit = _TimeLimit()
    observe_reference: bool = False  # the reference joints the residual is added to, in the observation
    demonstrations: _Demos
    preset: str = "fast8"


@dataclass(frozen=True)
class WalkSpec:
    """A validated walking-skill spec (``make_adapter`` gives the trainer's view)."""

    name: str
    task: str
    env: WalkEnvConfig
    clip_paths: tuple[Path, ...]
    held_out_paths: tuple[Path, ...]
    preset: str
    source: Path
    raw: dict[str, Any] = field(default_factory=dict)

    def make_adapter(self) -> Any:
        from workers.locomotion.adapter import WalkAdapter

        return WalkAdapter(self)


def load_walk_spec(path: Path, raw: dict[str, Any]) -> WalkSpec:
    """Validate a ``task: walk`` spec already read from ``path`` (errors name file and field)."""
    try:
        s = _WalkSpec.model_validate(raw)
    except ValidationError as exc:
        first = exc.errors()[0]
        loc = ".".join(str(p) for p in first["loc"]) or "(top level)"
        raise ConfigError(f"{path}: field '{loc}': {first['msg']}") from exc
    env = walk_env_config(s)
    clips = tuple((path.parent / c).resolve() for c in s.demonstrations.clips)
    held = tuple((path.parent / c).resolve() for c in s.demonstrations.held_out)
    for c in clips + held:
        if not c.exists():
            raise ConfigError(f"{path}: field 'demonstrations': {c} does not exist; import it with "
                              "`site-abs import-bvh FILE --map cmu --skill walk --out ...` or fix the path")
    return WalkSpec(s.name, s.task, env, clips, held, s.preset, path.resolve(), raw)


def walk_env_config(s: _WalkSpec) -> WalkEnvConfig:
    lo, hi = s.course.length_m
    if not 0.5 <= lo <= hi:
        raise ConfigError(f"course.length_m must satisfy 0.5 <= low <= high, got {s.course.length_m}")
    return WalkEnvConfig(
        assist=AssistConfig(**s.assist.model_dump()),
        action_mode=s.action_mode,
        residual_arms=s.residual.arms, residual_trunk=s.residual.trunk,
        residual_legs=s.residual.legs, residual_ankles=s.residual.ankles,
        course=CourseConfig(length_m=(lo, hi), waypoints=s.course.waypoints,
                            max_turn_rad=math.radians(s.course.max_turn_deg),
                            start_heading_range=math.radians(s.course.start_heading_deg),
                            easy_share=s.course.easy_share, easy_turn_rad=math.radians(s.course.easy_turn_deg),
                            easy_heading_rad=math.radians(s.course.easy_heading_deg)),
        command=CommandConfig(speed_mps=s.command.speed_mps, accel_mps2=s.command.accel_mps2,
                              decel_mps2=s.command.decel_mps2, stride_m=s.command.stride_m,
                              reference=s.command.reference, planned_step_m=s.command.planned.step_m,
                              planned_step_s=s.command.planned.step_s, planned_pelvis_z=s.command.planned.pelvis_z,
                              stepper=StepperConfig(
                                  turn_walk_rad=math.radians(s.command.stepper.turn_walk_deg),
                                  turn_place_rad=math.radians(s.command.stepper.turn_place_deg),
                                  turn_in_place_rad=math.radians(s.command.stepper.turn_in_place_deg),
                                  lookahead_m=s.command.stepper.lookahead_m, stop_m=s.command.stepper.stop_m,
                                  start_steps=s.command.stepper.start_steps)),
        reward=WalkRewardConfig(w_task=s.reward.w_task, w_velocity=s.reward.w_velocity,
                                w_heading=s.reward.w_heading, w_lateral=s.reward.w_lateral,
                                w_goal=s.reward.w_goal, w_upright=s.reward.w_upright, w_pose=s.reward.w_pose,
                                composition=s.reward.composition, velocity_sigma=s.reward.velocity_sigma,
                                speed_target=s.reward.speed_target, w_turn=s.reward.w_turn,
                                turn_sigma=s.reward.turn_sigma, turn_floor=s.reward.turn_floor),
        time_limit_speed=s.time_limit.speed_mps, time_slack_s=s.time_limit.slack_s,
        observe_reference=s.observe_reference,
    )


def env_config_from_dict(d: dict[str, Any]) -> WalkEnvConfig:
    """Rebuild the env config recorded in a model folder's training.json (``dataclasses.asdict`` form)."""
    d = dict(d)
    course_kw: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in d.pop("course").items()}
    course = CourseConfig(**course_kw)
    c = dict(d.pop("command"))
    from workers.locomotion.command import GaitConfig

    stepper = StepperConfig(**c.pop("stepper", {}))  # absent before session 12: the defaults
    command = CommandConfig(**{**c, "gait": GaitConfig(**c.pop("gait")), "stepper": stepper})
    reward = WalkRewardConfig(**d.pop("reward"))
    assist = AssistConfig(**d.pop("assist", {}))
    return WalkEnvConfig(**d, course=course, command=command, reward=reward, assist=assist)
