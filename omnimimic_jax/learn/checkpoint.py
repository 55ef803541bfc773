"""Resumable runs: Orbax ``CheckpointManager`` over the whole :class:`TrainState` (parameters, optimizer
state, normalizers, RNG, iteration, schedule counters and the env states, so a resumed run continues
exactly), with the experiment's config saved as JSON beside every checkpoint.

Orbax writes each step to a temporary directory and renames it when complete (atomic); leftover
temporary directories from a killed save are cleaned at start-up, and only finalized steps are restored.
A state with non-finite parameters, optimizer moments or normalizer statistics is never saved, so a
diverged run cannot rotate its last healthy checkpoints away.
"""

from __future__ import annotations

import json
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import orbax.checkpoint as ocp

from omnimimic_jax.core.atomic import write_atomic
from omnimimic_jax.core.errors import InputError

# What Orbax leaves in a finished step directory of ours (a step without them is damaged or foreign).
STEP_FILES = ("_CHECKPOINT_METADATA", "state/_METADATA", "config/metadata")


def _leaves(tree) -> dict:
    """Non-empty leaves keyed by their path (Orbax refuses zero-size arrays, which mjx.Data has)."""
    return {jax.tree_util.keystr(p): x for p, x in jax.tree_util.tree_flatten_with_path(tree)[0] if x.size}


def _rebuild(like, leaves: dict):
    paths, treedef = jax.tree_util.tree_flatten_with_path(like)
    return jax.tree_util.tree_unflatten(treedef, [leaves.get(jax.tree_util.keystr(p), x) for p, x in paths])


# Leaves a state saved before they existed lacks (keyed as :func:`_leaves` keys them): DOCE's expansion
# counts, in the learner's state and in the env parameters' progress. A state without them resumes with
# the counts the ungated expansion had, the iteration for every gait and direction (:func:`_fill_legacy`).
LEGACY_LEAVES = (".expansion", ".env_params.progress.expansion")


def _fill_legacy(state, restored_keys) -> object:
    """``state`` (rebuilt onto a fresh one) with the :data:`LEGACY_LEAVES` its file lacked filled in."""
    if ".expansion" in restored_keys or getattr(state, "expansion", None) is None:
        return state
    i = jnp.asarray(state.iteration, jnp.float32)[..., None, None]
    return state.replace(expansion=jnp.broadcast_to(i, state.expansion.shape))


class CheckpointError(InputError):
    """No checkpoint or portable state of a run can be read; the message names the files."""


def step_is_intact(step_dir: Path) -> bool:
    """Whether ``step_dir`` holds what a finished save of ours writes (:data:`STEP_FILES`, the JSON ones
    parseable): a cheap check before a restore of minutes is tried on it."""
    try:
        return all((step_dir / f).is_file() for f in STEP_FILES) and all(
            isinstance(json.loads((step_dir / f).read_text()), dict) for f in ("_CHECKPOINT_METADATA",)
        )
    except (OSError, ValueError):
        return False


class NonFiniteStateError(RuntimeError):
    """The learner's state holds NaN or Inf: the run diverged and the state is not worth saving."""


@jax.jit
def _all_finite(tree) -> jnp.ndarray:
    return jnp.all(jnp.stack([jnp.all(jnp.isfinite(x)) for x in jax.tree.leaves(tree)]))


def learner_is_finite(state) -> bool:
    """True when every parameter, optimizer moment and normalizer statistic of ``state`` (the AMP
    discriminator's too) is finite. Not checked: the env states (the env resets a diverged env itself)
    and the AMP replay buffer (it stores finite transitions only)."""
    amp = None if state.amp is None else (state.amp.params, state.amp.opt_state)
    return bool(_all_finite((state.params, state.opt_state, state.actor_stats, state.critic_stats, amp)))


class RunCheckpoints:
    def __init__(self, directory: Path | str, max_to_keep: int = 3, save_interval: int = 50):
        self.directory = Path(directory).absolute()
        options = ocp.CheckpointManagerOptions(
            max_to_keep=max_to_keep,
            save_interval_steps=save_interval,
            create=True,
            cleanup_tmp_directories=True,
        )
        self.manager = ocp.CheckpointManager(self.directory, options=options)

    def latest_step(self) -> int | None:
        return self.manager.latest_step()

    def intact_steps(self) -> list[int]:
        """Saved steps whose directory looks complete (:func:`step_is_intact`), newest first."""
        return sorted(
            (s for s in self.manager.all_steps() if step_is_intact(self.directory / str(s))), reverse=True
        )

    def restore_readable(self, like):
        """``(state, config, step)`` of the newest checkpoint that restores, trying older ones after a
        damaged one (each skipped with a message naming it); :class:`CheckpointError` when none does."""
        failures = []
        for step in sorted(self.manager.all_steps(), reverse=True):
            where = self.directory / str(step)
            if not step_is_intact(where):
                failures.append(f"{where}: incomplete (missing or unreadable {', '.join(STEP_FILES)})")
            else:
                try:
                    state, config = self.restore(like, step)
                    if failures:
                        print(f"skipped damaged checkpoint(s): {'; '.join(failures)}", flush=True)
                    return state, config, step
                except Exception as err:  # Orbax raises many kinds for a damaged step
                    failures.append(f"{where}: not readable ({type(err).__name__}: {str(err)[:120]})")
            print(f"checkpoint {failures[-1]}; trying an older one", flush=True)
        raise CheckpointError(
            f"{self.directory}: no readable checkpoint"
            + (f" ({'; '.join(failures)})" if failures else "")
            + ": start a new run, or copy a run's portable.npz beside it"
        )

    def due(self, step: int) -> bool:
        """Whether ``step`` is on the save interval (a save there without ``force`` writes)."""
        return bool(self.manager.should_save(step))

    def save(self, step: int, state, config: dict, force: bool = False) -> bool:
        """Save ``state`` and ``config`` at ``step`` (on the interval, or always with ``force``); a state
        that is not :func:`learner_is_finite` raises :class:`NonFiniteStateError` and nothing is written."""
        if (force or self.manager.should_save(step)) and not learner_is_finite(state):
            raise NonFiniteStateError(
                f"{self.directory}: not saving step {step}: the learner's state is not finite (the run "
                f"diverged); the latest saved step is {self.latest_step()}"
            )
        args = ocp.args.Composite(
            state=ocp.args.StandardSave(_leaves(state)), config=ocp.args.JsonSave(config)
        )
        return self.manager.save(step, args=args, force=force)

    def restore(self, like, step: int | None = None):
        """Restore (state, config) at ``step`` (default: the latest) onto the structure and shardings of
        ``like`` (a freshly initialised state)."""
        step = self.latest_step() if step is None else step
        if step is None:
            raise FileNotFoundError(f"{self.directory}: no finished checkpoint to resume from")
        abstract = jax.tree.map(ocp.utils.to_shape_dtype_struct, _leaves(like))

        def restored(tree):
            args = ocp.args.Composite(state=ocp.args.StandardRestore(tree), config=ocp.args.JsonRestore())
            return self.manager.restore(step, args=args)

        try:
            out = restored(abstract)
        except Exception as err:  # a checkpoint saved before the LEGACY_LEAVES (or a damaged one)
            older = {k: v for k, v in abstract.items() if k not in LEGACY_LEAVES}
            if len(older) == len(abstract):
                raise
            try:
                out = restored(older)
            except Exception:
                raise err from None
        return _fill_legacy(_rebuild(like, out.state), out.state), out.config

    def wait(self) -> None:
        self.manager.wait_until_finished()

    def close(self) -> None:
        self.manager.wait_until_finished()
        self.manager.close()


# --- portable state: what a run needs to continue on another machine --------------------------------

PORTABLE_FILE = "portable.npz"


def _portable_part(state):
    """The learner's state without the env states, the per-env randomization and the AMP replay buffer
    (about 15 MB at most, against ~100 MB for the env states): small enough to leave a GPU machine."""
    amp = None if state.amp is None else state.amp.replace(buffer=None)
    return state.replace(env_state=None, env_params=None, amp=amp)


def write_portable(path: Path | str, state) -> Path:
    """Save the portable part of ``state`` to ``path`` (npz, written atomically)."""
    leaves = {k: np.asarray(v) for k, v in _leaves(jax.device_get(_portable_part(state))).items()}
    return write_atomic(path, lambda fh: np.savez(fh, **leaves))


def saved_iteration(run_dir: Path | str) -> int | None:
    """The iteration a resume of ``run_dir`` starts from: its latest Orbax checkpoint's step, else (a run
    carried from another machine) its portable state's; None when it holds neither."""
    run_dir = Path(run_dir)
    if (run_dir / "checkpoints").is_dir():
        manager = ocp.CheckpointManager((run_dir / "checkpoints").absolute())
        steps = [s for s in manager.all_steps() if step_is_intact(run_dir / "checkpoints" / str(s))]
        manager.close()
        if steps:
            return int(max(steps))
    if (run_dir / PORTABLE_FILE).is_file():
        try:
            with np.load(run_dir / PORTABLE_FILE, allow_pickle=False) as npz:
                return int(npz[".iteration"])
        except Exception as err:  # numpy and zipfile raise many kinds for a damaged file
            raise CheckpointError(
                f"{run_dir / PORTABLE_FILE}: not a readable portable state ({type(err).__name__}): copy it "
                "again from the run it came from"
            ) from err
    return None


def latest_run(experiment_dir: Path) -> Path | None:
    """The run directory under ``experiment_dir`` trained last (``config.json`` is rewritten by every
    invocation, so its modification time says), or None when there is none."""
    runs = [d for d in experiment_dir.glob("*/") if (d / "config.json").is_file()]
    return max(runs, key=lambda d: (d / "config.json").stat().st_mtime_ns) if runs else None


def read_portable(path: Path | str, like):
    """``like`` (a freshly initialised state) with the portable part read from ``path``: parameters,
    optimizer state, normalizers, RNG and every schedule counter continue; the env states, their
    randomization and the AMP replay buffer are ``like``'s (fresh), so the run goes on, not exactly."""
    path = Path(path)
    part = _portable_part(like)
    try:
        with np.load(path, allow_pickle=False) as npz:
            saved = {k: npz[k] for k in npz.files}
    except Exception as err:  # numpy and zipfile raise many kinds for a damaged file
        raise CheckpointError(
            f"{path}: not a readable portable state ({type(err).__name__}; damaged or not written by "
            "experiments.train): copy it again from the run, or resume from an Orbax checkpoint"
        ) from err
    expected = _leaves(part)
    missing = sorted(set(expected) - set(saved) - set(LEGACY_LEAVES))
    if missing:
        raise CheckpointError(f"{path}: portable state lacks {missing[:5]} (a run of another configuration?)")
    for key, x in expected.items():
        if key in saved and saved[key].shape != x.shape:
            raise CheckpointError(f"{path}: '{key}' has shape {saved[key].shape}, expected {x.shape}")
    present = {k: jax.numpy.asarray(saved[k], dtype=x.dtype) for k, x in expected.items() if k in saved}
    restored = _fill_legacy(_rebuild(part, present), present)
    amp = None if like.amp is None else restored.amp.replace(buffer=like.amp.buffer)
    return restored.replace(env_state=like.env_state, env_params=like.env_params, amp=amp)
