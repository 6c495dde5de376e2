"""Ergonomic scores of a worker's posture: REBA, RULA, OWAS and ISO 11226, from the humanoid's joint angles.

``assess_qpos(qpos, fps, task)`` -> angles and per-frame scores; ``summarise`` / ``summarise_by`` -> JSON-ready
summaries; ``frame_exposure`` / ``sample_exposure`` -> the six additive exposure statistics the posture
records carry (:mod:`.exposure`). The methods themselves (tables, body-part scores) are in :mod:`.reba`, :mod:`.rula`, :mod:`.owas`
and :mod:`.iso11226`; the angles in :mod:`.angles`.
"""

from site_abs.ergonomics.angles import (
    AngleConfig,
    PostureAngles,
    PostureFrame,
    PostureSampler,
    angles_from_clip,
    angles_from_data,
    angles_from_qpos,
    stack_angles,
)
from site_abs.ergonomics.exposure import (
    EXPOSURE_FIELDS,
    frame_exposure,
    mean_exposure,
    sample_exposure,
)
from site_abs.ergonomics.score import (
    Assessment,
    FrameScores,
    ScoringConfig,
    TaskFactors,
    assess_qpos,
    score_angles,
)
from site_abs.ergonomics.summary import ErgonomicsSummary, LevelSummary, summarise, summarise_by

__all__ = [
    "EXPOSURE_FIELDS", "frame_exposure", "mean_exposure", "sample_exposure",
    "AngleConfig", "Assessment", "ErgonomicsSummary", "FrameScores", "LevelSummary", "PostureAngles", "ScoringConfig",
    "TaskFactors", "PostureFrame", "PostureSampler", "angles_from_clip", "angles_from_data", "angles_from_qpos",
    "assess_qpos", "score_angles", "stack_angles", "summarise", "summarise_by",
]
