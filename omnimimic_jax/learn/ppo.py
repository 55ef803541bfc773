"""Multi-critic PPO as pure functions: GAE per reward group with time-out bootstrapping, advantage
normalization and weighting, the clipped losses and the adaptive-KL learning rate (rsl_rl's defaults,
APEX's multi-critic variant; see ``../shared/reference/apex_digest.md`` section 5)."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
from flax import struct

from omnimimic_jax.core import reflection
from omnimimic_jax.core.settings import sweepable
from omnimimic_jax.learn import networks


# Static: the batch layout and the optimizer (built once); every other field may differ across the variants
# of a sweep (omnimimic_jax.core.settings).
@sweepable("steps_per_env", "epochs", "minibatches", "max_grad_norm")
@dataclasses.dataclass(frozen=True)
class PPOConfig:
    steps_per_env: int = 24
    epochs: int = 5
    minibatches: int = 4
    gamma: float = 0.99
    lam: float = 0.95
    clip: float = 0.2
    value_clip: float = 0.2
    value_coef: float = 1.0
    entropy_coef: float = 0.01
    max_grad_norm: float = 1.0
    learning_rate: float = 1e-3
    desired_kl: float = 0.01
    lr_min: float = 1e-5
    lr_max: float = 1e-2
    group_weights: tuple[float, float] = (0.5, 0.5)  # (w_style, w_task)
    init_std: float = 1.0
    # Weight of the mirror loss (rsl_rl's symmetry module; 0.1 is its common setting): the actor's mean
    # for the mirrored observation should be the mirrored mean. 0 = the paper (no symmetry term).
    mirror_coef: float = 0.0


def gae(rewards, values, next_values, dones, truncated, gamma, lam):
    """Generalized advantage estimation for one reward group, time-major ``[T, B]``.

    ``next_values[t]`` is V(s_{t+1}) for a continuing step and V(s_terminal) at a time-out (the value of
    the state the episode was cut in, not of the next episode's first state). A termination
    (``dones`` and not ``truncated``) bootstraps nothing:

        delta_t = r_t + gamma * V_next_t * (1 - terminated_t) - V_t
        A_t     = delta_t + gamma * lam * (1 - done_t) * A_{t+1}

    Returns (advantages, returns = advantages + values), both [T, B].
    """
    terminated = dones * (1.0 - truncated)
    deltas = rewards + gamma * next_values * (1.0 - terminated) - values

    def backward(carry, x):
        delta, done = x
        adv = delta + gamma * lam * (1.0 - done) * carry
        return adv, adv

    _, adv = jax.lax.scan(backward, jnp.zeros_like(deltas[0]), (deltas, dones), reverse=True)
    return adv, adv + values


def normalize_advantages(adv):
    """(A - mean) / (std + 1e-8) over the whole rollout."""
    return (adv - adv.mean()) / (adv.std() + 1e-8)


def combine_advantages(advantages, weights):
    """Each group's advantage normalized, then averaged: sum_g w_g norm(A_g). ``advantages`` [G, ...]."""
    return sum(w * normalize_advantages(a) for w, a in zip(weights, advantages, strict=True))


def clipped_surrogate(log_prob, old_log_prob, advantages, clip):
    """-mean(min(rho A, clip(rho, 1 +- eps) A)), rho = exp(log_prob - old_log_prob)."""
    ratio = jnp.exp(log_prob - old_log_prob)
    return -jnp.mean(jnp.minimum(ratio * advantages, jnp.clip(ratio, 1.0 - clip, 1.0 + clip) * advantages))


def clipped_value_loss(values, old_values, returns, clip):
    """mean(max((V - R)^2, (V_old + clip(V - V_old, +-eps) - R)^2))."""
    clipped = old_values + jnp.clip(values - old_values, -clip, clip)
    return jnp.mean(jnp.maximum((values - returns) ** 2, (clipped - returns) ** 2))


def gaussian_kl(mean_old, log_std_old, mean_new, log_std_new):
    """Mean over the batch of KL(old || new) of diagonal Gaussians, summed over action dimensions:

        KL = sum_i [ (expm1(2 r_i) - 2 r_i) / 2 + (mu_old - mu_new)_i^2 / (2 sigma_new_i^2) ],
        r_i = log sigma_old_i - log sigma_new_i,

    the textbook log(sigma_new / sigma_old) + (sigma_old^2 + d^2) / (2 sigma_new^2) - 1/2 rearranged so
    that nothing cancels: an unchanged policy gives 0 (not +-1e-7 of float32 noise per dimension, whose
    sign used to decide the schedule's first step of an iteration), and a changed one a KL >= 0."""
    r = log_std_old - log_std_new
    spread = 0.5 * (jnp.expm1(2.0 * r) - 2.0 * r)
    kl = spread + (mean_old - mean_new) ** 2 / (2.0 * jnp.exp(2.0 * log_std_new))
    return jnp.mean(jnp.sum(kl, axis=-1))


def adapt_learning_rate(lr, kl, config: PPOConfig):
    """rsl_rl's schedule: KL > 2 x desired -> lr / 1.5; KL < desired / 2 -> lr x 1.5; within bounds.

    rsl_rl also asks KL > 0 before raising the rate, but its PPO's KL adds 1e-5 inside the log, so that
    test always passes; ours has no such bias, and a zero KL (the policy has not moved yet: an iteration's
    first minibatch) raises the rate as rsl_rl's does, instead of hanging on the sign of rounding."""
    lr = jnp.where(kl > 2.0 * config.desired_kl, lr / 1.5, lr)
    lr = jnp.where(kl < 0.5 * config.desired_kl, lr * 1.5, lr)
    return jnp.clip(lr, config.lr_min, config.lr_max)


@struct.dataclass
class Minibatch:
    """One minibatch of N samples; values and returns per group (style, task)."""

    # [N, 49] actor observations as observed: the update normalizes each minibatch's (and, for the mirror
    # loss, their mirror images') with the iteration's statistics, so no mirrored copy is gathered
    obs: jnp.ndarray
    critic_obs: jnp.ndarray  # [N, 81] normalized critic observations
    action: jnp.ndarray  # [N, 12]
    log_prob: jnp.ndarray  # [N] under the rollout policy
    mean: jnp.ndarray  # [N, 12] rollout policy mean (for the KL)
    advantage: jnp.ndarray  # [N] combined, normalized
    values: jnp.ndarray  # [2, N] rollout values
    returns: jnp.ndarray  # [2, N]


@struct.dataclass
class LossParts:
    surrogate: jnp.ndarray
    value: jnp.ndarray
    entropy: jnp.ndarray
    mirror: jnp.ndarray


def mirror_loss(mirrored_out, actor_out):
    """Mean over samples and joints of (mu(M_o o) - M_a mu(o))^2, rsl_rl's symmetry loss: ``mirrored_out``
    [N, 12] the actor's means for the mirrored observations M_o o, ``actor_out`` [N, 12] its means for o
    (a fixed target: no gradient flows through it); M_a = :func:`reflection.reflect_joints`. Zero for a
    mirror-symmetric policy."""
    target = reflection.reflect_joints(jax.lax.stop_gradient(actor_out))
    return jnp.mean((mirrored_out - target) ** 2)


def ppo_loss(actor_out, log_std, values, batch: Minibatch, config: PPOConfig, mirror=0.0):
    """Total loss and its parts: surrogate + value_coef x value - entropy_coef x entropy
    + mirror_coef x mirror.

    ``actor_out`` [N, 12] the new means and ``values`` [2, N] the new style and task values; the value
    loss is averaged over the two heads. ``mirror``: the :func:`mirror_loss` of the new means (0 where
    it is not computed).
    """
    log_prob = networks.gaussian_log_prob(actor_out, log_std, batch.action)
    surrogate = clipped_surrogate(log_prob, batch.log_prob, batch.advantage, config.clip)
    value = jnp.mean(
        jnp.stack(
            [
                clipped_value_loss(values[g], batch.values[g], batch.returns[g], config.value_clip)
                for g in range(2)
            ]
        )
    )
    entropy = networks.gaussian_entropy(log_std)
    mirror = jnp.asarray(mirror, jnp.float32)
    total = (
        surrogate + config.value_coef * value - config.entropy_coef * entropy + config.mirror_coef * mirror
    )
    return total, LossParts(surrogate=surrogate, value=value, entropy=entropy, mirror=mirror)
