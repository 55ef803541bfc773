"""Adversarial motion prior (AMP; Peng et al. 2021, "AMP: Adversarial Motion Priors for Stylized
Physics-Based Character Control"; legged settings after Escontrela et al. 2022) for the ``amp_baseline``.

A discriminator D(s, s', z) scores state transitions: reference transitions of the motion bank (the
"expert" data M) against the policy's. It is trained with the least-squares GAN loss and a gradient
penalty on the reference samples (Peng et al. 2021):

    L_D = E_M[(D - 1)^2] + E_pi[(D + 1)^2] + (w_gp / 2) E_M[ || grad_{s,s'} D ||^2 ]

and its score becomes the style reward r^S = max(0, 1 - (D - 1)^2 / 4), which replaces the
imitation and physics terms of the style group. Task and style are mixed like every method of this stack:
two critics, each group's advantage normalized, then weighted (w_style, w_task) = (0.5, 0.5) (Peng et
al. mix the rewards 0.5 / 0.5; mixing the normalized advantages keeps the comparison with the other
methods to the style signal alone).

Settings (``AMPConfig``), each documented there: discriminator MLP 1024-512 ReLU with a linear output
(both papers); w_gp = 10 (Peng et al.); Adam, learning rate 1e-4 (constant), decoupled weight decay
1e-4, gradient-norm clip 1; per iteration as many discriminator steps as PPO minibatch steps (5 epochs x
4 minibatches = 20), each on a minibatch-sized draw from a replay buffer of recent policy transitions
(about 1M, Escontrela et al.) and as many reference transitions drawn uniformly over the experiment's
reference conditions (forward and time-reversed for the baseline); inputs standardized with fixed
statistics of the reference transitions; the gait one-hot z is an input (one discriminator for the four
gaits, conditioned on the gait, since one policy plays all four); reward scale 2 (per second, times the
control dt).

The motion features of one state are :func:`omnimimic_jax.core.observation.motion_features`; the functions
here take one sample or a batch as documented.
"""

from __future__ import annotations

import dataclasses
import math

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np
import optax
from flax import struct

from omnimimic_jax.core.observation import MOTION_FEATURE_SIZE, motion_features


@dataclasses.dataclass(frozen=True)
class AMPConfig:
    hidden: tuple[int, ...] = (1024, 512)  # discriminator widths (ReLU)
    gradient_penalty: float = 10.0  # w_gp: (w_gp / 2) E_M ||grad D||^2
    learning_rate: float = 1e-4  # Adam, constant
    weight_decay: float = 1e-4  # decoupled (AdamW)
    max_grad_norm: float = 1.0
    replay_rollouts: int = 10  # replay buffer = this many rollouts (10 x 24 x 4096 = 983,040 transitions)
    reward_scale: float = 2.0  # r_style per step = reward_scale * dt * max(0, 1 - (D - 1)^2 / 4)
    feature_std_floor: float = 1e-2  # floor of the standardization scale (constant features)


class Discriminator(nn.Module):
    """D(x) [...] for inputs x [..., 2F + 4] = (standardized s, standardized s', gait one-hot z)."""

    hidden: tuple[int, ...] = (1024, 512)

    @nn.compact
    def __call__(self, x):
        for w in self.hidden:
            x = nn.relu(nn.Dense(w, kernel_init=nn.initializers.orthogonal(math.sqrt(2.0)))(x))
        return nn.Dense(1)(x)[..., 0]


# --- the losses and the reward (pure) --------------------------------------------------------------


def lsgan_loss(d_expert, d_policy, policy_weight=None):
    """E_M[(D - 1)^2] + E_pi[(D + 1)^2]: scores of reference samples [Ne] pushed to +1, policy [Np] to -1.
    ``policy_weight`` [Np] (optional, {0, 1}) drops policy samples from their mean (unwritten or
    non-finite replay slots)."""
    w = jnp.ones_like(d_policy) if policy_weight is None else policy_weight
    policy_term = jnp.sum(w * (d_policy + 1.0) ** 2) / jnp.maximum(jnp.sum(w), 1.0)
    return jnp.mean((d_expert - 1.0) ** 2) + policy_term


def gradient_penalty(score_fn, features, codes):
    """E_M ||grad_x D(x, z)||^2 over reference samples: ``features`` [N, 2F] (standardized s, s'),
    ``codes`` [N, 4]; the gradient is taken with respect to the motion features only."""
    grad = jax.vmap(jax.grad(score_fn), in_axes=(0, 0))(features, codes)
    return jnp.mean(jnp.sum(grad**2, axis=-1))


def style_reward(d):
    """r^S = max(0, 1 - (D - 1)^2 / 4), elementwise: 1 at D = 1 (reference-like), 0 at D <= -1."""
    return jnp.maximum(0.0, 1.0 - 0.25 * (d - 1.0) ** 2)


@struct.dataclass
class DiscriminatorLoss:
    total: jnp.ndarray
    lsgan: jnp.ndarray
    gradient_penalty: jnp.ndarray
    d_expert: jnp.ndarray  # mean score of the reference samples
    d_policy: jnp.ndarray  # mean score of the policy samples


def discriminator_loss(
    apply, params, expert_x, expert_z, policy_x, policy_z, w_gp: float, policy_weight=None
) -> tuple[jnp.ndarray, DiscriminatorLoss]:
    """L_D of the module docstring on standardized feature pairs ``*_x`` [N, 2F] and codes ``*_z`` [N, 4]
    (``policy_weight`` as in :func:`lsgan_loss`)."""

    def score(x, z):
        return apply(params, jnp.concatenate([x, z], axis=-1))

    d_e, d_p = score(expert_x, expert_z), score(policy_x, policy_z)
    ls = lsgan_loss(d_e, d_p, policy_weight)
    gp = gradient_penalty(score, expert_x, expert_z)
    total = ls + 0.5 * w_gp * gp
    w = jnp.ones_like(d_p) if policy_weight is None else policy_weight
    d_policy = jnp.sum(w * d_p) / jnp.maximum(jnp.sum(w), 1.0)
    return total, DiscriminatorLoss(total, ls, gp, jnp.mean(d_e), d_policy)


# --- reference transitions, the replay buffer, the discriminator's state --------------------------


@struct.dataclass
class ReferenceTransitions:
    features: jnp.ndarray  # [G, C, N, F] motion features of every (gait, condition, frame)
    num_frames: jnp.ndarray  # [G] int32
    gait_code: jnp.ndarray  # [G] int32: one-hot index of each gait
    conditions: jnp.ndarray  # [K] int32: the conditions sampled (the experiment's episode.conditions)


def reference_transitions(tables, conditions) -> ReferenceTransitions:
    """Motion features of every reference frame from the env's :class:`ReferenceTables`."""
    feats = motion_features(
        tables.qpos, tables.qvel, tables.feet_heading.reshape(*tables.qpos.shape[:-1], 12)
    )
    return ReferenceTransitions(
        features=feats,
        num_frames=jnp.asarray(tables.num_frames, dtype=jnp.int32),
        gait_code=jnp.asarray(tables.gait_code, dtype=jnp.int32),
        conditions=jnp.asarray(conditions, dtype=jnp.int32),
    )


def sample_reference(ref: ReferenceTransitions, key, n: int):
    """``n`` reference transitions drawn uniformly over gaits, the allowed conditions and each clip's
    frames 0..N-2: (s [n, F], s' [n, F], gait one-hot [n, 4])."""
    k_g, k_c, k_f = jax.random.split(key, 3)
    g = jax.random.randint(k_g, (n,), 0, ref.features.shape[0])
    c = ref.conditions[jax.random.randint(k_c, (n,), 0, ref.conditions.shape[0])]
    f = jnp.floor(jax.random.uniform(k_f, (n,)) * (ref.num_frames[g] - 1)).astype(jnp.int32)
    s, s_next = ref.features[g, c, f], ref.features[g, c, f + 1]
    return s, s_next, jax.nn.one_hot(ref.gait_code[g], 4)


@struct.dataclass
class ReplayBuffer:
    """Circular buffer of policy transitions, filled one rollout ([M = T x B] samples) at a time."""

    s: jnp.ndarray  # [R * M, F]
    s_next: jnp.ndarray
    code: jnp.ndarray  # [R * M, 4]
    valid: jnp.ndarray  # [R * M] float: a finite transition
    rollouts: jnp.ndarray  # int32: rollouts written so far
    capacity_rollouts: int = struct.field(pytree_node=False, default=1)  # R


def empty_buffer(rollouts: int, rollout_size: int) -> ReplayBuffer:
    n = rollouts * rollout_size
    return ReplayBuffer(
        s=jnp.zeros((n, MOTION_FEATURE_SIZE)),
        s_next=jnp.zeros((n, MOTION_FEATURE_SIZE)),
        code=jnp.zeros((n, 4)),
        valid=jnp.zeros(n),
        rollouts=jnp.asarray(0, dtype=jnp.int32),
        capacity_rollouts=rollouts,
    )


def insert(buffer: ReplayBuffer, s, s_next, code, valid) -> ReplayBuffer:
    """Write one rollout's transitions (each [M, ...], M = the buffer's rollout size) over the oldest."""
    m = s.shape[0]
    if m * buffer.capacity_rollouts != buffer.s.shape[0]:
        raise ValueError(
            f"a rollout of {m} transitions does not fit a buffer of {buffer.capacity_rollouts} rollouts"
        )
    start = (buffer.rollouts % buffer.capacity_rollouts) * m

    def put(buf, x):
        return jax.lax.dynamic_update_slice_in_dim(buf, x.astype(buf.dtype), start, axis=0)

    return buffer.replace(
        s=put(buffer.s, s),
        s_next=put(buffer.s_next, s_next),
        code=put(buffer.code, code),
        valid=put(buffer.valid, valid),
        rollouts=buffer.rollouts + 1,
    )


def sample_buffer(buffer: ReplayBuffer, key, n: int):
    """``n`` transitions drawn uniformly from the written slots: (s, s', code, valid), each [n, ...];
    ``valid`` marks the finite ones (the loss drops the others)."""
    slots = buffer.s.shape[0]
    rollout_size = slots // buffer.capacity_rollouts
    written = jnp.minimum(buffer.rollouts * rollout_size, slots)
    idx = jnp.floor(jax.random.uniform(key, (n,)) * jnp.maximum(written, 1)).astype(jnp.int32)
    return buffer.s[idx], buffer.s_next[idx], buffer.code[idx], buffer.valid[idx]


@struct.dataclass
class AMPState:
    params: dict
    opt_state: optax.OptState
    feature_mean: jnp.ndarray  # [F] standardization of the discriminator inputs (reference statistics)
    feature_std: jnp.ndarray  # [F]
    buffer: ReplayBuffer


def standardize(state: AMPState, s, s_next):
    """[..., 2F]: both states standardized with the reference statistics."""
    z = lambda x: (x - state.feature_mean) / state.feature_std  # noqa: E731
    return jnp.concatenate([z(s), z(s_next)], axis=-1)


class AMP:
    """The discriminator's pure functions for one experiment: ``init``, ``scores`` and ``step``."""

    def __init__(self, config: AMPConfig, reference: ReferenceTransitions, rollout_size: int):
        self.config = config
        self.reference = reference
        self.rollout_size = rollout_size
        self.network = Discriminator(config.hidden)
        self.optimizer = optax.chain(
            optax.clip_by_global_norm(config.max_grad_norm),
            optax.adamw(config.learning_rate, weight_decay=config.weight_decay),
        )

    def init(self, key) -> AMPState:
        # Statistics over every real frame (clips are padded to the longest) of the sampled conditions.
        ref = self.reference
        feats = np.asarray(ref.features[:, ref.conditions])  # [G, K, N, F]
        real = np.arange(feats.shape[2]) < np.asarray(ref.num_frames)[:, None]  # [G, N]
        frames = feats[np.broadcast_to(real[:, None], feats.shape[:3])]  # [M, F]
        mean, std = jnp.asarray(frames.mean(0)), jnp.asarray(frames.std(0))
        params = self.network.init(key, jnp.zeros((1, 2 * MOTION_FEATURE_SIZE + 4)))
        return AMPState(
            params=params,
            opt_state=self.optimizer.init(params),
            feature_mean=mean,
            feature_std=jnp.maximum(std, self.config.feature_std_floor),
            buffer=empty_buffer(self.config.replay_rollouts, self.rollout_size),
        )

    def scores(self, state: AMPState, s, s_next, code):
        """D(s, s', z) [...] of transitions s, s' [..., F] with gait codes [..., 4]."""
        return self.network.apply(state.params, jnp.concatenate([standardize(state, s, s_next), code], -1))

    def step(self, state: AMPState, key, n: int) -> tuple[AMPState, DiscriminatorLoss]:
        """One discriminator step on ``n`` replayed policy and ``n`` reference transitions."""
        k_ref, k_pol = jax.random.split(key)
        e_s, e_n, e_z = sample_reference(self.reference, k_ref, n)
        p_s, p_n, p_z, p_valid = sample_buffer(state.buffer, k_pol, n)

        def loss(params):
            return discriminator_loss(
                self.network.apply,
                params,
                standardize(state, e_s, e_n),
                e_z,
                standardize(state, p_s, p_n),
                p_z,
                self.config.gradient_penalty,
                p_valid,
            )

        (_, parts), grads = jax.value_and_grad(loss, has_aux=True)(state.params)
        updates, opt_state = self.optimizer.update(grads, state.opt_state, state.params)
        return state.replace(params=optax.apply_updates(state.params, updates), opt_state=opt_state), parts
