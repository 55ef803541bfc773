"""Typed configuration of the Go2 environment. Frozen dataclasses of plain values (JSON-serialisable with
``dataclasses.asdict``); defaults are the full method's settings. Units in the field comments."""

from __future__ import annotations

import dataclasses

from omnimimic_jax.core import robot
from omnimimic_jax.core.settings import sweepable


@sweepable("iterations", "ls_iterations", "substep_unroll")
@dataclasses.dataclass(frozen=True)
class SolverConfig:
    # Two Newton iterations: one leaves foot forces ~20 N RMSE from converged MuJoCo C, two ~3 N
    # (benchmarks/RESULTS.md, solver fidelity); the physics reward and force feedback compare them.
    iterations: int = 2  # MJX Newton iterations per physics step
    ls_iterations: int = 4  # MJX line-search iterations
    substep_unroll: int = 1  # unroll of the substep scan


@sweepable("start", "clip_end_timeout", "phase_bins")
@dataclasses.dataclass(frozen=True)
class EpisodeConfig:
    """Episode starts and ends. The full method starts from the reference state at a sampled frame
    ("reference"): every gait, condition and cycle stage (and its physical labels) is visited from the
    first iteration, and the balanced sampling of conditions within cycle-progress bins is only
    possible that way; "standing" (APEX's default, a perturbed default pose) is kept for baselines."""

    start: str = "reference"  # "reference" (reference-state init at a sampled frame) or "standing"
    max_steps: int = 1000  # control steps (20 s)
    clip_end_timeout: bool = True  # time-out at the reference clip's last frame; False: the frame wraps
    phase_bins: int = 8  # cycle-progress bins within which the four conditions are balanced
    # Which reference conditions episodes sample (0 fwd, 1 reversed, 2 reflected, 3 reversed-reflected):
    # 1 samples it, 0 leaves it out, uniformly among those in. A 0/1 entry per condition, not a list of
    # indices, so that runs which differ in it (the baselines without DMA use the forward and reversed
    # clips only) can train together as one program. ``conditions`` lists the indices.
    condition_mask: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    joint_noise: float = 0.05  # rad, uniform, on reference-state init
    standing_noise: float = 1.0  # scale of APEX's standing perturbation (0: exact default pose at rest)
    # Failures that terminate (robot.failure_flags; native MuJoCo's sim-to-sim counts falls by the defaults).
    base_height_min: float = robot.BASE_CONTACT_HEIGHT  # m: lowest base-box corner below this = base contact
    hip_height_min: float = robot.HIP_CONTACT_HEIGHT  # m: hip body below this = hip contact
    tilt_cos_max: float = robot.TILT_COS_MAX  # projected gravity z above this: tilted beyond 60 deg

    @property
    def conditions(self) -> tuple[int, ...]:
        """The indices of the conditions sampled (of a concrete config, not a traced one)."""
        return tuple(i for i, included in enumerate(self.condition_mask) if included > 0)

    @staticmethod
    def migrate_saved(data: dict) -> dict:
        """A config saved before ``condition_mask`` (``conditions``: a list of indices) as it reads now."""
        if "conditions" not in data:
            return data
        kept = {k: v for k, v in data.items() if k != "conditions"}
        return kept | {"condition_mask": [1.0 if c in data["conditions"] else 0.0 for c in range(4)]}


@sweepable("follow_reference")
@dataclasses.dataclass(frozen=True)
class CommandConfig:
    # 1: the baselines' sampler (each component uniform over the box); 0: DOCE (Eq. 5). A traced 0/1,
    # not a kind, so that runs which differ in it (ablations A and B) train together as one program.
    uniform_commands: float = 0.0
    follow_reference: bool = False  # evaluation: the command is the reference's at every frame
    c_max: tuple[float, float, float] = (2.0, 2.0, 1.5)  # m/s, m/s, rad/s
    resample_steps: int = 100  # control steps between command draws
    curriculum_iterations: float = 2000.0  # I_c: p = min(i / I_c, 1)
    # 0: the paper (one p = min(i / I_c, 1) for every clip). tau in (0, 1]: each gait and clip direction
    # has its own p = min(e / I_c, 1), and its count e of expansion iterations advances by one only in
    # an iteration where that gait and direction followed at least tau of its planar command (the
    # rollout's sum(c . v) / sum(|c|^2)): the range a clip is asked to cover grows as the gait keeps up,
    # as legged_gym's command curriculum does, not with the iteration alone. A departure, for #43.
    expansion_gate: float = 0.0
    stand_threshold: float = 0.1  # m/s: |c_xy| below this is "stand": c_xy = 0, imitate the default pose
    tolerance: tuple[float, float, float] = (0.5, 0.5, 0.5)  # per-axis tolerance of g_cmd

    @property
    def sampler(self) -> str:
        """The sampler by name, "uniform" or "doce" (of a concrete config, not a traced one)."""
        return "uniform" if self.uniform_commands > 0 else "doce"

    @staticmethod
    def migrate_saved(data: dict) -> dict:
        """A config saved before ``uniform_commands`` (``sampler``: "doce" or "uniform") as it reads now."""
        if "sampler" not in data:
            return data
        if data["sampler"] not in ("doce", "uniform"):
            raise ValueError(f"command.sampler = {data['sampler']!r}: expected 'doce' or 'uniform'")
        kept = {k: v for k, v in data.items() if k != "sampler"}
        return kept | {"uniform_commands": 1.0 if data["sampler"] == "uniform" else 0.0}


@sweepable("touchdown_frames")
@dataclasses.dataclass(frozen=True)
class GuidanceConfig:
    enabled: bool = True
    physical_residual: bool = True  # False: APEX's kinematic prior only
    decay_base: float = 0.998  # d_t = base^(n_t / decay_per)
    decay_per: float = 100.0
    # d_t = floor + (1 - floor) base^(n_t / decay_per): 0 is the paper. A fast decay (0.99) with a floor
    # keeps part of the prior while DOCE's box grows, for gaits (pronk) that lose their style without it.
    decay_floor: float = 0.0
    alpha_stop: float = 2000.0  # alpha(i): half-cosine 1 -> 0 over [0, alpha_stop]
    w_v: float = 0.12
    w_tau: float = 0.016
    w_s: float = 0.004
    w_f: float = 0.03
    gamma_tau: float = 0.05
    stable_weight: float = 1.0  # weight of the stable-support indicator in the gate
    touchdown_frames: int = 2  # "near touchdown": a reference touchdown within +-2 frames
    # tau_guide x (1 - k (1 - g_cmd)) (guidance.command_weight): k = 0 is the paper, whose kinematic
    # term Kp (q_ref - q) pulls toward the clip's joints whatever the command; k = 1 leaves a command
    # the clip cannot serve (sideways from a forward trot) unguided.
    command_gate: float = 0.0


@sweepable("change_gait")
@dataclasses.dataclass(frozen=True)
class PhysicsRewardConfig:
    enabled: bool = True
    lam: float = 0.2925
    beta: tuple[float, ...] = (0.55, 0.08, 0.04, 0.08, 0.25, 0.02)  # Table I order
    sigma: tuple[float, ...] = (0.25, 0.05, 0.1, 0.1, 0.25, 0.5)  # tolerances of R_k = exp(-e_k/sigma_k)
    rho_start: float = 700.0
    rho_stop: float = 2000.0
    change_start: float = 1800.0  # beta_change ramp (canter only)
    change_stop: float = 2200.0
    change_gait: str = "canter"
    contact_threshold: float = 1.0  # N: a foot is in contact above this normal force


@sweepable()
@dataclasses.dataclass(frozen=True)
class RewardScales:
    """Scales of the named terms; each term is multiplied by its scale and the control dt."""

    joint_imitation: float = 3.5
    feet_imitation: float = 2.5
    orientation_imitation: float = 0.5
    physics: float = 1.0  # lambda is inside the term
    lin_vel_tracking: float = 2.0
    ang_vel_tracking: float = 1.5
    height: float = -10.0
    ang_vel_xy: float = -0.05
    torques: float = -1e-5
    joint_acceleration: float = -2.5e-7
    action_rate: float = -0.01
    feet_slip: float = -0.04
    impact_reduction: float = 2.5e-3


@sweepable()
@dataclasses.dataclass(frozen=True)
class RewardSigmas:
    """Kernel widths of the exponential imitation and tracking terms, r = exp(-e / sigma), in the units
    of their error e (APEX's values): mean squared joint error (rad^2), summed squared foot-position
    error over 12 coordinates (m^2), squared quaternion distance, squared velocity errors ((m/s)^2,
    (rad/s)^2)."""

    joint_imitation: float = 0.01
    feet_imitation: float = 0.01
    orientation_imitation: float = 0.5
    lin_vel_tracking: float = 0.25
    ang_vel_tracking: float = 0.25
    # > 0: lin-vel tracking averages a second, wider kernel with the first (rewards.lin_vel_tracking), so
    # that large errors keep a gradient; 0 = the paper's single kernel.
    lin_vel_tracking_wide: float = 0.0


@sweepable()
@dataclasses.dataclass(frozen=True)
class NoiseConfig:
    level: float = 1.0
    ang_vel: float = 0.2  # rad/s
    gravity: float = 0.05
    joint_pos: float = 0.01  # rad
    joint_vel: float = 1.5  # rad/s
    lin_vel: float = 0.1  # m/s; legged_gym's, where the actor sees its base linear velocity


@sweepable()
@dataclasses.dataclass(frozen=True)
class DomainRandomizationConfig:
    enabled: bool = True
    friction: tuple[float, float] = (0.3, 1.25)
    added_mass: tuple[float, float] = (-1.0, 2.0)  # kg on the base
    com_offset: tuple[float, float, float] = (0.05, 0.03, 0.03)  # m, +- per axis
    kp_factor: tuple[float, float] = (0.9, 1.1)
    kd_factor: tuple[float, float] = (0.9, 1.1)
    motor_offset: float = 0.035  # rad, +-
    push_interval: int = 200  # control steps; 0 disables pushes
    push_lin_vel: float = 0.6  # m/s: base v_xy set to U(-v, v)
    push_ang_vel: float = 0.8  # rad/s: base angular velocity set to U(-w, w)


@sweepable(
    "gaits",
    "substeps",
    "solver",
    "reference_observation",
    "actor_base_lin_vel",
    "actor_clip_clock",
    "clip_clock_free_running",
    "actor_reference_lead",
    "step_mean_foot_force",
)
@dataclasses.dataclass(frozen=True)
class EnvConfig:
    gaits: tuple[str, ...] = ("trot", "pace", "canter", "pronk")
    kp: float = robot.KP
    kd: float = robot.KD
    action_scale: float = robot.ACTION_SCALE
    substeps: int = robot.SUBSTEPS
    solver: SolverConfig = dataclasses.field(default_factory=SolverConfig)
    episode: EpisodeConfig = dataclasses.field(default_factory=EpisodeConfig)
    command: CommandConfig = dataclasses.field(default_factory=CommandConfig)
    guidance: GuidanceConfig = dataclasses.field(default_factory=GuidanceConfig)
    physics_reward: PhysicsRewardConfig = dataclasses.field(default_factory=PhysicsRewardConfig)
    rewards: RewardScales = dataclasses.field(default_factory=RewardScales)
    sigmas: RewardSigmas = dataclasses.field(default_factory=RewardSigmas)
    # Not in the paper (#43): the joint and feet imitation terms weighted by command compatibility,
    # r x (1 - k (1 - g_cmd)) with g_cmd of Eq. 2's gate: k = 0 is the paper, k = 1 imitates the clip
    # fully only where the command matches the reference's, so a command the clip cannot serve
    # (sideways from a forward trot) is not fought by the style group.
    imitation_command_gate: float = 0.0
    noise: NoiseConfig = dataclasses.field(default_factory=NoiseConfig)
    domain: DomainRandomizationConfig = dataclasses.field(default_factory=DomainRandomizationConfig)
    # Tracking policies (label collection, never deployed): the actor also sees the reference frame's
    # motion features and l / (N - 1) (observation.REFERENCE_OBS_TERMS).
    reference_observation: bool = False
    # Not in the paper (#43): the actor also sees its base linear velocity (observation.BASE_LIN_VEL_TERM,
    # with noise.lin_vel), as legged_gym's and MuJoCo Playground's joystick policies do; the paper's
    # actor has none, so it can follow a lateral command only open loop. Structural: the actor's size.
    actor_base_lin_vel: bool = False
    # Not in the paper (#43): the actor also sees the reference's cycle progress as a clock
    # (observation.CLIP_CLOCK_TERM), so that a gait's cadence can lock to its clip's stride instead of
    # running free (pronk's hop drifted to 0.48 s against the clip's 0.50 under the command gate).
    # Structural: the actor's size.
    actor_clip_clock: bool = False
    # Where that clock comes from. False: the reference frame's cycle progress (training, and the
    # reference-aligned evaluation, where the clip is tracked and jumps at its seam). True: it runs from
    # p = 0 at each episode's start at the clip's mean stride (tables.stride_frames), as a deployed
    # policy's does (the export's clock.law): the command-following evaluations from standing, so that
    # MJX and native MuJoCo observe the same clock. evaluation_config sets it for start="standing".
    clip_clock_free_running: bool = False
    # Not in the paper (#48): the actor also sees the reference condition's reflection sign s_r
    # (observation.REFERENCE_LEAD_TERM), so that a clip and its sagittal reflection (a canter's two leads)
    # are two commands instead of one observation asking for two poses. Evaluations and deployment run
    # the clips as recorded (s_r = +1). Structural: the actor's size.
    actor_reference_lead: bool = False
    # Measure contact forces over the whole control step: keep each foot's force averaged over the
    # step's substeps (its contact impulse / dt, consistent with the step-mean qacc and torque) in
    # EnvState.foot_force_step_mean, and let the physics terms read it instead of the last substep's
    # sample, which misses or over-reads touchdowns inside the step: load shares, foot forces and
    # touchdown impulses of the physics reward, the guidance's force feedback and the evaluation's
    # Force / Load / TD. On in label recording and the reference-aligned evaluation; off in training
    # (a contact-force decode per substep). Contact flags stay the step-end force's (the foot's state).
    step_mean_foot_force: bool = False

    @property
    def control_dt(self) -> float:
        return robot.PHYSICS_DT * self.substeps


EVALUATION_RESAMPLE_STEPS = 1_000_000  # control steps: an evaluation command is never redrawn


def evaluation_config(config: EnvConfig, start: str | None = None) -> EnvConfig:
    """The same environment with guidance, domain randomization (pushes included), observation noise and
    start perturbations off, commands fixed for the episode (set them with ``Go2Env.reset_to``) and no
    time-outs (episodes end only by failure; the reference frame wraps at the clip's end). ``start``
    ("reference" or "standing") replaces the episode start; from standing the actor's clip clock (if it
    has one) runs free, as at deployment."""
    start = start or config.episode.start
    return dataclasses.replace(
        config,
        clip_clock_free_running=start == "standing",
        guidance=dataclasses.replace(config.guidance, enabled=False),
        domain=dataclasses.replace(config.domain, enabled=False),
        noise=dataclasses.replace(config.noise, level=0.0),
        episode=dataclasses.replace(
            config.episode,
            joint_noise=0.0,
            standing_noise=0.0,
            clip_end_timeout=False,  # the actor sees no phase: long evaluation rollouts loop the clip
            max_steps=EVALUATION_RESAMPLE_STEPS,
            start=start,
        ),
        command=dataclasses.replace(config.command, resample_steps=EVALUATION_RESAMPLE_STEPS),
    )
