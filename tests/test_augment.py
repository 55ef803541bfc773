"""Reversal and reflection: involutions, commuting, and agreement with re-deriving from positions."""

import dataclasses

import numpy as np
import pytest

from omnimimic_jax.core import reflection
from omnimimic_jax.motion import augment
from omnimimic_jax.motion import clip as clip_lib

ARRAY_FIELDS = [f.name for f in dataclasses.fields(clip_lib.Clip) if f.metadata.get("pytree_node", True)]


# Fields that clip_from_qpos derives from positions (phase and source_frame are bookkeeping).
DERIVED_FIELDS = [
    "qpos",
    "qvel",
    "qacc",
    "base_lin_vel",
    "base_ang_vel",
    "foot_pos_world",
    "foot_pos_heading",
    "contact",
    "command",
]


def _assert_same(a, b, atol=1e-12, fields=ARRAY_FIELDS):
    for name in fields:
        np.testing.assert_allclose(
            np.asarray(getattr(a, name), dtype=float),
            np.asarray(getattr(b, name), dtype=float),
            atol=atol,
            err_msg=name,
        )


@pytest.fixture(scope="module")
def trot(default_set):
    return default_set.clips["trot"]


def test_involutions_and_commuting(trot):
    _assert_same(augment.reverse(augment.reverse(trot)), trot)
    _assert_same(augment.reflect(augment.reflect(trot)), trot)
    _assert_same(augment.reflect(augment.reverse(trot)), augment.reverse(augment.reflect(trot)))
    assert augment.reverse(augment.reflect(trot)).condition == (-1, -1)


def test_four_conditions_order(trot):
    conds = augment.four_conditions(trot)
    assert [c.condition for c in conds] == list(clip_lib.CONDITIONS)
    assert clip_lib.CONDITIONS == ((1, 1), (-1, 1), (1, -1), (-1, -1))
    n = trot.num_frames
    np.testing.assert_array_equal(conds[1].source_frame, np.arange(n)[::-1])
    np.testing.assert_array_equal(conds[2].source_frame, np.arange(n))


def test_reversal_matches_differencing_the_reversed_positions(trot, dynamics):
    rev = augment.reverse(trot)
    window = clip_lib.command_window(trot.contact)
    fresh = clip_lib.clip_from_qpos(rev.qpos, trot.fps, trot.gait, dynamics, window=window)
    _assert_same(
        rev,
        fresh,
        atol=1e-9,
        fields=DERIVED_FIELDS,
    )
    # Re-anchored: the reversed clip starts where the forward clip starts.
    np.testing.assert_allclose(rev.qpos[0, :2], trot.qpos[0, :2], atol=1e-12)
    np.testing.assert_allclose(rev.qpos[-1, :2] - rev.qpos[0, :2], trot.qpos[0, :2] - trot.qpos[-1, :2])
    # Touchdowns and liftoffs swap.
    td_fwd = clip_lib.touchdowns(trot.contact[:, 0])
    lo_rev = np.flatnonzero(rev.contact[:-1, 0] & ~rev.contact[1:, 0]) + 1
    np.testing.assert_array_equal(np.sort(trot.num_frames - lo_rev), td_fwd)


def test_reflection_matches_kinematics_of_the_reflected_state(trot, dynamics):
    refl = augment.reflect(trot)
    window = clip_lib.command_window(trot.contact)
    fresh = clip_lib.clip_from_qpos(refl.qpos, trot.fps, trot.gait, dynamics, window=window)
    # The reflected clip's feet, from Pinocchio forward kinematics, are the mirrored feet.
    _assert_same(
        refl,
        fresh,
        atol=1e-9,
        fields=DERIVED_FIELDS,
    )
    np.testing.assert_allclose(
        refl.foot_pos_world[:, 0], trot.foot_pos_world[:, 1] * reflection.LINEAR_SIGN, atol=1e-12
    )


def test_command_signs(trot):
    fwd, rev, refl, rev_refl = augment.four_conditions(trot)
    assert fwd.command[:, 0].mean() > 0.5
    assert rev.command[:, 0].mean() < -0.5  # a reversed forward trot moves backwards
    assert (rev.command[:, 0] < 0).all()
    np.testing.assert_allclose(refl.command[:, 0], fwd.command[:, 0])
    np.testing.assert_allclose(refl.command[:, 1:], -fwd.command[:, 1:])
    np.testing.assert_allclose(rev_refl.command, -reflection.reflect_command(fwd.command)[::-1])
    # Phase: reversal maps p to (1 - p) mod 1 on the mirrored frame; reflection keeps it.
    np.testing.assert_allclose(rev.phase, np.mod(1 - fwd.phase[::-1], 1))
    np.testing.assert_allclose(refl.phase, fwd.phase)
