"""Shared fixtures. JAX runs on the CPU in tests; motion data comes from the usual search path."""

from __future__ import annotations

import atexit
import os
import shutil
import subprocess
import sys
import tempfile

os.environ.setdefault("JAX_PLATFORMS", "cpu")
os.environ.setdefault("MUJOCO_GL", "egl")  # headless rendering tests; read when mujoco is imported


def _xla_knows(flag: str) -> bool:
    """Whether this jaxlib's XLA accepts ``flag``: it aborts a process on an unknown XLA_FLAGS entry, so a
    throwaway process asks (about 2 s; a known flag is then in XLA_FLAGS, so the workers ask no more)."""
    probe = [sys.executable, "-c", "import jax; jax.devices()"]
    env = dict(os.environ, XLA_FLAGS=flag, JAX_PLATFORMS="cpu")
    return subprocess.run(probe, env=env, capture_output=True, timeout=300).returncode == 0


def _add_xla_flag(flag: str, experimental: bool = False) -> None:
    """Append ``flag`` to XLA_FLAGS unless it is set there already (a user's value wins); an experimental
    flag only where this XLA knows it. Read when jax first starts a backend; subprocesses inherit it."""
    current = os.environ.get("XLA_FLAGS", "")
    if flag.split("=")[0] in current or (experimental and not _xla_knows(flag)):
        return
    os.environ["XLA_FLAGS"] = f"{current} {flag}".strip()


# Tests run a few envs for a few steps, so their time is XLA's compile, not the programs': at LLVM's
# optimization level 0 a training iteration compiles in 44 s instead of 78 s (2 cores) and runs 3x
# slower, a second at 8 envs; the whole suite took 11 min instead of 24.
_add_xla_flag("--xla_backend_optimization_level=0")
# XLA's classic CPU emitters instead of its newer fusion emitters: the 8-env trainer's reset and first
# iteration take 24.5 s instead of 32 s, its iteration runs as fast (0.33 s), and the suite took 344 s
# instead of 410 s (2 workers, 2 cores; jax 0.10.2). The flag is experimental, hence the check.
_add_xla_flag("--xla_cpu_use_fusion_emitters=false", experimental=True)
# One persistent compilation cache per test session, shared with the tests' subprocesses (they inherit
# the environment): a program compiled again (a resumed run rebuilds its trainer, a subprocess trains
# the same config) is loaded instead of recompiled, which is most of a CPU training test's time. It is
# new in every session, so no stale entry can outlive a change; read when jax is first imported.
if "JAX_COMPILATION_CACHE_DIR" not in os.environ:
    _cache_dir = tempfile.mkdtemp(prefix="omnimimic-jax-cache-")
    atexit.register(shutil.rmtree, _cache_dir, ignore_errors=True)
    os.environ["JAX_COMPILATION_CACHE_DIR"] = _cache_dir
    os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "0.2")

import pytest

from omnimimic_jax.core.dynamics import Go2Dynamics
from omnimimic_jax.motion import load_set
from omnimimic_jax.motion.sources import MotionDataNotFound

# `make test` sends whole files to its two workers (--dist loadfile) in collection order
# (--no-loadscope-reorder; xdist's own order is by number of tests, which put test_kernel_time's six tests
# and two minutes 29th of 46 files and test_tracking's six and 2.5 minutes 23rd). The heaviest files go
# first, so that the last ones to start are short and the two workers finish close together (one fresh
# clone each way at d6ca407, 2 cores: 843 s with workers busy 814 / 826 s, against 873 s and 798 / 856
# s). Seconds of their slowest tests in a fresh clone's --durations (2 cores, 2026-12-25); an unlisted
# file keeps its place after these.
HEAVY_FILES = {
    "test_training.py": 300,
    "test_jobs.py": 296,
    "test_sweep.py": 212,
    "test_train_throughput.py": 185,
    "test_tracking.py": 141,
    "test_kernel_time.py": 125,
    "test_evaluate_cli.py": 124,
    "test_actor_clock.py": 119,
    "test_actor_lin_vel.py": 84,
    "test_compiled_cost.py": 69,
    "test_golden.py": 67,
    "test_evaluation_rollout.py": 59,
    "test_hardening.py": 58,
    "test_amp.py": 46,
}


def pytest_collection_modifyitems(items):
    """Heaviest files first (:data:`HEAVY_FILES`); a stable sort, so each file's tests keep their order."""
    items.sort(key=lambda item: -HEAVY_FILES.get(item.path.name, 0))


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


@pytest.fixture(scope="session")
def trot_env(default_bank, default_set, dynamics, tmp_path_factory):
    """A one-gait (trot) environment on a bank written to disk and loaded like in training, with
    batched, jitted reset and step for 4 envs (compiled once for the whole session), and
    ``with_config(cfg)``: the same for another env config on the same tables."""
    import jax

    from omnimimic_jax.env import batch, config, go2, reference
    from omnimimic_jax.env.state import Progress
    from omnimimic_jax.labels import io

    directory = tmp_path_factory.mktemp("trot_bank")
    meta = io.bank_metadata(
        "trot", "trot_pace_canter_pronk", default_set.motion_set.fingerprint(), dynamics.model_hash()
    )
    io.write_bank(io.bank_path(directory, "trot"), default_bank["trot"], meta)
    bank = io.load_device_bank(
        ("trot",), directory, dynamics.model_hash(), default_set.motion_set.fingerprint()
    )
    tables = reference.build_reference_tables(bank)
    cfg = config.EnvConfig(gaits=("trot",))
    env = go2.Go2Env(cfg, tables)
    progress = Progress.at()
    params = batch.make_params(jax.random.PRNGKey(0), 4, cfg.domain, progress)
    reset = jax.jit(batch.batched_reset(env))
    step = jax.jit(batch.batched_step(env))

    def with_config(other: config.EnvConfig):
        """``(env, reset, step)`` of the same tables under another env config, jitted for the 4 envs."""
        variant = go2.Go2Env(other, tables)
        return variant, jax.jit(batch.batched_reset(variant)), jax.jit(batch.batched_step(variant))

    return {
        "env": env,
        "params": params,
        "reset": reset,
        "step": step,
        "tables": tables,
        "config": cfg,
        "with_config": with_config,
    }


@pytest.fixture(scope="session")
def bank_dir(tmp_path_factory, default_bank, default_set, dynamics):
    """The four-gait bank written to disk like ``make labels`` does."""
    from omnimimic_jax.labels import io

    directory = tmp_path_factory.mktemp("bank")
    for gait, arrays in default_bank.items():
        meta = io.bank_metadata(
            gait, "trot_pace_canter_pronk", default_set.motion_set.fingerprint(), dynamics.model_hash()
        )
        io.write_bank(io.bank_path(directory, gait), arrays, meta)
    return directory
