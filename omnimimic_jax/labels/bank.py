"""The physical label bank of one gait: forward seeds, dynamics completion, reflection, variants.

For one forward clip the four conditions (forward, reversed, reflected, reversed-reflected) get:

* forward: the forward seeds (inverse-dynamics QP of Eq. 1 on the clip, or tracked rollouts);
* reversed: Eq. 1 at every reversed frame, targets = the reversed kinematic acceleration and the
  temporally reordered seeds, smoothing toward the previous completed frame (variant R3, default);
  R2 reorders the seeds without completion; R1 is R3 with backward supervision masked (invalid);
* reflected, reversed-reflected: the forward and reversed labels through the tested reflection maps,
  then checked against the dynamics of the reflected states.

Arrays are indexed ``[condition, frame, ...]``; see ``motion_bank/README.md`` for the schema.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from omnimimic_jax.core import reflection, robot
from omnimimic_jax.core.dynamics import Go2Dynamics
from omnimimic_jax.labels import events
from omnimimic_jax.labels import qp as label_qp
from omnimimic_jax.labels.io import COMPLETED_VARIANT, VARIANTS
from omnimimic_jax.motion import augment
from omnimimic_jax.motion.clip import Clip

SEED_SOURCES = ("inverse_dynamics", "tracked")
# Forward inverse dynamics: forces and torques are free up to a tiny minimum-norm term, so the clip's
# accelerations are matched wherever contact allows (a zero-force prior at the paper's weight
# under-supports the robot: mean vertical force 0.5-0.7 m g).
SEED_FORCE_WEIGHT = 1e-6
# ... and the whole-body centre-of-mass acceleration is matched with 100x the base-translation weight
# (scale 1 m/s^2): where the reference's rotation cannot be produced by the stance feet (single support,
# canter), the QP then corrects rotation rather than giving up vertical support. Without it the canter
# seeds carry 0.90 m g on average; with it 0.97 m g (the rest is the reference's non-ballistic flight).
SEED_COM_WEIGHT = 100.0
CONTACT_OFFSET = np.array([0.0, 0.0, -robot.FOOT_RADIUS])  # sphere centre -> lowest point (flat floor)
CONDITION_NAMES = ("forward", "reversed", "reflected", "reversed_reflected")


@dataclasses.dataclass(frozen=True)
class ForwardSeeds:
    """Forward physical measurements per forward frame: the priors of the completion."""

    qacc: np.ndarray  # [N, 18]
    force: np.ndarray  # [N, 4, 3] world frame at the contact points (N)
    tau: np.ndarray  # [N, 12] (N m)
    tracking_rmse: np.ndarray  # [N] joint-tracking RMSE of the seed source (rad)
    source: str  # one of SEED_SOURCES
    solve_time_s: np.ndarray  # [N] (0 where no QP was solved)
    iterations: np.ndarray  # [N]

    def check(self, num_frames: int, where: str) -> None:
        shapes = {
            "qacc": (num_frames, 18),
            "force": (num_frames, 4, 3),
            "tau": (num_frames, 12),
            "tracking_rmse": (num_frames,),
        }
        for name, shape in shapes.items():
            value = getattr(self, name)
            if value.shape != shape:
                raise ValueError(f"{where}: seeds field '{name}' has shape {value.shape}, expected {shape}")
            if not np.all(np.isfinite(value)):
                raise ValueError(f"{where}: seeds field '{name}' is not finite")
        if self.source not in SEED_SOURCES:
            raise ValueError(f"{where}: seed source '{self.source}', expected one of {SEED_SOURCES}")


@dataclasses.dataclass(frozen=True)
class FrameTerms:
    """Pinocchio terms of one state."""

    mass: np.ndarray
    bias: np.ndarray
    passive: np.ndarray
    contact_jac: np.ndarray
    foot_point: np.ndarray  # [4, 3] world contact points


def frame_terms(dyn: Go2Dynamics, qpos: np.ndarray, qvel: np.ndarray) -> FrameTerms:
    mass, bias = dyn.mass_and_bias(qpos, qvel)
    return FrameTerms(
        mass=mass,
        bias=bias,
        passive=dyn.passive_force(qvel),
        contact_jac=dyn.foot_jacobians(qpos, offset_world=CONTACT_OFFSET),
        foot_point=dyn.foot_positions(qpos) + CONTACT_OFFSET,
    )


def _problem(terms: FrameTerms, stance, acc, force, tau, weight, prev=None) -> label_qp.FrameProblem:
    return label_qp.FrameProblem(
        mass=terms.mass,
        bias=terms.bias,
        passive=terms.passive,
        contact_jac=terms.contact_jac,
        stance=stance,
        acc_target=acc,
        force_target=force,
        tau_target=tau,
        force_weight=weight,
        force_prev=None if prev is None else prev[0],
        tau_prev=None if prev is None else prev[1],
    )


def seed_problem(dyn: Go2Dynamics, qpos, qvel, qacc, stance) -> label_qp.FrameProblem:
    """Eq. 1 for a forward frame: the frame's own acceleration as the target, forces nearly free."""
    terms = frame_terms(dyn, qpos, qvel)
    return dataclasses.replace(
        _problem(terms, stance, qacc, np.zeros((4, 3)), np.zeros(12), SEED_FORCE_WEIGHT),
        com_jac=dyn.com_jacobian(qpos),
        com_weight=SEED_COM_WEIGHT,
    )


def inverse_dynamics_seeds(dyn: Go2Dynamics, clip: Clip, name: str = "") -> ForwardSeeds:
    """Forward seeds from Eq. 1 on the forward clip with its own acceleration as the target."""
    n = clip.num_frames
    out = _empty_solution(n)
    for t in range(n):
        problem = seed_problem(dyn, clip.qpos[t], clip.qvel[t], clip.qacc[t], clip.contact[t])
        sol = label_qp.solve_frame(problem, dyn.total_mass, where=f"{name} forward frame {t}")
        _store(out, t, sol)
    return ForwardSeeds(
        qacc=out["qacc"],
        force=out["force"],
        tau=out["tau"],
        tracking_rmse=np.zeros(n),
        source="inverse_dynamics",
        solve_time_s=out["solve_time_s"],
        iterations=out["iterations"],
    )


def _empty_solution(n: int) -> dict[str, np.ndarray]:
    return {
        "qacc": np.zeros((n, 18)),
        "force": np.zeros((n, 4, 3)),
        "tau": np.zeros((n, 12)),
        "solve_time_s": np.zeros(n),
        "iterations": np.zeros(n, dtype=np.int32),
    }


def _store(out: dict, t: int, sol: label_qp.FrameSolution) -> None:
    out["qacc"][t], out["force"][t], out["tau"][t] = sol.qacc, sol.force, sol.tau
    out["solve_time_s"][t], out["iterations"][t] = sol.solve_time_s, sol.iterations


def complete_reversed(dyn: Go2Dynamics, rev: Clip, seeds: ForwardSeeds, name: str = "") -> dict:
    """Eq. 1 at every frame of the reversed clip ``rev`` (targets: reversed kinematics, reordered seeds)."""
    n = rev.num_frames
    out = _empty_solution(n)
    prev = None
    for k in range(n):
        s = rev.source_frame[k]
        terms = frame_terms(dyn, rev.qpos[k], rev.qvel[k])
        problem = _problem(terms, rev.contact[k], rev.qacc[k], seeds.force[s], seeds.tau[s], 1.0, prev)
        sol = label_qp.solve_frame(problem, dyn.total_mass, where=f"{name} reversed frame {k}")
        _store(out, k, sol)
        prev = (sol.force, sol.tau)
    return out


def _check(dyn: Go2Dynamics, clip: Clip, qacc, force, tau) -> dict[str, np.ndarray]:
    """Dynamics residual and constraint violation of labels on the states of ``clip``."""
    n = clip.num_frames
    residual, violation = np.zeros(n), np.zeros(n)
    points = np.zeros((n, 4, 3))
    for t in range(n):
        terms = frame_terms(dyn, clip.qpos[t], clip.qvel[t])
        problem = _problem(terms, clip.contact[t], qacc[t], force[t], tau[t], 1.0)
        residual[t] = label_qp.dynamics_residual(problem, qacc[t], force[t], tau[t])
        violation[t] = label_qp.constraint_violation(clip.contact[t], force[t], tau[t], dyn.total_mass)
        points[t] = terms.foot_point
    return {"residual": residual, "violation": violation, "foot_point": points}


def _reflect_labels(lab: dict) -> dict:
    return {
        "qacc": reflection.reflect_qvel(lab["qacc"]),
        "force": reflection.reflect_feet_vectors(lab["force"]),
        "tau": reflection.reflect_joints(lab["tau"]),
        "solve_time_s": lab["solve_time_s"].copy(),
        "iterations": lab["iterations"].copy(),
    }


def build_gait_bank(
    dyn: Go2Dynamics,
    clip: Clip,
    seeds: ForwardSeeds | None = None,
    variant: str = COMPLETED_VARIANT,
    name: str | None = None,
) -> dict[str, np.ndarray]:
    """Every label array of one gait, ``[condition, frame, ...]`` (schema: motion_bank/README.md)."""
    if variant not in VARIANTS:
        raise ValueError(f"variant '{variant}': expected one of {VARIANTS}")
    name = name or clip.gait
    start = time.perf_counter()
    if seeds is None:
        seeds = inverse_dynamics_seeds(dyn, clip, name)
    seeds.check(clip.num_frames, name)
    clips = augment.four_conditions(clip)
    labels = _condition_labels(dyn, clips[1], seeds, variant, name)
    checks = [
        _check(dyn, c, lab["qacc"], lab["force"], lab["tau"]) for c, lab in zip(clips, labels, strict=True)
    ]
    valid = _validity(labels, checks, seeds.source, variant, clips[1].source_frame)
    load = np.stack([events.load_shares(lab["force"], dyn.total_mass, robot.GRAVITY) for lab in labels])
    impulses, impulse_ok = zip(
        *[
            events.touchdown_impulses(lab["force"], c.contact, v, clip.fps)
            for lab, c, v in zip(labels, clips, valid, strict=True)
        ],
        strict=True,
    )
    impulse, impulse_ok = np.stack(impulses), np.stack(impulse_ok)
    confidence = _confidence(clips, labels, seeds, impulse, impulse_ok, clip.fps)
    confidence = np.where(valid, confidence, 0.0)

    return {
        "qpos": np.stack([c.qpos for c in clips]),
        "qvel": np.stack([c.qvel for c in clips]),
        "qacc": np.stack([lab["qacc"] for lab in labels]),
        "qacc_kinematic": np.stack([c.qacc for c in clips]),
        "tau": np.stack([lab["tau"] for lab in labels]),
        "foot_force": np.stack([lab["force"] for lab in labels]),
        "foot_point": np.stack([ch["foot_point"] for ch in checks]),
        "contact": np.stack([c.contact for c in clips]),
        "contact_change": np.stack([events.contact_changes(c.contact) for c in clips]),
        "valid": valid,
        "confidence": confidence,
        "load_share": load,
        "touchdown_impulse": impulse,
        "touchdown_valid": impulse_ok,
        "command": np.stack([c.command for c in clips]),
        "phase": np.stack([c.phase for c in clips]),
        "source_frame": np.stack([c.source_frame for c in clips]),
        "dynamics_residual": np.stack([ch["residual"] for ch in checks]),
        "constraint_violation": np.stack([ch["violation"] for ch in checks]),
        "solver_status": np.stack([(lab["iterations"] > 0).astype(np.int8) for lab in labels]),
        "solver_iterations": np.stack([lab["iterations"] for lab in labels]),
        "solve_time_s": np.stack([lab["solve_time_s"] for lab in labels]),
        "seed_tracking_rmse": seeds.tracking_rmse,
        "build_time_s": np.array(time.perf_counter() - start),
    }


def _condition_labels(dyn: Go2Dynamics, rev: Clip, seeds: ForwardSeeds, variant: str, name: str) -> list:
    """The labels (qacc, force, tau, solve time, iterations) of the four conditions: the forward seeds,
    the completed reversal (R3, R1) or the reordered seeds (R2), and their reflections."""
    forward = {
        "qacc": seeds.qacc,
        "force": seeds.force,
        "tau": seeds.tau,
        "solve_time_s": seeds.solve_time_s,
        "iterations": seeds.iterations,
    }
    if variant == "R2":
        src = rev.source_frame
        backward = {
            "qacc": rev.qacc.copy(),  # kinematic target: no completion
            "force": seeds.force[src],
            "tau": seeds.tau[src],
            "solve_time_s": np.zeros(rev.num_frames),
            "iterations": np.zeros(rev.num_frames, dtype=np.int32),
        }
    else:
        backward = complete_reversed(dyn, rev, seeds, name)
    return [forward, backward, _reflect_labels(forward), _reflect_labels(backward)]


def _validity(labels: list, checks: list, seed_source: str, variant: str, source_frame) -> np.ndarray:
    """Per condition and frame ``[4, N]``: finite labels that satisfy Eq. 1 within the QP's tolerances,
    with the exceptions of tracked seeds and of the R1 and R2 ablations."""
    finite = [
        np.isfinite(lab["force"]).all(axis=(1, 2)) & np.isfinite(lab["tau"]).all(axis=1) for lab in labels
    ]
    verified = [
        f & (ch["residual"] <= label_qp.DYNAMICS_TOL) & (ch["violation"] <= label_qp.VIOLATION_TOL)
        for f, ch in zip(finite, checks, strict=True)
    ]
    if seed_source == "tracked":
        # Tracked forward labels are measurements on the robot's own (tracking) states, not a solution of
        # Eq. 1 at the reference states: their validity is finiteness (the paper's forward check); the
        # residuals against the reference dynamics are kept as a diagnostic, and the confidence follows
        # the tracking RMSE.
        verified[0], verified[2] = finite[0], finite[2]
    valid = np.stack(verified)
    if variant == "R2":
        # Naively reversed labels are accepted as they are (that is the ablation): validity of the
        # source frame, not of the reversed dynamics; their residuals are stored all the same.
        valid[1] = verified[0][source_frame] & finite[1]
        valid[3] = verified[2][source_frame] & finite[3]
    elif variant == "R1":
        valid[1] = valid[3] = False
    return valid


def _confidence(clips, labels, seeds: ForwardSeeds, impulse, impulse_ok, fps: float) -> np.ndarray:
    """Per condition and frame ``[4, N]``: the forward confidence of the seeds' tracking RMSE, and the
    completed confidence of the reversed conditions (their correction and touchdown impulses against the
    forward impulse envelope, reflected for the reversed-reflected condition)."""
    fwd, rev, _, rev_refl = clips
    envelope = np.linalg.norm(impulse[0], axis=-1).max(axis=0)  # forward, per foot
    conf_fwd = events.forward_confidence(seeds.tracking_rmse, fwd.contact)
    correction = labels[1]["qacc"] - rev.qacc
    conf_bwd = events.completed_confidence(correction, rev.contact, impulse[1], impulse_ok[1], envelope, fps)
    conf_bwd_refl = events.completed_confidence(
        reflection.reflect_qvel(correction),
        rev_refl.contact,
        impulse[3],
        impulse_ok[3],
        reflection.reflect_feet_scalars(envelope),
        fps,
    )
    return np.stack([conf_fwd, conf_bwd, conf_fwd.copy(), conf_bwd_refl])
