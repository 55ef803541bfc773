"""Shared fixtures. JAX runs on the CPU in tests; motion data comes from the usual search path."""

from __future__ import annotations

import os

os.environ.setdefault("JAX_PLATFORMS", "cpu")

import pytest

from omnimimic_jax.dynamics import Go2Dynamics
from omnimimic_jax.motion import load_set
from omnimimic_jax.motion.sources import MotionDataNotFound


@pytest.fixture(scope="session")
def dynamics() -> Go2Dynamics:
    return Go2Dynamics()


def _load_or_skip(name: str, dynamics: Go2Dynamics):
    try:
        return load_set(name, dynamics=dynamics)
    except MotionDataNotFound as err:
        # CI sets OMNIMIMIC_REQUIRE_MOTIONS=1: there a missing data folder is a failure, not a skip.
        if os.environ.get("OMNIMIMIC_REQUIRE_MOTIONS") == "1":
            raise
        pytest.skip(str(err))


@pytest.fixture(scope="session")
def default_set(dynamics):
    """The four forward clips of ``trot_pace_canter_pronk``."""
    return _load_or_skip("trot_pace_canter_pronk", dynamics)


@pytest.fixture(scope="session")
def long_set(dynamics):
    return _load_or_skip("long_clips", dynamics)


@pytest.fixture(scope="session")
def default_bank(default_set, dynamics):
    """R3 label arrays of every gait of the default set, built in-process (about 6 s)."""
    from omnimimic_jax.labels import bank

    return {g: bank.build_gait_bank(dynamics, c) for g, c in default_set.clips.items()}
