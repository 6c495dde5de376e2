"""Motion clips: the clip format and datasets, forward kinematics, validation and the quality report,
the phase-aligned reference, BVH parsing; ``demonstrator/`` makes synthetic clips, ``retarget/`` real ones."""

from workers.motion.bvh import read_bvh
from workers.motion.clip import Clip, ClipMeta, load_clip
from workers.motion.dataset import write_dataset
from workers.motion.ik import ComTask, IKConfig, IKSolver, OrientationTask, PointTask, PostureTask, Task
from workers.motion.kinematics import clip_qvel, default_model, play_clip
from workers.motion.quality import QualityReport, is_excluded, quality_report
from workers.motion.reference import PHASE_ORDER, Reference, ReferenceLibrary, phase_bounds
from workers.motion.validate import ClipValidation, format_validation, validate_clip

__all__ = ["Clip", "ClipMeta", "ClipValidation", "ComTask", "IKConfig", "IKSolver", "OrientationTask", "PointTask", "PostureTask", "Task", "PHASE_ORDER", "QualityReport", "Reference", "ReferenceLibrary", "phase_bounds", "clip_qvel", "default_model", "format_validation", "is_excluded", "load_clip", "play_clip", "quality_report", "read_bvh", "validate_clip", "write_dataset"]
