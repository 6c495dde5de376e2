"""The physics executor: every worker in one MuJoCo world (:class:`workers.world.SiteWorld`).

Per control step all workers advance together. Walking is kinematic playback of a procedural gait
along the planned path (:mod:`site_abs.walking`, label ``walk:kinematic-gait``); walking and idle
workers are driven kinematically with their contacts off (proximity is still checked and logged).
At arrival the worker is placed in the skill's start pose at the area and the learned skill takes
over (:mod:`site_abs.executors.tying`), with one batched ``skill.act`` call per skill per step for all
tying workers. Progress comes from the world. A tie order is done when the area is finished and the
worker has risen, or on timeout (logged as an incident). A fall (world ``fell`` event, unstable or
non-finite state) is an incident: the worker is held for ``recovery_s``, reset to the standing start
pose at the area and the tie resumes (progress kept); the lost time is reported. Conflicts: workers
closer than ``conflict_m``, a worker within ``block_m`` of another's tie point, body contacts, and a
walker yielding to another. Deterministic for the ``rng`` given to ``setup``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from site_abs.errors import ScenarioError
from site_abs.events import PostureExposure
from site_abs.executors.base import Advance, Executor, Order, Report, TaskTiming, TieOrder, WalkOrder
from site_abs.executors.instability import (
    Instability,
    Snapshot,
    find_instability,
    restore,
    snapshot,
    warning_counts,
)
from site_abs.executors.tying import TieJob, batched_actions, obs_array, placed_qpos, set_contacts, start_time
from site_abs.standing import area_tie_point, arrival_heading
from site_abs.walking import GaitConfig, Polyline, gait_qpos
from workers.observation import OBS_DIM
from workers.skills import Skill
from workers.tasks import WorkArea
from workers.world import SiteWorld, standing_qpos
from workers.world_config import WorldConfig

if TYPE_CHECKING:
    from site_abs.scenario import Scenario
    from site_abs.site import PathPlanner


@dataclass(frozen=True)
class Push:
    """An external horizontal push on a worker's pelvis (a disturbance, e.g. to test fall recovery)."""

    worker: str  # worker id
    t_s: float  # start [s]
    duration_s: float  # how long [s]
    force_n: float  # force along the worker's +y axis in the site frame [N]


@dataclass(frozen=True)
class PhysicsConfig:
    """Settings of the physics executor."""

    gait: GaitConfig = field(default_factory=GaitConfig)  # kinematic walking gait
    conflict_m: float = 0.8  # two workers' roots closer than this (plan) is a conflict [m]
    block_m: float = 0.6  # another worker's root this close to a worker's tie point blocks the area [m]
    yield_m: float = 1.2  # a walker waits for a higher-priority walker this close ahead [m]
    yield_max_s: float = 5.0  # longest wait before walking on regardless [s]
    recovery_s: float = 10.0  # time a fallen worker needs to get up and restart (assumption) [s]
    stall_s: float = 3.0  # hands out of the area this long while tying: the worker re-positions (incident) [s]
    timeout_factor: float = 4.0  # a tie order times out after factor x its nominal duration ...
    timeout_min_s: float = 60.0  # ... but not before this [s]
    spawn_spacing_m: float = 0.9  # workers start side by side at the entrance, this far apart [m]
    pushes: tuple[Push, ...] = ()  # disturbances to apply
    frame_hz: float = 10.0  # rate at which worker poses are kept for the recording [Hz]; 0: none


@dataclass
class BodyFrames:
    """Worker poses sampled while the world runs, for the recording (plain memory: no I/O here).

    ``site_abs.run_recording`` replays ``qpos`` through ``model``'s kinematics to draw the bodies.
    """

    model: mujoco.MjModel | None = None  # the world model the poses belong to (None: nothing sampled)
    workers: tuple[str, ...] = ()  # worker ids in world order
    geom_ids: tuple[np.ndarray, ...] = ()  # per worker: its geom ids in ``model``
    period_s: float = 0.1  # sampling period [s] (inf: sampling off); doubles whenever max_frames is passed
    max_frames: int = 18_000  # most samples kept (30 min at 10 Hz): beyond, every other one is dropped
    t_s: list[float] = field(default_factory=list)  # sample times [s], increasing
    qpos: list[np.ndarray] = field(default_factory=list)  # per sample: the world's qpos (nq,)

    def sample(self, t_s: float, qpos: np.ndarray) -> None:
        """Keep ``qpos`` at ``t_s`` if a period has passed since the last sample (memory stays bounded)."""
        if not self.t_s or t_s >= self.t_s[-1] + self.period_s - 1e-9:
            self.t_s.append(float(t_s))
            self.qpos.append(np.array(qpos, dtype=np.float64))
            if len(self.t_s) > self.max_frames:
                self.t_s, self.qpos, self.period_s = self.t_s[::2], self.qpos[::2], 2.0 * self.period_s


@dataclass
class _W:
    """Executor-side state of one worker."""

    id: str
    index: int
    agent: str
    skill: Skill
    mode: str = "idle"  # idle | walk | tie
    order: Order | None = None
    paused: bool = False
    hold: np.ndarray | None = None  # pose held kinematically (idle, paused, walk finished)
    path: Polyline | None = None
    s: float = 0.0  # distance walked [m]
    yaw: float = 0.0  # current heading [rad]
    facing: float | None = None  # heading planned for the next tie [rad]
    yield_s: float = 0.0  # current wait [s]
    job: TieJob | None = None
    seg_start: float = 0.0  # start of the current worked segment [s]
    work_s: float = 0.0  # working time of the current order [s]
    timeout_s: float = math.inf
    ties_done: int = 0
    fell_at: float = math.nan

    # Accessors for state that ``mode`` guarantees (an error here is a bug in the executor, not user input).

    def tie_job(self) -> TieJob:
        """The current tie job (set by ``begin`` for a TieOrder until the tie is done)."""
        if self.job is None:
            raise RuntimeError(f"worker {self.id} has no tie job (mode {self.mode!r})")
        return self.job

    def tie_order(self) -> TieOrder:
        """The current order, which must be a TieOrder (mode "tie")."""
        if not isinstance(self.order, TieOrder):
            raise RuntimeError(f"worker {self.id} has no tie order (mode {self.mode!r}, order {self.order!r})")
        return self.order

    def walk_path(self) -> Polyline:
        """The path being walked (set by ``begin`` for a WalkOrder)."""
        if self.path is None:
            raise RuntimeError(f"worker {self.id} has no path to walk (mode {self.mode!r})")
        return self.path


@dataclass
class PhysicsExecutor(Executor):
    """All workers in one SiteWorld; see the module docstring."""

    name: str = "physics"
    walk_label: str = "walk:kinematic-gait"
    config: PhysicsConfig = field(default_factory=PhysicsConfig)
    world: SiteWorld | None = field(default=None, repr=False)
    frames: BodyFrames = field(default_factory=BodyFrames, repr=False)  # poses for the recording

    def setup(self, scenario: Scenario, planner: PathPlanner, rng: np.random.Generator) -> None:
        self._rng = rng
        crew = scenario.crew
        robots = [w.id for w in crew if w.kind != "humanoid"]
        if robots:
            raise ScenarioError(f"the physics executor simulates humanoid workers only; robots: {robots}",
                                field="crew.workers", fix="use executor: surrogate for robot workers")
        tools = {w.tool.name for w in crew}
        if len(tools) > 1:
            raise ScenarioError(f"the physics executor needs one tool for the whole crew, got {sorted(tools)}",
                                field="crew.workers", fix="give all workers the same tool or use the surrogate")
        skills: dict[Path, Skill] = {}
        for w in crew:
            if w.skill_dir not in skills:
                skills[w.skill_dir] = Skill.load(w.skill_dir)
        skill0 = skills[crew[0].skill_dir]
        ecfg = skill0.env_config
        spt = crew[0].tool.seconds_per_tie
        self._areas = {a.id: a for a in scenario.areas}
        self._area_index = {a.id: i for i, a in enumerate(scenario.areas)}
        self._tie = {a.id: area_tie_point(a) for a in scenario.areas}
        areas = tuple(WorkArea(center=(*self._tie[a.id][0], a.height_m), half_size=ecfg.area_half_size,
                               yaw=self._tie[a.id][1] or 0.0, work_s=a.ties * spt) for a in scenario.areas)
        spawn = self._spawn(scenario, len(crew))
        self.world = SiteWorld(WorldConfig(
            n_workers=len(crew), areas=areas, spawn=tuple((x, y, 0.0) for x, y in spawn),
            physics_dt=ecfg.control_dt / ecfg.substeps, substeps=ecfg.substeps, max_cycles=2**62,
            terminate_on_fall=False, spawn_pos_noise_m=0.0, spawn_yaw_noise_rad=0.0, joint_noise_rad=0.0))
        world = self.world
        world.reset(seed=int(rng.integers(2**31)))
        self._dt = world.config.control_dt
        self._qadr = [np.r_[np.arange(b.qpos_root, b.qpos_root + 7), b.qpos_joints] for b in world.bodies]
        self._t = 0.0
        self._contacts: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._workers: dict[str, _W] = {}
        for i, w in enumerate(crew):
            st = _W(w.id, i, f"w{i}", skills[w.skill_dir])
            st.hold = standing_qpos(spawn[i][0], spawn[i][1], 0.0, np.zeros(28))
            set_contacts(world, i, False, self._contacts)
            world.set_pose(st.agent, st.hold)
            self._workers[w.id] = st
        self._obs = np.zeros((len(crew), OBS_DIM))
        obs_array(world, world.observe(), self._obs)
        self._near: set[tuple[str, str]] = set()
        self._blocked: set[tuple[str, str]] = set()
        self._touch: set[tuple[str, str]] = set()
        self._warnings = warning_counts(world.data)
        self._dadr = [np.r_[np.arange(b.qvel_root, b.qvel_root + 6), b.qvel_joints] for b in world.bodies]
        hz = self.config.frame_hz
        self.frames = BodyFrames(world.model, tuple(w.id for w in crew), tuple(b.geom_ids for b in world.bodies),
                                 1.0 / hz if hz > 0 else math.inf)
        if hz > 0:
            self.frames.sample(0.0, world.data.qpos)

    def _world(self) -> SiteWorld:
        """The world built by :meth:`setup`."""
        if self.world is None:
            raise RuntimeError("PhysicsExecutor: setup() must be called before the executor is used")
        return self.world

    def _spawn(self, scenario: Scenario, n: int) -> list[tuple[float, float]]:
        ex, ey = scenario.site.entrance
        x0, y0, x1, y1 = scenario.site.bounds
        sign = 1.0 if ey - y0 <= y1 - ey else -1.0
        return [(ex, ey + sign * self.config.spawn_spacing_m * k) for k in range(n)]

    def meta(self) -> dict[str, object]:
        return {"executor": self.name, "walking": self.walk_label,
                "skills": sorted({str(w.skill.folder) for w in self._workers.values()})}

    # --- protocol -------------------------------------------------------------------------------

    def begin(self, t_s: float, order: Order) -> None:
        w = self._workers[order.worker.id]
        w.order, w.paused, w.work_s, w.seg_start = order, False, 0.0, t_s
        area_id = order.area_id if isinstance(order, WalkOrder) else order.area.id
        tie_xy, facing = self._tie[area_id]
        cur = self._root_xy(w)
        if isinstance(order, WalkOrder):
            pts = list(order.path)
            if facing is None:  # face along the last leg of the path
                facing = arrival_heading(pts, w.yaw)
            ref = w.skill.library.reference(round(self._areas[area_id].height_m, 3), w.skill.env_config.control_dt)
            goal = placed_qpos(ref, start_time(w.skill, ref), tie_xy, facing)[:2]
            w.facing, w.mode, w.s, w.yield_s = facing, "walk", 0.0, 0.0
            w.path = Polyline.of([tuple(cur), *pts[1:-1], (float(goal[0]), float(goal[1]))])
            return
        area = order.area
        yaw = facing if facing is not None else (w.facing if w.facing is not None else w.yaw)
        job = TieJob.make(w.agent, w.index, w.skill, self._area_index[area.id], (*tie_xy, area.height_m), yaw,
                          area.ties * order.worker.tool.seconds_per_tie)
        nominal = job.ref.duration - job.t_start + job.work_s
        w.timeout_s = max(self.config.timeout_min_s, self.config.timeout_factor * nominal)
        w.job, w.mode, w.ties_done, w.facing = job, "tie", 0, None
        w.hold = None
        world = self._world()
        set_contacts(world, w.index, True, self._contacts)
        job.place(world, self._rng)
        obs_array(world, world.observe(), self._obs)

    def pause(self, t_s: float, worker: str) -> None:
        w = self._workers[worker]
        if w.order is None or w.paused:
            return
        w.paused = True
        if w.mode == "walk" and w.path is not None:
            w.hold = gait_qpos(w.path, w.s, self.config.gait, w.yaw)
        if w.mode == "tie" and w.job is not None:
            self._posture_segment(w, t_s)
            if w.job.state != "recover":
                world = self._world()
                w.hold = world.data.qpos[self._qadr[w.index]].copy()
                set_contacts(world, w.index, False, self._contacts)

    def resume(self, t_s: float, worker: str) -> None:
        w = self._workers[worker]
        if w.order is None or not w.paused:
            return
        w.paused, w.seg_start = False, t_s
        if w.mode == "walk":
            w.hold = None
        if w.mode == "tie" and w.job is not None and w.job.state != "recover" and w.hold is not None:
            world = self._world()
            set_contacts(world, w.index, True, self._contacts)
            world.set_pose(w.agent, w.hold)
            w.hold = None
            w.job.rephase(world)
            obs_array(world, world.observe(), self._obs)

    def advance(self, t_s: float, until_s: float) -> Advance:
        if self._t < t_s - self._dt:  # nothing ran since the scheduler's last step (all idle or paused)
            self._t = t_s
        if not any(w.order is not None and not w.paused for w in self._workers.values()):
            if math.isfinite(until_s):
                self._t = max(self._t, until_s)
            return Advance(until_s)
        while self._t + self._dt <= until_s + 1e-9:
            reports = self._step()
            if reports:
                return Advance(self._t, tuple(reports))
        return Advance(until_s)

    # --- one control step -----------------------------------------------------------------------

    def _step(self) -> list[Report]:
        world, dt = self._world(), self._dt
        ws = list(self._workers.values())
        tying = [w for w in ws if w.mode == "tie" and not w.paused and w.job is not None
                 and w.job.state in ("lower", "tie", "rise")]
        self._apply_pushes(tying)
        actions = batched_actions([w.tie_job() for w in tying], self._obs) if tying else {}
        snap = snapshot(world.data)
        obs, _, _, _, infos = world.step(actions)
        self._t += dt
        t = self._t
        reports: list[Report] = []
        unstable = self._instability(snap, tying)
        refresh = self._step_tying(tying, infos, t, unstable, reports) or unstable is not None
        for w in ws:
            if w.mode == "tie" and not w.paused and w.job is not None and w.job.state == "recover":
                w.work_s += dt
                w.job.recover_left_s -= dt
                if w.job.recover_left_s <= 1e-9:
                    refresh = True
                    reports.append(self._recover(w, t))
        walkers = [w for w in ws if w.mode == "walk" and not w.paused]
        for w in walkers:
            reports.extend(self._walk(w, t))
        for w in ws:
            if w.hold is not None:
                world.set_pose(w.agent, w.hold)
        obs_array(world, world.observe() if refresh else obs, self._obs)
        if self.config.frame_hz > 0:
            self.frames.sample(t, world.data.qpos)
        reports.extend(self._conflicts(t))
        return reports

    def _instability(self, snap: Snapshot, tying: list[_W]) -> Instability | None:
        """After a MuJoCo reset: the culprits, with every other worker put back as before the step."""
        world = self._world()
        found = find_instability(world.data, self._warnings, self._qadr, self._dadr)
        self._warnings = warning_counts(world.data)
        if found is None:
            return None
        if not found.known:  # cannot tell who: every tying worker falls (the others are posed kinematically)
            return found._replace(culprits=frozenset(w.index for w in tying))
        others = [w.index for w in self._workers.values() if w.index not in found.culprits]
        restore(world.model, world.data, snap, others, self._qadr, self._dadr, [b.ctrl for b in world.bodies])
        return found

    def _step_tying(self, tying: list[_W], infos: dict, t: float, unstable: Instability | None,
                    reports: list[Report]) -> bool:
        """Falls, reference clock, progress and completion of the tying workers; True if observations are stale."""
        world, dt = self._world(), self._dt
        refresh = False
        for w in tying:
            w.work_s += dt
            if unstable is not None:  # this step's world readings come from a reset state: skip them
                if w.index in unstable.culprits:
                    reports.append(self._fall(w, t, f"physics unstable ({unstable.kind}; worker reset)"))
                continue
            info = infos[w.agent]
            qpos = world.data.qpos[self._qadr[w.index]]
            fell = not np.all(np.isfinite(qpos)) or any(e["kind"] == "fell" for e in info["events"])
            if fell:
                reports.append(self._fall(w, t, "fell"))
                continue
            for e in info["events"]:
                if e["kind"] == "collision":
                    self._contact(w, e, t, reports)
            job = w.tie_job()
            refresh |= job.after_step(world, dt, bool(info["in_area"]), float(info["progress"]))
            reports.extend(self._progress(w, t))
            if job.state == "done":
                reports.append(self._tie_done(w, t, ""))
            elif job.stall_s >= self.config.stall_s:
                lost = job.stall_s
                reports.append(Report(t, "incident", w.id, w.order, value=lost,
                                      detail=f"stall: hands out of the work area for {lost:.1f} s at progress "
                                             f"{job.progress:.2f}; worker re-positioned at the tie point"))
                job.reseat(world)
                refresh = True
            elif w.work_s >= w.timeout_s:
                reports.append(Report(t, "incident", w.id, w.order,
                                      detail=f"timeout after {w.work_s:.1f} s at progress {job.progress:.2f}"))
                reports.append(self._tie_done(w, t, "timeout"))
        return refresh

    def _apply_pushes(self, tying: list[_W]) -> None:
        world = self._world()
        xfrc = world.data.xfrc_applied
        for w in self._workers.values():
            xfrc[world.bodies[w.index].root_body] = 0.0
        for p in self.config.pushes:
            if p.t_s <= self._t < p.t_s + p.duration_s and p.worker in self._workers:
                w = self._workers[p.worker]
                xfrc[world.bodies[w.index].root_body, 1] = p.force_n

    def _root_xy(self, w: _W) -> np.ndarray:
        return self._world().data.qpos[self._qadr[w.index][:2]].copy()

    # --- walking --------------------------------------------------------------------------------

    def _walk(self, w: _W, t: float) -> list[Report]:
        cfg = self.config
        reports: list[Report] = []
        path = w.walk_path()
        pos = path.at(w.s)
        heading = path.heading(w.s, cfg.gait.lookahead_m, w.yaw)
        blocker = self._yield_to(w, pos, heading)
        if blocker is not None and w.yield_s < cfg.yield_max_s:
            if w.yield_s == 0.0:
                reports.append(Report(t, "conflict", w.id, w.order, value=cfg.yield_m, detail=f"yield:{blocker}",
                                      x=float(pos[0]), y=float(pos[1])))
            w.yield_s += self._dt
        else:
            w.yield_s = 0.0 if blocker is None else w.yield_s
            w.s = min(path.length, w.s + cfg.gait.speed_mps * self._dt)
        q = gait_qpos(path, w.s, cfg.gait, w.yaw)
        w.yaw = path.heading(w.s, cfg.gait.lookahead_m, w.yaw)
        self._world().set_pose(w.agent, q)
        w.work_s += self._dt
        if w.s >= path.length - 1e-9:
            end = q.copy()
            end[7:] = 0.0
            end[2] = standing_qpos(0.0, 0.0, 0.0, np.zeros(28))[2]
            w.hold, w.mode = end, "idle"
            order, w.order = w.order, None
            reports.append(Report(t, "done", w.id, order, detail=self.walk_label))
        else:
            w.hold = None
        return reports

    def _yield_to(self, w: _W, pos: np.ndarray, heading: float) -> str | None:
        """The walker with priority (lower index) that ``w`` must wait for, or None."""
        hx, hy = math.cos(heading), math.sin(heading)
        for o in self._workers.values():
            if o is w or o.mode != "walk" or o.paused or o.index > w.index:
                continue
            d = self._root_xy(o) - pos
            dist = float(np.hypot(d[0], d[1]))
            if dist < self.config.yield_m and (d[0] * hx + d[1] * hy) > 0.5 * dist:
                return o.id
        return None

    # --- tying ----------------------------------------------------------------------------------

    def _progress(self, w: _W, t: float) -> list[Report]:
        order, job = w.tie_order(), w.tie_job()
        ties = order.area.ties
        k = min(ties, int(math.floor(job.progress * ties + 1e-9)))
        out = []
        if k > w.ties_done:
            w.ties_done = k
            out.append(Report(t, "progress", w.id, order, value=job.progress, detail=f"ties {k}/{ties}"))
        return out

    def _tie_done(self, w: _W, t: float, why: str) -> Report:
        job, world = w.tie_job(), self._world()
        self._posture_segment(w, t)
        timing = TaskTiming(0.0, job.phase_s["lower"], job.phase_s["tie"], job.phase_s["rise"])
        world.unassign(w.agent)
        w.hold = world.data.qpos[self._qadr[w.index]].copy()
        w.hold[7:] = 0.0
        w.hold[2] = standing_qpos(0.0, 0.0, 0.0, np.zeros(28))[2]
        w.hold[3:7] = standing_qpos(0.0, 0.0, _yaw_of(w.hold[3:7]), np.zeros(28))[3:7]
        w.yaw = _yaw_of(w.hold[3:7])
        set_contacts(world, w.index, False, self._contacts)
        order, w.order, w.mode, w.job = w.order, None, "idle", None
        return Report(t, "done", w.id, order, timing=timing, detail=why)

    def _fall(self, w: _W, t: float, why: str) -> Report:
        job = w.tie_job()
        job.state, job.falls = "recover", job.falls + 1
        job.recover_left_s = self.config.recovery_s
        w.fell_at = t
        x, y = (float(v) for v in self._root_xy(w))
        if not (math.isfinite(x) and math.isfinite(y)) or why.startswith("physics unstable"):
            x, y = float(job.tie_xy[0]), float(job.tie_xy[1])  # the state was reset: log where it worked
        set_contacts(self._world(), w.index, False, self._contacts)
        q = placed_qpos(job.ref, float(job.ref.phase_times[0]), job.tie_xy, job.yaw)
        if not np.all(np.isfinite(q)):
            q = standing_qpos(job.tie_xy[0], job.tie_xy[1], job.yaw, np.zeros(28))
        w.hold = q
        # value NaN: the lost time is the span until the "recovered" report (site_abs.metrics reads it so).
        return Report(t, "incident", w.id, w.order, detail=f"{why} at progress {job.progress:.2f}", x=x, y=y)

    def _recover(self, w: _W, t: float) -> Report:
        job, world = w.tie_job(), self._world()
        w.hold = None
        set_contacts(world, w.index, True, self._contacts)
        job.place(world, self._rng)
        job.state = "lower"
        lost = t - w.fell_at
        return Report(t, "recovered", w.id, w.order, value=lost,
                      detail=f"reset to the standing start pose after {lost:.1f} s; tie resumed at progress "
                             f"{job.progress:.2f} (fall {job.falls})")

    def _posture_segment(self, w: _W, t: float) -> None:
        job = w.tie_job()
        acc = job.segment
        if acc.steps and t > w.seg_start:
            g20, g60, knee = acc.shares()
            area = w.tie_order().area
            self.postures.append(PostureExposure(w.id, area.id, area.height_m, w.seg_start, t, g20, g60, knee))
        job.segment = type(acc)()

    # --- conflicts ------------------------------------------------------------------------------

    def _contact(self, w: _W, e: dict, t: float, reports: list[Report]) -> None:
        other = next((o for o in self._workers.values() if o.agent == e["other"]), None)
        if other is None:
            return
        lo, hi = sorted((w.id, other.id))
        key = (lo, hi)
        if key not in self._touch:
            self._touch.add(key)
            reports.append(Report(t, "conflict", w.id, w.order, value=float(e["force"]), detail=f"contact:{other.id}"))

    def _conflicts(self, t: float) -> list[Report]:
        ws = list(self._workers.values())
        xy = {w.id: self._root_xy(w) for w in ws}
        out: list[Report] = []
        cfg = self.config
        for i, a in enumerate(ws):
            for b in ws[i + 1:]:
                d = float(np.hypot(*(xy[a.id] - xy[b.id])))
                key = (a.id, b.id)
                if d < cfg.conflict_m and key not in self._near:
                    self._near.add(key)
                    out.append(Report(t, "conflict", a.id, a.order, value=d, detail=f"near:{b.id}",
                                      x=float(xy[a.id][0]), y=float(xy[a.id][1])))
                elif d > cfg.conflict_m + 0.1:
                    self._near.discard(key)
                    self._touch.discard(key)
        for w in ws:
            area = w.order.area_id if isinstance(w.order, WalkOrder) else (
                w.order.area.id if isinstance(w.order, TieOrder) else None)
            if area is None:
                continue
            tx, ty = self._tie[area][0]
            for o in ws:
                if o is w:
                    continue
                d = float(math.hypot(xy[o.id][0] - tx, xy[o.id][1] - ty))
                key = (area, o.id)
                if d < cfg.block_m and key not in self._blocked:
                    self._blocked.add(key)
                    out.append(Report(t, "conflict", w.id, w.order, value=d, detail=f"blocked:{area} by {o.id}"))
                elif d > cfg.block_m + 0.1:
                    self._blocked.discard(key)
        return out


def _yaw_of(quat: np.ndarray) -> float:
    w, x, y, z = (float(v) for v in quat)
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
