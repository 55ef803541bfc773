"""Several policies trained as one program.

Trainers that share every setting but their env's reference tables (the four ``tracking_<gait>`` runs,
one clip each) step one :class:`~omnimimic_jax.learn.trainer.TrainState` stacked along a leading policy
axis [P]: ``jax.vmap`` over that axis and over the stacked tables
(:func:`~omnimimic_jax.env.reference.stack_tables`). Every policy keeps its own parameters, optimizer,
normalizers, adaptive learning rate, RNG and envs, so policy p follows exactly the run its own
:class:`Trainer` would (up to float reassociation); on one GPU the P x B envs share each kernel where P
processes would time-slice the card, and the iteration compiles once instead of P times.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import jax
import jax.numpy as jnp

from omnimimic_jax.env.reference import stack_tables
from omnimimic_jax.learn.trainer import Trainer, TrainState


class StackedTrainer:
    def __init__(self, trainers: Sequence[Trainer]):
        if len(trainers) < 2:
            raise ValueError(f"StackedTrainer: expected two or more trainers, got {len(trainers)}")
        base = trainers[0]
        for i, t in enumerate(trainers[1:], start=1):
            differ = [
                name
                for name, same in (
                    ("learner config", t.config == base.config),
                    ("num_envs", t.num_envs == base.num_envs),
                    (
                        "env config (gaits aside)",
                        dataclasses.replace(t.env.config, gaits=())
                        == dataclasses.replace(base.env.config, gaits=()),
                    ),
                    ("devices", t.devices == base.devices),
                )
                if not same
            ]
            if differ:
                raise ValueError(
                    f"StackedTrainer: trainer {i} differs from trainer 0 in {', '.join(differ)}; stacked "
                    "policies may differ only in their reference clips"
                )
        if base.amp is not None:
            raise ValueError("StackedTrainer: AMP's reference transitions and replay buffer are not stacked")
        if len(base.devices) != 1:
            raise ValueError(
                f"StackedTrainer: runs on one device, the trainers use {len(base.devices)} (the policy axis "
                "is not sharded; a multi-device run trains one policy per process)"
            )
        self.trainers = tuple(trainers)
        self.tables = stack_tables([t.env.tables for t in trainers])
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

    def train_iteration(self, state: TrainState):
        """One iteration of every policy: ``(state, metrics)``, both with the leading axis [P];
        ``state``'s buffers are donated."""
        if self._compiled is None:
            self._compiled = jax.jit(self._train_iteration, donate_argnums=0)
        return self._compiled(state, self.tables)

    def _train_iteration(self, state: TrainState, tables):
        base = self.trainers[0]
        return jax.vmap(lambda s, t: base.on_tables(t)._train_iteration(s))(state, tables)
