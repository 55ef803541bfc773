"""Contact events, derived physical quantities and label confidence. Every threshold is here.

* Loaded frame: total vertical force > ``LOADED_FRACTION`` m g. Vertical load share of foot j on a
  loaded frame: ``f_z,j / sum_k f_z,k`` (0 on unloaded frames).
* Touchdown of foot j at frame t: swing at t-1, stance at t (the condition's own stance mask).
  Touchdown impulse: ``sum_{k=t}^{t+W-1} f_j,k dt`` over ``W = TOUCHDOWN_WINDOW_S * fps`` frames
  (0.1 s = 5 frames at 50 Hz), stored at frame t; the window is valid only if it lies inside the clip
  and every label in it is valid (otherwise "impulse reconstruction failed").
* Signed contact change: +1 at touchdown frames, -1 at liftoff frames, 0 elsewhere.
* Contact transition frames: any foot changes contact between t-1 and t or t and t+1.
* Forward-label confidence: ``exp(-rmse_q / SIGMA_TRACK_Q) * (TRANSITION_FACTOR at transitions)``, with
  ``rmse_q`` the joint-tracking RMSE (rad) of the seed source at that frame (0 for inverse-dynamics
  seeds, which sit exactly on the reference).
* Completed-label confidence: ``clip(exp(-e_base / SIGMA_BASE) * exp(-e_joint / SIGMA_JOINT) * events,
  0, 1)`` with ``e_base``, ``e_joint`` the RMS acceleration corrections of the base (6) and joints (12)
  in the QP's scaled units (10, 30, 80) and ``events`` the product of ``TRANSITION_FACTOR`` at
  transitions, ``IMPULSE_FACTOR`` on touchdown windows whose impulse norm exceeds
  ``IMPULSE_ENVELOPE`` x the largest forward touchdown impulse of that foot, and
  ``RECONSTRUCTION_FACTOR`` on touchdown windows whose impulse could not be reconstructed.
"""

from __future__ import annotations

import numpy as np

LOADED_FRACTION = 0.05
TOUCHDOWN_WINDOW_S = 0.1
SIGMA_TRACK_Q = 0.1  # rad
SIGMA_BASE = 0.5  # scaled units: 5 m/s^2 or 15 rad/s^2 RMS correction -> factor e^-1
SIGMA_JOINT = 0.25  # scaled units: 20 rad/s^2 RMS joint correction -> factor e^-1
TRANSITION_FACTOR = 0.5
IMPULSE_ENVELOPE = 1.25
IMPULSE_FACTOR = 0.5
RECONSTRUCTION_FACTOR = 0.25


def load_shares(force: np.ndarray, total_mass: float, gravity: float) -> np.ndarray:
    """Vertical load shares [N, 4] from foot forces [N, 4, 3] (N)."""
    fz = force[..., 2]
    total = fz.sum(axis=-1, keepdims=True)
    loaded = total > LOADED_FRACTION * total_mass * gravity
    return np.where(loaded, fz / np.where(loaded, total, 1.0), 0.0)


def contact_changes(contact: np.ndarray) -> np.ndarray:
    """Signed contact change [N, 4] (int8): +1 touchdown, -1 liftoff, 0 otherwise; frame 0 is 0."""
    c = contact.astype(np.int8)
    out = np.zeros_like(c)
    out[1:] = c[1:] - c[:-1]
    return out


def transition_frames(contact: np.ndarray) -> np.ndarray:
    """Frames [N] (bool) at which any foot changes contact with a neighbouring frame."""
    change = np.any(contact_changes(contact) != 0, axis=-1)
    out = change.copy()
    out[:-1] |= change[1:]
    return out


def window_frames(fps: float) -> int:
    return round(TOUCHDOWN_WINDOW_S * fps)


def touchdown_impulses(force: np.ndarray, contact: np.ndarray, valid: np.ndarray, fps: float):
    """Touchdown impulses [N, 4, 3] (N s) and their validity [N, 4] (see the module docstring)."""
    n = force.shape[0]
    w = window_frames(fps)
    impulse = np.zeros_like(force)
    ok = np.zeros(contact.shape, dtype=bool)
    touch = contact_changes(contact) == 1
    for t, j in zip(*np.nonzero(touch), strict=True):
        if t + w <= n and valid[t : t + w].all():
            impulse[t, j] = force[t : t + w, j].sum(axis=0) / fps
            ok[t, j] = True
    return impulse, ok


def forward_confidence(tracking_rmse: np.ndarray, contact: np.ndarray) -> np.ndarray:
    """Confidence [N] of forward labels."""
    c = np.exp(-tracking_rmse / SIGMA_TRACK_Q)
    return np.where(transition_frames(contact), TRANSITION_FACTOR * c, c)


def correction_factors(acc_correction: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The two acceleration factors of the completed-label confidence, ``exp(-e_base / SIGMA_BASE)`` and
    ``exp(-e_joint / SIGMA_JOINT)`` [N] each, from the solved minus the target acceleration [N, 18] (SI)."""
    from omnimimic_jax.labels.qp import ACC_SCALE

    scaled = acc_correction / ACC_SCALE
    e_base = np.sqrt(np.mean(scaled[:, :6] ** 2, axis=1))
    e_joint = np.sqrt(np.mean(scaled[:, 6:] ** 2, axis=1))
    return np.exp(-e_base / SIGMA_BASE), np.exp(-e_joint / SIGMA_JOINT)


def completed_confidence(
    acc_correction: np.ndarray,
    contact: np.ndarray,
    impulse: np.ndarray,
    impulse_ok: np.ndarray,
    forward_envelope: np.ndarray,
    fps: float,
) -> np.ndarray:
    """Confidence [N] of completed labels.

    ``acc_correction`` [N, 18] is the solved minus the target acceleration (SI); ``forward_envelope``
    [4] the largest forward touchdown-impulse norm per foot (N s).
    """
    base, joint = correction_factors(acc_correction)
    c = base * joint
    c = np.where(transition_frames(contact), TRANSITION_FACTOR * c, c)
    n, w = contact.shape[0], window_frames(fps)
    touch = contact_changes(contact) == 1
    for t, j in zip(*np.nonzero(touch), strict=True):
        stop = min(t + w, n)
        if not impulse_ok[t, j]:
            c[t:stop] *= RECONSTRUCTION_FACTOR
        elif np.linalg.norm(impulse[t, j]) > IMPULSE_ENVELOPE * forward_envelope[j]:
            c[t:stop] *= IMPULSE_FACTOR
    return np.clip(c, 0.0, 1.0)
