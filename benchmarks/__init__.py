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


def excess(mine: dict[str, float], solo: dict[str, float], k: int) -> list[tuple[str, float, float]]:
    """``(group, the K-variant program's value, K x the single run's)`` for every group of either (time by
    phase, bytes by instruction kind, ...), largest excess first; a group one side lacks counts 0 there."""
    rows = [(g, mine.get(g, 0.0), k * solo.get(g, 0.0)) for g in set(mine) | set(solo)]
    return sorted(rows, key=lambda r: -(r[1] - r[2]))
