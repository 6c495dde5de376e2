"""The native kernel (``workers/_kernel.c``, built at ``pip install -e .``): one import point.

``features`` is the one implementation of the per-worker observation rows (used through
:mod:`workers.observation` by the skill env, the world and clip features); ``World`` is the per-step
kernel of :class:`workers.world.env.SiteWorld` (actions → ctrl; hands-in-area, progress, reward terms,
fall checks and observations after ``mj_step``); ``SkillStep`` is the same for one
:class:`workers.skill_env.SkillEnv`; ``step_batch`` steps many ``SkillStep`` envs (their PD targets,
``mj_step`` and the arithmetic after it) on native threads with the GIL released
(:class:`workers.training.batched_vec.BatchedVecEnv`); ``reach_feedback`` is the tie-by-tie arms' closed
loop (:class:`workers.tie_points.ReachFeedback`). :func:`mujoco_function` finds a MuJoCo C function in the
loaded library for the kernel to call.
"""

from __future__ import annotations

import ctypes
import functools
import os

import mujoco

from workers.body import NUM_JOINTS
from workers.errors import ConfigError
from workers.native import not_built

try:
    from workers._kernel import (
        MJ_HEADER_VERSION,
        OBS_DIM,
        TASK_DIM,
        SkillStep,
        World,
        features,
        reach_feedback,
        step_batch,
    )
    from workers._kernel import NUM_JOINTS as _KERNEL_JOINTS
except ImportError as err:  # pragma: no cover - only without a build
    raise not_built("workers._kernel", "workers/_kernel.c", "the native world kernel") from err

if _KERNEL_JOINTS != NUM_JOINTS:  # pragma: no cover - a stale build
    raise ImportError(
        f"workers._kernel was built for {_KERNEL_JOINTS} joints, the body has {NUM_JOINTS}; "
        "rebuild it with `pip install -e .`"
    )



@functools.cache
def mujoco_function(name: str) -> int:
    """Address of the C function ``name`` (e.g. ``mj_step``) in the libmujoco the ``mujoco`` package loaded,
    checked against the headers ``workers._kernel`` was built with."""
    if mujoco.mj_version() != MJ_HEADER_VERSION:
        raise ConfigError(
            f"workers._kernel was built with MuJoCo headers {MJ_HEADER_VERSION}, the loaded library is "
            f"{mujoco.mj_version()}; fix: rebuild with `pip install -e .` against the installed mujoco"
        )
    base = os.path.dirname(mujoco.__file__)
    names = [n for n in os.listdir(base) if n.startswith("libmujoco")]
    if not names:
        raise ConfigError(f"no libmujoco in {base}; fix: reinstall the mujoco package")
    lib = ctypes.CDLL(os.path.join(base, sorted(names)[0]))  # already loaded: the same handle
    try:
        addr = ctypes.cast(getattr(lib, name), ctypes.c_void_p).value
    except AttributeError:
        addr = None
    if not addr:
        raise ConfigError(f"{name} not found in {names[0]}; fix: reinstall the mujoco package")
    return int(addr)


__all__ = ["MJ_HEADER_VERSION", "OBS_DIM", "TASK_DIM", "SkillStep", "World", "features", "mujoco_function",
           "reach_feedback", "step_batch"]
