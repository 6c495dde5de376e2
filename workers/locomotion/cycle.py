"""A gait cycle fitted to walking clips: joint angles as a Fourier series of the gait phase.

Phase convention (the procedural gait's, :func:`workers.locomotion.gait.gait_joints`): phase 0 when the
left hip passes the right one moving forward (``hip_flex_l - hip_flex_r`` crosses zero upwards), π at
the opposite crossing. Each clip frame gets a phase by linear interpolation between its upward
crossings (extrapolated with the median period at the ends); then each joint is least-squares fitted as
``a0 + Σ_k (a_k cos kφ + b_k sin kφ)``. The fit is the residual policy's kinematic reference when the
spec asks for ``reference: mocap_cycle``; :mod:`workers.locomotion.planned` fits the same form to a
dynamically planned walk (``reference: planned_cycle``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from workers.body import JOINT_NAMES, NUM_JOINTS
from workers.errors import ClipError
from workers.motion import Clip

_HL, _HR = JOINT_NAMES.index("hip_flex_l"), JOINT_NAMES.index("hip_flex_r")


@dataclass(frozen=True)
class GaitCycle:
    """Fourier coefficients of every joint over the gait phase."""

    coeffs: np.ndarray  # (1 + 2·harmonics, NUM_JOINTS): a0, then (cos k, sin k) pairs [rad]
    period_s: float  # median cycle duration of the fitted clips [s]
    speed_mps: float  # median planar root speed of the fitted clips [m/s]
    stand: np.ndarray | None = None  # (NUM_JOINTS,) targets the reference blends from at low speed; None = zeros

    @property
    def harmonics(self) -> int:
        return (self.coeffs.shape[0] - 1) // 2

    @property
    def stride_m(self) -> float:
        """Distance of one cycle at the clips' speed [m]."""
        return self.speed_mps * self.period_s

    def joints(self, phase: float) -> np.ndarray:
        """Joint angles (NUM_JOINTS,) [rad] at ``phase`` [rad]."""
        return basis(np.array([phase]), self.harmonics)[0] @ self.coeffs


def basis(phase: np.ndarray, harmonics: int) -> np.ndarray:
    """Fourier design matrix (len(phase), 1 + 2·harmonics)."""
    cols = [np.ones_like(phase)]
    for k in range(1, harmonics + 1):
        cols += [np.cos(k * phase), np.sin(k * phase)]
    return np.stack(cols, axis=1)


def clip_phases(clip: Clip) -> tuple[np.ndarray, float]:
    """Gait phase of every frame [rad, unwrapped] and the clip's median period [s]."""
    x = clip.joints[:, _HL] - clip.joints[:, _HR]
    up = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
    if len(up) < 2:
        raise ClipError(f"{clip.meta.source}: fewer than two gait cycles starts (left-hip crossings); "
                        "not a walking clip")
    # Sub-frame crossing times.
    t_up = up + (-x[up]) / (x[up + 1] - x[up])
    period_frames = float(np.median(np.diff(t_up)))
    frames = np.arange(clip.num_frames, dtype=np.float64)
    knots = np.concatenate([[t_up[0] - period_frames * 8], t_up, [t_up[-1] + period_frames * 8]])
    cycles = np.concatenate([[-8.0], np.arange(len(t_up), dtype=np.float64), [len(t_up) - 1 + 8.0]])
    phase = 2.0 * math.pi * np.interp(frames, knots, cycles)
    return phase, period_frames / clip.meta.fps


def fit_cycle(clips: Sequence[Clip], harmonics: int = 4) -> GaitCycle:
    """Fit one :class:`GaitCycle` to the walking ``clips``."""
    phases, joints, periods, speeds = [], [], [], []
    for c in clips:
        ph, period = clip_phases(c)
        phases.append(ph)
        joints.append(c.joints)
        periods.append(period)
        v = np.linalg.norm(np.diff(c.root_pos[:, :2], axis=0), axis=1) * c.meta.fps
        speeds.append(float(np.median(v)))
    a = basis(np.concatenate(phases), harmonics)
    coeffs, *_ = np.linalg.lstsq(a, np.concatenate(joints), rcond=None)
    if coeffs.shape != (1 + 2 * harmonics, NUM_JOINTS):  # pragma: no cover - lstsq shape contract
        raise ClipError("gait-cycle fit produced coefficients of the wrong shape")
    return GaitCycle(coeffs, float(np.median(periods)), float(np.median(speeds)))
