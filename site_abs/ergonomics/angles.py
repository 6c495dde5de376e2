"""Posture angles of the humanoid worker (``workers/assets/humanoid.xml``) per frame, for the ergonomic
methods of this package.

Forward kinematics (``mujoco.mj_kinematics``) of each frame gives the body frames; the angles are then
computed for all frames at once. Frames: world z up; the heading (forward) is the pelvis x axis projected
on the floor, left is z × forward.

Trunk flexion is the project's definition (``site_abs.executors.physics.tying.posture``,
``site_abs.calibration.fit.clip_posture_series``): the angle of the vector from the ``root`` site (pelvis)
to the ``chest`` site from the vertical, >= 0. The methods also need its parts: the sagittal component
(signed, extension negative), the side bend, and the twist of the chest relative to the pelvis.

Wrist: the body has one wrist hinge per hand (``wrist_l``/``wrist_r``, flexion/extension), so wrist
flexion is measured; it has no radial/ulnar deviation and no forearm pronation/supination, so the
methods' "wrist deviated" is always False and RULA's wrist twist is the mid-range score 1
(:mod:`site_abs.ergonomics.score`). The shoulder girdle has no joint either (a raised shoulder is never
seen) and there are no seats (sitting is never seen).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import mujoco
import numpy as np

from workers.body import JOINT_NAMES, BodyIndex
from workers.errors import ConfigError
from workers.motion import Clip, default_model

SIDES = ("l", "r")


@dataclass(frozen=True)
class AngleConfig:
    """How support and walking are read from kinematics alone (no contact forces)."""

    floor_z: float = 0.0  # height of the floor under the worker [m]
    foot_contact_m: float = 0.03  # a foot bears weight when its sole's lowest point is within this of the floor [m]
    knee_contact_m: float = 0.10  # a knee is on the floor when the knee site is within this of the floor [m]
    walking_speed_mps: float = 0.3  # horizontal pelvis speed above which the worker counts as walking [m/s]

    def __post_init__(self) -> None:
        for name in ("foot_contact_m", "knee_contact_m", "walking_speed_mps"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ConfigError(f"AngleConfig.{name} must be a positive number, got {v}")


class PostureAngles(NamedTuple):
    """Posture of one worker over ``T`` frames. Angles [deg]; ``(T, 2)`` arrays are [left, right]."""

    trunk_flexion: np.ndarray  # (T,) pelvis->chest vector from the vertical, >= 0 (project definition)
    trunk_sagittal: np.ndarray  # (T,) sagittal component of that vector, forward +, backward -
    trunk_side_bend: np.ndarray  # (T,) lateral component, toward the left +
    trunk_twist: np.ndarray  # (T,) axial rotation of the chest relative to the pelvis, toward the left +
    neck_flexion: np.ndarray  # (T,) head relative to the trunk, sagittal, forward +
    neck_side_bend: np.ndarray  # (T,) head relative to the trunk, lateral, toward the left +
    neck_twist: np.ndarray  # (T,) axial rotation of the head relative to the trunk
    head_inclination: np.ndarray  # (T,) head axis from the vertical, sagittal, forward + (ISO 11226)
    upper_arm_flexion: np.ndarray  # (T, 2) upper arm from the trunk's downward axis, negative when behind
    upper_arm_abduction: np.ndarray  # (T, 2) upper arm out of the trunk's sagittal plane, outward +
    upper_arm_elevation: np.ndarray  # (T, 2) upper arm from the downward vertical (ISO 11226)
    upper_arm_retroflexion: np.ndarray  # (T, 2) how far the upper arm points behind the trunk, >= 0
    elbow_flexion: np.ndarray  # (T, 2) elbow joint angle, 0 = straight
    wrist_flexion: np.ndarray  # (T, 2) wrist joint angle, flexion +
    knee_flexion: np.ndarray  # (T, 2) knee joint angle, 0 = straight
    hand_lateral: np.ndarray  # (T, 2) hand's distance outward from the trunk midline [m] (< 0: across it)
    arm_above_shoulder: np.ndarray  # (T, 2) bool, elbow at or above shoulder height
    foot_down: np.ndarray  # (T, 2) bool, foot bearing weight (sole on the floor)
    knee_down: np.ndarray  # (T, 2) bool, knee on the floor
    walking: np.ndarray  # (T,) bool, pelvis moving faster than AngleConfig.walking_speed_mps

    @property
    def num_frames(self) -> int:
        return int(self.trunk_flexion.shape[0])

    @property
    def kneeling(self) -> np.ndarray:
        """(T,) bool, one or both knees on the floor."""
        return np.asarray(self.knee_down.any(axis=1))

    @property
    def leg_bears_weight(self) -> np.ndarray:
        """(T, 2) bool, the leg rests on the floor by its foot or its knee."""
        return np.asarray(self.foot_down | self.knee_down)


@dataclass(frozen=True)
class _Ids:
    pelvis: int
    torso: int
    head: int
    upper_arm: tuple[int, int]
    lower_arm: tuple[int, int]
    chest: int  # site
    root: int  # site
    hand: tuple[int, int]  # sites
    knee: tuple[int, int]  # sites
    foot_geoms: np.ndarray  # (2,) box geoms of the feet
    foot_size: np.ndarray  # (2, 3) their half-sizes [m]
    q_all: np.ndarray  # (6,) qpos addresses of elbow l/r, wrist l/r, knee l/r

    @staticmethod
    def of(model: mujoco.MjModel, idx: BodyIndex) -> _Ids:
        p = idx.prefix

        def body(n: str) -> int:
            return int(model.body(p + n).id)

        def q(n: str) -> np.ndarray:
            return np.array([idx.qpos_joints[JOINT_NAMES.index(f"{n}_{s}")] for s in SIDES], dtype=np.int64)

        feet = np.array([model.geom(p + "foot_l").id, model.geom(p + "foot_r").id], dtype=np.int64)
        if not np.all(model.geom_type[feet] == mujoco.mjtGeom.mjGEOM_BOX):
            raise ConfigError(f"the feet of worker '{p}' must be box geoms (workers/assets/humanoid.xml) to read "
                              "ground support; found other geom types")
        return _Ids(
            pelvis=idx.root_body, torso=body("torso"), head=body("head"),
            upper_arm=(body("upper_arm_l"), body("upper_arm_r")), lower_arm=(body("lower_arm_l"), body("lower_arm_r")),
            chest=idx.sites["chest"], root=idx.sites["root"], hand=(idx.sites["hand_l"], idx.sites["hand_r"]),
            knee=(idx.sites["knee_l"], idx.sites["knee_r"]),
            foot_geoms=feet, foot_size=np.array(model.geom_size[feet]),
            q_all=np.concatenate([q("elbow"), q("wrist"), q("knee")]),
        )


class _Frames(NamedTuple):
    """Raw kinematics of T frames."""

    rot_pelvis: np.ndarray  # (T, 3, 3)
    rot_torso: np.ndarray  # (T, 3, 3)
    rot_head: np.ndarray  # (T, 3, 3)
    torso_pos: np.ndarray  # (T, 3)
    chest: np.ndarray  # (T, 3)
    root: np.ndarray  # (T, 3)
    shoulder: np.ndarray  # (T, 2, 3)
    elbow: np.ndarray  # (T, 2, 3)
    hand: np.ndarray  # (T, 2, 3)
    knee_z: np.ndarray  # (T, 2)
    foot_low_z: np.ndarray  # (T, 2)
    joints: np.ndarray  # (T, 6): elbow l/r, wrist l/r, knee l/r [rad]


class _Recorder:
    """Copies the rows of one worker's frames out of ``data`` frame by frame (views fetched once)."""

    def __init__(self, data: mujoco.MjData, ids: _Ids, t: int) -> None:
        self.ids = ids
        self.views = (data.xmat, data.xpos, data.site_xpos, data.geom_xpos, data.geom_xmat, data.qpos)
        self.bodies = np.array([ids.pelvis, ids.torso, ids.head, *ids.upper_arm, *ids.lower_arm], dtype=np.int64)
        self.sites = np.array([ids.chest, ids.root, *ids.hand, *ids.knee], dtype=np.int64)
        self.mat = np.empty((t, 7, 9))
        self.pos = np.empty((t, 7, 3))
        self.site = np.empty((t, 6, 3))
        self.gpos = np.empty((t, 2, 3))
        self.gmat = np.empty((t, 2, 9))
        self.joints = np.empty((t, 6))

    def record(self, k: int) -> None:
        xmat, xpos, site, gpos, gmat, qpos = self.views
        np.take(xmat, self.bodies, axis=0, out=self.mat[k])
        np.take(xpos, self.bodies, axis=0, out=self.pos[k])
        np.take(site, self.sites, axis=0, out=self.site[k])
        np.take(gpos, self.ids.foot_geoms, axis=0, out=self.gpos[k])
        np.take(gmat, self.ids.foot_geoms, axis=0, out=self.gmat[k])
        np.take(qpos, self.ids.q_all, out=self.joints[k])

    def frames(self) -> _Frames:
        return _frames_of(self.ids, self.mat, self.pos, self.site, self.gpos, self.gmat, self.joints)


def _frames_of(ids: _Ids, mat9: np.ndarray, pos: np.ndarray, site: np.ndarray, gpos: np.ndarray,
               gmat: np.ndarray, joints: np.ndarray) -> _Frames:
    """Recorded rows (T leading) as frames; the foot soles' lowest z is that of a box (the foot geoms are
    boxes), as :func:`workers.motion.kinematics.geom_lowest_z` computes it: centre z - sum_j |R_zj| half-size_j."""
    t = mat9.shape[0]
    mat = mat9.reshape(t, 7, 3, 3)
    low = gpos[..., 2] - np.einsum("tsj,sj->ts", np.abs(gmat.reshape(t, 2, 3, 3)[:, :, 2, :]), ids.foot_size)
    return _Frames(rot_pelvis=mat[:, 0], rot_torso=mat[:, 1], rot_head=mat[:, 2], torso_pos=pos[:, 1],
                   chest=site[:, 0], root=site[:, 1], shoulder=pos[:, 3:5], elbow=pos[:, 5:7], hand=site[:, 2:4],
                   knee_z=site[:, 4:6, 2], foot_low_z=low, joints=joints)


def _deg(x: np.ndarray) -> np.ndarray:
    return np.degrees(x)


def _twist_z(rel: np.ndarray) -> np.ndarray:
    """Twist angle [deg] about the local z axis of relative rotations (T, 3, 3) (swing-twist split)."""
    r = rel
    return _deg(2.0 * np.arctan2(r[:, 1, 0] - r[:, 0, 1], 1.0 + r[:, 0, 0] + r[:, 1, 1] + r[:, 2, 2]))


def _heading(rot_pelvis: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Horizontal forward, left and up unit vectors (T, 3) from the pelvis orientation."""
    fwd = rot_pelvis[:, :, 0].copy()
    fwd[:, 2] = 0.0
    n = np.linalg.norm(fwd, axis=1, keepdims=True)
    # A pelvis pitched to vertical has no horizontal x axis; its -z axis then points forward.
    alt = -rot_pelvis[:, :, 2].copy()
    alt[:, 2] = 0.0
    fwd = np.where(n > 1e-6, fwd / np.maximum(n, 1e-12), alt / np.maximum(np.linalg.norm(alt, axis=1, keepdims=True), 1e-12))
    up = np.broadcast_to(np.array([0.0, 0.0, 1.0]), fwd.shape)
    return fwd, np.cross(up, fwd), up


def _angles(f: _Frames, walking: np.ndarray, cfg: AngleConfig) -> PostureAngles:
    fwd, left, up = _heading(f.rot_pelvis)
    v = f.chest - f.root
    vf, vl, vz = (np.einsum("ti,ti->t", v, e) for e in (fwd, left, up))
    trunk_flex = _deg(np.arctan2(np.hypot(v[:, 0], v[:, 1]), v[:, 2]))
    rel_trunk = np.einsum("tji,tjk->tik", f.rot_pelvis, f.rot_torso)
    rel_head = np.einsum("tji,tjk->tik", f.rot_torso, f.rot_head)
    h = rel_head[:, :, 2]  # head axis in the torso frame
    hz = f.rot_head[:, :, 2]  # head axis in the world
    head_incl = _deg(np.arctan2(np.einsum("ti,ti->t", hz, fwd), hz[:, 2]))
    # Upper arm (shoulder -> elbow) and hand, in the torso frame.
    u = f.elbow - f.shoulder
    u = u / np.maximum(np.linalg.norm(u, axis=2, keepdims=True), 1e-12)
    ut = np.einsum("tji,tsj->tsi", f.rot_torso, u)
    out_sign = np.array([1.0, -1.0])  # outward is +y for the left arm, -y for the right
    elev_trunk = _deg(np.arccos(np.clip(-ut[..., 2], -1.0, 1.0)))
    behind = (ut[..., 0] < 0) & (ut[..., 2] < 0) & (np.abs(ut[..., 0]) >= np.abs(ut[..., 1]))
    retro = np.where((ut[..., 0] < 0) & (ut[..., 2] < 0), _deg(np.arctan2(-ut[..., 0], -ut[..., 2])), 0.0)
    hand_t = np.einsum("tji,tsj->tsi", f.rot_torso, f.hand - f.torso_pos[:, None, :])
    j = _deg(f.joints)
    return PostureAngles(
        trunk_flexion=trunk_flex,
        trunk_sagittal=_deg(np.arctan2(vf, vz)),
        trunk_side_bend=_deg(np.arctan2(vl, np.hypot(vf, vz))),
        trunk_twist=_twist_z(rel_trunk),
        neck_flexion=_deg(np.arctan2(h[:, 0], h[:, 2])),
        neck_side_bend=_deg(np.arctan2(h[:, 1], np.hypot(h[:, 0], h[:, 2]))),
        neck_twist=_twist_z(rel_head),
        head_inclination=head_incl,
        upper_arm_flexion=np.where(behind, -elev_trunk, elev_trunk),
        upper_arm_abduction=_deg(np.arcsin(np.clip(ut[..., 1] * out_sign, -1.0, 1.0))),
        upper_arm_elevation=_deg(np.arccos(np.clip(-u[..., 2], -1.0, 1.0))),
        upper_arm_retroflexion=retro,
        elbow_flexion=j[:, 0:2],
        wrist_flexion=j[:, 2:4],
        knee_flexion=j[:, 4:6],
        hand_lateral=hand_t[..., 1] * out_sign,
        arm_above_shoulder=f.elbow[..., 2] >= f.shoulder[..., 2],
        foot_down=f.foot_low_z <= cfg.floor_z + cfg.foot_contact_m,
        knee_down=f.knee_z <= cfg.floor_z + cfg.knee_contact_m,
        walking=walking,
    )


def angles_from_qpos(qpos: np.ndarray, fps: float, model: mujoco.MjModel | None = None,
                     index: BodyIndex | None = None, cfg: AngleConfig | None = None) -> PostureAngles:
    """Posture angles of one worker from a (T, nq) ``qpos`` series of ``model`` sampled at ``fps`` [1/s].

    ``model`` defaults to the single-worker model (``qpos`` rows are then the clip layout: root position,
    root quaternion w x y z, the 28 hinges in ``JOINT_NAMES`` order); pass a composed world's model and the
    worker's :class:`~workers.body.BodyIndex` to measure one worker of many.
    """
    model = default_model() if model is None else model
    idx = BodyIndex.from_model(model) if index is None else index
    cfg = AngleConfig() if cfg is None else cfg
    q = np.asarray(qpos, dtype=np.float64)
    if q.ndim != 2 or q.shape[1] != model.nq or q.shape[0] < 1:
        raise ConfigError(f"qpos must have shape (T >= 1, nq={model.nq}) for this model, got {q.shape}")
    if not np.all(np.isfinite(q)):
        raise ConfigError("qpos contains NaN or infinite values; pass finite generalised coordinates")
    if not (np.isfinite(fps) and fps > 0):
        raise ConfigError(f"fps must be a positive number of frames per second, got {fps}")
    data = mujoco.MjData(model)
    rec = _Recorder(data, _Ids.of(model, idx), q.shape[0])
    qv = data.qpos
    for k in range(q.shape[0]):
        qv[:] = q[k]
        mujoco.mj_kinematics(model, data)
        rec.record(k)
    root_xy = q[:, idx.qpos_root:idx.qpos_root + 2]
    speed = (np.linalg.norm(np.gradient(root_xy, 1.0 / fps, axis=0), axis=1) if q.shape[0] > 1
             else np.zeros(1))
    return _angles(rec.frames(), speed > cfg.walking_speed_mps, cfg)


def angles_from_clip(clip: Clip, cfg: AngleConfig | None = None) -> PostureAngles:
    """Posture angles of every frame of a single-worker clip (at the clip's frame rate)."""
    return angles_from_qpos(clip.qpos, clip.meta.fps, cfg=cfg)


def angles_from_data(model: mujoco.MjModel, data: mujoco.MjData, index: BodyIndex,
                     cfg: AngleConfig | None = None) -> PostureAngles:
    """Posture angles (T = 1) of one worker in the current state of ``data`` (after ``mj_kinematics`` or a
    step); walking is read from the root's linear velocity in ``data.qvel``."""
    sampler = PostureSampler(model, index, cfg)
    return sampler.angles([sampler.frame(data)])


class PostureFrame(NamedTuple):
    """One worker's raw kinematics in one state (what :func:`_angles` needs), copied out of ``data``."""

    mat: np.ndarray  # (7, 9) pelvis, torso, head, upper arms, lower arms: orientations
    pos: np.ndarray  # (7, 3) their positions
    site: np.ndarray  # (6, 3) chest, root, hands, knees
    gpos: np.ndarray  # (2, 3) foot geoms' centres
    gmat: np.ndarray  # (2, 9) foot geoms' orientations
    joints: np.ndarray  # (6,) elbow l/r, wrist l/r, knee l/r [rad]
    walking: bool


class PostureSampler:
    """Posture frames of one worker of ``model``, taken now and turned into angles later, many at once.

    :meth:`frame` only copies rows out of ``data`` (a few µs); :meth:`angles` computes the angles of a list
    of frames in one vectorised pass, bit for bit what :func:`angles_from_data` gives frame by frame
    (``tests/test_ergonomics.py``). The physics executor samples a tying worker's posture every 0.2 s and
    scores the samples once per segment.
    """

    def __init__(self, model: mujoco.MjModel, index: BodyIndex, cfg: AngleConfig | None = None) -> None:
        self.cfg = AngleConfig() if cfg is None else cfg
        self.ids = _Ids.of(model, index)
        self._v = (index.qvel_root, index.qvel_root + 2)
        self._bodies = np.array([self.ids.pelvis, self.ids.torso, self.ids.head, *self.ids.upper_arm,
                                 *self.ids.lower_arm], dtype=np.int64)
        self._sites = np.array([self.ids.chest, self.ids.root, *self.ids.hand, *self.ids.knee], dtype=np.int64)

    def frame(self, data: mujoco.MjData) -> PostureFrame:
        """The current state of ``data`` (kinematics up to date)."""
        ids, (v0, v1) = self.ids, self._v
        speed = float(np.hypot(*data.qvel[v0:v1]))
        return PostureFrame(data.xmat[self._bodies], data.xpos[self._bodies], data.site_xpos[self._sites],
                            data.geom_xpos[ids.foot_geoms], data.geom_xmat[ids.foot_geoms],
                            data.qpos[ids.q_all], speed > self.cfg.walking_speed_mps)

    def angles(self, frames: list[PostureFrame]) -> PostureAngles:
        """Posture angles of ``frames`` (T = len(frames)), in order."""
        if not frames:
            raise ConfigError("PostureSampler.angles needs at least one frame")
        rows = (np.stack([f[k] for f in frames]) for k in range(6))
        return _angles(_frames_of(self.ids, *rows), np.array([f.walking for f in frames]), self.cfg)


def stack_angles(parts: list[PostureAngles]) -> PostureAngles:
    """Frames of several :class:`PostureAngles` (e.g. one per control step from :func:`angles_from_data`)
    concatenated in order into one series."""
    if not parts:
        raise ConfigError("stack_angles needs at least one PostureAngles to concatenate")
    return PostureAngles(*(np.concatenate(field, axis=0) for field in zip(*parts, strict=True)))
