"""The demonstrations and reference clips a skill spec asks for (synthetic and/or clip files)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from workers.errors import ClipError
from workers.motion import Clip, load_clip


class DemoSource(Protocol):
    """What a skill spec says about its demonstrations (:class:`~workers.training.spec.SkillSpec` is one)."""

    @property
    def source(self) -> Path: ...  # the spec file (named in errors)
    @property
    def synthetic_heights(self) -> Sequence[float]: ...  # work heights of synthetic clips [m]
    @property
    def synthetic_per_height(self) -> int: ...  # synthetic clips per height
    @property
    def clip_paths(self) -> Sequence[Path]: ...  # clip files or dataset folders
    @property
    def reference_heights(self) -> Sequence[float]: ...  # heights of the canonical reference clips [m]
    def demo_config(self) -> Any: ...  # the demonstrator's DemoConfig for synthetic clips and references


def _load_clips(path: Path) -> list[Clip]:
    """Clips from a file or a dataset folder; clips flagged by the quality report are skipped."""
    from workers.motion import is_excluded

    clips = [load_clip(p) for p in sorted(path.glob("*.npz"))] if path.is_dir() else [load_clip(path)]
    kept = [c for c in clips if not is_excluded(c)]
    if clips and not kept:
        raise ClipError(f"{path}: every clip is flagged 'excluded' by its quality report; re-import with --force")
    return kept


def build_demonstrations(spec: DemoSource, rng: np.random.Generator) -> list[Clip]:
    """Synthetic clips at the spec's heights (varied by ``rng``) plus the listed clip files."""
    from workers.motion.demonstrator import generate_clip

    config = spec.demo_config()
    clips = [
        generate_clip(h, rng, config) for h in spec.synthetic_heights for _ in range(spec.synthetic_per_height)
    ]
    for p in spec.clip_paths:
        clips.extend(_load_clips(p))
    if not clips:
        raise ClipError(f"{spec.source}: the skill spec yields no demonstration clips")
    return clips


def build_reference_clips(spec: DemoSource) -> list[Clip]:
    """Canonical (unvaried) demonstrator clips at the spec's reference heights."""
    from workers.motion.demonstrator import canonical_clip

    config = spec.demo_config()
    return [canonical_clip(h, config) for h in spec.reference_heights]
