"""Label-bank files: atomic writing, validated reading, and the device-ready bank with integer lookup.

One ``<gait>.npz`` per gait (float64, see ``motion_bank/README.md`` for the schema) holds the arrays of
:func:`omnimimic_jax.labels.bank.build_gait_bank` and the metadata that ties it to its inputs: the
SHA-256 of the robot MJCF, the motion set's name and fingerprint, the variant, the seed source, fps and
the schema version. A bank built from another model or motion set than the one being trained is refused.
"""

from __future__ import annotations

from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from omnimimic_jax.core.atomic import write_atomic
from omnimimic_jax.core.errors import InputError
from omnimimic_jax.motion.clip import CONDITIONS
from omnimimic_jax.motion.sources import REPO_ROOT

SCHEMA_VERSION = 1
# Table IV's label variants: R1 masks backward physical labels, R2 reverses them naively, R3 is DMA's
# completion, the default bank and the common labels every evaluation scores against.
VARIANTS = ("R1", "R2", "R3")
COMPLETED_VARIANT = "R3"
DEFAULT_DIR = REPO_ROOT / "motion_bank" / "labels"

# name -> shape after the leading [condition, frame] axes (None: a per-clip array without them).
ARRAY_SCHEMA = {
    "qpos": (19,),
    "qvel": (18,),
    "qacc": (18,),
    "qacc_kinematic": (18,),
    "tau": (12,),
    "foot_force": (4, 3),
    "foot_point": (4, 3),
    "contact": (4,),
    "contact_change": (4,),
    "valid": (),
    "confidence": (),
    "load_share": (4,),
    "touchdown_impulse": (4, 3),
    "touchdown_valid": (4,),
    "command": (3,),
    "phase": (),
    "source_frame": (),
    "dynamics_residual": (),
    "constraint_violation": (),
    "solver_status": (),
    "solver_iterations": (),
    "solve_time_s": (),
}
META_KEYS = (
    "schema_version",
    "gait",
    "fps",
    "variant",
    "seed_source",
    "model_hash",
    "motion_set",
    "motion_set_fingerprint",
)


class LabelBankError(InputError):
    """A label-bank file is missing, malformed, or built from other inputs."""


def bank_path(directory: Path | str, gait: str) -> Path:
    return Path(directory) / f"{gait}.npz"


def write_bank(path: Path | str, arrays: dict[str, np.ndarray], meta: dict[str, object]) -> Path:
    """Write ``arrays`` and ``meta`` to ``path`` atomically (temp file, fsync, rename, fsync dir)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = {k: np.asarray(v) for k, v in arrays.items()}
    payload.update({k: np.asarray(v) for k, v in meta.items()})
    missing = [k for k in (*ARRAY_SCHEMA, *META_KEYS) if k not in payload]
    if missing:
        raise LabelBankError(f"{path}: refusing to write a bank without {missing}")
    write_atomic(path, lambda fh: np.savez(fh, **payload))
    return path


def read_bank(
    path: Path | str,
    model_hash: str | None = None,
    motion_set_fingerprint: str | None = None,
) -> dict[str, np.ndarray]:
    """Read and validate one gait's bank; refuse one built from another model or motion set."""
    path = Path(path)
    if not path.is_file():
        raise LabelBankError(f"{path}: no label bank here; build it with `make labels`")
    try:
        with np.load(path, allow_pickle=False) as npz:
            data = {k: npz[k] for k in npz.files}
    except Exception as err:  # numpy, zipfile and zlib raise many kinds for a damaged file
        raise LabelBankError(
            f"{path}: not a readable .npz label bank ({type(err).__name__}: truncated, damaged or not "
            "written by make_labels); rebuild it with `make labels`"
        ) from err
    for key in (*META_KEYS, *ARRAY_SCHEMA):
        if key not in data:
            raise LabelBankError(f"{path}: field '{key}' is missing")
    if int(data["schema_version"]) != SCHEMA_VERSION:
        raise LabelBankError(
            f"{path}: schema_version {int(data['schema_version'])}, expected {SCHEMA_VERSION}; rebuild it"
        )
    n = data["qpos"].shape[1] if data["qpos"].ndim == 3 else -1
    for key, tail in ARRAY_SCHEMA.items():
        expected = (len(CONDITIONS), n, *tail)
        if data[key].shape != expected:
            raise LabelBankError(f"{path}: field '{key}' has shape {data[key].shape}, expected {expected}")
    if model_hash is not None and str(data["model_hash"]) != model_hash:
        raise LabelBankError(
            f"{path}: built from a robot model with SHA-256 {str(data['model_hash'])[:12]}..., but the "
            f"model in use has {model_hash[:12]}...; rebuild it with `make labels`"
        )
    if motion_set_fingerprint is not None and str(data["motion_set_fingerprint"]) != motion_set_fingerprint:
        raise LabelBankError(
            f"{path}: built from motion set '{data['motion_set']}' with another definition than the one "
            "being trained; rebuild it with `make labels SET=...`"
        )
    return data


@struct.dataclass
class FrameLabels:
    """Per-frame label arrays. In a :class:`LabelBank` every field is stacked ``[gait, condition, frame,
    ...]`` (float32 for the float fields); :func:`lookup` returns one frame's values."""

    qpos: jnp.ndarray
    qvel: jnp.ndarray
    qacc: jnp.ndarray
    tau: jnp.ndarray
    foot_force: jnp.ndarray
    foot_point: jnp.ndarray
    contact: jnp.ndarray
    contact_change: jnp.ndarray
    valid: jnp.ndarray
    confidence: jnp.ndarray
    load_share: jnp.ndarray
    touchdown_impulse: jnp.ndarray
    touchdown_valid: jnp.ndarray
    command: jnp.ndarray
    phase: jnp.ndarray
    source_frame: jnp.ndarray


DEVICE_FIELDS = tuple(FrameLabels.__dataclass_fields__)


@struct.dataclass
class LabelBank:
    """Device-ready labels of several gaits. Clips are padded to the longest one; ``num_frames[g]``
    gives each gait's length and padded frames are invalid. Look up with :func:`lookup`."""

    frames: FrameLabels  # stacked [G, 4, N_max, ...]
    num_frames: jnp.ndarray  # [G] int32
    gaits: tuple[str, ...] = struct.field(pytree_node=False, default=())
    fps: float = struct.field(pytree_node=False, default=50.0)
    variant: str = struct.field(pytree_node=False, default=COMPLETED_VARIANT)


def pad_frames(a, length: int, axis: int, is_valid: bool) -> np.ndarray:
    """``a`` padded along its frame ``axis`` to ``length`` frames, so clips of different lengths stack:
    the last frame repeated, except the validity mask b_t (``is_valid``), padded with 0 so that no padded
    frame is ever a valid label."""
    widths = [(0, 0)] * np.ndim(a)
    widths[axis] = (0, length - np.shape(a)[axis])
    return np.pad(a, widths, mode="constant" if is_valid else "edge")


def load_device_bank(
    gaits: tuple[str, ...],
    directory: Path | str = DEFAULT_DIR,
    model_hash: str | None = None,
    motion_set_fingerprint: str | None = None,
) -> LabelBank:
    """Read every gait's bank, check they agree, pad, convert to float32 and stack into a LabelBank."""
    banks = [read_bank(bank_path(directory, g), model_hash, motion_set_fingerprint) for g in gaits]
    for g, b in zip(gaits, banks, strict=True):
        if str(b["gait"]) != g:
            raise LabelBankError(f"{bank_path(directory, g)}: holds gait '{b['gait']}', expected '{g}'")
    for key in ("fps", "variant", "seed_source", "model_hash", "motion_set_fingerprint"):
        values = {str(b[key]) for b in banks}
        if len(values) > 1:
            raise LabelBankError(f"{directory}: the gaits' banks disagree on '{key}': {sorted(values)}")
    lengths = [b["qpos"].shape[1] for b in banks]
    n_max = max(lengths)

    def stacked(key):
        arr = np.stack([pad_frames(b[key], n_max, axis=1, is_valid=key == "valid") for b in banks])
        if arr.dtype == np.float64:
            arr = arr.astype(np.float32)
        return jnp.asarray(arr)

    return LabelBank(
        frames=FrameLabels(**{key: stacked(key) for key in DEVICE_FIELDS}),
        num_frames=jnp.asarray(lengths, dtype=jnp.int32),
        gaits=tuple(gaits),
        fps=float(banks[0]["fps"]),
        variant=str(banks[0]["variant"]),
    )


def lookup(bank: LabelBank, gait: jnp.ndarray, condition: jnp.ndarray, frame: jnp.ndarray) -> FrameLabels:
    """Integer lookup (jittable, one env): ``frame`` is clipped to the gait's last frame."""
    frame = jnp.clip(frame, 0, bank.num_frames[gait] - 1)
    return jax.tree.map(lambda x: x[gait, condition, frame], bank.frames)


def bank_metadata(
    gait: str,
    motion_set: str,
    motion_set_fingerprint: str,
    model_hash: str,
    fps: float = 50.0,
    variant: str = COMPLETED_VARIANT,
    seed_source: str = "inverse_dynamics",
) -> dict[str, object]:
    """The metadata every bank file carries (see the module docstring)."""
    return {
        "schema_version": SCHEMA_VERSION,
        "gait": gait,
        "fps": fps,
        "variant": variant,
        "seed_source": seed_source,
        "model_hash": model_hash,
        "motion_set": motion_set,
        "motion_set_fingerprint": motion_set_fingerprint,
    }
