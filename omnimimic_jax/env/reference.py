"""Reference tables for the environment: the label bank plus the per-frame quantities the rewards,
guidance and resets read, precomputed once (NumPy) and stored on the device as one pytree.

Every array is indexed ``[gait, condition, frame, ...]`` like the bank (see ``motion_bank/README.md``).
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from omnimimic_jax.core import frames, robot
from omnimimic_jax.labels.events import LOADED_FRACTION
from omnimimic_jax.labels.io import LabelBank, pad_frames
from omnimimic_jax.motion.sources import GAITS


@struct.dataclass
class ReferenceTables:
    qpos: jnp.ndarray  # [G, 4, N, 19]
    qvel: jnp.ndarray  # [G, 4, N, 18]
    tilt_quat: jnp.ndarray  # [G, 4, N, 4] yaw-free base orientation (w, x, y, z)
    yaw: jnp.ndarray  # [G, 4, N] base yaw (rad)
    feet_heading: jnp.ndarray  # [G, 4, N, 4, 3] base-relative feet in the heading frame (m)
    contact: jnp.ndarray  # [G, 4, N, 4] float {0, 1}
    contact_change: jnp.ndarray  # [G, 4, N, 4] float {-1, 0, 1}
    transition: jnp.ndarray  # [G, 4, N] float: a contact change at this or a neighbouring frame
    stable_support: jnp.ndarray  # [G, 4, N] float: >= 2 stance feet, loaded, no transition
    near_touchdown: jnp.ndarray  # [G, 4, N] float: a touchdown within +-touchdown_frames
    command: jnp.ndarray  # [G, 4, N, 3]
    force_heading: jnp.ndarray  # [G, 4, N, 4, 3] label forces in the reference heading frame (N)
    total_fz: jnp.ndarray  # [G, 4, N] (N)
    load_share: jnp.ndarray  # [G, 4, N, 4]
    touchdown_impulse: jnp.ndarray  # [G, 4, N, 4, 3] heading frame (N s)
    touchdown_valid: jnp.ndarray  # [G, 4, N, 4] float
    tau: jnp.ndarray  # [G, 4, N, 12] completed (or forward) torque labels
    tau_seed: jnp.ndarray  # [G, 4, N, 12] the forward seed torque of the source frame, reflected as needed
    valid: jnp.ndarray  # [G, 4, N] float b_t
    confidence: jnp.ndarray  # [G, 4, N]
    phase: jnp.ndarray  # [G, 4, N] cycle progress in [0, 1)
    num_frames: jnp.ndarray  # [G] int32
    stride_frames: jnp.ndarray  # [G] mean stride of the forward clip in frames (stride_frames())
    gait_code: jnp.ndarray  # [G] int32: index into omnimimic_jax.motion.GAITS (the one-hot order)
    force_norm: jnp.ndarray  # [G] median total vertical force on loaded frames (N), fwd/bwd averaged
    impulse_norm: jnp.ndarray  # [G] median touchdown-impulse norm (N s), fwd/bwd averaged
    is_change_gait: jnp.ndarray  # [G] float: the gait whose signed contact change is rewarded
    reset_frames: jnp.ndarray  # [G, 4, B, K] int32: frames of each cycle-progress bin
    reset_counts: jnp.ndarray  # [G, 4, B] int32
    gaits: tuple[str, ...] = struct.field(pytree_node=False, default=())


# The bank's per-frame fields the tables derive from as float64 arrays.
_FLOAT_FRAME_FIELDS = (
    "qpos",
    "qvel",
    "foot_force",
    "foot_point",
    "load_share",
    "touchdown_impulse",
    "tau",
    "confidence",
    "command",
    "phase",
)


def build_reference_tables(
    bank: LabelBank,
    phase_bins: int = 8,
    touchdown_frames: int = 2,
    change_gait: str = "canter",
    total_mass: float = 15.017,
) -> ReferenceTables:
    """Derive every table from a device :class:`LabelBank` (see the module docstring)."""
    fr = bank.frames
    a = {k: np.asarray(getattr(fr, k), dtype=np.float64) for k in _FLOAT_FRAME_FIELDS}
    contact = np.asarray(fr.contact).astype(bool)
    change = np.asarray(fr.contact_change).astype(np.float64)
    valid = np.asarray(fr.valid).astype(bool)
    td_valid = np.asarray(fr.touchdown_valid).astype(bool)
    source = np.asarray(fr.source_frame).astype(np.int64)
    n_frames = np.asarray(bank.num_frames)

    quat = a["qpos"][..., 3:7]
    yaw = frames.quat_yaw(quat)
    tilt = frames.tilt_quat(quat)
    centres = a["foot_point"] - np.array([0.0, 0.0, -robot.FOOT_RADIUS])
    feet_heading = frames.world_to_heading(centres - a["qpos"][..., None, 0:3], yaw[..., None])
    force_heading = frames.world_to_heading(a["foot_force"], yaw[..., None])
    impulse_heading = frames.world_to_heading(a["touchdown_impulse"], yaw[..., None])
    total_fz = a["foot_force"][..., 2].sum(-1)

    loaded = total_fz > LOADED_FRACTION * total_mass * robot.GRAVITY
    transition, stable, near = _support_flags(contact, change, valid, loaded, touchdown_frames)
    tau_seed = _seed_torques(a["tau"], source)
    force_norm, impulse_norm = _force_normalisers(total_fz, loaded, a["touchdown_impulse"], td_valid)
    reset_frames, reset_counts = _reset_bins(a["phase"], n_frames, phase_bins)

    f32 = lambda x: jnp.asarray(np.asarray(x, dtype=np.float32))  # noqa: E731
    return ReferenceTables(
        qpos=f32(a["qpos"]),
        qvel=f32(a["qvel"]),
        tilt_quat=f32(tilt),
        yaw=f32(yaw),
        feet_heading=f32(feet_heading),
        contact=f32(contact),
        contact_change=f32(change),
        transition=f32(transition),
        stable_support=f32(stable),
        near_touchdown=f32(near),
        command=f32(a["command"]),
        force_heading=f32(force_heading),
        total_fz=f32(total_fz),
        load_share=f32(a["load_share"]),
        touchdown_impulse=f32(impulse_heading),
        touchdown_valid=f32(td_valid),
        tau=f32(a["tau"]),
        tau_seed=f32(tau_seed),
        valid=f32(valid),
        confidence=f32(a["confidence"]),
        phase=f32(a["phase"]),
        num_frames=jnp.asarray(n_frames, dtype=jnp.int32),
        stride_frames=f32(stride_frames(a["phase"], n_frames, bank.gaits)),
        gait_code=jnp.asarray([GAITS.index(g) for g in bank.gaits], dtype=jnp.int32),
        force_norm=f32(force_norm),
        impulse_norm=f32(impulse_norm),
        is_change_gait=f32([g == change_gait for g in bank.gaits]),
        reset_frames=jnp.asarray(reset_frames),
        reset_counts=jnp.asarray(reset_counts),
        gaits=tuple(bank.gaits),
    )


def _support_flags(contact, change, valid, loaded, touchdown_frames: int):
    """Per-frame flags ``[G, 4, N]``: a contact change at this or the next frame (transition), stable
    support (>= 2 feet, loaded, valid, no transition) and within ``touchdown_frames`` of a touchdown."""
    any_change = np.any(change != 0, axis=-1)
    transition = any_change.copy()
    transition[..., :-1] |= any_change[..., 1:]
    stable = (contact.sum(-1) >= 2) & loaded & ~transition & valid
    touch = np.any(change > 0, axis=-1)
    near = np.zeros_like(touch)
    for s in range(-touchdown_frames, touchdown_frames + 1):
        near |= np.roll(touch, s, axis=-1)
    return transition, stable, near


def _seed_torques(tau, source):
    """The forward seed torque ``[G, 4, N, 12]`` of each frame's source frame, in that condition's
    reflection (conditions 0, 1 read the forward bank, 2, 3 the reflected one)."""
    tau_seed = np.empty_like(tau)
    for c in range(4):
        base = 2 if c in (2, 3) else 0
        tau_seed[:, c] = np.take_along_axis(tau[:, base], source[:, c][..., None], axis=1)
    return tau_seed


def _force_normalisers(total_fz, loaded, impulse, touchdown_valid):
    """Per gait ``[G]``: the median loaded vertical force (N) and the median touchdown impulse (N s),
    each the mean of the forward and the backward banks' medians."""
    g_count = total_fz.shape[0]
    force_norm = np.zeros(g_count)
    impulse_norm = np.zeros(g_count)
    for g in range(g_count):
        meds_f, meds_i = [], []
        for conds in ((0, 2), (1, 3)):  # forward and backward banks
            fz = total_fz[g, list(conds)][loaded[g, list(conds)]]
            meds_f.append(np.median(fz))
            imp = np.linalg.norm(impulse[g, list(conds)], axis=-1)[touchdown_valid[g, list(conds)]]
            meds_i.append(np.median(imp) if imp.size else 1.0)
        force_norm[g] = np.mean(meds_f)
        impulse_norm[g] = np.mean(meds_i)
    return force_norm, impulse_norm


def _reset_bins(phase, n_frames, phase_bins: int):
    """Frames of each (gait, condition, cycle-progress bin), padded: ``[G, 4, B, K]`` and counts
    ``[G, 4, B]``. Episodes need >= 1 frame left, so the last frame of a clip is never a start."""
    bins = np.minimum((phase * phase_bins).astype(np.int64), phase_bins - 1)
    g_count = phase.shape[0]
    lists = {}
    for g in range(g_count):
        usable = np.arange(n_frames[g] - 1)
        for c in range(4):
            for b in range(phase_bins):
                lists[g, c, b] = usable[bins[g, c, usable] == b]
    k_max = max(1, max(sel.size for sel in lists.values()))
    reset_frames = np.zeros((g_count, 4, phase_bins, k_max), dtype=np.int32)
    reset_counts = np.zeros((g_count, 4, phase_bins), dtype=np.int32)
    for (g, c, b), sel in lists.items():
        reset_frames[g, c, b, : sel.size] = sel
        reset_counts[g, c, b] = sel.size
    if np.any(reset_counts == 0):
        raise ValueError("a cycle-progress bin holds no frame; use fewer phase_bins")
    return reset_frames, reset_counts


# The fields indexed [G, 4, N, ...]; the rest are per gait or per cycle-progress bin.
PER_FRAME_FIELDS = tuple(
    f.name
    for f in dataclasses.fields(ReferenceTables)
    if f.name
    not in {
        "num_frames",
        "stride_frames",
        "gait_code",
        "force_norm",
        "impulse_norm",
        "is_change_gait",
        "reset_frames",
        "reset_counts",
        "gaits",
    }
)


def stack_tables(tables: list[ReferenceTables]) -> ReferenceTables:
    """Tables of envs that differ only in their clips or labels, stacked along a new leading axis [P] (one per
    policy of a stacked trainer). Each is padded to the longest clip N (the last frame repeated, b_t = 0)
    and to the most frames K of a cycle-progress bin (zeros): the env reads frames below ``num_frames``
    and reset slots below ``reset_counts`` only, so the padding changes no result. ``gaits`` of the stack
    is every table's gaits in order. The gait count G must agree."""
    counts = {t.num_frames.shape[0] for t in tables}
    if len(counts) > 1:
        raise ValueError(f"stack_tables: the tables hold different gait counts {sorted(counts)}")
    n_max = max(t.qpos.shape[2] for t in tables)
    k_max = max(t.reset_frames.shape[3] for t in tables)

    def pad(t: ReferenceTables) -> ReferenceTables:
        per_frame = {
            name: pad_frames(getattr(t, name), n_max, axis=2, is_valid=name == "valid")
            for name in PER_FRAME_FIELDS
        }
        slots = [(0, 0)] * 3 + [(0, k_max - t.reset_frames.shape[3])]
        return t.replace(**per_frame, reset_frames=jnp.pad(t.reset_frames, slots), gaits=())

    padded = [pad(t) for t in tables]
    stacked = jax.tree.map(lambda *x: jnp.stack(x), *padded)
    return stacked.replace(gaits=tuple(g for t in tables for g in t.gaits))


def stride_frames(phase, num_frames, gaits) -> np.ndarray:
    """Each gait's mean stride [G] in frames from its forward reference's cycle progress p ``phase``
    [G, 4, N]: the clip's N - 1 frame intervals (``num_frames`` [G]) over the cycles p advances through,
    sum of (p[n + 1] - p[n]) mod 1."""
    phase = np.asarray(phase, dtype=np.float64)
    strides = []
    for g, gait in enumerate(gaits):
        n = int(num_frames[g])
        cycles = float(np.sum(np.mod(np.diff(phase[g, 0, :n]), 1.0)))
        if cycles <= 0.0:
            raise ValueError(f"reference tables: gait '{gait}' has no cycle in its {n} frames")
        strides.append((n - 1) / cycles)
    return np.asarray(strides)


def stride_periods(tables: ReferenceTables, control_dt: float) -> dict[str, float]:
    """Each gait's mean stride period (s): its forward reference's ``tables.stride_frames``
    (:func:`stride_frames`) times ``control_dt`` (s). What a deployed clock (``env.actor_clip_clock``) runs
    at."""
    return {gait: float(tables.stride_frames[g]) * control_dt for g, gait in enumerate(tables.gaits)}
