"""Several policies trained as one program: a sweep.

Trainers whose configs share every structural setting (:mod:`omnimimic_jax.core.settings`: sizes, kinds,
gait count, actor) may differ in any numeric setting (reward scales and kernel widths, guidance weights
and decay, DOCE's range, PPO's entropy, clip and learning-rate bounds, ...) and in their reference tables
(the four ``tracking_<gait>`` runs, one clip each; ``data_r1`` and ``data_r2``, one label bank each).
They step one :class:`~omnimimic_jax.learn.trainer.TrainState` stacked along a leading policy axis [P]:
``jax.vmap`` of :meth:`Trainer.iteration` over that axis and over the runs' stacked
:class:`~omnimimic_jax.learn.trainer.RunParams` (settings and tables). Every policy keeps its own
parameters, optimizer, normalizers, adaptive learning rate, RNG and envs, so policy p follows exactly the
run its own :class:`Trainer` would (up to float reassociation); on one GPU the P x B envs share each
kernel where P processes would time-slice the card, and the iteration compiles once instead of P times.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import jax
import jax.numpy as jnp
import numpy as np

from omnimimic_jax.core import settings
from omnimimic_jax.env.reference import stack_tables
from omnimimic_jax.learn.trainer import RunParams, Trainer, TrainState


def _structure(trainer: Trainer) -> list[tuple[str, object]]:
    """What a stacked program fixes for all its policies, as (setting, value) pairs: the batch, the
    devices and every structural setting of the env and learner configs; of the gaits only their
    count (the tables say which clips each policy follows)."""
    env, learner = trainer.env.config, trainer.config
    return (
        [
            ("num_envs", trainer.num_envs),
            ("devices", tuple(trainer.devices)),
            ("env.gaits (count)", len(env.gaits)),
        ]
        + [(f"env.{p}", settings.field_at(env, p)) for p in settings.static_paths(env) if p != "gaits"]
        + [(f"learner.{p}", settings.field_at(learner, p)) for p in settings.static_paths(learner)]
    )


class StackedTrainer:
    def __init__(self, trainers: Sequence[Trainer], share_common_settings: bool = True):
        if len(trainers) < 2:
            raise ValueError(f"StackedTrainer: expected two or more trainers, got {len(trainers)}")
        # The program is traced with a trainer that computes the physical residual if any policy applies it.
        base = next((t for t in trainers if t.env.config.guidance.physical_residual), trainers[0])
        reference = dict(_structure(trainers[0]))
        for i, t in enumerate(trainers):
            differ = [name for name, value in _structure(t) if reference[name] != value]
            if differ:
                raise ValueError(
                    f"StackedTrainer: trainer {i} differs from trainer 0 in structural setting(s) "
                    f"{', '.join(differ)}; stacked policies may differ only in numeric settings and in their "
                    "reference clips or labels"
                )
        if base.amp is not None:
            raise ValueError("StackedTrainer: AMP's reference transitions and replay buffer are not stacked")
        if len(base.devices) != 1:
            raise ValueError(
                f"StackedTrainer: runs on one device, the trainers use {len(base.devices)} (the policy axis "
                "is not sharded; a multi-device run trains one policy per process)"
            )
        self.trainers = tuple(trainers)
        self.base = base
        runs = [t.run_params() for t in trainers]
        # Which clips a policy follows is in its tables; the settings stack under the first run's gait names.
        envs = [dataclasses.replace(r.env, gaits=runs[0].env.gaits) for r in runs]
        stacked = RunParams(
            env=settings.stack(envs),
            learner=settings.stack([r.learner for r in runs]),
            tables=stack_tables([r.tables for r in runs]),
        )
        if share_common_settings:
            params, self.run_axes = common_leaves_unbatched(stacked)
        else:  # every leaf batched, even where all policies agree (a benchmark's comparison)
            params, self.run_axes = stacked, jax.tree.map(lambda _: 0, stacked)
        self.run_params = jax.device_put(params)
        self.devices = base.devices
        self._compiled = None

    @property
    def num_policies(self) -> int:
        return len(self.trainers)

    @staticmethod
    def stack(states: Sequence[TrainState]) -> TrainState:
        """States of the P policies (one trainer's layout each) as one state with a leading axis [P]."""
        return jax.tree.map(lambda *x: jnp.stack(x), *states)

    def unstack(self, tree) -> list:
        """A stacked state (or metrics) as P single-policy ones."""
        return [jax.tree.map(lambda x, p=p: x[p], tree) for p in range(self.num_policies)]

    def over_policies(self, f, batched_args: int = 1):
        """``f(*batched, run)`` mapped over the policy axis: its first ``batched_args`` arguments carry the
        axis [P], ``run`` is :attr:`run_params` (batched only where the policies differ)."""
        return jax.vmap(f, in_axes=(0,) * batched_args + (self.run_axes,))

    def train_iteration(self, state: TrainState):
        """One iteration of every policy: ``(state, metrics)``, both with the leading axis [P];
        ``state``'s buffers are donated."""
        if self._compiled is None:
            self._compiled = jax.jit(self.over_policies(self.base.iteration), donate_argnums=0)
        return self._compiled(state, self.run_params)


def common_leaves_unbatched(stacked: RunParams) -> tuple[RunParams, RunParams]:
    """Stacked run parameters (leaves [P, ...]) as ``(params, in_axes)`` for ``vmap``: a leaf equal in
    every policy keeps one copy and axis ``None``, the others keep their axis 0. Why: ``vmap`` turns a
    ``lax.cond`` on a batched predicate into both branches (the mirror loss's second actor pass even where
    every variant's ``mirror_coef`` is 0), and a shared table need not be held P times."""
    leaves, treedef = jax.tree.flatten(stacked)
    axes = [
        None if np.array_equal(x, np.broadcast_to(x[:1], x.shape), equal_nan=True) else 0
        for x in map(np.asarray, leaves)
    ]
    params = [x[0] if a is None else x for x, a in zip(leaves, axes, strict=True)]
    return treedef.unflatten(params), treedef.unflatten(axes)
