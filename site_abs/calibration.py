"""The duration and posture model of a skill, stored as ``calibration.json`` in its model folder.

Per work height (a grid), per phase of a task — ``approach`` (stepping in), ``lower``, ``tie`` (per
tie), ``rise`` — a duration distribution and the posture during that phase; plus the walking speed.
Distributions are empirical quantile functions (:class:`Dist`), so any shape (including constant
durations) is kept; between grid heights quantile functions are interpolated linearly, outside the
grid the nearest height is used.

Tie time: a task of ``n`` ties takes ``tie_setup + sum_i(60 / rate * factor_i)`` where ``rate`` is
the worker's tool tie rate [ties/min] and ``factor_i`` is drawn from ``tie_factor`` (per-tie time
relative to the nominal time of the source: 1 = exactly the nominal tie rate).

Sources: :func:`calibration_from_clips` fits it from demonstration clips (``source:
"synthetic-demonstrator"`` for the synthetic demonstrator); ``site-abs calibrate`` (physics rollouts)
writes the physics-based one with ``source: "physics"``; :func:`calibration_from_cycles` a robot's
from measured placement cycle times (``site-abs arm-calibrate``).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from workers.atomic import write_text
from workers.errors import ClipError, ConfigError, ModelFileError

CALIBRATION_FILE = "calibration.json"
CALIBRATION_FORMAT = "site-abs-calibration"
CALIBRATION_VERSION = 1
#: Quantile levels stored for every distribution.
LEVELS: tuple[float, ...] = tuple(i / 20 for i in range(21))
_LEVELS = np.asarray(LEVELS)
PHASES = ("approach", "lower", "tie", "rise")
#: Clip phase names (workers.motion.demonstrator) for each model phase.
CLIP_PHASES = {"approach": "step", "lower": "lower", "tie": "tie", "rise": "rise"}


@dataclass(frozen=True)
class Dist:
    """An empirical distribution: values at the quantile levels :data:`LEVELS` (non-decreasing)."""

    quantiles: tuple[float, ...]  # value at each level [unit of the quantity]
    n: int  # number of samples fitted (0: set, not fitted)

    @staticmethod
    def fit(values: Sequence[float]) -> Dist:
        v = np.asarray(values, dtype=np.float64)
        if not len(v) or not np.all(np.isfinite(v)):
            raise ConfigError(f"cannot fit a distribution to {len(v)} values (need finite samples)")
        return Dist(tuple(float(x) for x in np.quantile(v, _LEVELS)), len(v))

    @staticmethod
    def constant(value: float) -> Dist:
        return Dist((float(value),) * len(LEVELS), 0)

    @property
    def median(self) -> float:
        return float(np.interp(0.5, _LEVELS, self.quantiles))

    @property
    def mean(self) -> float:
        """Mean of the piecewise-linear quantile function."""
        q = np.asarray(self.quantiles)
        return float(np.sum(0.5 * (q[1:] + q[:-1]) * np.diff(_LEVELS)))

    def ppf(self, u: np.ndarray | float) -> np.ndarray:
        """Quantile function at ``u`` in [0, 1]."""
        return np.asarray(np.interp(u, _LEVELS, self.quantiles))

    def mix(self, other: Dist, w: float) -> Dist:
        """(1 - w) * self + w * other, quantile by quantile."""
        a, b = np.asarray(self.quantiles), np.asarray(other.quantiles)
        return Dist(tuple(float(x) for x in (1.0 - w) * a + w * b), min(self.n, other.n))


@dataclass(frozen=True)
class PostureStats:
    """Posture during a phase (frame averages)."""

    share_trunk_gt20: float  # share of time with trunk flexion > 20° [0-1]
    share_trunk_gt60: float  # share of time with trunk flexion > 60° [0-1]
    mean_knee_flexion_deg: float  # mean knee flexion, both knees [deg]

    def mix(self, other: PostureStats, w: float) -> PostureStats:
        return PostureStats(*((1.0 - w) * a + w * b for a, b in zip(_pt(self), _pt(other), strict=True)))


def _pt(p: PostureStats) -> tuple[float, float, float]:
    return (p.share_trunk_gt20, p.share_trunk_gt60, p.mean_knee_flexion_deg)


@dataclass(frozen=True)
class PhaseModel:
    """Duration and posture of one phase at one height."""

    duration_s: Dist  # phase duration [s] (for "tie": the per-task set-up time beyond the ties)
    posture: PostureStats  # posture during the phase


@dataclass(frozen=True)
class HeightPoint:
    """The model at one work height."""

    height_m: float  # work height [m]
    n_samples: int  # clips / rollouts fitted at this height
    phases: dict[str, PhaseModel]  # PHASES -> model
    tie_factor: Dist  # per-tie time / nominal per-tie time [1]
    # Where the worker stands to work: its root at the skill's start pose relative to the tie point, in
    # the frame of its heading (x forward, y left) [m]. A walk ends there, not on the tie point.
    start_offset_m: tuple[float, float] = (0.0, 0.0)

    def mix(self, other: HeightPoint, w: float) -> HeightPoint:
        return HeightPoint(
            height_m=(1.0 - w) * self.height_m + w * other.height_m,
            n_samples=min(self.n_samples, other.n_samples),
            phases={p: PhaseModel(self.phases[p].duration_s.mix(other.phases[p].duration_s, w),
                                  self.phases[p].posture.mix(other.phases[p].posture, w)) for p in PHASES},
            tie_factor=self.tie_factor.mix(other.tie_factor, w),
            start_offset_m=((1.0 - w) * self.start_offset_m[0] + w * other.start_offset_m[0],
                            (1.0 - w) * self.start_offset_m[1] + w * other.start_offset_m[1]),
        )


@dataclass(frozen=True)
class Calibration:
    """A skill's duration and posture model."""

    skill: str  # skill name, e.g. "rebar_tie"
    source: str  # "synthetic-demonstrator" | "physics" | ...
    heights: tuple[HeightPoint, ...]  # sorted by height
    walking_speed_mps: Dist  # walking speed [m/s]
    walking_speed_source: str  # where the walking speed comes from
    meta: dict[str, Any] = field(default_factory=dict)  # provenance (command, clip count, config)

    def at(self, height_m: float) -> HeightPoint:
        """The model at ``height_m`` [m]: linear in the quantiles between grid heights, clamped outside."""
        hs = self.heights
        if height_m <= hs[0].height_m:
            return hs[0]
        if height_m >= hs[-1].height_m:
            return hs[-1]
        k = int(np.searchsorted([h.height_m for h in hs], height_m))
        a, b = hs[k - 1], hs[k]
        w = (height_m - a.height_m) / (b.height_m - a.height_m)
        return a.mix(b, w)


# --- fitting from clips ---------------------------------------------------------------------------

def clip_posture_series(clip: Any) -> tuple[np.ndarray, np.ndarray]:
    """Per-frame trunk flexion [deg] (chest-above-pelvis vector from vertical) and mean knee flexion [deg]."""
    import mujoco

    from workers.body import JOINT_NAMES, BodyIndex
    from workers.motion.kinematics import default_model

    model = default_model()
    idx = BodyIndex.from_model(model)
    data = mujoco.MjData(model)
    chest, root = idx.sites["chest"], idx.sites["root"]
    qpos = clip.qpos
    trunk = np.empty(clip.num_frames)
    for k in range(clip.num_frames):
        data.qpos[:] = qpos[k]
        mujoco.mj_kinematics(model, data)
        v = data.site_xpos[chest] - data.site_xpos[root]
        trunk[k] = math.degrees(math.atan2(math.hypot(v[0], v[1]), v[2]))
    kl, kr = JOINT_NAMES.index("knee_l"), JOINT_NAMES.index("knee_r")
    knee = np.degrees(0.5 * (clip.joints[:, kl] + clip.joints[:, kr]))
    return trunk, knee


def _posture(trunk: np.ndarray, knee: np.ndarray) -> PostureStats:
    return PostureStats(float(np.mean(trunk > 20.0)), float(np.mean(trunk > 60.0)), float(np.mean(knee)))


def calibration_from_clips(
    clips: Sequence[Any],
    walking_speed_mps: float,
    walking_speed_source: str,
    *,
    source: str = "synthetic-demonstrator",
    skill: str = "rebar_tie",
    ties_per_clip: int = 1,
    nominal_tie_s: float | None = None,
    height_resolution_m: float = 0.05,
    meta: dict[str, Any] | None = None,
) -> Calibration:
    """Fit a :class:`Calibration` from tying clips (``meta.phases`` with step, lower, tie, rise).

    Clips are grouped by work height (rounded to ``height_resolution_m``). Phase durations come from
    the phase frame ranges; posture from forward kinematics of every frame of the phase. The tie
    phase of a clip holds ``ties_per_clip`` ties; with ``nominal_tie_s`` (the source's time per tie
    at its tie rate) the excess becomes the tie set-up time and the per-tie factor is measured
    against it; without, the set-up is 0 and the factor is normalised to median 1 (spread only).
    Walking speed is an input: tying clips contain no walking gait.
    """
    if not clips:
        raise ConfigError("calibration_from_clips needs at least one clip")
    if not (math.isfinite(walking_speed_mps) and walking_speed_mps > 0):
        raise ConfigError(f"walking_speed_mps must be > 0, got {walking_speed_mps}")
    groups: dict[float, list[Any]] = {}
    for clip in clips:
        h = round(float(clip.meta.work_height) / height_resolution_m) * height_resolution_m
        groups.setdefault(round(h, 6), []).append(clip)
    points = [_fit_height(h, cs, ties_per_clip, nominal_tie_s) for h, cs in sorted(groups.items())]
    return Calibration(
        skill=skill, source=source, heights=tuple(points),
        walking_speed_mps=Dist.constant(walking_speed_mps), walking_speed_source=walking_speed_source,
        meta={"n_clips": len(clips), "ties_per_clip": ties_per_clip, "nominal_tie_s": nominal_tie_s,
              **(meta or {})},
    )


def _fit_height(h: float, clips: list[Any], ties: int, nominal_tie_s: float | None) -> HeightPoint:
    durations: dict[str, list[float]] = {p: [] for p in PHASES}
    trunk_by: dict[str, list[np.ndarray]] = {p: [] for p in PHASES}
    knee_by: dict[str, list[np.ndarray]] = {p: [] for p in PHASES}
    for clip in clips:
        missing = [CLIP_PHASES[p] for p in PHASES if CLIP_PHASES[p] not in clip.meta.phases]
        if missing:
            raise ClipError(
                f"clip (height {clip.meta.work_height} m, source {clip.meta.source}, seed {clip.meta.seed}) "
                f"lacks phases {missing}; it has {sorted(clip.meta.phases)}"
            )
        trunk, knee = clip_posture_series(clip)
        for p in PHASES:
            a, b = clip.meta.phases[CLIP_PHASES[p]]
            if b <= a:
                raise ClipError(f"clip at height {clip.meta.work_height} m: phase {CLIP_PHASES[p]} is empty")
            durations[p].append((b - a) / clip.meta.fps)
            trunk_by[p].append(trunk[a:b])
            knee_by[p].append(knee[a:b])
    tie_total = np.asarray(durations["tie"])
    if nominal_tie_s is not None:
        setup = np.maximum(tie_total - ties * nominal_tie_s, 0.0)
        factor = np.minimum(tie_total, ties * nominal_tie_s) / (ties * nominal_tie_s)
    else:
        setup = np.zeros_like(tie_total)
        per_tie = tie_total / ties
        factor = per_tie / float(np.median(per_tie))
    phases = {}
    for p in PHASES:
        dur = Dist.fit(setup.tolist() if p == "tie" else durations[p])
        phases[p] = PhaseModel(dur, _posture(np.concatenate(trunk_by[p]), np.concatenate(knee_by[p])))
    return HeightPoint(height_m=float(h), n_samples=len(clips), phases=phases, tie_factor=Dist.fit(factor))


# --- robots: from placement cycle times ----------------------------------------------------------

def calibration_from_cycles(
    cycles_s: Sequence[float],
    height_m: float,
    base_speed_mps: float,
    base_speed_source: str,
    *,
    skill: str,
    source: str,
    setup_s: float = 0.0,
    meta: dict[str, Any] | None = None,
) -> Calibration:
    """A robot's calibration from measured times per placement ``cycles_s`` [s] (one height point).

    ``tie_factor`` holds the seconds per placement (relative to a 1 s nominal: the robot's tool
    ``robot_gripper`` has the unit rate 60/min), the per-area set-up is ``setup_s`` [s], and approach,
    lower and rise take 0 s (the base's travel between areas is the walk, at ``base_speed_mps``). The
    posture fields are zero: a robot has no trunk (the surrogate writes no posture for robots).
    """
    if not (math.isfinite(base_speed_mps) and base_speed_mps > 0):
        raise ConfigError(f"base_speed_mps must be > 0, got {base_speed_mps}")
    if not (math.isfinite(setup_s) and setup_s >= 0):
        raise ConfigError(f"setup_s must be >= 0, got {setup_s}")
    factor = Dist.fit(cycles_s)
    if factor.quantiles[0] <= 0:
        raise ConfigError("placement cycle times must be > 0 s")
    none = PostureStats(0.0, 0.0, 0.0)
    zero = PhaseModel(Dist.constant(0.0), none)
    phases = {"approach": zero, "lower": zero, "rise": zero, "tie": PhaseModel(Dist.constant(setup_s), none)}
    point = HeightPoint(height_m=float(height_m), n_samples=len(cycles_s), phases=phases, tie_factor=factor)
    return Calibration(
        skill=skill, source=source, heights=(point,), walking_speed_mps=Dist.constant(base_speed_mps),
        walking_speed_source=base_speed_source,
        meta={"nominal_tie_s": 1.0, "unit": "placement", "n_cycles": len(cycles_s), **(meta or {})},
    )


# --- JSON -----------------------------------------------------------------------------------------

def calibration_to_dict(cal: Calibration) -> dict[str, Any]:
    def dist(d: Dist) -> dict[str, Any]:
        return {"quantiles": list(d.quantiles), "n": d.n}

    return {
        "format": CALIBRATION_FORMAT, "version": CALIBRATION_VERSION, "skill": cal.skill, "source": cal.source,
        "levels": list(LEVELS),
        "walking_speed_mps": dist(cal.walking_speed_mps), "walking_speed_source": cal.walking_speed_source,
        "heights": [
            {"height_m": hp.height_m, "n_samples": hp.n_samples, "tie_factor": dist(hp.tie_factor),
             "start_offset_m": list(hp.start_offset_m),
             "phases": {p: {"duration_s": dist(m.duration_s), "posture": {
                 "share_trunk_gt20": m.posture.share_trunk_gt20, "share_trunk_gt60": m.posture.share_trunk_gt60,
                 "mean_knee_flexion_deg": m.posture.mean_knee_flexion_deg}} for p, m in hp.phases.items()}}
            for hp in cal.heights
        ],
        "meta": cal.meta,
    }


def calibration_from_dict(d: Any, where: str = "calibration") -> Calibration:
    """Validate and convert; raises ModelFileError naming ``where`` and the bad field."""
    try:
        if not isinstance(d, dict) or d.get("format") != CALIBRATION_FORMAT:
            raise ValueError(f"'format' must be '{CALIBRATION_FORMAT}'")
        if d.get("version") != CALIBRATION_VERSION:
            raise ValueError(f"'version' {d.get('version')!r} is not supported (expected {CALIBRATION_VERSION})")
        if list(d.get("levels", [])) != list(LEVELS):
            raise ValueError("'levels' differ from this version's quantile levels")
        heights = tuple(_height_from(h, i) for i, h in enumerate(d["heights"]))
        if not heights:
            raise ValueError("'heights' is empty")
        hs = [h.height_m for h in heights]
        if any(b <= a for a, b in zip(hs, hs[1:], strict=False)):
            raise ValueError("'heights' must be sorted by strictly increasing height_m")
        walk = _dist_from(d["walking_speed_mps"], "walking_speed_mps")
        if walk.quantiles[0] <= 0:
            raise ValueError("walking_speed_mps must be > 0")
        return Calibration(
            skill=str(d["skill"]), source=str(d["source"]), heights=heights, walking_speed_mps=walk,
            walking_speed_source=str(d.get("walking_speed_source", "")), meta=dict(d.get("meta", {})),
        )
    except (KeyError, TypeError, ValueError) as exc:
        name = f"missing field {exc}" if isinstance(exc, KeyError) else str(exc)
        raise ModelFileError(f"{where}: invalid calibration ({name}); re-create it with site-abs calibrate") from exc


def _dist_from(d: Any, name: str) -> Dist:
    q = tuple(float(v) for v in d["quantiles"])
    if len(q) != len(LEVELS) or not all(math.isfinite(v) and v >= 0 for v in q):
        raise ValueError(f"{name}: expected {len(LEVELS)} finite non-negative quantiles")
    if any(b < a for a, b in zip(q, q[1:], strict=False)):
        raise ValueError(f"{name}: quantiles must be non-decreasing")
    return Dist(q, int(d.get("n", 0)))


def _height_from(h: Any, i: int) -> HeightPoint:
    phases = {}
    for p in PHASES:
        m = h["phases"][p]
        post = m["posture"]
        stats = PostureStats(float(post["share_trunk_gt20"]), float(post["share_trunk_gt60"]),
                             float(post["mean_knee_flexion_deg"]))
        if not (0 <= stats.share_trunk_gt20 <= 1 and 0 <= stats.share_trunk_gt60 <= 1):
            raise ValueError(f"heights[{i}].phases.{p}.posture: shares must be in [0, 1]")
        phases[p] = PhaseModel(_dist_from(m["duration_s"], f"heights[{i}].phases.{p}.duration_s"), stats)
    factor = _dist_from(h["tie_factor"], f"heights[{i}].tie_factor")
    if factor.quantiles[0] <= 0:
        raise ValueError(f"heights[{i}].tie_factor must be > 0")
    off = h.get("start_offset_m", (0.0, 0.0))  # absent in files written before it existed: stand on the point
    if len(off) != 2 or not all(math.isfinite(float(v)) and abs(float(v)) <= 3.0 for v in off):
        raise ValueError(f"heights[{i}].start_offset_m: expected [x, y] within 3 m of the tie point")
    return HeightPoint(float(h["height_m"]), int(h["n_samples"]), phases, factor, (float(off[0]), float(off[1])))


def save_calibration(cal: Calibration, folder: str | Path) -> Path:
    """Write ``folder/calibration.json`` atomically."""
    path = Path(folder) / CALIBRATION_FILE
    write_text(path, json.dumps(calibration_to_dict(cal), indent=1) + "\n")
    return path


def load_calibration(folder: str | Path) -> Calibration:
    """Read ``folder/calibration.json``; raises ModelFileError when missing or malformed."""
    path = Path(folder) / CALIBRATION_FILE
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError as exc:
        raise ModelFileError(f"{path}: no calibration; run site-abs calibrate (or calibrate-demos)") from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise ModelFileError(f"{path}: cannot read ({exc})") from exc
    try:
        d = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ModelFileError(f"{path}: not valid JSON (line {exc.lineno}): {exc.msg}") from exc
    return calibration_from_dict(d, str(path))
