"""Trained skills: load a model folder (weights only, checksummed), act, evaluate over heights, style
score against reference clips, and write the model card."""

from workers.skills.card import check_card_overwrite, evaluate_and_write
from workers.skills.curve import learning_curve_png
from workers.skills.evaluate import evaluate, reference_completion_s, zero_policy
from workers.skills.heights import (
    SUCCESS_BAR,
    ValidatedRange,
    evaluation_heights,
    height_grid,
    validated_range,
    validated_ranges,
)
from workers.skills.loader import Skill
from workers.skills.style import (
    clip_transitions,
    folder_source,
    rollout_transitions,
    style_score,
    synthetic_source,
)
from workers.skills.validation import validate_tie_candidate

__all__ = ["SUCCESS_BAR", "Skill", "ValidatedRange", "check_card_overwrite", "clip_transitions", "evaluate", "evaluate_and_write", "evaluation_heights", "height_grid", "folder_source", "learning_curve_png", "reference_completion_s", "rollout_transitions", "style_score", "synthetic_source", "validate_tie_candidate", "validated_range", "validated_ranges", "zero_policy"]
