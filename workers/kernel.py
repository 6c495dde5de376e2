"""The native kernel (``workers/_kernel.c``, built at ``pip install -e .``): one import point.

``features`` is the one implementation of the per-worker observation rows (used through
:mod:`workers.observation` by the skill env, the world and clip features); ``World`` is the per-step
kernel of :class:`workers.world.env.SiteWorld` (actions → ctrl; hands-in-area, progress, reward terms,
fall checks and observations after ``mj_step``); ``SkillStep`` is the same for one
:class:`workers.skill_env.SkillEnv`; ``step_batch`` steps many ``SkillStep`` envs (their PD targets,
``mj_step`` and the arithmetic after it) on native threads with the GIL released
(:class:`workers.training.batched_vec.BatchedVecEnv`).
"""

from __future__ import annotations

from workers.body import NUM_JOINTS
from workers.native import not_built

try:
    from workers._kernel import MJ_HEADER_VERSION, OBS_DIM, TASK_DIM, SkillStep, World, features, step_batch
    from workers._kernel import NUM_JOINTS as _KERNEL_JOINTS
except ImportError as err:  # pragma: no cover - only without a build
    raise not_built("workers._kernel", "workers/_kernel.c", "the native world kernel") from err

if _KERNEL_JOINTS != NUM_JOINTS:  # pragma: no cover - a stale build
    raise ImportError(
        f"workers._kernel was built for {_KERNEL_JOINTS} joints, the body has {NUM_JOINTS}; "
        "rebuild it with `pip install -e .`"
    )

__all__ = ["MJ_HEADER_VERSION", "OBS_DIM", "TASK_DIM", "SkillStep", "World", "features", "step_batch"]
