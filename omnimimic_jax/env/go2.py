"""The Go2 imitation environment on MJX: pure ``reset(params, key)`` and ``step(params, state, action)``
for ONE env; batch them with :mod:`omnimimic_jax.env.batch` (the one place ``vmap`` is applied).

One control step (50 Hz):

1. kinematics of the incoming state (fresh foot Jacobians and positions, also right after a reset);
2. the guidance torque's per-step part (Eq. 2-3) from the reference frame f, the labels and the
   contact forces measured at the end of the previous step;
3. 4 physics substeps of ``mjx.step``; per substep tau = Kp f_kp (q* - q + offset) - f_kd Kd qdot +
   d_t Kp (q_ref - q) + d_t alpha g clip(dtau_phy), clipped to the effort limits, q* = q_default + 0.25 a;
4. kinematics of the new state, foot contact forces (MJX's constraint forces of the last substep);
5. rewards against the same reference frame f (APEX's convention), terminations and time-outs;
6. the frame advances to f + 1; commands are redrawn every ``resample_steps``; pushes;
7. auto-reset of an env that is done (or went non-finite) to a freshly sampled reference state.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from flax import struct
from mujoco import mjx
from mujoco.mjx._src import support as mjx_support

from omnimimic_jax.core import frames, robot, settings
from omnimimic_jax.core.observation import (
    ACTOR_OBS_TERMS,
    LIN_VEL_OBS_SCALE,
    MOTION_FEATURE_SIZE,
    actor_obs_terms,
    actor_terms,
    motion_features,
    with_base_lin_vel,
    with_clip_clock,
    with_reference_lead,
)
from omnimimic_jax.env import doce, guidance, rewards, schedules
from omnimimic_jax.env.config import EnvConfig
from omnimimic_jax.env.reference import ReferenceTables
from omnimimic_jax.env.state import (
    DomainParams,
    EnvParams,
    EnvState,
    PhysicsTerms,
    Reference,
    StyleTerms,
    TaskTerms,
)
from omnimimic_jax.labels.events import LOADED_FRACTION
from omnimimic_jax.motion.sources import GAITS

CRITIC_OBS_SIZE = 81
CONDITION_SIGNS = ((1, 1), (-1, 1), (1, -1), (-1, -1))


def condition_signs(condition):
    """(s_x, s_r) of reference conditions ``condition`` [...] (0 forward, 1 reversed, 2 reflected,
    3 reversed-reflected): [..., 2], s_x = -1 time-reversed, s_r = -1 reflected (Eq. 5)."""
    return jnp.asarray(CONDITION_SIGNS)[condition]


@struct.dataclass
class Guide:
    """The guidance stage's outputs for one env (Eq. 2-3): what the simulation and the rewards read."""

    g_cmd: jnp.ndarray  # command compatibility
    gate: jnp.ndarray  # g_t
    valid: jnp.ndarray  # b_t of the reference frame
    confidence: jnp.ndarray  # c_t
    q_ref: jnp.ndarray  # [12] reference joint angles (rad)
    residual: jnp.ndarray  # [12] alpha(i) g_t clip(dtau_phy) (N m)
    d_t: jnp.ndarray  # the prior's applied scale: d_t, x command_weight (0 where guidance is off)


@struct.dataclass
class Measurement:
    """The measured quantities of one env's new state (after the substeps)."""

    data: mjx.Data  # with fresh kinematics
    finite: jnp.ndarray  # qpos, qvel and foot forces are finite
    rot: jnp.ndarray  # [3, 3] base-to-world rotation
    lin_vel_body: jnp.ndarray  # [3] base linear velocity in the base frame (m/s)
    feet: jnp.ndarray  # [4, 3] world foot positions (m)
    feet_heading: jnp.ndarray  # [4, 3] base-relative feet in the heading frame (m)
    foot_vel: jnp.ndarray  # [4, 3] foot velocity over the step (m/s)
    foot_force: jnp.ndarray  # [4, 3] world contact forces at the step's end (N)
    foot_force_step_mean: jnp.ndarray  # [4, 3] their mean over the substeps (zeros unless kept)
    contact: jnp.ndarray  # [4] bool, normal force above the threshold
    total_fz: jnp.ndarray  # total vertical force of the measured forces (N)
    load_share: jnp.ndarray  # [4] vertical load shares
    force_heading: jnp.ndarray  # [4, 3] measured forces in the heading frame (N)
    hip_z: jnp.ndarray  # [4] hip body heights (m)


@struct.dataclass
class StepOutputs:
    """What a step reports about itself (kept through an auto-reset): rewards, measured velocity, AMP
    features, torque and the named terms."""

    reward: jnp.ndarray  # [2] (style, task)
    base_velocity: jnp.ndarray  # [3] (v_x, v_y, w_z)
    motion_transition: jnp.ndarray  # [2, F]
    joint_torque: jnp.ndarray  # [12]
    style: StyleTerms
    task: TaskTerms
    physics: PhysicsTerms


def load_shares(fz, total_fz, total_mass: float):
    """Vertical load shares [4] of foot forces ``fz`` [4] (N): fz / sum(fz) while the feet carry more
    than ``LOADED_FRACTION`` (5 %) of the robot's weight (``total_mass`` kg), else zeros; the env's twin
    of :func:`omnimimic_jax.labels.events.load_shares`, which labels the bank in NumPy."""
    loaded = total_fz > LOADED_FRACTION * total_mass * robot.GRAVITY
    return jnp.where(loaded, fz / jnp.where(loaded, total_fz, 1.0), 0.0)


def failure_flags(base_z, rot, hip_z, episode):
    """:func:`omnimimic_jax.core.robot.failure_flags` at the thresholds of ``episode`` (EpisodeConfig)."""
    return robot.failure_flags(
        base_z, rot, hip_z, episode.base_height_min, episode.hip_height_min, episode.tilt_cos_max
    )


def frame_of(tables: ReferenceTables, name: str, ref: Reference):
    """Table ``name`` at the reference's (gait, condition, frame)."""
    return getattr(tables, name)[ref.gait, ref.condition, ref.frame]


class Go2Env:
    """Static parts of the environment (MJX model, reference tables, config); its methods are pure."""

    def __init__(self, config: EnvConfig, tables: ReferenceTables, mj_model: mujoco.MjModel | None = None):
        self.config = config
        self.tables = tables
        self.actor_obs_terms = actor_obs_terms(
            config.reference_observation,
            config.actor_base_lin_vel,
            config.actor_clip_clock,
            config.actor_reference_lead,
        )
        self.actor_obs_size = sum(t.size for t in self.actor_obs_terms)
        m = mj_model if mj_model is not None else mujoco.MjModel.from_xml_path(str(robot.SCENE_XML))
        m.opt.iterations = config.solver.iterations
        m.opt.ls_iterations = config.solver.ls_iterations
        self.mj_model = m
        self.model = mjx.put_model(m)
        self.foot_geoms = np.array([m.geom(s).id for s in robot.FOOT_SITES])
        self.floor_geom = m.geom("floor").id
        self.foot_sites = np.array([m.site(s).id for s in robot.FOOT_SITES])
        self.foot_bodies = np.array([m.site_bodyid[i] for i in self.foot_sites])
        self.base_body = m.body(robot.BASE_BODY).id
        self.hip_bodies = np.array([m.body(name).id for name in robot.HIP_BODIES])
        d = mujoco.MjData(m)
        mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
        mujoco.mj_forward(m, d)
        self._data0 = mjx.put_data(m, d)
        # MJX keeps one contact slot per foot-floor pair, in a fixed order: map slots to feet.
        slots = np.asarray(self._data0._impl.contact.geom)
        self.contact_slot = np.array([int(np.flatnonzero(slots[:, 1] == g)[0]) for g in self.foot_geoms])
        if not np.all(slots[self.contact_slot, 0] == self.floor_geom):
            raise ValueError("expected every contact slot to be floor (geom1) against a foot (geom2)")
        self.default_pose = jnp.asarray(robot.DEFAULT_JOINT_POS, dtype=jnp.float32)
        self.effort_limit = jnp.asarray(robot.EFFORT_LIMIT, dtype=jnp.float32)
        d.qpos[7:] = robot.DEFAULT_JOINT_POS
        d.qpos[3:7] = [1, 0, 0, 0]
        self.standing_height = robot.standing_base_height(m, d)
        feet = d.site_xpos[self.foot_sites]
        self.default_feet_heading = jnp.asarray(feet - d.qpos[:3], dtype=jnp.float32)
        self.total_mass = float(m.body_mass.sum())
        self.touchdown_window = round(0.1 / config.control_dt)

    def resolve(self, params: EnvParams) -> tuple[EnvConfig, ReferenceTables]:
        """The settings and tables a call reads: ``params``' own where given (one run of a sweep, its
        numeric settings traced), else the env's. Structural settings always come from ``self.config``
        (they are the same in every run of a program)."""
        cfg = self.config if params.settings is None else params.settings
        tables = self.tables if params.tables is None else params.tables
        return cfg, tables

    # --- model and references -----------------------------------------------------------------

    def _domain_model(self, domain: DomainParams) -> mjx.Model:
        m = self.model
        friction = m.geom_friction.at[self.foot_geoms, 0].set(domain.friction)
        friction = friction.at[self.floor_geom, 0].set(domain.friction)
        mass = m.body_mass.at[self.base_body].add(domain.added_mass)
        ipos = m.body_ipos.at[self.base_body].add(domain.com_offset)
        return m.replace(geom_friction=friction, body_mass=mass, body_ipos=ipos)

    def _sample_reference(self, cfg: EnvConfig, t: ReferenceTables, key) -> Reference:
        """Gait uniform; cycle-progress bin uniform; condition uniform over those of
        ``episode.condition_mask`` (traced: runs that differ in it share one program) within the bin;
        frame uniform."""
        kg, kb, kc, kf = jax.random.split(key, 4)
        gait = jax.random.randint(kg, (), 0, t.num_frames.shape[0])
        b = jax.random.randint(kb, (), 0, t.reset_counts.shape[2])
        included = jnp.asarray(cfg.episode.condition_mask) > 0
        # The included conditions first, in index order: the k-th of n drawn as from their list.
        in_order = jnp.argsort(~included, stable=True).astype(jnp.int32)
        cond = in_order[jax.random.randint(kc, (), 0, included.sum(dtype=jnp.int32))]
        count = t.reset_counts[gait, cond, b]
        k = jnp.floor(jax.random.uniform(kf, ()) * count).astype(jnp.int32)
        return Reference(gait=gait, condition=cond, frame=t.reset_frames[gait, cond, b, k])

    def _draw_command(self, cfg: EnvConfig, t: ReferenceTables, key, ref: Reference, sched):
        """A command for ``ref`` (Eq. 5, or uniform), at the p of its gait and clip direction."""
        cmd = cfg.command
        signs = condition_signs(ref.condition)
        p = sched.expansion_p[t.gait_code[ref.gait], (signs[0] < 0).astype(jnp.int32)]
        args = (key, frame_of(t, "command", ref), signs[0], signs[1], p, jnp.asarray(cmd.c_max))
        # ``uniform_commands`` is traced (0 DOCE, 1 uniform): a branch per sampler, both from the same key
        # (a sweep whose runs differ in it computes both and keeps each run's).
        c = jax.lax.cond(cmd.uniform_commands > 0, doce.uniform_command, doce.doce_command, *args)
        stand = jnp.linalg.norm(c[:2]) < cmd.stand_threshold
        return c.at[:2].set(jnp.where(stand, 0.0, c[:2]))

    # --- reset ---------------------------------------------------------------------------------

    def reset(self, params: EnvParams, key) -> EnvState:
        """A fresh episode at a sampled reference (gait, condition, frame) with a drawn command."""
        k_ref, k_rest = jax.random.split(key)
        cfg, t = self.resolve(params)
        return self.reset_to(params, k_rest, self._sample_reference(cfg, t, k_ref))

    def reset_to(self, params: EnvParams, key, ref: Reference, command=None) -> EnvState:
        """A fresh episode at the given reference; ``command`` [3] (vx, vy m/s base frame, wz rad/s)
        fixes the first command (default: drawn by the sampler). For evaluation, with
        ``command.resample_steps`` beyond the episode the command then stays fixed."""
        k_noise, k_cmd, k_state, k_obs = jax.random.split(key, 4)
        cfg, t = self.resolve(params)
        ep = cfg.episode
        if ep.start == "reference":
            qpos = frame_of(t, "qpos", ref)
            qvel = frame_of(t, "qvel", ref)
            noise = jax.random.uniform(k_noise, (12,), minval=-ep.joint_noise, maxval=ep.joint_noise)
            qpos = qpos.at[7:].add(noise)
        elif ep.start == "standing":
            k1, k2 = jax.random.split(k_noise)
            # APEX: joints at default x U(0.5, 1.5), base velocity U(-0.5, 0.5); scaled by standing_noise.
            u_joint = jax.random.uniform(k1, (12,), minval=-0.5, maxval=0.5)
            u_base = jax.random.uniform(k2, (6,), minval=-0.5, maxval=0.5)
            joints = self.default_pose * (1.0 + ep.standing_noise * u_joint)
            qpos = jnp.concatenate([jnp.array([0.0, 0.0, self.standing_height, 1.0, 0.0, 0.0, 0.0]), joints])
            qvel = jnp.concatenate([ep.standing_noise * u_base, jnp.zeros(12)])
        else:
            raise ValueError(f"episode.start = '{ep.start}': expected 'reference' or 'standing'")
        data = self._data0.replace(
            qpos=qpos, qvel=qvel, ctrl=jnp.zeros(12), qacc_warmstart=jnp.zeros(robot.NV), time=jnp.zeros(())
        )
        if cfg.command.follow_reference:
            command = frame_of(t, "command", ref)
        elif command is None:
            command = self._draw_command(cfg, t, k_cmd, ref, schedules.at(cfg, params.progress))
        zeros4, zeros43 = jnp.zeros(4), jnp.zeros((4, 3))
        state = EnvState(
            data=data,
            ref=ref,
            command=command,
            resample_in=jnp.asarray(cfg.command.resample_steps, dtype=jnp.int32),
            episode_step=jnp.zeros((), dtype=jnp.int32),
            last_action=jnp.zeros(12),
            last_joint_vel=qvel[6:],
            last_foot_pos=zeros43,
            last_foot_vz=zeros4,
            last_contact=frame_of(t, "contact", ref) > 0.5,
            foot_force=zeros43,
            foot_force_step_mean=zeros43,
            impulse_accum=zeros43,
            impulse_ref=zeros43,
            impulse_timer=jnp.zeros(4, dtype=jnp.int32),
            obs=jnp.zeros(self.actor_obs_size),
            critic_obs=jnp.zeros(CRITIC_OBS_SIZE),
            terminal_critic_obs=jnp.zeros(CRITIC_OBS_SIZE),
            reward=jnp.zeros(2),
            base_velocity=jnp.zeros(3),
            motion_transition=jnp.zeros((2, MOTION_FEATURE_SIZE)),
            joint_torque=jnp.zeros(12),
            style=StyleTerms(*([jnp.zeros(())] * 4)),
            task=TaskTerms(*([jnp.zeros(())] * 9)),
            physics=PhysicsTerms(
                r=jnp.zeros(6),
                masks=jnp.zeros(6),
                g_cmd=jnp.zeros(()),
                gate=jnp.zeros(()),
                guide_norm=jnp.zeros(()),
            ),
            done=jnp.zeros(()),
            terminated=jnp.zeros(()),
            truncated=jnp.zeros(()),
            nonfinite=jnp.zeros(()),
            key=k_state,
        )
        obs, critic = self._observe(cfg, t, state, k_obs)
        return state.replace(obs=obs, critic_obs=critic, terminal_critic_obs=critic)

    # --- observations --------------------------------------------------------------------------

    def _observe(self, cfg: EnvConfig, t: ReferenceTables, state: EnvState, key):
        """Actor [49] (noisy) and critic [81] (noise-free, privileged) observations."""
        qpos, qvel = state.data.qpos, state.data.qvel
        quat = qpos[3:7]
        one_hot = jax.nn.one_hot(t.gait_code[state.ref.gait], len(GAITS))
        terms = actor_terms(
            qvel[3:6], quat, qpos[7:] - self.default_pose, qvel[6:], state.last_action, state.command, one_hot
        )
        clean, tail = terms[:4], terms[4:]  # noise on the sensed terms only
        n = cfg.noise
        noise = [n.ang_vel, n.gravity, n.joint_pos, n.joint_vel]  # raw units: scaled like their term
        scales = [s * jnp.asarray(t.scale) for s, t in zip(noise, ACTOR_OBS_TERMS[:4], strict=True)]
        keys = jax.random.split(key, 4)
        noisy = [
            x + n.level * s * jax.random.uniform(k, x.shape, minval=-1.0, maxval=1.0)
            for x, s, k in zip(clean, scales, keys, strict=True)
        ]
        lin_vel_body = frames.base_linear_velocity(quat, qvel)
        sensed_tail = tail
        if cfg.actor_base_lin_vel:  # its own key: the other terms' noise stays what it is without it
            k_lin = jax.random.fold_in(key, len(keys))
            lin_noise = n.level * n.lin_vel * jax.random.uniform(k_lin, (3,), minval=-1.0, maxval=1.0)
            sensed_tail = with_base_lin_vel(tail, lin_vel_body + lin_noise)
        ref = state.ref
        if cfg.actor_clip_clock:  # exact: a clock, not a sensor
            if cfg.clip_clock_free_running:  # from 0 at the episode's start, at the clip's stride
                progress = jnp.mod(state.episode_step / t.stride_frames[ref.gait], 1.0)
            else:
                progress = frame_of(t, "phase", ref)
            sensed_tail = with_clip_clock(sensed_tail, progress)
        if cfg.actor_reference_lead:  # exact: the condition's s_r, a command
            sensed_tail = with_reference_lead(sensed_tail, condition_signs(ref.condition)[1])
        phase_index = ref.frame / jnp.maximum(t.num_frames[ref.gait] - 1, 1)
        reference = []
        if cfg.reference_observation:
            feet = frame_of(t, "feet_heading", ref).reshape(-1)
            ref_features = motion_features(frame_of(t, "qpos", ref), frame_of(t, "qvel", ref), feet)
            reference = [ref_features, phase_index[None]]
        actor = jnp.concatenate([*noisy, *sensed_tail, *reference])
        critic = jnp.concatenate(
            [
                *clean,
                *tail,
                lin_vel_body * LIN_VEL_OBS_SCALE,
                phase_index[None],
                frame_of(t, "qpos", ref)[7:],
                frame_of(t, "feet_heading", ref).reshape(-1),
                frame_of(t, "contact", ref),
            ]
        )
        return actor, critic

    # --- one control step ----------------------------------------------------------------------

    def foot_forces(self, model: mjx.Model, data: mjx.Data) -> jnp.ndarray:
        """World-frame contact forces on the four feet [4, 3] (N) from the last physics step.

        MJX keeps one contact slot per foot-floor pair; with the pyramidal cone each contact's
        constraint forces ``efc_force`` are the pyramid-edge forces, decoded to (normal, tangent1,
        tangent2) in the contact frame (``mjx support.contact_force``) and rotated to the world with
        the contact frame. A slot without contact has ``efc_address < 0`` and gives zero. Tested
        against ``mujoco.mj_contactForce`` on the same state (``tests/test_env.py``)."""
        forces = [
            mjx_support.contact_force(model, data, int(slot), to_world_frame=True)[:3]
            for slot in self.contact_slot
        ]
        # The contact frame's normal points from geom1 (floor) to geom2 (foot): the force on the foot.
        return jnp.stack(forces)

    def step(self, params: EnvParams, state: EnvState, action: jnp.ndarray) -> EnvState:
        """One control step, as the stages of the module docstring: guidance, simulation, measurement,
        style and task terms, the episode's end, the reference and command advance, auto-reset."""
        cfg, t = self.resolve(params)
        model = self._domain_model(params.domain)
        key, k_noise, k_cmd, k_push, k_reset = jax.random.split(state.key, 5)
        sched = schedules.at(cfg, params.progress)
        data, last_foot_pos, robot_yaw, features_start = self._start(model, state)
        guide = self._guidance(cfg, t, model, data, state, robot_yaw, sched)
        kp = cfg.kp * params.domain.kp_factor
        kd = cfg.kd * params.domain.kd_factor
        q_target = self.default_pose + cfg.action_scale * action
        data, taus, guides, substep_forces = self.simulate(
            model,
            data,
            q_target,
            kp,
            kd,
            params.domain.motor_offset,
            guide.d_t,
            guide.q_ref,
            guide.residual,
            cfg.kp,
        )
        m = self._measure(cfg, model, data, substep_forces, last_foot_pos)
        style, physics_terms, impulse = self._style_terms(cfg, t, state, m, guide, sched)
        physics_terms = physics_terms.replace(guide_norm=jnp.linalg.norm(guides[-1]))
        task = self._task_terms(cfg, t, state, m, action, taus[-1])
        terminated, truncated, next_frame = self._episode_end(cfg, t, state, m)
        next_ref, command, resample_in = self._advance_command(cfg, t, state, next_frame, k_cmd, sched)
        pushed = self._push(cfg.domain, state.episode_step, m.data.qvel, k_push)
        next_state = self._next_state(state, m, pushed, next_ref, command, resample_in, action, impulse, key)
        outputs = StepOutputs(
            reward=jnp.stack([sum(jax.tree.leaves(style)), sum(jax.tree.leaves(task))]),
            base_velocity=jnp.stack([m.lin_vel_body[0], m.lin_vel_body[1], m.data.qvel[5]]),
            motion_transition=jnp.stack(
                [features_start, motion_features(m.data.qpos, m.data.qvel, m.feet_heading.reshape(-1))]
            ),
            joint_torque=jnp.mean(taus, axis=0),
            style=style,
            task=task,
            physics=physics_terms,
        )
        return self._finish(
            params, cfg, t, next_state, outputs, m.finite, terminated, truncated, k_noise, k_reset
        )

    def _start(self, model, state: EnvState):
        """Kinematics of the incoming state: ``(data, last_foot_pos, yaw, motion features)``, fresh right
        after a reset too (the feet's previous position is then the current one)."""
        data = mjx.com_pos(model, mjx.kinematics(model, state.data))
        feet = data.site_xpos[self.foot_sites]
        last_foot_pos = jnp.where(state.episode_step == 0, feet, state.last_foot_pos)
        yaw = frames.quat_yaw(data.qpos[3:7])
        heading = frames.world_to_heading(feet - data.qpos[:3], yaw).reshape(-1)
        return data, last_foot_pos, yaw, motion_features(data.qpos, data.qvel, heading)

    @staticmethod
    def _next_state(state, m: Measurement, qvel, next_ref, command, resample_in, action, impulse, key):
        """The state after the step, before observations and auto-reset (``qvel`` after any push)."""
        return state.replace(
            data=m.data.replace(qvel=qvel),
            ref=next_ref,
            command=command,
            resample_in=resample_in,
            episode_step=state.episode_step + 1,
            last_action=action,
            last_joint_vel=m.data.qvel[6:],
            last_foot_pos=m.feet,
            last_foot_vz=m.foot_vel[:, 2],
            last_contact=m.contact,
            foot_force=m.foot_force,
            foot_force_step_mean=m.foot_force_step_mean,
            impulse_accum=impulse[0],
            impulse_ref=impulse[1],
            impulse_timer=impulse[2],
            key=key,
        )

    def _guidance(self, cfg, t, model, data, state: EnvState, robot_yaw, sched) -> Guide:
        """Eq. 2-3, the per-step part: command compatibility, the gate, and the physical residual
        alpha(i) g_t clip(dtau_phy) (computed where any run of the program applies it)."""
        ref, g = state.ref, cfg.guidance
        g_cmd = guidance.command_compatibility(
            state.command, frame_of(t, "command", ref), jnp.asarray(cfg.command.tolerance)
        )
        ref_contact = frame_of(t, "contact", ref)
        gate = guidance.guidance_gate(
            g_cmd,
            frame_of(t, "stable_support", ref),
            frame_of(t, "near_touchdown", ref),
            (jnp.sum(ref_contact) > 0).astype(jnp.float32),
            g.stable_weight,
        )
        valid, conf = frame_of(t, "valid", ref), frame_of(t, "confidence", ref)
        dtau_phy = jnp.zeros(12)
        if self.config.guidance.physical_residual:  # structural: computed if any run of the program uses it
            jac = self._foot_joint_jacobians(model, data, robot_yaw)
            eta = valid * conf * ref_contact * (1.0 - frame_of(t, "transition", ref))
            eta = eta * (state.episode_step > 0)  # no measured force yet after a reset
            measured = self.measured_foot_force(state.foot_force, state.foot_force_step_mean)
            force_actual_h = frames.world_to_heading(measured, robot_yaw)
            feedback = guidance.force_feedback(jac, frame_of(t, "force_heading", ref), force_actual_h, eta)
            tau_ref, tau_seed = frame_of(t, "tau", ref), frame_of(t, "tau_seed", ref)
            dtau_phy = settings.factor(g.physical_residual) * guidance.physical_residual(
                g, cfg.kd, frame_of(t, "qvel", ref)[6:], valid, conf, tau_ref, tau_seed, feedback
            )
        limit = g.gamma_tau * self.effort_limit
        residual = sched.alpha * gate * jnp.clip(dtau_phy, -limit, limit)
        q_ref = frame_of(t, "qpos", ref)[7:]
        return Guide(
            g_cmd=g_cmd,
            gate=gate,
            valid=valid,
            confidence=conf,
            q_ref=q_ref,
            residual=residual,
            d_t=sched.d_t * guidance.command_weight(g_cmd, g.command_gate),
        )

    def _measure(self, cfg, model, data, substep_forces, last_foot_pos) -> Measurement:
        """The new state's measured quantities (kinematics, base velocity, feet, contact forces)."""
        data = mjx.kinematics(model, data)
        foot_force = self.foot_forces(model, data)
        finite = (
            jnp.all(jnp.isfinite(data.qpos))
            & jnp.all(jnp.isfinite(data.qvel))
            & jnp.all(jnp.isfinite(foot_force))
        )
        qpos, qvel = data.qpos, data.qvel
        yaw = frames.quat_yaw(qpos[3:7])
        rot = frames.quat_to_matrix(qpos[3:7])
        feet = data.site_xpos[self.foot_sites]
        foot_force_step_mean = jnp.mean(substep_forces, axis=0)
        measured = self.measured_foot_force(foot_force, foot_force_step_mean)
        total_fz = jnp.sum(measured[:, 2])
        return Measurement(
            data=data,
            finite=finite,
            rot=rot,
            lin_vel_body=rot.T @ qvel[:3],
            feet=feet,
            feet_heading=frames.world_to_heading(feet - qpos[:3], yaw),
            foot_vel=(feet - last_foot_pos) / cfg.control_dt,
            foot_force=foot_force,
            foot_force_step_mean=foot_force_step_mean,
            contact=foot_force[:, 2] > cfg.physics_reward.contact_threshold,
            total_fz=total_fz,
            load_share=load_shares(measured[:, 2], total_fz, self.total_mass),
            force_heading=frames.world_to_heading(measured, yaw),
            hip_z=data.xpos[self.hip_bodies, 2],
        )

    def _style_terms(self, cfg, t, state: EnvState, m: Measurement, guide: Guide, sched):
        """The style group (APEX's imitation terms and Eq. 4's physics reward), scaled by name; with the
        physics terms and the touchdown-impulse trackers."""
        ref, sig = state.ref, cfg.sigmas
        stand = jnp.linalg.norm(state.command[:2]) < cfg.command.stand_threshold
        q_imit = jnp.where(stand, self.default_pose, guide.q_ref)
        feet_imit = jnp.where(stand, self.default_feet_heading, frame_of(t, "feet_heading", ref))
        compatible = guidance.command_weight(guide.g_cmd, cfg.imitation_command_gate)
        qpos = m.data.qpos
        physics, physics_terms, impulse = self._physics_reward(
            cfg, t, state, ref, sched, guide.g_cmd, guide.gate, m.contact, m.load_share, m.total_fz,
            m.force_heading, guide.valid, guide.confidence,
        )  # fmt: skip
        raw = StyleTerms(
            joint_imitation=compatible * rewards.joint_imitation(qpos[7:], q_imit, sig.joint_imitation),
            feet_imitation=compatible * rewards.feet_imitation(m.feet_heading, feet_imit, sig.feet_imitation),
            orientation_imitation=rewards.orientation_imitation(
                frames.tilt_quat(qpos[3:7]), frame_of(t, "tilt_quat", ref), sig.orientation_imitation
            ),
            physics=physics,
        )
        return rewards.scaled(raw, cfg.rewards, cfg.control_dt), physics_terms, impulse

    def _task_terms(self, cfg, t, state: EnvState, m: Measurement, action, last_torque) -> TaskTerms:
        """The task group (velocity tracking and APEX's regularizers), scaled by name."""
        sig, qpos, qvel = cfg.sigmas, m.data.qpos, m.data.qvel
        raw = TaskTerms(
            lin_vel_tracking=rewards.lin_vel_tracking(
                state.command[:2], m.lin_vel_body[:2], sig.lin_vel_tracking, sig.lin_vel_tracking_wide
            ),
            ang_vel_tracking=rewards.ang_vel_tracking(state.command[2], qvel[5], sig.ang_vel_tracking),
            height=rewards.height_error(qpos[2], frame_of(t, "qpos", state.ref)[2]),
            ang_vel_xy=rewards.ang_vel_xy(qvel[3:6]),
            torques=rewards.torque_magnitude(last_torque),
            joint_acceleration=rewards.joint_acceleration(qvel[6:], state.last_joint_vel, cfg.control_dt),
            action_rate=rewards.action_rate(action, state.last_action),
            feet_slip=rewards.feet_slip(m.contact, state.last_contact, m.foot_vel[:, :2]),
            impact_reduction=rewards.impact_reduction(m.foot_vel[:, 2], state.last_foot_vz),
        )
        return rewards.scaled(raw, cfg.rewards, cfg.control_dt)

    def _episode_end(self, cfg, t, state: EnvState, m: Measurement):
        """``(terminated, truncated, next_frame)``: a failure (or non-finite physics) terminates; the
        episode's step limit (and, with ``clip_end_timeout``, the clip's last frame) truncates; else the
        reference frame advances (wrapping at the clip's end)."""
        ep, ref = cfg.episode, state.ref
        terminated = jnp.any(jnp.stack(failure_flags(m.data.qpos[2], m.rot, m.hip_z, ep)))
        next_frame = ref.frame + 1
        clip_end = next_frame >= t.num_frames[ref.gait]
        timeout = state.episode_step + 1 >= ep.max_steps
        if ep.clip_end_timeout:
            timeout = timeout | clip_end
            next_frame = jnp.minimum(next_frame, t.num_frames[ref.gait] - 1)
        else:
            next_frame = jnp.where(clip_end, 0, next_frame)
        truncated = timeout & ~terminated
        return terminated | ~m.finite, truncated, next_frame

    def _advance_command(self, cfg, t, state: EnvState, next_frame, key, sched):
        """``(next_ref, command, resample_in)``: the reference at its next frame, and the command, redrawn
        every ``resample_steps`` (the reference's own with ``follow_reference``)."""
        next_ref = state.ref.replace(frame=next_frame)
        resample = state.resample_in <= 1
        command = jnp.where(resample, self._draw_command(cfg, t, key, next_ref, sched), state.command)
        if cfg.command.follow_reference:
            command = frame_of(t, "command", next_ref)
        resample_in = jnp.where(resample, cfg.command.resample_steps, state.resample_in - 1)
        return next_ref, command, resample_in.astype(jnp.int32)

    @staticmethod
    def _push(dr, episode_step, qvel, key):
        """Every ``push_interval`` steps (with randomization on), the base's v_xy and angular velocity set
        to U(+-push_lin_vel) and U(+-push_ang_vel); ``qvel`` [18] otherwise unchanged."""
        push = (
            jnp.asarray(dr.enabled, dtype=bool)
            & (dr.push_interval > 0)
            & ((episode_step + 1) % jnp.maximum(dr.push_interval, 1) == 0)
        )
        kv, kw = jax.random.split(key)
        v_xy = jax.random.uniform(kv, (2,), minval=-dr.push_lin_vel, maxval=dr.push_lin_vel)
        w = jax.random.uniform(kw, (3,), minval=-dr.push_ang_vel, maxval=dr.push_ang_vel)
        return jnp.where(push, qvel.at[0:2].set(v_xy).at[3:6].set(w), qvel)

    def _finish(
        self, params, cfg, t, next_state, out: StepOutputs, finite, terminated, truncated, k_obs, k_reset
    ):
        """The step's observations and outputs (zeros where the physics went non-finite), then auto-reset:
        an env that is done continues from a fresh episode but reports this step's outputs."""
        obs, critic = self._observe(cfg, t, next_state, k_obs)
        safe = lambda x: jnp.where(finite, x, jnp.zeros_like(x))  # noqa: E731
        done = terminated | truncated
        out = jax.tree.map(safe, out)
        flags = dict(
            done=done.astype(jnp.float32),
            terminated=terminated.astype(jnp.float32),
            truncated=truncated.astype(jnp.float32),
            nonfinite=(~finite).astype(jnp.float32),
            terminal_critic_obs=safe(critic),
        )
        reported = dict(
            reward=out.reward, base_velocity=out.base_velocity, motion_transition=out.motion_transition,
            joint_torque=out.joint_torque, style=out.style, task=out.task, physics=out.physics, **flags,
        )  # fmt: skip
        next_state = next_state.replace(obs=safe(obs), critic_obs=safe(critic), **reported)
        fresh = self.reset(params, k_reset).replace(
            foot_force_step_mean=next_state.foot_force_step_mean, **reported
        )
        return jax.tree.map(lambda a, b: jnp.where(done, a, b), fresh, next_state)

    def measured_foot_force(self, step_end: jnp.ndarray, step_mean: jnp.ndarray) -> jnp.ndarray:
        """The contact forces [4, 3] (world, N) the physics terms read: the step's mean (its impulse / dt)
        with ``config.step_mean_foot_force``, else the step-end sample."""
        return step_mean if self.config.step_mean_foot_force else step_end

    def simulate(
        self, model, data, q_target, kp, kd, motor_offset, guide_scale, q_ref, residual, guide_kp=None
    ):
        """The substeps of one control step. Per substep
        ``tau = clip(kp (q* - q + offset) - kd qdot + guide_scale (Kp (q_ref - q) + residual), +-tau_max)``
        with the nominal Kp in the guide (APEX: the prior is not randomized; ``guide_kp``, default the
        config's ``kp``). Returns the new data, the
        torques and guidance torques of every substep ([S, 12] each) and, with
        ``config.step_mean_foot_force``, the world-frame foot contact forces of every substep ([S, 4, 3],
        N; zeros otherwise)."""
        cfg = self.config
        guide_kp = cfg.kp if guide_kp is None else guide_kp

        def substep(d, _):
            qj, qdj = d.qpos[7:], d.qvel[6:]
            pd = kp * (q_target - qj + motor_offset) - kd * qdj
            guide = guide_scale * (guide_kp * (q_ref - qj) + residual)
            tau = jnp.clip(pd + guide, -self.effort_limit, self.effort_limit)
            d = mjx.step(model, d.replace(ctrl=tau))
            # efc_force after mjx.step is the force this substep applied (its constraints were made at
            # the substep's start), so the mean over substeps is the step's contact impulse / dt.
            force = self.foot_forces(model, d) if cfg.step_mean_foot_force else jnp.zeros((4, 3))
            return d, (tau, guide, force)

        data, (taus, guides, forces) = jax.lax.scan(
            substep, data, None, length=cfg.substeps, unroll=cfg.solver.substep_unroll
        )
        return data, taus, guides, forces

    def _foot_joint_jacobians(self, model, data, yaw) -> jnp.ndarray:
        """Contact-point Jacobians w.r.t. the 12 joints, in the robot's heading frame [4, 3, 12]."""
        offset = jnp.array([0.0, 0.0, -robot.FOOT_RADIUS])
        columns = []
        for site, body in zip(self.foot_sites, self.foot_bodies, strict=True):
            jacp, _ = mjx_support.jac(model, data, data.site_xpos[site] + offset, int(body))
            columns.append(frames.world_to_heading(jacp[6:], yaw))  # [12, 3]: one 3-vector per joint
        return jnp.stack(columns).swapaxes(-1, -2)

    def _physics_reward(
        self,
        env_cfg,
        t,
        state,
        ref,
        sched,
        g_cmd,
        gate,
        contact,
        load_share,
        total_fz,
        force_h,
        valid,
        conf,
    ):
        cfg = env_cfg.physics_reward
        dt = env_cfg.control_dt
        start = frame_of(t, "touchdown_valid", ref) > 0.5
        timer = state.impulse_timer
        accum = jnp.where(
            start[:, None], force_h * dt, state.impulse_accum + force_h * dt * (timer > 0)[:, None]
        )
        latched = jnp.where(start[:, None], frame_of(t, "touchdown_impulse", ref), state.impulse_ref)
        new_timer = jnp.where(start, self.touchdown_window - 1, jnp.maximum(timer - 1, 0))
        ended = (~start) & (timer == 1)
        ref_contact = frame_of(t, "contact", ref)
        stance = ref_contact
        change = contact.astype(jnp.int32) - state.last_contact.astype(jnp.int32)
        ref_change = frame_of(t, "contact_change", ref)
        errors = rewards.PhysicsErrors(
            contact=rewards.contact_error(contact, ref_contact > 0.5),
            load_share=rewards.load_share_error(load_share, frame_of(t, "load_share", ref)),
            total_force=rewards.total_force_error(
                total_fz, frame_of(t, "total_fz", ref), t.force_norm[ref.gait]
            ),
            foot_force=rewards.foot_force_error(
                force_h, frame_of(t, "force_heading", ref), stance, t.force_norm[ref.gait]
            ),
            impulse=rewards.impulse_error(
                accum, latched, ended.astype(jnp.float32), t.impulse_norm[ref.gait]
            ),
            contact_change=rewards.contact_change_error(change, ref_change),
        )
        stable = frame_of(t, "stable_support", ref)
        is_change = t.is_change_gait[ref.gait] * jnp.any(ref_change != 0)
        masks = jnp.stack([1.0, stable, stable, stable, jnp.any(ended).astype(jnp.float32), is_change])
        beta = jnp.asarray(cfg.beta).at[5].multiply(sched.change_weight)  # beta_change(i), Table I
        rho = sched.rho
        value, r = rewards.physics_reward(
            errors, masks, beta, jnp.asarray(cfg.sigma), cfg.lam, rho, g_cmd, valid * conf
        )
        value = jnp.where(cfg.enabled, value, 0.0)
        terms = PhysicsTerms(r=r, masks=masks, g_cmd=g_cmd, gate=gate, guide_norm=jnp.zeros(()))
        return value, terms, (accum, latched, new_timer.astype(jnp.int32))
