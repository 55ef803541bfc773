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


def lateral_gain(command_y, velocity_y, gait_code):
    """Per gait [G], sum(c_y v_y) / sum(c_y^2) over its transitions: the least-squares slope through 0 of
    the base's lateral velocity v_y (m/s) on the lateral command c_y (m/s). 1 follows the command, 0
    ignores it, negative steps the other way; 0 where a gait got no lateral command."""
    num = _gait_sums(command_y * velocity_y, gait_code)
    den = _gait_sums(command_y * command_y, gait_code)
    return jnp.where(den > 0, num / jnp.where(den > 0, den, 1.0), 0.0)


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


@struct.dataclass
class GaitMetrics:
    lateral_gain: PerGait  # sum(c_y v_y) / sum(c_y^2), :func:`lateral_gain`
    lateral_gain_forward: PerGait  # the same over transitions that follow a forward clip (s_x = +1)
    lateral_gain_reversed: PerGait  # ... a time-reversed clip (s_x = -1)
    lin_vel_error: PerGait  # mean |c_xy - v_xy| (m/s)
    yaw_rate_error: PerGait  # mean |c_wz - w_z| (rad/s)
    failures_per_1000: PerGait  # episodes ended by a failure (not a time-out) per 1,000 of the gait's steps


GROUP = "by_gait"  # the metrics' prefix in metrics.jsonl: by_gait/<metric>/<gait>


def gait_metrics(lateral, clip_direction, lin_vel_error, yaw_rate_error, failed, gait_code) -> GaitMetrics:
    """The rollout's per-gait metrics. ``lateral`` [T, B, 2]: (c_y, v_y) m/s, base frame (the command and
    the base velocity after the step); ``clip_direction`` [T, B]: the reference's s_x (+1 forward, -1
    time-reversed); the errors [T, B]; ``failed`` [T, B]: 1 where the step ended its episode by a failure;
    ``gait_code`` [T, B, G]. Every gait gets a value, trained or not (a stacked program's runs may train
    different gaits with one env config): :func:`keep_gaits` drops the others from a run's logged row."""
    c_y, v_y = lateral[..., 0], lateral[..., 1]
    forward = (clip_direction > 0)[..., None].astype(gait_code.dtype)
    return GaitMetrics(
        lateral_gain=PerGait.of(lateral_gain(c_y, v_y, gait_code)),
        lateral_gain_forward=PerGait.of(lateral_gain(c_y, v_y, gait_code * forward)),
        lateral_gain_reversed=PerGait.of(lateral_gain(c_y, v_y, gait_code * (1.0 - forward))),
        lin_vel_error=PerGait.of(gait_means(lin_vel_error, gait_code)),
        yaw_rate_error=PerGait.of(gait_means(yaw_rate_error, gait_code)),
        failures_per_1000=PerGait.of(1000.0 * gait_means(failed, gait_code)),
    )


def keep_gaits(row: dict[str, float], gaits) -> dict[str, float]:
    """A flat metrics row without the ``by_gait/<metric>/<gait>`` entries of gaits not in ``gaits`` (the
    names a run trains), so ``metrics.jsonl`` has no column for a gait the run never saw."""
    untrained = set(GAITS) - set(gaits)
    return {
        k: v for k, v in row.items() if not (k.startswith(f"{GROUP}/") and k.rsplit("/", 1)[1] in untrained)
    }
