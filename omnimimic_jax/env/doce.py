"""Demonstration-guided Omnidirectional Command Expansion (DOCE, the paper's Eq. 5), and the uniform
command sampler of the baselines, behind one signature (the env draws both from one key and keeps the
one ``command.uniform_commands`` names, so runs with either train as one program).

``sampler(key, reference_command, s_x, s_r, p, c_max) -> command``, one env, shapes [3]:
``reference_command`` = c^E, the selected reference's command (v_x, v_y m/s, w_z rad/s) at its current
frame; ``s_x, s_r`` in {-1, +1} the condition's signs; ``p`` in [0, 1] the progress.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

C_MAX = (2.0, 2.0, 1.5)  # m/s, m/s, rad/s


def doce_command(key, reference_command, s_x, s_r, p, c_max=C_MAX):
    """Eq. 5: c~ = (1 - p) c^E + p S (c_max * xi), xi ~ U(-1, 1)^3 independent per axis;
    c = clip(c~, -c_max, c_max); v_x <- s_x |v_x|, with S = diag(s_x, s_r, s_r)."""
    c_max = jnp.asarray(c_max)
    xi = jax.random.uniform(key, (3,), minval=-1.0, maxval=1.0)
    signs = jnp.stack([s_x, s_r, s_r]).astype(jnp.float32)
    c = (1.0 - p) * reference_command + p * signs * (c_max * xi)
    c = jnp.clip(c, -c_max, c_max)
    return c.at[0].set(s_x * jnp.abs(c[0]))


def uniform_command(key, reference_command, s_x, s_r, p, c_max=C_MAX):
    """Baselines: each component independently uniform over [-c_max, c_max] (the other arguments
    are accepted and ignored so both samplers share one signature)."""
    del reference_command, s_x, s_r, p
    c_max = jnp.asarray(c_max)
    return jax.random.uniform(key, (3,), minval=-c_max, maxval=c_max)


def gated_expansion(expansion, planar_gain, gate):
    """One iteration of DOCE's per-clip expansion counts: ``expansion`` [G, 2] (iterations advanced, per
    gait and clip direction: forward, time-reversed), ``planar_gain`` [G, 2] the rollout's
    sum(c_xy . v_xy) / sum(|c_xy|^2) of each (dimensionless: 1 follows the planar command, 0 ignores
    it), ``gate`` [] tau. Each count advances by 1 where ``gate`` <= 0 (the paper: every count is then
    the iteration i) or where its gain is >= tau, and holds otherwise; p = min(e / I_c, 1) reads it."""
    advance = (gate <= 0.0) | (planar_gain >= gate)
    return expansion + advance.astype(expansion.dtype)
