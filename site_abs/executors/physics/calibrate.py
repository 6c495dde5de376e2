"""Physics calibration of a skill: rollouts in the site world over a grid of heights -> ``calibration.json``.

Each rollout is one worker tying one area with the learned skill through the same code path as the
physics executor (:class:`site_abs.executors.physics.tying.TieJob`: placement with the skill env's start noise,
reference clock, batched inference), so the surrogate reproduces what the physics executor does. Up to
16 rollouts run side by side in one world (3 m apart, contacts between them irrelevant at that
distance), one ``skill.act`` call per step for all. Per rollout: lowering (start until both hands are
first in the area), tying (until the area's ``work_s`` of hands-in time is done), rising (until the
reference's rise is over and the root is upright), posture per phase; a fall or timeout makes the
rollout a failure (counted, not fitted). Ergonomic exposure per phase (REBA, RULA, OWAS, ISO 11226:
:mod:`site_abs.ergonomics.exposure`) is scored every ``ERGO_SAMPLE_S`` of sim time, as in the executor.
One nominal tie = the skill env's ``work_s``; ``tie_factor`` = measured tying time / ``work_s`` (time with hands outside the area stretches every tie), set-up 0.
Walking speed: the kinematic gait's root displacement over time along a straight 5 m path.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from site_abs.calibration import PHASES, Calibration, Dist, HeightPoint, PhaseModel, PostureStats, TieByTie
from site_abs.ergonomics import sample_exposure
from site_abs.executors.physics.tie_patches import TieArea
from site_abs.executors.physics.tying import (
    ERGO_SAMPLE_S,
    TieJob,
    batched_actions,
    obs_array,
    placed_qpos,
    posture,
    set_contacts,
    start_time,
    tie_obs,
)
from workers.errors import ConfigError
from workers.locomotion import GaitConfig, Polyline, gait_qpos
from workers.observation import OBS_DIM
from workers.skills import Skill
from workers.tasks import WorkArea
from workers.world import SiteWorld, WorldConfig

#: Rollouts side by side in one world (the world's worker limit).
BATCH = 16
SPACING_M = 3.0


@dataclass(frozen=True)
class Rollout:
    """One physics tying rollout."""

    height_m: float  # work height [m]
    ok: bool  # finished and stood up without falling within the time limit
    lower_s: float  # [s]
    tie_s: float  # [s]
    rise_s: float  # [s]
    posture: dict[str, tuple[float, ...]]  # phase -> (share > 20°, share > 60°, knee [deg], *ergonomic exposure)
    why: str  # "" or the failure
    reach_s: tuple[float, ...] = ()  # tie by tie: finished tie to working on the next, less the cycle [s]


def run_rollouts(skill: Skill, heights: Sequence[float], rng: np.random.Generator,
                 max_s: float = 60.0, placement_noise: bool = True) -> list[Rollout]:
    """Tie once at each of ``heights`` (batched 16 per world); start noise from ``rng`` (``placement_noise``
    False: every worker exactly at its nominal start, as benchmarks/site_start_noise.py compares)."""
    out: list[Rollout] = []
    for k in range(0, len(heights), BATCH):
        out.extend(_batch(skill, list(heights[k:k + BATCH]), rng, max_s, placement_noise))
    return out


def _batch(skill: Skill, heights: list[float], rng: np.random.Generator, max_s: float,
           placement_noise: bool = True) -> list[Rollout]:
    cfg = skill.env_config
    n = len(heights)
    cols = math.ceil(math.sqrt(n))
    spots = [(SPACING_M * (i % cols), SPACING_M * (i // cols)) for i in range(n)]
    tbt = cfg.ties
    areas = tuple(WorkArea(center=(x, y, h), half_size=cfg.area_half_size,
                           work_s=cfg.work_s if tbt is None else math.inf)  # tie by tie: the job advances it
                  for (x, y), h in zip(spots, heights, strict=True))
    world = SiteWorld(WorldConfig(
        n_workers=n, areas=areas, spawn=tuple((x - 1.0, y, 0.0) for x, y in spots),
        physics_dt=cfg.control_dt / cfg.substeps, substeps=cfg.substeps, max_cycles=2**62,
        terminate_on_fall=False, spawn_pos_noise_m=0.0, spawn_yaw_noise_rad=0.0, joint_noise_rad=0.0))
    world.reset(seed=int(rng.integers(2**31)))
    jobs = [TieJob.make(f"w{i}", i, skill, i, (x, y, h), 0.0, cfg.work_s, patch_area(skill, h))
            for i, ((x, y), h) in enumerate(zip(spots, heights, strict=True))]
    for job in jobs:
        job.place(world, rng if placement_noise else None)
    obs = obs_array(world, world.observe(), np.zeros((n, OBS_DIM)))
    tie_obs(world, jobs, obs)
    failed: dict[int, str] = {}
    frozen: dict[str, np.ndarray] = {}
    active = list(jobs)
    t = 0.0
    while active and t < max_s:
        o, _, _, _, infos = world.step(batched_actions(active, obs, world))
        t += world.config.control_dt
        retimed = False
        for job in list(active):
            info = infos[job.agent]
            if any(e["kind"] == "fell" for e in info["events"]) or not np.all(np.isfinite(world.data.qpos)):
                failed[job.index] = f"fell in phase {job.state} at {t:.1f} s"
                active.remove(job)
                frozen[job.agent] = _freeze(world, job)
                continue
            retimed |= job.after_step(world, world.config.control_dt, bool(info["in_area"]), float(info["progress"]))
            if job.state == "done":
                active.remove(job)
                frozen[job.agent] = _freeze(world, job)
        for agent, q in frozen.items():
            world.set_pose(agent, q)
        obs_array(world, world.observe() if retimed else o, obs)
        tie_obs(world, active, obs)
    for job in active:
        failed[job.index] = f"timeout after {max_s:.0f} s in phase {job.state}"
    return [Rollout(h, j.index not in failed, j.phase_s["lower"], j.phase_s["tie"], j.phase_s["rise"],
                    {p: j.phase_posture[p].stats() for p in ("lower", "tie", "rise")}, failed.get(j.index, ""),
                    _reaches(j))
            for j, h in zip(jobs, heights, strict=True)]


#: Tie by tie: the spacing and tool cycle of the calibration rollouts (one patch each) [m], [s]. The reach
#: between ties does not contain the cycle, so the surrogate adds the scenario tool's own cycle.
CAL_SPACING_M = 0.15
CAL_CYCLE_S = 1.0


def patch_area(skill: Skill, height_m: float) -> TieArea | None:
    """Tie by tie: one patch of the skill's most ties per stance at :data:`CAL_SPACING_M` (None otherwise)."""
    tbt = skill.env_config.ties
    if tbt is None:
        return None
    k = tbt.count[1]
    vertical = height_m >= tbt.vertical_from_m
    side = CAL_SPACING_M * (math.ceil(k / 2) if vertical else math.sqrt(k))
    return TieArea(k, (0.0, 0.0, side, 0.0 if vertical else side), CAL_CYCLE_S)


def _reaches(job: TieJob) -> tuple[float, ...]:
    """Tie by tie: time from each finished tie to the next one's finish, less the cycle [s]."""
    pw = job.points
    if pw is None or pw.seq is None:
        return ()
    at = pw.seq.done_at
    return tuple(float(b - a - pw.cycle_s) for a, b in zip(at, at[1:], strict=False))


def _freeze(world: SiteWorld, job: TieJob) -> np.ndarray:
    """Take a finished rollout out of the world: area away, contacts off; returns the pose to hold."""
    world.unassign(job.agent)
    set_contacts(world, job.index, False, {})
    b = world.bodies[job.index]
    q = world.data.qpos[np.r_[np.arange(b.qpos_root, b.qpos_root + 7), b.qpos_joints]].copy()
    return q if np.all(np.isfinite(q)) else world.model.qpos0[np.r_[np.arange(b.qpos_root, b.qpos_root + 7), b.qpos_joints]].copy()


def gait_speed(gait: GaitConfig, dt: float, length_m: float = 5.0) -> float:
    """Walking speed of the kinematic gait [m/s]: root displacement along a straight path / time."""
    path = Polyline.of([(0.0, 0.0), (length_m, 0.0)])
    s, t = 0.0, 0.0
    while s < length_m - 1e-9:
        s = min(length_m, s + gait.speed_mps * dt)
        t += dt
    end = gait_qpos(path, s, gait, 0.0)
    start = gait_qpos(path, 0.0, gait, 0.0)
    return float(np.hypot(end[0] - start[0], end[1] - start[1]) / t)


def stand_posture(skill: Skill, world: SiteWorld | None = None) -> tuple[float, ...]:
    """Posture of the start pose (the zero-length approach phase): trunk shares, knee, ergonomic exposure."""
    cfg = skill.env_config
    w = SiteWorld(WorldConfig(n_workers=1, areas=(WorkArea((1.0, 0.0, 0.5), cfg.area_half_size),)))
    w.reset(seed=0)
    job = TieJob.make("w0", 0, skill, 0, (1.0, 0.0, 0.5), 0.0, cfg.work_s)
    job.place(w, None)
    trunk, knee = posture(w, 0)
    ergo = sample_exposure(w.model, w.data, w.bodies[0], 1.0 / ERGO_SAMPLE_S)
    return (float(trunk > 20.0), float(trunk > 60.0), knee, *(float(v) for v in ergo))


def fit_calibration(skill: Skill, rollouts: list[Rollout], gait: GaitConfig, meta: dict) -> Calibration:
    """Fit the duration and posture model from successful rollouts (ConfigError if a height has none)."""
    tbt = skill.env_config.ties
    by_h: dict[float, list[Rollout]] = {}
    for r in rollouts:
        by_h.setdefault(round(r.height_m, 6), []).append(r)
    approach_posture = PostureStats(*stand_posture(skill))
    points = []
    for h, rs in sorted(by_h.items()):
        ok = [r for r in rs if r.ok]
        if not ok:
            raise ConfigError(f"calibrate: no successful rollout at height {h} m ({len(rs)} tried: "
                              f"{sorted({r.why for r in rs})}); the skill cannot tie there - train it further "
                              "or leave the height out of --heights")
        phases = {"approach": PhaseModel(Dist.constant(0.0), approach_posture),
                  "tie": PhaseModel(Dist.constant(0.0), _mean_posture(ok, "tie"))}
        phases["lower"] = PhaseModel(Dist.fit([r.lower_s for r in ok]), _mean_posture(ok, "lower"))
        phases["rise"] = PhaseModel(Dist.fit([r.rise_s for r in ok]), _mean_posture(ok, "rise"))
        if tbt is None:
            factor = Dist.fit([r.tie_s / skill.env_config.work_s for r in ok])
            reach = None
        else:  # tie by tie: the ties are the tool's cycle plus a measured reach each (the factor is unused)
            factor, reach = Dist.constant(1.0), Dist.fit([x for r in ok for x in r.reach_s] or [0.0])
        points.append(HeightPoint(float(h), len(ok), {p: phases[p] for p in PHASES}, factor, start_offset(skill, h),
                                  reach))
    speed = gait_speed(gait, skill.env_config.control_dt)
    return Calibration(
        skill=skill.name, source="physics", heights=tuple(points), walking_speed_mps=Dist.constant(speed),
        walking_speed_source="kinematic gait of the physics executor (workers.locomotion.gait.GaitConfig.speed_mps, "
                             "an assumption: schedules/README.md DEFAULTS), measured as root displacement / time",
        meta={**meta, "rollouts": len(rollouts), "successful": sum(r.ok for r in rollouts),
              "failures": {str(h): [r.why for r in rs if not r.ok] for h, rs in sorted(by_h.items())},
              "nominal_tie_s": skill.env_config.work_s,
              "note": "tie_factor = tying time / work_s (hands-in-area time of one nominal tie); set-up 0; "
                      "approach 0 (the executor's walk ends in the start pose)" if tbt is None else
                      f"tie by tie: one patch of {tbt.count[1]} ties per rollout, {CAL_SPACING_M} m apart, tool "
                      f"cycle {CAL_CYCLE_S} s; reach_s = finished tie to the next one's finish less the cycle; "
                      "lower/rise per patch; tie_factor unused"},
        tie_by_tie=None if tbt is None else TieByTie(tbt.count[1], tbt.spacing_m, tbt.vertical_from_m, CAL_SPACING_M),
    )


def start_offset(skill: Skill, height_m: float) -> tuple[float, float]:
    """Root of the skill's start pose relative to the tie point, heading frame (x forward, y left) [m].

    The physics executor's walk ends at this pose (``placed_qpos`` at the start phase), so the surrogate
    walks there too.
    """
    ref = skill.library.reference(round(float(height_m), 3), skill.env_config.control_dt)
    q = placed_qpos(ref, start_time(skill, ref), (0.0, 0.0), 0.0)
    return float(q[0]), float(q[1])


def _mean_posture(rs: list[Rollout], phase: str) -> PostureStats:
    v = np.array([r.posture[phase] for r in rs])
    return PostureStats(*(float(x) for x in v.mean(axis=0)))
