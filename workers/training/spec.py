"""Skill specs: a YAML file that says what a skill is, so a new skill trains without code changes."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from workers.errors import ConfigError
from workers.height_sampling import HeightSamplingConfig
from workers.skill_env import SkillEnvConfig
from workers.tasks import TaskRewardConfig
from workers.tie_points import TiePointsConfig
from workers.training.selection import SelectionConfig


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


class _Ties(BaseModel):
    """Tie by tie (workers.tie_points.TiePointsConfig): the area's individual tie points, one after another."""

    model_config = ConfigDict(extra="forbid")
    count: tuple[int, int] = (1, 4)  # tie points per episode [1]
    spacing_m: tuple[float, float] = (0.10, 0.20)  # rebar spacing between neighbouring points [m]
    cycle_s: tuple[float, float] = (0.8, 2.5)  # tool cycle per tie, drawn per training episode [s]
    reach_tol_m: float = Field(default=0.03, gt=0, le=0.2)  # tool hand within this of the point ties it [m]
    tool_hand: Literal["left", "right"] = "right"
    vertical_from_m: float = Field(default=1.0, ge=0)  # from this work height the points lie in a wall face [m]
    w_tie: float = Field(default=2.0, ge=0)  # one-step bonus per finished tie, times ω^T
    reach_allow_s: float = Field(default=2.0, gt=0)  # per tie, in the episode's time limit beside the cycle [s]
    reach_reference: bool = True  # the reference reaches each point by IK (arms, trunk); false = the area centre
    reach_tau_s: float = Field(default=0.2, gt=0)  # time constant of the reference's move to the next point [s]
    reach_gravity: bool = False  # the reach also holds the upper body against gravity under PD (τ_g / k_p)
    reach_feedback_per_s: float = Field(default=0.0, ge=0, le=100)  # closed-loop reach: the arms' integral gain [1/s]
    reach_feedback_damping_m: float = Field(default=0.05, gt=0, le=1)  # its least-squares damping [m]
    reach_feedback_trunk: Literal["twist", "twist_bend"] = "twist"  # the tool arm's extra trunk joints in the loop
    reach_retract_tau_s: float | None = Field(default=None, gt=0)  # the arms' return once every tie is done [s]; unset = reach_tau_s


class _HeightSampling(BaseModel):
    """How training episodes draw their work height (workers.height_sampling)."""

    model_config = ConfigDict(extra="forbid")
    mode: Literal["uniform", "adaptive"] = "uniform"
    bin_m: float = Field(default=0.05, gt=0, le=3)  # adaptive: bin width [m]
    uniform_share: float = Field(default=0.5, ge=0, le=1)  # adaptive: share of draws spread evenly over the bins
    ema: float = Field(default=0.05, gt=0, le=1)  # adaptive: weight of one episode in its bin's failure average


class _Selection(BaseModel):
    """Checkpoint selection on validation episodes (workers.training.selection)."""

    model_config = ConfigDict(extra="forbid")
    every: int = Field(default=65_536, ge=1)  # samples between candidates
    start: float = Field(default=0.5, ge=0, le=1)  # share of the run before the first candidate
    bins: int = Field(default=16, ge=1, le=1000)  # height bins, one validation height in each
    episodes: int = Field(default=8, ge=1, le=1000)  # validation episodes per height
    seed: int = Field(default=30_000_000, ge=0)  # validation heights and episode seeds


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
    end_slack_s: float = Field(default=1.5, ge=0, le=30)  # the episode goes on this long after the reference ends [s]
    start_noise: Literal["rigid", "body"] = "rigid"  # the start noise moves body and area together, or the body only
    reward: _Reward = _Reward()
    demonstrations: _Demos
    reference: _Reference
    demonstrator: _Demonstrator = _Demonstrator()
    ties: _Ties | None = None  # tie by tie; omitted = one tie point per area (work_s with both hands in the area)
    height_sampling: _HeightSampling = _HeightSampling()
    selection: _Selection | None = None  # omitted: the run's last policy ships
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
    selection: SelectionConfig | None = None  # checkpoint selection; None: the last policy ships

    def demo_config(self) -> Any:
        """The demonstrator settings of this skill's synthetic demos and reference clips."""
        from workers.motion.demonstrator import DemoConfig

        timing, base = dict(self.demo_timing), DemoConfig()
        return DemoConfig(lower_s=timing.get("lower_s", base.lower_s), rise_s=timing.get("rise_s", base.rise_s))

    def make_adapter(self) -> Any:
        """The trainer's view of this skill (env factories, demonstrations, BC pairs)."""
        from workers.training.adapter import HumanoidTieAdapter

        return HumanoidTieAdapter(self)


def _ties_config(path: Path, ties: _Ties | None) -> TiePointsConfig | None:
    if ties is None:
        return None
    try:
        return TiePointsConfig(**ties.model_dump())
    except ValueError as exc:
        raise ConfigError(f"{path}: field 'ties': {exc}") from exc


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
        end_slack_s=s.end_slack_s,
        start_noise=s.start_noise,
        reward=TaskRewardConfig(
            w_task=s.reward.w_task,
            w_root=s.reward.w_root,
            w_hands=s.reward.w_hands,
            w_precision=s.reward.w_precision,
            precision_baseline_m=s.reward.precision_m,
        ),
        ties=_ties_config(path, s.ties),
        height_sampling=HeightSamplingConfig(**s.height_sampling.model_dump()),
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
        selection=SelectionConfig(**s.selection.model_dump()) if s.selection is not None else None,
    )
