"""omnimimic_jax.core.cholesky: the fused factor against NumPy and by hand, and the lowering swap itself,
installed here for the CPU (training installs it for CUDA only) so that CI sees the dispatch work."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from benchmarks.small_cholesky import spd_batch
from omnimimic_jax.core import cholesky


def _lowered(fn, x) -> str:
    return jax.jit(fn).lower(x).as_text()


# JAX caches a program's lowering, so every assertion on what a lowering holds uses a shape no other
# test lowered (which is also why training installs the rule before its first trace).
_batches = iter(range(7, 100))


def _fresh(n: int) -> jax.Array:
    return spd_batch(next(_batches), n)


@pytest.fixture
def fused_on_cpu():
    assert cholesky.lowering("cpu") == "library"
    assert cholesky.install("cpu") == "fused"
    try:
        yield
    finally:
        cholesky.uninstall("cpu")
    assert cholesky.lowering("cpu") == "library"


def test_fused_factor_of_a_hand_factored_matrix():
    # [[4, 2], [2, 5]] = L L^T with L = [[2, 0], [1, 2]].
    lower = cholesky.fused_cholesky(jnp.array([[4.0, 2.0], [2.0, 5.0]]))
    np.testing.assert_allclose(np.asarray(lower), [[2.0, 0.0], [1.0, 2.0]], atol=1e-6)


def test_fused_factor_matches_numpy_and_reads_only_the_lower_triangle():
    a = np.asarray(spd_batch(6, 18, seed=3))
    expected = np.linalg.cholesky(a.astype(np.float64))
    garbage = a + np.triu(np.full_like(a, 7.0), 1)  # upper triangle ignored, as lax.linalg.cholesky's
    lower = np.asarray(cholesky.fused_cholesky(jnp.asarray(garbage)))
    np.testing.assert_allclose(lower, expected, rtol=0, atol=2e-5)
    assert np.all(np.triu(lower, 1) == 0.0)


def test_a_matrix_that_is_not_positive_definite_comes_back_all_nan():
    a = jnp.stack([jnp.eye(3), jnp.diag(jnp.array([1.0, -1.0, 1.0]))])
    lower = np.asarray(cholesky.fused_cholesky(a))
    assert np.all(np.isfinite(lower[0])) and np.all(np.isnan(lower[1]))


def test_installed_rule_replaces_the_library_call_for_small_matrices_only(fused_on_cpu):
    small, large = _fresh(18), _fresh(cholesky.MAX_FUSED_N + 1)
    assert "potrf" not in _lowered(jnp.linalg.cholesky, small)
    assert "potrf" in _lowered(jnp.linalg.cholesky, large)
    np.testing.assert_allclose(
        np.asarray(jax.jit(jnp.linalg.cholesky)(small)),
        np.linalg.cholesky(np.asarray(small, np.float64)),
        atol=2e-5,
    )


def test_mjx_style_solve_and_its_gradient_are_unchanged_under_the_fused_rule():
    # What MJX runs: cho_factor then cho_solve, differentiated through (the primitive's own JVP rule).
    a = _fresh(18)
    b = jnp.ones(a.shape[:2])

    def solve_sum(a):
        factor = jax.scipy.linalg.cho_factor(a)
        return jnp.sum(jax.vmap(jax.scipy.linalg.cho_solve, in_axes=((0, None), 0))(factor, b) ** 2)

    library = jax.jit(jax.value_and_grad(solve_sum))(a)
    cholesky.install("cpu")
    try:
        assert "potrf" not in _lowered(jax.value_and_grad(solve_sum), a)
        fused = jax.jit(jax.value_and_grad(solve_sum))(a)
    finally:
        cholesky.uninstall("cpu")
    np.testing.assert_allclose(fused[0], library[0], rtol=1e-5)
    np.testing.assert_allclose(fused[1], library[1], rtol=1e-4, atol=1e-6)


def test_go2env_hook_installs_only_when_asked(monkeypatch):
    monkeypatch.delenv(cholesky.REQUEST_ENV, raising=False)
    assert cholesky.install_if_requested("cpu") == "library"
    assert "potrf" in _lowered(jnp.linalg.cholesky, _fresh(6))
    monkeypatch.setenv(cholesky.REQUEST_ENV, "1")
    try:
        assert cholesky.install_if_requested("cpu") == "fused"
        assert "potrf" not in _lowered(jnp.linalg.cholesky, _fresh(6))
    finally:
        cholesky.uninstall("cpu")


def test_install_is_idempotent_and_uninstall_restores_the_library(fused_on_cpu):
    assert cholesky.install("cpu") == "fused"
    assert "potrf" not in _lowered(jnp.linalg.cholesky, _fresh(6))
    cholesky.uninstall("cpu")
    assert "potrf" in _lowered(jnp.linalg.cholesky, _fresh(6))
    cholesky.install("cpu")  # the fixture uninstalls again


def test_a_cpu_process_records_the_library_lowering_whatever_cuda_has():
    was = cholesky.lowering("cuda")
    cholesky.install("cuda")  # as Go2Env does; the CPU still runs LAPACK
    try:
        assert cholesky.lowering("cuda") == "fused"
        assert cholesky.current_platform() != "cpu" or cholesky.lowering() == "library"
    finally:
        if was == "library":
            cholesky.uninstall("cuda")
