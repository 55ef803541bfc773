"""benchmarks.small_cholesky: its library side is the lower factor the fused one computes, and the
benchmark writes one row per batch size."""

import json

import numpy as np

from benchmarks import small_cholesky
from omnimimic_jax.core.cholesky import fused_cholesky


def test_library_cholesky_is_the_lower_factor():
    a = small_cholesky.spd_batch(3, 6, seed=1)
    np.testing.assert_allclose(
        np.asarray(small_cholesky.library_cholesky(a)), np.asarray(fused_cholesky(a)), atol=2e-5
    )


def test_the_benchmark_writes_a_row_per_batch(tmp_path):
    out = tmp_path / "cholesky.json"
    small_cholesky.main(["--n", "4", "--batch", "2", "3", "--repeats", "2", "--out", str(out)])
    rows = json.loads(out.read_text())["rows"]
    assert [r["batch"] for r in rows] == [2, 3]
    for r in rows:
        assert r["library_us"] > 0 and r["fused_us"] > 0
        assert r["library_error"] < 1e-5 and r["fused_error"] < 1e-5
