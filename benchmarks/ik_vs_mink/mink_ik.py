"""A mink-based drop-in for ``workers.motion.ik.IKSolver`` (benchmark only; needs mink 1.3.0, see README).

``MinkSolver.solve(data, tasks)`` takes the *same* task objects the demonstrator builds
(``workers.motion.ik`` PointTask / OrientationTask / ComTask / PostureTask / JointFloorTask), maps them
onto mink tasks and iterates mink's QP step (``mink.solve_ik``) with a ``mink.ConfigurationLimit`` for
the joint ranges.

Weight mapping (ours -> mink)::

    ours minimises   Σ_i w_i ‖J_i dq − e_i‖² + λ ‖dq‖²
    mink minimises   ½ Σ_i ‖c_i ⊙ (J_i dq + e_i)‖² + ½ damping ‖dq‖²
    so  c_i = sqrt(w_i) (per axis or dof)  and  damping = λ  give the same minimiser.

- PointTask + OrientationTask on a foot -> one ``mink.FrameTask`` on the foot site (the sole centre).
- PointTask on a hand -> ``mink.FrameTask`` on the hand site, orientation cost 0.
- OrientationTask on the pelvis -> ``mink.FrameTask`` on the pelvis body, position cost 0.
- ComTask (xy) -> ``mink.ComTask``, cost (sqrt(w), sqrt(w), 0).
- PostureTask (per-joint weights) -> ``mink.PostureTask``, cost[hinge dof] = sqrt(w · w_j), free dofs 0.
- PointTask with a world-axis mask (pelvis z) -> :class:`WorldPointTask`: ``mink.FrameTask``'s cost is
  per *local* axis, so it cannot mask world z on a pitched pelvis.
- JointFloorTask (soft knee floor) -> :class:`JointFloorTask` (same one-sided residual), or with
  ``MinkVariant.floor_as_limit`` the hard :class:`JointFloorLimit`.
- Joint ranges -> ``mink.ConfigurationLimit`` (a hard inequality in the QP).

Loops (``MinkVariant.loop``): "plain" is the mink way (``dq = solve_ik(...)``; integrate; stop after
``max_iters`` or when max|dq| < ``min_step``; no line search, no step cap); "guarded" keeps our outer
loop (step scaled to max|dq| <= ``max_step``, up to ``max_backtracks`` halvings when the weighted cost
rises) and only replaces our active-set DLS step by mink's QP step.
"""

from __future__ import annotations

from dataclasses import dataclass

import mink
import mujoco
import numpy as np
from variants import VARIANTS, MinkVariant

from workers.body import BodyIndex
from workers.motion import ik as ours

__all__ = ["VARIANTS", "JointFloorLimit", "JointFloorTask", "MinkSolver", "MinkVariant", "WorldPointTask"]


class WorldPointTask(mink.Task):
    """A body point to a world target on selected *world* axes (``mink.FrameTask`` masks local axes)."""

    def __init__(self, model: mujoco.MjModel, body: int, lm_damping: float = 0.0) -> None:
        super().__init__(cost=np.zeros(3), lm_damping=lm_damping)
        self.k = 3
        self.body = body
        self.offset = np.zeros(3)  # (3,) point in the body frame [m]
        self.target = np.zeros(3)  # (3,) world target [m]
        self._jac = np.zeros((3, model.nv))

    def _point(self, conf: mink.Configuration) -> np.ndarray:
        d = conf.data
        return d.xpos[self.body] + d.xmat[self.body].reshape(3, 3) @ self.offset

    def compute_error(self, configuration: mink.Configuration) -> np.ndarray:
        """Point minus target, (3,) [m] (mink's sign convention)."""
        return self._point(configuration) - self.target

    def compute_jacobian(self, configuration: mink.Configuration) -> np.ndarray:
        """Translational Jacobian of the point, (3, nv)."""
        mujoco.mj_jac(configuration.model, configuration.data, self._jac, None, self._point(configuration), self.body)
        return self._jac.copy()


class JointFloorTask(mink.Task):
    """Soft one-sided lower bound on some hinges: residual ``min(0, q − floor)`` per joint."""

    def __init__(self, model: mujoco.MjModel, qpos_adr: np.ndarray, dof_adr: np.ndarray) -> None:
        super().__init__(cost=np.zeros(len(qpos_adr)))
        self.k = len(qpos_adr)
        self.qpos_adr, self.dof_adr, self.nv = qpos_adr, dof_adr, model.nv
        self.floor = np.zeros(self.k)  # (k,) soft lower bounds [rad]

    def compute_error(self, configuration: mink.Configuration) -> np.ndarray:
        """(k,) [rad], zero where the hinge is above its floor."""
        q = configuration.data.qpos[self.qpos_adr]
        return np.where(q < self.floor, q - self.floor, 0.0)

    def compute_jacobian(self, configuration: mink.Configuration) -> np.ndarray:
        """(k, nv): a one on the hinge's dof where it is below its floor."""
        q = configuration.data.qpos[self.qpos_adr]
        jac = np.zeros((self.k, self.nv))
        jac[np.arange(self.k), self.dof_adr] = (q < self.floor).astype(float)
        return jac


class JointFloorLimit(mink.Limit):
    """Hard knee floor: ``−dq_j <= gain (q_j − floor_j)``, like ``mink.ConfigurationLimit``'s lower bound."""

    def __init__(self, model: mujoco.MjModel, gain: float = 0.95) -> None:
        self.nv, self.gain = model.nv, gain
        self.qpos_adr = np.zeros(0, dtype=int)
        self.dof_adr = np.zeros(0, dtype=int)
        self.floor = np.zeros(0)  # (k,) lower bounds [rad]; empty: inactive

    def compute_qp_inequalities(self, configuration: mink.Configuration, dt: float) -> mink.Constraint:
        """``G dq <= h`` rows for the floors above zero (inactive when there are none)."""
        if len(self.floor) == 0 or not np.any(self.floor > 0):
            return mink.Constraint()
        g = np.zeros((len(self.floor), self.nv))
        g[np.arange(len(self.floor)), self.dof_adr] = -1.0
        q = configuration.data.qpos[self.qpos_adr]
        return mink.Constraint(G=g, h=self.gain * (q - self.floor))


@dataclass
class _FrameParts:
    """The full-mask point and orientation tasks of one body, merged into one ``mink.FrameTask``."""

    pos: ours.PointTask | None = None
    rot: ours.OrientationTask | None = None


class MinkSolver:
    """Same interface as ``workers.motion.ik.IKSolver``: ``solve(data, tasks) -> IKResult`` and ``clamp``."""

    def __init__(
        self,
        model: mujoco.MjModel,
        idx: BodyIndex,
        config: ours.IKConfig | None = None,
        variant: MinkVariant | None = None,
    ) -> None:
        self.model, self.idx = model, idx
        self.config = ours.IKConfig() if config is None else config
        self.variant = VARIANTS["mink"] if variant is None else variant
        self._ours = ours.IKSolver(model, idx, self.config)  # clamp() and evaluate(): identical accounting
        self.conf = mink.Configuration(model)
        self.limits: list[mink.Limit] = [mink.ConfigurationLimit(model)]
        cap = self.variant.velocity_cap
        if cap is not None:
            hinges = {
                model.joint(j).name: cap for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE
            }
            self.limits += [mink.VelocityLimit(model, hinges), mink.FreeJointVelocityLimit(model, cap, cap)]
        self._floor_limit = JointFloorLimit(model)
        if self.variant.floor_as_limit:
            self.limits.append(self._floor_limit)
        # Feet and hand point tasks sit on the sole and hand sites: find the site by (body, offset).
        self._sites = {
            (int(model.site_bodyid[s]), tuple(np.round(model.site_pos[s], 9))): s for s in range(model.nsite)
        }
        self._frames: dict[tuple[str, int], mink.FrameTask] = {}
        self._world_points: dict[int, WorldPointTask] = {}
        self._floors: dict[tuple[int, ...], JointFloorTask] = {}
        self._com: mink.ComTask | None = None
        self._posture: mink.PostureTask | None = None

    def clamp(self, data: mujoco.MjData) -> None:
        """Our clamp: hinges into their ranges, unit root quaternion."""
        self._ours.clamp(data)

    # --- task mapping ---------------------------------------------------------------------------
    def mink_tasks(self, data: mujoco.MjData, tasks: list[ours.Task]) -> list[mink.Task]:
        """The mink tasks for our ``tasks`` at the kinematics in ``data`` (the knee floor may become a limit)."""
        self._floor_limit.floor = np.zeros(0)
        out: list[mink.Task] = []
        frames: dict[int, _FrameParts] = {}
        for t in tasks:
            if isinstance(t, ours.PointTask) and all(t.mask):
                frames.setdefault(t.body, _FrameParts()).pos = t
            elif isinstance(t, ours.OrientationTask) and all(t.mask):
                frames.setdefault(t.body, _FrameParts()).rot = t
            else:
                mt = self._map_task(data, t)
                if mt is not None:
                    out.append(mt)
        out += [self._frame_task(data, body, parts) for body, parts in frames.items()]
        return out

    def _map_task(self, data: mujoco.MjData, t: ours.Task) -> mink.Task | None:
        """Every task but the full-mask point/orientation ones; None where it became a limit."""
        if isinstance(t, ours.PointTask):
            return self._world_point(t)
        if isinstance(t, ours.ComTask):
            if self._com is None:
                self._com = mink.ComTask(cost=np.zeros(3), lm_damping=self.variant.lm_damping)
            self._com.set_cost(np.sqrt(t.weight) * np.asarray(t.mask, dtype=float))
            self._com.set_target(np.asarray(t.target, dtype=float))
            return self._com
        if isinstance(t, ours.PostureTask):
            return self._posture_task(data, t)
        if isinstance(t, ours.JointFloorTask):
            return self._floor_task(t)
        raise TypeError(f"MinkSolver has no mink mapping for {type(t).__name__}")

    def _world_point(self, t: ours.PointTask) -> WorldPointTask:
        mt = self._world_points.get(t.body)
        if mt is None:
            mt = self._world_points[t.body] = WorldPointTask(self.model, t.body, self.variant.lm_damping)
        mt.offset = np.asarray(t.offset, dtype=float)
        mt.cost[:] = np.sqrt(t.weight) * np.asarray(t.mask, dtype=float)
        mt.target = np.asarray(t.target, dtype=float).copy()
        return mt

    def _posture_task(self, data: mujoco.MjData, t: ours.PostureTask) -> mink.PostureTask:
        m = self.model
        if self._posture is None:
            self._posture = mink.PostureTask(m, cost=np.zeros(m.nv))
        cost = np.zeros(m.nv)
        jw = np.ones(len(self.idx.qvel_joints)) if t.joint_weights is None else np.asarray(t.joint_weights)
        cost[self.idx.qvel_joints] = np.sqrt(t.weight * jw)
        self._posture.set_cost(cost)
        q = data.qpos.copy()
        q[self.idx.qpos_joints] = t.target
        self._posture.set_target(q)
        return self._posture

    def _floor_task(self, t: ours.JointFloorTask) -> JointFloorTask | None:
        qpos_adr, dof_adr = self.idx.qpos_joints[t.joints], self.idx.qvel_joints[t.joints]
        if self.variant.floor_as_limit:
            lim = self._floor_limit
            lim.qpos_adr, lim.dof_adr, lim.floor = qpos_adr, dof_adr, np.asarray(t.floor, dtype=float).copy()
            return None
        key = tuple(int(a) for a in qpos_adr)
        mt = self._floors.get(key)
        if mt is None:
            mt = self._floors[key] = JointFloorTask(self.model, qpos_adr, dof_adr)
        mt.cost[:] = np.sqrt(t.weight)
        mt.floor = np.asarray(t.floor, dtype=float).copy()
        return mt

    def _frame_task(self, data: mujoco.MjData, body: int, parts: _FrameParts) -> mink.FrameTask:
        """One FrameTask on the point task's site (or on the body when there is only an orientation)."""
        pos, rot = parts.pos, parts.rot
        site_rot = np.eye(3)
        key: tuple[str, int] = ("body", body)
        if pos is not None:
            site = self._sites.get((body, tuple(np.round(np.asarray(pos.offset), 9))))
            if site is None:
                raise ValueError(f"point task on body {body} at offset {pos.offset} matches no site of the model")
            key = ("site", site)
            flat = np.empty(9)
            mujoco.mju_quat2Mat(flat, self.model.site_quat[site])
            site_rot = flat.reshape(3, 3)
        mt = self._frames.get(key)
        if mt is None:
            mt = self._frames[key] = mink.FrameTask(key[1], key[0], 0.0, 0.0, lm_damping=self.variant.lm_damping)
        mt.set_position_cost(np.sqrt(pos.weight) if pos is not None else 0.0)
        mt.set_orientation_cost(np.sqrt(rot.weight) if rot is not None else 0.0)
        # The frame's target rotation: the body's target (or current) rotation times the site's.
        r_body = np.asarray(rot.target) if rot is not None else data.xmat[body].reshape(3, 3)
        p = np.asarray(pos.target) if pos is not None else data.xpos[body]
        mt.set_target(mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(r_body @ site_rot), p))
        return mt

    # --- solve ----------------------------------------------------------------------------------
    def _step(self, mtasks: list[mink.Task]) -> np.ndarray:
        """mink's QP step from ``self.conf``, (nv,) [rad or m]."""
        return mink.solve_ik(
            self.conf, mtasks, dt=1.0, solver=self.variant.qp_solver, damping=self.config.damping, limits=self.limits
        )

    def solve(self, data: mujoco.MjData, tasks: list[ours.Task]) -> ours.IKResult:
        """Iterate from ``data.qpos``; leaves the solution (with kinematics) in ``data``, like ours."""
        self.clamp(data)  # parity with ours: start inside the ranges, unit root quaternion
        mujoco.mj_kinematics(self.model, data)
        mujoco.mj_comPos(self.model, data)
        mtasks = self.mink_tasks(data, tasks)
        self.conf.update(q=data.qpos)
        it = self._plain(data, mtasks) if self.variant.loop == "plain" else self._guarded(data, tasks, mtasks)
        err, _, norms = self._ours.evaluate(data, tasks, with_norms=True)  # also leaves kinematics in data
        return ours.IKResult(it, float(err @ err), tuple(norms))

    def _plain(self, data: mujoco.MjData, mtasks: list[mink.Task]) -> int:
        """mink's loop: integrate every QP step in full; returns the iterations used."""
        cfg = self.config
        it = 0
        for it in range(1, cfg.max_iters + 1):  # noqa: B007 - iteration count is reported
            dq = self._step(mtasks)
            self.conf.integrate_inplace(dq, 1.0)
            if float(np.max(np.abs(dq))) < cfg.min_step:
                break
        data.qpos[:] = self.conf.data.qpos
        return it

    def _guarded(self, data: mujoco.MjData, tasks: list[ours.Task], mtasks: list[mink.Task]) -> int:
        """Our step cap and backtracking around mink's QP step; returns the iterations used."""
        cfg = self.config
        err, _, _ = self._ours.evaluate(data, tasks)
        cost = float(err @ err)
        it = 0
        for it in range(1, cfg.max_iters + 1):  # noqa: B007 - iteration count is reported
            dq = self._step(mtasks)
            big = float(np.max(np.abs(dq)))
            if big > cfg.max_step:
                dq *= cfg.max_step / big
                big = cfg.max_step
            q0 = data.qpos.copy()
            accepted = False
            for _ in range(cfg.max_backtracks + 1):
                data.qpos[:] = q0
                mujoco.mj_integratePos(self.model, data.qpos, dq, 1.0)
                err_new, _, _ = self._ours.evaluate(data, tasks)
                cost_new = float(err_new @ err_new)
                if cost_new <= cost:
                    accepted = True
                    break
                dq *= 0.5
                big *= 0.5
            if not accepted:
                data.qpos[:] = q0
                break
            cost = cost_new
            self.conf.update(q=data.qpos)
            if big < cfg.min_step:
                break
        return it
