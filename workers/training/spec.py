"""Skill specs: a YAML file that says what a skill is, so a new skill trains without code changes."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from workers.errors import ConfigError
from workers.skill_env import SkillEnvConfig
from workers.tasks import TaskRewardConfig


class _Synthetic(BaseModel):
    model_config = ConfigDict(extra="forbid")
    heights: list[float] = Field(min_length=1)
    per_height: int = Field(ge=1, le=1000)
    seed: int = 0


class _Demos(BaseModel):
    model_config = ConfigDict(extra="forbid")
    synthetic: _Synthetic | None = None
    clips: list[str] = []


class _Reward(BaseModel):
    model_config = ConfigDict(extra="forbid")
    w_task: float = Field(default=0.5, ge=0, le=1)
    w_root: float = Field(default=0.5, ge=0)
    w_hands: float = Field(default=0.5, ge=0)
    w_precision: float = Field(default=0.0, ge=0)  # narrow hands kernel (L = precision_m); 0 = the paper's reward
    precision_m: float = Field(default=0.1, gt=0)


class _Demonstrator(BaseModel):
    """Timing of the synthetic demonstrator (workers.motion.demonstrator.DemoConfig) for this skill's demos and
    reference; omitted fields keep the demonstrator's defaults."""

    model_config = ConfigDict(extra="forbid")
    lower_s: float | None = Field(default=None, gt=0)  # lowering into the work posture [s]
    rise_s: float | None = Field(default=None, gt=0)  # rising back to stand [s]


class _Reference(BaseModel):
    model_config = ConfigDict(extra="forbid")
    heights: list[float] = Field(min_length=1)


class _Spec(BaseModel):
    model_config = ConfigDict(extra="forbid")
    name: str = Field(pattern=r"^[a-z][a-z0-9_]*$")
    task: Literal["tie_area"]
    height_range: tuple[float, float]
    area_half_size: tuple[float, float, float]
    work_s: float = Field(gt=0)
    action_mode: Literal["absolute", "residual"] = "residual"
    start_phase: Literal["stand", "step", "lower"] = "stand"
    residual_scale: float = Field(default=0.4, gt=0)
    residual_scale_trunk: float = Field(default=0.15, gt=0)
    residual_scale_legs: float = Field(default=0.1, gt=0)
    residual_scale_ankles: float = Field(default=0.05, gt=0)
    reward: _Reward = _Reward()
    demonstrations: _Demos
    reference: _Reference
    demonstrator: _Demonstrator = _Demonstrator()
    preset: str = "fast"

    @model_validator(mode="after")
    def _check(self) -> _Spec:
        lo, hi = self.height_range
        if not 0.0 <= lo <= hi <= 3.0:
            raise ValueError(f"height_range must satisfy 0 <= low <= high <= 3 m, got {self.height_range}")
        if self.demonstrations.synthetic is None and not self.demonstrations.clips:
            raise ValueError("demonstrations need 'synthetic' or at least one entry in 'clips'")
        return self


#: Skill-spec loaders of other worker kinds, by ``task``: "module:function(path, raw) -> spec".
TASK_LOADERS: dict[str, str] = {"arm_pick_place": "workers.arm.training:load_arm_spec",
                                "walk": "workers.locomotion.spec:load_walk_spec"}


@dataclass(frozen=True)
class SkillSpec:
    """A validated skill spec; ``source`` is the file it came from (relative clip paths resolve there)."""

    name: str
    task: str
    env: SkillEnvConfig
    synthetic_heights: tuple[float, ...]
    synthetic_per_height: int
    synthetic_seed: int
    clip_paths: tuple[Path, ...]
    reference_heights: tuple[float, ...]
    preset: str
    source: Path
    raw: dict[str, Any] = field(default_factory=dict)
    demo_timing: tuple[tuple[str, float], ...] = ()  # DemoConfig overrides (name, seconds) from 'demonstrator'

    def demo_config(self) -> Any:
        """The demonstrator settings of this skill's synthetic demos and reference clips."""
        from workers.motion.demonstrator import DemoConfig

        timing, base = dict(self.demo_timing), DemoConfig()
        return DemoConfig(lower_s=timing.get("lower_s", base.lower_s), rise_s=timing.get("rise_s", base.rise_s))

    def make_adapter(self) -> Any:
        """The trainer's view of this skill (env factories, demonstrations, BC pairs)."""
        from workers.training.adapter import HumanoidTieAdapter

        return HumanoidTieAdapter(self)


def load_skill_spec(path: str | Path) -> SkillSpec:
    """Read and validate a skill spec YAML; errors name the file, the field and what was expected."""
    path = Path(path)
    try:
        raw = yaml.safe_load(path.read_text())
    except FileNotFoundError as exc:
        raise ConfigError(f"{path}: no such skill spec file") from exc
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML ({exc})") from exc
    if not isinstance(raw, dict):
        raise ConfigError(f"{path}: a skill spec must be a mapping of fields, got {type(raw).__name__}")
    task = raw.get("task")
    if task in TASK_LOADERS:
        module, func = TASK_LOADERS[task].split(":")
        import importlib

        return getattr(importlib.import_module(module), func)(path, raw)  # type: ignore[no-any-return]
    try:
        s = _Spec.model_validate(raw)
    except ValidationError as exc:
        first = exc.errors()[0]
        loc = ".".join(str(p) for p in first["loc"]) or "(top level)"
        raise ConfigError(f"{path}: field '{loc}': {first['msg']}") from exc
    env = SkillEnvConfig(
        height_range=s.height_range,
        work_s=s.work_s,
        area_half_size=s.area_half_size,
        action_mode=s.action_mode,
        start_phase=s.start_phase,
        residual_scale=s.residual_scale,
        residual_scale_trunk=s.residual_scale_trunk,
        residual_scale_legs=s.residual_scale_legs,
        residual_scale_ankles=s.residual_scale_ankles,
        reward=TaskRewardConfig(
            w_task=s.reward.w_task,
            w_root=s.reward.w_root,
            w_hands=s.reward.w_hands,
            w_precision=s.reward.w_precision,
            precision_baseline_m=s.reward.precision_m,
        ),
    )
    syn = s.demonstrations.synthetic
    clips = tuple((path.parent / c).resolve() for c in s.demonstrations.clips)
    for c in clips:
        if not c.exists():
            raise ConfigError(f"{path}: field 'demonstrations.clips': {c} does not exist")
    return SkillSpec(
        name=s.name,
        task=s.task,
        env=env,
        synthetic_heights=tuple(syn.heights) if syn else (),
        synthetic_per_height=syn.per_height if syn else 0,
        synthetic_seed=syn.seed if syn else 0,
        clip_paths=clips,
        reference_heights=tuple(s.reference.heights),
        preset=s.preset,
        source=path.resolve(),
        raw=raw,
        demo_timing=tuple((k, float(v)) for k, v in s.demonstrator.model_dump().items() if v is not None),
    )
