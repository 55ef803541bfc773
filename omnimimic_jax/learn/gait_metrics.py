"""Training metrics split by gait: how each gait follows its commands during training.

A four-gait run's all-gait means (``lin_vel_error``, ``yaw_rate_error``) hide which gait fails. Issue #43
found pronk's forward clip alone not stepping sideways, visible only in evaluation probes after training;
these metrics show it in ``metrics.jsonl`` while the run trains, as ``by_gait/<metric>/<gait>``. The lateral
gain is also split by the reference's direction s_x (forward clips, conditions 0 and 2; time-reversed, 1 and
3): the probes found lateral stepping in reversed clips only (``artifacts/diagnostics/lateral/README.md``).

Every function takes one rollout's time-major buffers [T, B] and the actor observation's one-hot gait code
[T, B, G] (G = len(GAITS), in the order of :data:`~omnimimic_jax.core.observation.GAITS`) and returns [G].
Sums are elementwise products summed, not matmuls: a GPU's default float32 matmul is TF32.
"""

from __future__ import annotations

import jax.numpy as jnp
from flax import struct

from omnimimic_jax.core.observation import GAITS


def _gait_sums(values, gait_code):
    """Sum of ``values`` [T, B] over each gait's transitions: [G]."""
    return jnp.sum(values.reshape(-1, 1) * gait_code.reshape(-1, gait_code.shape[-1]), axis=0)


def gait_means(values, gait_code):
    """Mean of ``values`` [T, B] over each gait's transitions: [G]; 0 for a gait with none."""
    return _gait_sums(values, gait_code) / jnp.maximum(_gait_sums(jnp.ones_like(values), gait_code), 1.0)


def _gain(command_dot_velocity, command_squared, gait_code):
    """Per gait [G], sum(c . v) / sum(|c|^2) of the per-transition products [T, B]; 0 where a gait got no
    command (0, not 0 / 0)."""
    num = _gait_sums(command_dot_velocity, gait_code)
    den = _gait_sums(command_squared, gait_code)
    return jnp.where(den > 0, num / jnp.where(den > 0, den, 1.0), 0.0)


def lateral_gain(command_y, velocity_y, gait_code):
    """Per gait [G], sum(c_y v_y) / sum(c_y^2) over its transitions: the least-squares slope through 0 of
    the base's lateral velocity v_y (m/s) on the lateral command c_y (m/s). 1 follows the command, 0
    ignores it, negative steps the other way; 0 where a gait got no lateral command."""
    return _gain(command_y * velocity_y, command_y * command_y, gait_code)


def planar_gain(command_xy, velocity_xy, gait_code):
    """Per gait [G], sum(c . v) / sum(|c|^2) over its transitions of the planar command c and base
    velocity v ([T, B, 2] each, m/s, base frame): the share of the commanded planar velocity followed
    (1 follows, 0 ignores; a policy that follows v_x and ignores c_y scores about 1/2 over DOCE's full
    box); 0 where a gait got no planar command."""
    return _gain(jnp.sum(command_xy * velocity_xy, axis=-1), jnp.sum(command_xy**2, axis=-1), gait_code)


def by_direction(gain, command, velocity, clip_direction, gait_code):
    """[G, 2]: ``gain(command, velocity, code)`` (:func:`lateral_gain`, :func:`planar_gain`) of each gait
    over its forward-clip (s_x = +1) and its time-reversed (s_x = -1) transitions; ``clip_direction``
    [T, B]. The per-clip planar gain is the signal of DOCE's gated expansion (``doce.gated_expansion``)."""
    forward = (clip_direction > 0)[..., None].astype(gait_code.dtype)
    codes = (gait_code * forward, gait_code * (1.0 - forward))
    return jnp.stack([gain(command, velocity, code) for code in codes], axis=-1)


@struct.dataclass
class PerGait:
    """One value per gait; the field names are :data:`GAITS`, in the gait code's order."""

    trot: jnp.ndarray
    pace: jnp.ndarray
    canter: jnp.ndarray
    pronk: jnp.ndarray

    @classmethod
    def of(cls, values) -> PerGait:
        """``values`` [G] in :data:`GAITS` order."""
        return cls(*(values[i] for i in range(len(GAITS))))

    def as_array(self):
        """The values [G] in :data:`GAITS` order (the inverse of :meth:`of`)."""
        return jnp.stack([getattr(self, g) for g in GAITS])


@struct.dataclass
class GaitMetrics:
    lateral_gain: PerGait  # sum(c_y v_y) / sum(c_y^2), :func:`lateral_gain`
    lateral_gain_forward: PerGait  # the same over transitions that follow a forward clip (s_x = +1)
    lateral_gain_reversed: PerGait  # ... a time-reversed clip (s_x = -1)
    lin_vel_error: PerGait  # mean |c_xy - v_xy| (m/s)
    yaw_rate_error: PerGait  # mean |c_wz - w_z| (rad/s)
    failures_per_1000: PerGait  # episodes ended by a failure (not a time-out) per 1,000 of the gait's steps
    planar_gain_forward: PerGait  # sum(c . v) / sum(|c|^2) over forward-clip transitions, :func:`planar_gain`
    planar_gain_reversed: PerGait  # ... time-reversed ones
    expansion_p_forward: PerGait  # the DOCE p the gait's forward clips drew at in this rollout
    expansion_p_reversed: PerGait  # ... its time-reversed clips


GROUP = "by_gait"  # the metrics' prefix in metrics.jsonl: by_gait/<metric>/<gait>


def gait_metrics(
    lateral, longitudinal, clip_direction, lin_vel_error, yaw_rate_error, failed, gait_code, expansion_p
) -> GaitMetrics:
    """The rollout's per-gait metrics. ``lateral`` [T, B, 2]: (c_y, v_y) m/s, base frame (the command and
    the base velocity after the step), ``longitudinal`` the same of x; ``clip_direction`` [T, B]: the
    reference's s_x (+1 forward, -1 time-reversed); the errors [T, B]; ``failed`` [T, B]: 1 where the step
    ended its episode by a failure; ``gait_code`` [T, B, G]; ``expansion_p`` [G, 2] DOCE's p of each gait
    and clip direction. Every gait gets a value, trained or not (a stacked program's runs may train
    different gaits with one env config): :func:`keep_gaits` drops the others from a run's logged row."""
    c_y, v_y = lateral[..., 0], lateral[..., 1]
    command_xy = jnp.stack([longitudinal[..., 0], c_y], axis=-1)
    velocity_xy = jnp.stack([longitudinal[..., 1], v_y], axis=-1)
    lateral_split = by_direction(lateral_gain, c_y, v_y, clip_direction, gait_code)
    planar = by_direction(planar_gain, command_xy, velocity_xy, clip_direction, gait_code)
    return GaitMetrics(
        lateral_gain=PerGait.of(lateral_gain(c_y, v_y, gait_code)),
        lateral_gain_forward=PerGait.of(lateral_split[:, 0]),
        lateral_gain_reversed=PerGait.of(lateral_split[:, 1]),
        lin_vel_error=PerGait.of(gait_means(lin_vel_error, gait_code)),
        yaw_rate_error=PerGait.of(gait_means(yaw_rate_error, gait_code)),
        failures_per_1000=PerGait.of(1000.0 * gait_means(failed, gait_code)),
        planar_gain_forward=PerGait.of(planar[:, 0]),
        planar_gain_reversed=PerGait.of(planar[:, 1]),
        expansion_p_forward=PerGait.of(expansion_p[:, 0]),
        expansion_p_reversed=PerGait.of(expansion_p[:, 1]),
    )


def keep_gaits(row: dict[str, float], gaits) -> dict[str, float]:
    """A flat metrics row without the ``by_gait/<metric>/<gait>`` entries of gaits not in ``gaits`` (the
    names a run trains), so ``metrics.jsonl`` has no column for a gait the run never saw."""
    untrained = set(GAITS) - set(gaits)
    return {
        k: v for k, v in row.items() if not (k.startswith(f"{GROUP}/") and k.rsplit("/", 1)[1] in untrained)
    }
