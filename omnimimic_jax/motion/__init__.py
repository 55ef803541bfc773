"""Motion bank: clip files, the Clip pytree, reversal and reflection."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from omnimimic_jax.motion.augment import four_conditions, reflect, reverse, to_condition
from omnimimic_jax.motion.clip import CONDITIONS, Clip, load_clip
from omnimimic_jax.motion.sources import (
    GAITS,
    MotionSet,
    load_motion_set,
    resolve_motion_dir,
    verify_checksums,
)

__all__ = [
    "CONDITIONS",
    "GAITS",
    "Clip",
    "LoadedSet",
    "MotionSet",
    "four_conditions",
    "load_clip",
    "load_motion_set",
    "load_set",
    "reflect",
    "resolve_motion_dir",
    "reverse",
    "to_condition",
]


@dataclasses.dataclass(frozen=True)
class LoadedSet:
    """A motion set's forward clips, keyed by gait in the set's order."""

    motion_set: MotionSet
    motion_dir: Path
    clips: dict[str, Clip]
    checksums_ok: dict[str, bool]


def load_set(name: str, motion_dir: str | Path | None = None, dynamics=None) -> LoadedSet:
    """Find, verify and load every forward clip of motion set ``name`` (``dynamics``: a Go2Dynamics)."""
    from omnimimic_jax.core.dynamics import Go2Dynamics  # Pinocchio: only where clips are derived

    motion_set = load_motion_set(name)
    root = resolve_motion_dir(motion_set, motion_dir)
    checks = verify_checksums(motion_set, root)
    dynamics = dynamics or Go2Dynamics()
    clips = {spec.gait: load_clip(root, spec, motion_set.fps, dynamics) for spec in motion_set.clips}
    return LoadedSet(motion_set, root, clips, checks)
