"""The mink solver variants the comparison runs (no mink import, so ``--help`` and checks work without it).

``mink_ik.MinkSolver`` takes one :class:`MinkVariant`; ``VARIANTS`` names the ones in the report.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

Loop = Literal["plain", "guarded"]


@dataclass(frozen=True)
class MinkVariant:
    """How ``MinkSolver`` iterates mink's QP step and which extra limits or damping it adds."""

    loop: Loop = "plain"  # "plain": integrate mink's step as is; "guarded": our step cap + backtracking
    velocity_cap: float | None = None  # per-iteration box on every dof (mink velocity limits) [rad or m]
    floor_as_limit: bool = False  # the soft knee floor task becomes a hard mink Limit (JointFloorLimit)
    lm_damping: float = 0.0  # mink Levenberg-Marquardt term on the frame, COM and pelvis-z tasks [1]
    qp_solver: str = "daqp"  # qpsolvers backend for mink.solve_ik

    def __post_init__(self) -> None:
        if self.loop not in ("plain", "guarded"):
            raise ValueError(f"MinkVariant.loop must be 'plain' or 'guarded', got {self.loop!r}")
        if self.velocity_cap is not None and not self.velocity_cap > 0:
            raise ValueError(f"MinkVariant.velocity_cap must be > 0 or None, got {self.velocity_cap}")
        if not self.lm_damping >= 0:
            raise ValueError(f"MinkVariant.lm_damping must be >= 0, got {self.lm_damping}")


VARIANTS: dict[str, MinkVariant] = {
    "mink": MinkVariant(),  # mink as its examples use it
    "mink_vlim": MinkVariant(velocity_cap=0.2),
    "mink_lm": MinkVariant(lm_damping=1.0),
    "mink_vlim_lm": MinkVariant(velocity_cap=0.2, lm_damping=1.0),
    "mink_floor": MinkVariant(floor_as_limit=True),
    "mink_floor_lm": MinkVariant(floor_as_limit=True, lm_damping=1.0),  # plain loop that matches ours
    "mink_guarded": MinkVariant(loop="guarded"),  # our outer loop around mink's QP step
}
"""Variant name -> settings; the report compares all but ``mink_vlim_lm``."""

SOLVERS: tuple[str, ...] = ("ours", *VARIANTS)
"""Every ``--solver`` choice: our ``workers.motion.ik.IKSolver`` and the mink variants."""
