"""Run an exported policy with NumPy alone (no JAX): observation, normalization, actor, PD law.

    policy = NumpyPolicy.load("assets/policies/trot_pace_canter_pronk")
    obs = policy.observation(ang_vel_body, quat_wxyz, joint_pos, joint_vel, last_action, command, "trot")
    action = policy.act(obs)                  # a [12]
    q_target = policy.joint_targets(action)   # q_default + action_scale * a
    tau = policy.pd_torque(q_target, joint_pos, joint_vel)

``joint_pos`` here is the absolute joint angle q (rad, joint order of the export); the observation
subtracts the default pose. The observation is built by :func:`omnimimic_jax.core.observation.actor_terms`,
the function the training environment uses.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from omnimimic_jax.core import observation
from omnimimic_jax.core.observation import GAITS
from omnimimic_jax.policy import export_format


def _elu(x):
    return np.where(x > 0, x, np.expm1(np.minimum(x, 0.0)))


def _mlp(layers: dict, x: np.ndarray) -> np.ndarray:
    """Flax ``MLP``: Dense_0 .. Dense_{L-1}, ELU between, linear output."""
    names = sorted(layers, key=lambda n: int(n.split("_")[1]))
    for i, name in enumerate(names):
        x = x @ layers[name]["kernel"] + layers[name]["bias"]
        if i < len(names) - 1:
            x = _elu(x)
    return x


def _softmax(x):
    e = np.exp(x - x.max(axis=-1, keepdims=True))
    return e / e.sum(axis=-1, keepdims=True)


class NumpyPolicy:
    def __init__(self, description: dict, arrays: dict[str, np.ndarray], source: str = "<memory>"):
        self.description = description
        self.source = source
        self.params = export_format.actor_params(arrays)["params"]
        self.obs_mean = arrays["obs_mean"].astype(np.float64)
        self.obs_std = np.sqrt(arrays["obs_var"].astype(np.float64) + export_format.NORMALIZER_EPS)
        self.network = description["network"]
        self.gaits = list(description["gaits"])
        self.default_joint_pos = np.asarray(description["default_joint_pos"])
        self.action_scale = float(description["action_scale"])
        self.kp, self.kd = float(description["kp"]), float(description["kd"])
        self.effort_limit = np.asarray(description["effort_limit"])
        self.control_dt = float(description["control_dt"])
        terms = [t["name"] for t in description["observation"]["terms"]]
        self.sees_lin_vel = observation.BASE_LIN_VEL_TERM.name in terms
        self.sees_lead = observation.REFERENCE_LEAD_TERM.name in terms
        self.stride_periods = None  # gait -> s: the clock's rate, for a policy that sees the clip clock
        if observation.CLIP_CLOCK_TERM.name in terms:
            periods = description.get("clock", {}).get("stride_period_s")
            if not isinstance(periods, dict) or any(g not in periods for g in self.gaits):
                raise export_format.ExportError(
                    f"{source}: its observation has the term 'clip_clock', but field "
                    f"'clock.stride_period_s' is {periods!r}, expected a stride period (s) for each of "
                    f"{self.gaits}"
                )
            self.stride_periods = {g: float(periods[g]) for g in self.gaits}
        kind = self.network["kind"]
        if kind not in ("smp", "dense"):
            raise export_format.ExportError(
                f"{source}: field 'network.kind' is '{kind}', expected 'smp' or 'dense'"
            )
        needed = ["shared", "gate"] + [f"residuals_{k}" for k in range(self.network.get("branches", 0))]
        missing = [n for n in (needed if kind == "smp" else ["MLP_0"]) if n not in self.params]
        if missing:
            raise export_format.ExportError(
                f"{source}: actor parameters {missing} missing for a '{kind}' network"
            )

    @classmethod
    def load(cls, directory: Path | str) -> NumpyPolicy:
        description, arrays = export_format.read_export(directory)
        return cls(description, arrays, str(directory))

    def gait_one_hot(self, gait: str) -> np.ndarray:
        """The gait code as the env builds it: one-hot over :data:`omnimimic_jax.motion.GAITS`."""
        if gait not in self.gaits:
            raise ValueError(f"gait '{gait}': this policy knows {self.gaits}")
        return np.eye(len(GAITS))[GAITS.index(gait)]

    def observation(
        self,
        ang_vel_body,
        quat_wxyz,
        joint_pos,
        joint_vel,
        last_action,
        command,
        gait,
        lin_vel_body=None,
        cycle_progress=None,
        reference_lead=1.0,
    ):
        """The raw [49] observation (before normalization) from sensor quantities; see the module doc. A
        policy whose export lists ``base_lin_vel`` (``env.actor_base_lin_vel``) also needs the base
        linear velocity ``lin_vel_body`` [3] (m/s, base frame: an estimator's on a robot) [52]; one that
        lists ``clip_clock`` (``env.actor_clip_clock``) its clock's ``cycle_progress`` p in [0, 1)
        (:meth:`advance_clock`); one that lists ``reference_lead`` (``env.actor_reference_lead``) reads
        ``reference_lead``, s_r: +1 (the default) the clip's own lead, -1 its mirror image's (any other policy
        refuses anything but +1)."""
        if self.sees_lin_vel and lin_vel_body is None:
            raise ValueError(
                f"{self.source}: its observation has the term 'base_lin_vel' (policy.json "
                "'observation.terms'): pass lin_vel_body, the base linear velocity in the base frame (m/s)"
            )
        if self.stride_periods is not None and cycle_progress is None:
            raise ValueError(
                f"{self.source}: its observation has the term 'clip_clock' (policy.json "
                "'observation.terms'): pass cycle_progress, its clock's p in [0, 1) (advance_clock)"
            )
        if self.sees_lead and reference_lead not in (1.0, -1.0):
            raise ValueError(
                f"{self.source}: reference_lead is {reference_lead!r}, expected +1 (the clip's lead) or -1 "
                "(its sagittal reflection)"
            )
        if not self.sees_lead and reference_lead != 1.0:
            # Silently dropping -1 would play the clip's own lead while the caller asked for its mirror.
            raise ValueError(
                f"{self.source}: reference_lead is {reference_lead!r}, but its observation has no term "
                "'reference_lead' (policy.json 'observation.terms'): it plays its clips as recorded (+1)"
            )
        terms = observation.actor_terms(
            np.asarray(ang_vel_body, np.float64),
            np.asarray(quat_wxyz, np.float64),
            np.asarray(joint_pos, np.float64) - self.default_joint_pos,
            np.asarray(joint_vel, np.float64),
            np.asarray(last_action, np.float64),
            np.asarray(command, np.float64),
            self.gait_one_hot(gait),
            np.asarray(lin_vel_body, np.float64) if self.sees_lin_vel else None,
            float(cycle_progress) if self.stride_periods is not None else None,
            float(reference_lead) if self.sees_lead else None,
        )
        return np.concatenate(terms)

    def advance_clock(self, cycle_progress: float, gait: str) -> float:
        """The clock one control step on: (p + control_dt / stride period of ``gait``) mod 1 (policy.json's
        ``clock.law``); p = 0 at the start. Only for a policy that sees the clip clock."""
        if self.stride_periods is None:
            raise ValueError(f"{self.source}: its observation has no 'clip_clock' term")
        self.gait_one_hot(gait)  # a known gait, or its error
        return float(np.mod(cycle_progress + self.control_dt / self.stride_periods[gait], 1.0))

    def normalize(self, obs):
        clip = export_format.NORMALIZER_CLIP
        return np.clip((np.asarray(obs, np.float64) - self.obs_mean) / self.obs_std, -clip, clip)

    def act(self, obs: np.ndarray) -> np.ndarray:
        """Deterministic action (the Gaussian's mean) [..., 12] for raw observations [..., 49]."""
        x = self.normalize(obs)
        p = self.params
        if self.network["kind"] == "dense":
            return _mlp(p["MLP_0"], x)
        z = x[..., -len(GAITS) :]
        o = x[..., : -len(GAITS)]
        a_shared = _mlp(p["shared"], x)
        w = _softmax(z @ p["gate"]["kernel"] + p["gate"]["bias"])
        r = np.stack([np.tanh(_mlp(p[f"residuals_{k}"], o)) for k in range(self.network["branches"])], -2)
        return a_shared + self.network["gamma_r"] * np.einsum("...k,...kj->...j", w, r)

    def joint_targets(self, action):
        return self.default_joint_pos + self.action_scale * np.asarray(action)

    def pd_torque(self, q_target, joint_pos, joint_vel):
        tau = self.kp * (q_target - np.asarray(joint_pos)) - self.kd * np.asarray(joint_vel)
        return np.clip(tau, -self.effort_limit, self.effort_limit)
