"""Type stub of the native kernel built from workers/_kernel.c (see workers/kernel.py)."""

from typing import Any

import numpy as np

NUM_JOINTS: int
OBS_DIM: int
TASK_DIM: int
MJ_HEADER_VERSION: int

def features(
    xpos: np.ndarray,
    xmat: np.ndarray,
    qpos: np.ndarray,
    qvel: np.ndarray,
    site_xpos: np.ndarray,
    roots: np.ndarray,
    qpos_idx: np.ndarray,
    qvel_idx: np.ndarray,
    ee_idx: np.ndarray,
    targets: np.ndarray | None,
    out: np.ndarray,
) -> None: ...

class World:
    def __init__(self, arrays: dict[str, np.ndarray], params: dict[str, Any]) -> None: ...
    def ctrl(self) -> None: ...
    def post(
        self, out: np.ndarray, time: float, geom: np.ndarray | None
    ) -> tuple[list[float], list[dict[str, Any]], list[int], bool]: ...
    def observe(self, out: np.ndarray, time: float) -> None: ...
    def falls(self, infos: list[dict[str, Any]]) -> list[bool]: ...

class SkillStep:
    def __init__(self, arrays: dict[str, np.ndarray], params: dict[str, float]) -> None: ...
    def set_episode(self, ref_qpos: np.ndarray, episode: np.ndarray) -> None: ...
    def ctrl(self, action: np.ndarray) -> None: ...
    def post(self, geom: np.ndarray, out: np.ndarray) -> tuple[float, bool, bool, dict[str, Any]]: ...

def step_batch(
    steps: list[SkillStep],
    sims: np.ndarray,
    mj_step: int,
    substeps: int,
    actions: np.ndarray,
    obs: np.ndarray,
    rewards: np.ndarray,
    terminated: np.ndarray,
    truncated: np.ndarray,
    n_threads: int,
) -> list[dict[str, Any]]: ...
def reach_feedback(
    model: int,
    data: int,
    mj_jac_site: int,
    sites: np.ndarray,
    qvel_joints: np.ndarray,
    arm_joints: np.ndarray,
    trunk: np.ndarray,
    targets: np.ndarray | None,
    joints: np.ndarray,
    ranges: np.ndarray,
    offset: np.ndarray,
    jac: np.ndarray,
    gain: float,
    damping: float,
    dt: float,
    tau_s: float,
    tool: int,
    stall_m: float,
) -> None: ...
