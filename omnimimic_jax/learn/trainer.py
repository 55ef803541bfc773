"""One jitted PPO iteration (rollout with ``lax.scan`` and the update) over a batch of envs sharded
across the local devices.

``Trainer(env, config, num_envs)`` builds pure functions; ``init(key)`` makes the :class:`TrainState`
and ``train_iteration(state) -> (state, IterationMetrics)`` advances it by one iteration (buffers
donated). Envs are sharded along the batch axis with ``jax.sharding`` over a 1-D mesh of the local
devices; every mean in the losses and the normalizer statistics is over the global batch, so
gradients and statistics are averaged across devices by XLA.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import optax
from flax import struct
from jax.sharding import Mesh, NamedSharding
from jax.sharding import PartitionSpec as P

from omnimimic_jax.core import settings
from omnimimic_jax.core.observation import GAITS, reflect_observation, term_slice
from omnimimic_jax.core.settings import sweepable
from omnimimic_jax.env import batch as env_batch
from omnimimic_jax.env import doce, schedules
from omnimimic_jax.env.config import EnvConfig
from omnimimic_jax.env.go2 import CRITIC_OBS_SIZE, Go2Env, condition_signs
from omnimimic_jax.env.reference import ReferenceTables
from omnimimic_jax.env.state import EnvParams, EnvState, Progress, StyleTerms, TaskTerms
from omnimimic_jax.learn import amp, gait_metrics, networks, normalizer, ppo

STYLE_REWARDS = ("imitation", "amp")


@sweepable("actor", "gamma_r", "style_reward", "amp")  # the networks and the style reward's kind
@dataclasses.dataclass(frozen=True)
class LearnerConfig:
    actor: str = "smp"  # "smp" or "dense"
    gamma_r: float = 0.2
    # The style group's reward: the env's imitation (+ physics) terms, or an AMP discriminator's score.
    style_reward: str = "imitation"
    ppo: ppo.PPOConfig = dataclasses.field(default_factory=ppo.PPOConfig)
    amp: amp.AMPConfig = dataclasses.field(default_factory=amp.AMPConfig)


@struct.dataclass
class RunParams:
    """What one run's jitted iteration reads besides its :class:`TrainState`: its numeric settings (the
    env's and the learner's configs with traced leaves, :mod:`omnimimic_jax.core.settings`) and its reference
    tables. A sweep stacks several runs' along a leading axis and ``vmap`` s the iteration over it."""

    env: EnvConfig
    learner: LearnerConfig
    tables: ReferenceTables


@struct.dataclass
class Params:
    actor: dict
    critic_style: dict
    critic_task: dict
    log_std: jnp.ndarray  # [12]


@struct.dataclass
class TrainState:
    params: Params
    opt_state: optax.OptState
    actor_stats: normalizer.RunningStats
    critic_stats: normalizer.RunningStats
    env_state: EnvState
    env_params: EnvParams
    key: jnp.ndarray
    iteration: jnp.ndarray  # int32, completed iterations
    control_steps: jnp.ndarray  # float32, n_t: accumulated control steps per env
    learning_rate: jnp.ndarray
    amp: amp.AMPState | None = None  # the discriminator (style_reward "amp" only)
    # [G, 2] float32: DOCE's expansion count e of each gait (the gait code's order) and clip direction
    # (forward, time-reversed), doce.gated_expansion; the iteration count itself unless
    # ``command.expansion_gate`` > 0 (a state saved before it resumes so: checkpoint.LEGACY_LEAVES).
    expansion: jnp.ndarray = None


@struct.dataclass
class Transition:
    """Time-major rollout buffers [T, B, ...]."""

    obs: jnp.ndarray
    critic_obs: jnp.ndarray
    next_critic_obs: jnp.ndarray  # critic obs after the step; at a time-out, of the cut-off state
    action: jnp.ndarray
    log_prob: jnp.ndarray
    mean: jnp.ndarray
    reward: jnp.ndarray  # [T, B, 2]
    done: jnp.ndarray
    truncated: jnp.ndarray
    style: StyleTerms
    task: TaskTerms
    lin_vel_error: jnp.ndarray  # |c_xy - v_xy| (m/s)
    yaw_rate_error: jnp.ndarray  # |c_wz - w_z| (rad/s)
    lateral: jnp.ndarray  # [T, B, 2] (c_y, v_y) (m/s), base frame: the per-gait lateral gain's inputs
    longitudinal: jnp.ndarray  # [T, B, 2] (c_x, v_x) (m/s), base frame: with lateral, the planar gain's
    clip_direction: jnp.ndarray  # [T, B] the reference's s_x (+1 forward, -1 time-reversed)
    nonfinite: jnp.ndarray
    gate: jnp.ndarray
    motion_transition: jnp.ndarray  # [T, B, 2, F] AMP features (s, s') of each step


@struct.dataclass
class AMPMetrics:
    loss: jnp.ndarray  # discriminator loss L_D, mean over this iteration's steps
    gradient_penalty: jnp.ndarray
    d_reference: jnp.ndarray  # mean score of reference transitions (target +1)
    d_policy: jnp.ndarray  # mean score of replayed policy transitions (target -1)
    style_score: jnp.ndarray  # mean r^S = max(0, 1 - (D - 1)^2 / 4) of this rollout


@struct.dataclass
class IterationMetrics:
    iteration: jnp.ndarray
    env_steps: jnp.ndarray
    style_reward: jnp.ndarray  # mean per-step reward of each group
    task_reward: jnp.ndarray
    style: StyleTerms
    task: TaskTerms
    episode_ends: jnp.ndarray  # done count in this rollout
    terminations: jnp.ndarray
    nonfinite: jnp.ndarray
    lin_vel_error: jnp.ndarray
    yaw_rate_error: jnp.ndarray
    by_gait: gait_metrics.GaitMetrics  # each gait's command following (run.py logs the run's gaits)
    surrogate: jnp.ndarray
    value_loss: jnp.ndarray
    entropy: jnp.ndarray
    mirror_loss: jnp.ndarray  # mean (mu(M_o o) - M_a mu(o))^2 of the update (0 without the mirror loss)
    kl: jnp.ndarray
    learning_rate: jnp.ndarray
    action_std: jnp.ndarray
    curriculum_p: jnp.ndarray
    d_t: jnp.ndarray
    alpha: jnp.ndarray
    rho: jnp.ndarray
    gate: jnp.ndarray
    amp: AMPMetrics | None = None


class Trainer:
    def __init__(self, env: Go2Env, config: LearnerConfig, num_envs: int, devices=None):
        self._use_env(env)
        self.config = config
        self.num_envs = num_envs
        self.devices = list(devices or jax.local_devices())
        if num_envs % len(self.devices):
            raise ValueError(f"num_envs {num_envs} is not a multiple of the {len(self.devices)} devices")
        batch_size = num_envs * config.ppo.steps_per_env
        if batch_size % config.ppo.minibatches:
            raise ValueError(f"batch {batch_size} is not divisible into {config.ppo.minibatches} minibatches")
        self.mesh = Mesh(np.array(self.devices), ("envs",))
        self.actor = networks.make_actor(config.actor, config.gamma_r)
        self.critic = networks.Critic()
        self.optimizer = optax.chain(
            optax.clip_by_global_norm(config.ppo.max_grad_norm), optax.scale_by_adam()
        )
        if env.config.reference_observation and config.actor == "smp":
            raise ValueError(
                "env.reference_observation: the SMP actor reads the gait code at the end of the 49-dim "
                "observation; reference-conditioned tracking policies use learner.actor = 'dense'"
            )
        if config.style_reward not in STYLE_REWARDS:
            raise ValueError(
                f"learner.style_reward = '{config.style_reward}': expected one of {STYLE_REWARDS}"
            )
        self.amp = None
        if config.style_reward == "amp":
            reference = amp.reference_transitions(env.tables, env.config.episode.conditions)
            self.amp = amp.AMP(config.amp, reference, rollout_size=batch_size)

    def _use_env(self, env: Go2Env) -> None:
        """Step ``env``: its batched reset and step."""
        self.env = env
        self._reset = env_batch.batched_reset(env)
        self._step = env_batch.batched_step(env)
        self._compiled = None

    def run_params(self) -> RunParams:
        """This run's settings (as fixed-dtype arrays: traced arguments of the iteration) and tables."""
        return RunParams(
            env=settings.as_arrays(self.env.config),
            learner=settings.as_arrays(self.config),
            tables=self.env.tables,
        )

    def train_iteration(self, state: TrainState, run: RunParams | None = None):
        """One iteration: ``(state, metrics)``; ``state``'s buffers are donated. ``run`` defaults to this
        trainer's own :meth:`run_params`."""
        if self._compiled is None:
            # Fixed output shardings: the next call then finds the same input layout (no recompile).
            self._compiled = jax.jit(
                self.iteration, donate_argnums=0, out_shardings=(self.shardings(state), None)
            )
            self._own_run = jax.device_put(self.run_params(), NamedSharding(self.mesh, P()))
        return self._compiled(state, self._own_run if run is None else run)

    # --- state ---------------------------------------------------------------------------------

    def init_params(self, k_actor, k_style, k_task) -> Params:
        """Fresh actor, style and task critics (one key each) and action noise (``init_std``)."""
        return Params(
            actor=self.actor.init(k_actor, jnp.zeros((1, self.env.actor_obs_size))),
            critic_style=self.critic.init(k_style, jnp.zeros((1, CRITIC_OBS_SIZE))),
            critic_task=self.critic.init(k_task, jnp.zeros((1, CRITIC_OBS_SIZE))),
            log_std=jnp.full(12, np.log(self.config.ppo.init_std), dtype=jnp.float32),
        )

    def init(self, key) -> TrainState:
        k_actor, k_style, k_task, k_dr, k_env, k_state, k_amp = jax.random.split(key, 7)
        params = self.init_params(k_actor, k_style, k_task)
        progress = Progress.at()
        env_params = env_batch.make_params(k_dr, self.num_envs, self.env.config.domain, progress)
        env_state = jax.jit(self._reset)(env_params, jax.random.split(k_env, self.num_envs))
        state = TrainState(
            params=params,
            opt_state=self.optimizer.init(params),
            actor_stats=normalizer.init_stats(self.env.actor_obs_size),
            critic_stats=normalizer.init_stats(CRITIC_OBS_SIZE),
            env_state=env_state,
            env_params=env_params,
            key=k_state,
            iteration=jnp.asarray(0, dtype=jnp.int32),
            control_steps=jnp.asarray(0.0, dtype=jnp.float32),
            learning_rate=jnp.asarray(self.config.ppo.learning_rate, dtype=jnp.float32),
            amp=None if self.amp is None else self.amp.init(k_amp),
            expansion=jnp.zeros((len(GAITS), 2), dtype=jnp.float32),
        )
        return self.shard(state)

    def shardings(self, state: TrainState):
        """Env-batched leaves split over the devices, everything else replicated."""
        replicated = NamedSharding(self.mesh, P())
        split = NamedSharding(self.mesh, P("envs"))
        rep = jax.tree.map(lambda _: replicated, state)
        return rep.replace(
            env_state=jax.tree.map(lambda _: split, state.env_state),
            env_params=rep.env_params.replace(domain=jax.tree.map(lambda _: split, state.env_params.domain)),
        )

    def shard(self, state: TrainState) -> TrainState:
        return jax.device_put(state, self.shardings(state))

    # --- pieces --------------------------------------------------------------------------------

    def _policy(self, params: Params, stats, obs):
        return self.actor.apply(params.actor, normalizer.normalize(stats, obs))

    def values(self, params: Params, stats, critic_obs):
        """The style and task critics' values [2, B] of raw critic observations [B, 81]."""
        x = normalizer.normalize(stats, critic_obs)
        return jnp.stack(
            [self.critic.apply(params.critic_style, x), self.critic.apply(params.critic_task, x)]
        )

    def rollout(self, state: TrainState, env_params: EnvParams):
        """``steps_per_env`` steps of every env under the current policy (sampled actions):
        ``(env_state, key, Transition [T, B, ...])``."""

        def one_step(carry, _):
            env_state, key = carry
            key, k_act = jax.random.split(key)
            mean = self._policy(state.params, state.actor_stats, env_state.obs)
            action = mean + jnp.exp(state.params.log_std) * jax.random.normal(k_act, mean.shape)
            log_prob = networks.gaussian_log_prob(mean, state.params.log_std, action)
            nxt = self._step(env_params, env_state, action)
            next_critic = jnp.where(nxt.truncated[:, None] > 0, nxt.terminal_critic_obs, nxt.critic_obs)
            tr = Transition(
                obs=env_state.obs,
                critic_obs=env_state.critic_obs,
                next_critic_obs=next_critic,
                action=action,
                log_prob=log_prob,
                mean=mean,
                reward=nxt.reward,
                done=nxt.done,
                truncated=nxt.truncated,
                style=nxt.style,
                task=nxt.task,
                lin_vel_error=jnp.linalg.norm(env_state.command[:, :2] - nxt.base_velocity[:, :2], axis=-1),
                yaw_rate_error=jnp.abs(env_state.command[:, 2] - nxt.base_velocity[:, 2]),
                lateral=jnp.stack([env_state.command[:, 1], nxt.base_velocity[:, 1]], axis=-1),
                longitudinal=jnp.stack([env_state.command[:, 0], nxt.base_velocity[:, 0]], axis=-1),
                clip_direction=condition_signs(env_state.ref.condition)[:, 0],
                nonfinite=nxt.nonfinite,
                gate=nxt.physics.gate,
                motion_transition=nxt.motion_transition,
            )
            return (nxt, key), tr

        (env_state, key), traj = jax.lax.scan(
            one_step, (state.env_state, state.key), None, length=self.config.ppo.steps_per_env
        )
        return env_state, key, traj

    @staticmethod
    def rollout_params(state: TrainState, run: RunParams) -> EnvParams:
        """The env parameters of this iteration's rollout: the state's envs at its progress (iteration and
        control steps: the schedules and DOCE's range stand there), with the run's settings and tables."""
        progress = Progress.at(state.iteration, state.control_steps, state.expansion)
        return state.env_params.replace(progress=progress, settings=run.env, tables=run.tables)

    def iteration(self, state: TrainState, run: RunParams):
        """The pure iteration ``(state, run) -> (state, metrics)`` that :meth:`train_iteration` jits and
        :class:`~omnimimic_jax.learn.stacked.StackedTrainer` maps over runs."""
        cfg = run.learner.ppo
        env_cfg = run.env
        env_params = self.rollout_params(state, run)
        # The named scopes label the compiled program's kernels by phase (benchmarks/kernel_time.py).
        with jax.named_scope("rollout"):
            env_state, key, traj = self.rollout(state, env_params)
        amp_state, amp_metrics = state.amp, None
        if self.amp is not None:
            key, k_amp = jax.random.split(key)
            with jax.named_scope("amp"):
                traj, amp_state, amp_metrics = self._amp_style(state.amp, traj, k_amp)

        with jax.named_scope("advantage"):
            flat = self.minibatch_source(state, traj, cfg)
        key, k_update = jax.random.split(key)
        with jax.named_scope("update"):
            params, opt_state, lr, loss_parts, kl = self.update(
                state.params,
                state.opt_state,
                state.learning_rate,
                flat,
                state.params.log_std,
                k_update,
                state.actor_stats,
                cfg,
            )

        new_state = state.replace(
            params=params,
            opt_state=opt_state,
            actor_stats=normalizer.update_stats(state.actor_stats, traj.obs),
            critic_stats=normalizer.update_stats(state.critic_stats, traj.critic_obs),
            env_state=env_state,
            key=key,
            iteration=state.iteration + 1,
            control_steps=state.control_steps + cfg.steps_per_env,
            learning_rate=lr,
            amp=amp_state,
        )
        sched = schedules.at(env_cfg, env_params.progress)
        by_gait = gait_metrics.gait_metrics(
            traj.lateral,
            traj.longitudinal,
            traj.clip_direction,
            traj.lin_vel_error,
            traj.yaw_rate_error,
            traj.done * (1 - traj.truncated),
            traj.obs[..., term_slice("gait_one_hot", self.env.actor_obs_terms)],
            sched.expansion_p,
        )
        planar = jnp.stack(
            [by_gait.planar_gain_forward.as_array(), by_gait.planar_gain_reversed.as_array()], axis=-1
        )
        new_state = new_state.replace(
            expansion=doce.gated_expansion(state.expansion, planar, env_cfg.command.expansion_gate)
        )
        metrics = _iteration_metrics(state, traj, sched, params, lr, loss_parts, kl, by_gait, amp_metrics)
        return new_state, metrics

    def minibatch_source(self, state: TrainState, traj: Transition, cfg) -> ppo.Minibatch:
        """The iteration's ``[steps * envs]`` samples for the update: actor observations as observed
        (:meth:`update` normalizes them), normalized critic observations, actions,
        the advantages of the two groups combined with their weights (Eq. 12), and per group values and
        returns of GAE with the time-out bootstrap (``[2, steps * envs]``)."""
        values_of = jax.vmap(lambda c: self.values(state.params, state.critic_stats, c))
        values, next_values = values_of(traj.critic_obs), values_of(traj.next_critic_obs)
        advantages, returns = [], []
        for g in range(2):
            adv, ret = ppo.gae(
                traj.reward[..., g],
                values[:, g],
                next_values[:, g],
                traj.done,
                traj.truncated,
                cfg.gamma,
                cfg.lam,
            )
            advantages.append(adv)
            returns.append(ret)
        combined = ppo.combine_advantages(advantages, cfg.group_weights)
        n = cfg.steps_per_env * self.num_envs
        return ppo.Minibatch(
            obs=traj.obs.reshape(n, -1),
            critic_obs=normalizer.normalize(state.critic_stats, traj.critic_obs).reshape(n, -1),
            action=traj.action.reshape(n, -1),
            log_prob=traj.log_prob.reshape(n),
            mean=traj.mean.reshape(n, -1),
            advantage=combined.reshape(n),
            values=jnp.stack([values[:, g].reshape(n) for g in range(2)]),
            returns=jnp.stack([r.reshape(n) for r in returns]),
        )

    def _amp_style(self, amp_state: amp.AMPState, traj: Transition, key):
        """AMP's style group: the rollout's style reward from the current discriminator, then the
        rollout enters the replay buffer and the discriminator takes ``epochs x minibatches`` steps
        (as many as the PPO update). Returns (traj with the style reward replaced, state, metrics)."""
        cfg = self.config.ppo
        s, s_next = traj.motion_transition[..., 0, :], traj.motion_transition[..., 1, :]
        code = traj.obs[..., term_slice("gait_one_hot", self.env.actor_obs_terms)]  # the gait one-hot
        finite = 1.0 - traj.nonfinite
        score = amp.style_reward(self.amp.scores(amp_state, s, s_next, code))
        style = self.amp.config.reward_scale * self.env.config.control_dt * score * finite
        traj = traj.replace(reward=traj.reward.at[..., 0].set(style))
        n = s.shape[0] * s.shape[1]
        flat = lambda x: x.reshape(n, *x.shape[2:])  # noqa: E731
        amp_state = amp_state.replace(
            buffer=amp.insert(amp_state.buffer, flat(s), flat(s_next), flat(code), flat(finite))
        )
        steps = cfg.epochs * cfg.minibatches

        def disc_step(st, k):
            return self.amp.step(st, k, n // cfg.minibatches)

        amp_state, parts = jax.lax.scan(disc_step, amp_state, jax.random.split(key, steps))
        metrics = AMPMetrics(
            loss=parts.total.mean(),
            gradient_penalty=parts.gradient_penalty.mean(),
            d_reference=parts.d_expert.mean(),
            d_policy=parts.d_policy.mean(),
            style_score=jnp.sum(score * finite) / jnp.maximum(jnp.sum(finite), 1.0),
        )
        return traj, amp_state, metrics

    def update(
        self, params: Params, opt_state, lr, data: ppo.Minibatch, old_log_std, key, actor_stats, cfg=None
    ):
        """``epochs`` passes over ``minibatches`` shuffled minibatches; the learning rate adapts to the KL
        of the current policy from the rollout policy, checked before every minibatch step. Each
        minibatch's observations are normalized with ``actor_stats`` (the rollout's statistics).
        ``cfg``: the run's (traced) PPO settings, default the trainer's own."""
        cfg = self.config.ppo if cfg is None else cfg
        n = data.action.shape[0]
        size = n // cfg.minibatches

        def mirror_loss(p: Params, obs, mean):
            mirrored = normalizer.normalize(actor_stats, reflect_observation(obs, self.env.actor_obs_terms))
            return ppo.mirror_loss(self.actor.apply(p.actor, mirrored), mean)

        def loss_fn(p: Params, mb: ppo.Minibatch):
            mean = self.actor.apply(p.actor, normalizer.normalize(actor_stats, mb.obs))
            # The mirror loss costs a reflection and a second actor pass: only where it counts (a sweep's
            # variants, vmapped, compute both branches).
            mirror = jax.lax.cond(
                cfg.mirror_coef > 0,
                lambda: mirror_loss(p, mb.obs, mean),
                lambda: jnp.zeros((), mean.dtype),
            )
            values = jnp.stack(
                [
                    self.critic.apply(p.critic_style, mb.critic_obs),
                    self.critic.apply(p.critic_task, mb.critic_obs),
                ]
            )
            total, parts = ppo.ppo_loss(mean, p.log_std, values, mb, cfg, mirror)
            return total, (parts, mean)

        def minibatch_step(carry, mb: ppo.Minibatch):
            p, o, rate = carry
            (_, (parts, mean_now)), grads = jax.value_and_grad(loss_fn, has_aux=True)(p, mb)
            # KL of the current policy from the rollout policy, before this step (rsl_rl's order); the
            # loss's own actor pass gives the current means (no second forward pass), and the rate only
            # scales this step's update, so adapting it after the gradient changes nothing.
            kl = ppo.gaussian_kl(mb.mean, old_log_std, mean_now, p.log_std)
            rate = ppo.adapt_learning_rate(rate, kl, cfg)
            updates, o = self.optimizer.update(grads, o, p)
            p = jax.tree.map(lambda w, u: w - rate * u, p, updates)
            return (p, o, rate), (parts, kl)

        def epoch(carry, k):
            # Each step gathers its own samples: a shuffled copy of the whole set, split [M, size, ...]
            # and scanned, would sit behind a sweep's policy axis ([K, M, ...]) and cost a transpose of
            # every sample field an epoch before the scan could take it (benchmarks/RESULTS.md, #44).
            perm = jax.random.permutation(k, n).reshape(cfg.minibatches, size)
            return jax.lax.scan(lambda c, idx: minibatch_step(c, minibatch_at(data, idx)), carry, perm)

        (params, opt_state, lr), (parts, kl) = jax.lax.scan(
            epoch, (params, opt_state, lr), jax.random.split(key, cfg.epochs)
        )
        mean_parts = jax.tree.map(jnp.mean, parts)
        return params, opt_state, lr, mean_parts, kl.mean()


def minibatch_at(data: ppo.Minibatch, idx) -> ppo.Minibatch:
    """The samples ``idx`` [size] of ``data`` [n, ...] (values/returns [2, n] -> [2, size])."""

    def samples(x):
        return jnp.take(x, idx, axis=0)

    def group_samples(x):
        return jnp.take(x, idx, axis=1)

    return data.replace(
        obs=samples(data.obs),
        critic_obs=samples(data.critic_obs),
        action=samples(data.action),
        log_prob=samples(data.log_prob),
        mean=samples(data.mean),
        advantage=samples(data.advantage),
        values=group_samples(data.values),
        returns=group_samples(data.returns),
    )


def shuffle_minibatches(data: ppo.Minibatch, perm, minibatches: int, size: int) -> ppo.Minibatch:
    """Permute the samples and split them into [minibatches, size, ...] (values/returns [M, 2, size]):
    every minibatch an epoch of :meth:`Trainer.update` takes, at once (``perm`` [n])."""
    return jax.vmap(lambda idx: minibatch_at(data, idx))(perm.reshape(minibatches, size))


def _iteration_metrics(
    state: TrainState, traj: Transition, sched, params, lr, loss_parts, kl, by_gait, amp_metrics
) -> IterationMetrics:
    """The iteration's means and counts over its ``[steps, envs]`` transitions, with the per-gait
    metrics and AMP's (None without a discriminator)."""
    return IterationMetrics(
        iteration=state.iteration + 1,
        env_steps=jnp.asarray(traj.done.size, dtype=jnp.float32),
        style_reward=traj.reward[..., 0].mean(),
        task_reward=traj.reward[..., 1].mean(),
        style=jax.tree.map(jnp.mean, traj.style),
        task=jax.tree.map(jnp.mean, traj.task),
        episode_ends=traj.done.sum(),
        terminations=(traj.done * (1 - traj.truncated)).sum(),
        nonfinite=traj.nonfinite.sum(),
        lin_vel_error=traj.lin_vel_error.mean(),
        yaw_rate_error=traj.yaw_rate_error.mean(),
        by_gait=by_gait,
        surrogate=loss_parts.surrogate,
        value_loss=loss_parts.value,
        entropy=loss_parts.entropy,
        mirror_loss=loss_parts.mirror,
        kl=kl,
        learning_rate=lr,
        action_std=jnp.exp(params.log_std).mean(),
        curriculum_p=sched.curriculum_p,
        d_t=sched.d_t,  # the prior's applied scale: zero where guidance is off (AMP, evaluation)
        alpha=sched.alpha,
        rho=sched.rho,
        gate=traj.gate.mean(),
        amp=amp_metrics,
    )
