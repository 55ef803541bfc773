"""Actors and critics (Flax linen), and the diagonal Gaussian policy.

* :class:`DenseActor`: MLP 49 -> 512 -> 256 -> 128 -> 12 (ELU), APEX's widths; 191,372 parameters.
* :class:`SMPActor` (the paper's Eq. 6): a = a_sh(o, z) + gamma_r sum_k w_k(z) r_k(o), with
  a shared MLP on (o, z) 49 -> 512 -> 160 -> 128 -> 12, K = 4 residual MLPs on o (45, the observation
  without the gait code) 45 -> 142 -> 57 -> 12 with tanh outputs, and a gate w = softmax(W z + b),
  W initialised to ``GATE_INIT`` x identity so gait k starts on branch k. These widths give exactly the
  dense actor's 191,372 parameters (tested): 129,836 shared + 4 x 15,379 branches + 20 gate.
* :class:`Critic`: MLP 81 -> 512 -> 256 -> 128 -> 1 (ELU); the style and task critics are two of them.

The policy's standard deviation is a learned, state-independent vector (log parametrised, std 1 at
initialisation, not counted in |theta_pi|).
"""

from __future__ import annotations

import math

import flax.linen as nn
import jax
import jax.numpy as jnp

from omnimimic_jax.core.observation import GAITS

NUM_GAITS = len(GAITS)  # the gait code closes every actor observation (observation.actor_obs_terms)
ACTION_SIZE = 12
DENSE_WIDTHS = (512, 256, 128)
SMP_SHARED_WIDTHS = (512, 160, 128)
SMP_BRANCH_WIDTHS = (142, 57)
SMP_BRANCHES = 4
GATE_INIT = 2.0
CRITIC_WIDTHS = (512, 256, 128)


class MLP(nn.Module):
    widths: tuple[int, ...]
    out: int
    out_scale: float = 1.0  # gain of the last layer's initialisation

    @nn.compact
    def __call__(self, x):
        for w in self.widths:
            x = nn.elu(nn.Dense(w, kernel_init=nn.initializers.orthogonal(math.sqrt(2.0)))(x))
        return nn.Dense(self.out, kernel_init=nn.initializers.orthogonal(self.out_scale))(x)


class DenseActor(nn.Module):
    """Mean action [12] from the 49-dim actor observation (its last 4 entries are the gait code)."""

    widths: tuple[int, ...] = DENSE_WIDTHS

    @nn.compact
    def __call__(self, obs):
        return MLP(self.widths, ACTION_SIZE, out_scale=0.01)(obs)


class SMPActor(nn.Module):
    """Shared-residual multi-gait policy, Eq. 6. ``obs`` [..., 49] = (o [45], z [4])."""

    shared_widths: tuple[int, ...] = SMP_SHARED_WIDTHS
    branch_widths: tuple[int, ...] = SMP_BRANCH_WIDTHS
    branches: int = SMP_BRANCHES
    gamma_r: float = 0.2

    def setup(self):
        self.shared = MLP(self.shared_widths, ACTION_SIZE, out_scale=0.01)
        self.residuals = [MLP(self.branch_widths, ACTION_SIZE, out_scale=0.01) for _ in range(self.branches)]
        self.gate = nn.Dense(
            self.branches,
            kernel_init=lambda key, shape, dtype=jnp.float32: GATE_INIT * jnp.eye(*shape, dtype=dtype),
        )

    def gate_weights(self, gait_code):
        """Softmax weights w_k(z) [..., K]; they sum to one."""
        return jax.nn.softmax(self.gate(gait_code), axis=-1)

    def residual_outputs(self, o):
        """Per-branch tanh-bounded residuals r_k(o) [..., K, 12] in [-1, 1]."""
        return jnp.stack([jnp.tanh(branch(o)) for branch in self.residuals], axis=-2)

    def __call__(self, obs):
        o, z = obs[..., :-NUM_GAITS], obs[..., -NUM_GAITS:]
        a_shared = self.shared(obs)
        w = self.gate_weights(z)
        r = self.residual_outputs(o)
        return a_shared + self.gamma_r * jnp.einsum("...k,...kj->...j", w, r)


class Critic(nn.Module):
    widths: tuple[int, ...] = CRITIC_WIDTHS

    @nn.compact
    def __call__(self, obs):
        return MLP(self.widths, 1)(obs)[..., 0]


def make_actor(kind: str, gamma_r: float = 0.2) -> nn.Module:
    if kind == "smp":
        return SMPActor(gamma_r=gamma_r)
    if kind == "dense":
        return DenseActor()
    raise ValueError(f"actor '{kind}': expected 'smp' or 'dense'")


def count_params(params) -> int:
    return int(sum(x.size for x in jax.tree.leaves(params)))


# --- diagonal Gaussian policy --------------------------------------------------------------------


def gaussian_log_prob(mean, log_std, action):
    """Sum over action dimensions of the log density of N(mean, exp(log_std)^2)."""
    var = jnp.exp(2.0 * log_std)
    return jnp.sum(-0.5 * (action - mean) ** 2 / var - log_std - 0.5 * jnp.log(2.0 * jnp.pi), axis=-1)


def gaussian_entropy(log_std):
    """Entropy of the diagonal Gaussian, summed over action dimensions."""
    return jnp.sum(log_std + 0.5 * jnp.log(2.0 * jnp.pi * jnp.e))
