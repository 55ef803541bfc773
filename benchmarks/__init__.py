"""Benchmark scripts (``python -m benchmarks.NAME``); figures go to ``benchmarks/RESULTS.md``."""

import jax

from omnimimic_jax.core import provenance


def program_header(experiment: str, overrides) -> dict:
    """What a compiled-program benchmark's JSON opens with: the device and backend it ran on, JAX's
    version, the commit, and the experiment with its ``--set`` overrides."""
    return {
        "device": jax.devices()[0].device_kind,
        "backend": jax.default_backend(),
        "jax": jax.__version__,
        "commit": provenance.commit(),
        "experiment": experiment,
        "overrides": overrides,
    }
