"""How much of a reference-aligned RMSE is phase: a policy's lag behind its clip, window by window.

The reference protocol (:mod:`~omnimimic_jax.evaluation.reference_protocol`) compares step t with the
reference frame f_t the step used. A policy that moves exactly like the clip but half a stride late scores
as badly as one that moves differently. These functions split the two, on the CPU, from one trajectory's
recorded quantity ``x`` [T, D] and the frames ``f`` [T] it was compared with:

* the error at offset delta (steps): ``e_t(delta) = sum_d (x_t - x_ref[f_t + delta])^2``, the frame clipped
  to the clip (no lookup across its end);
* per window of ``window`` consecutive steps (one stride), the offset delta* in ``offsets`` of least mean
  error (:func:`window_lags`): the policy's lag behind the clip there (delta* < 0: behind);
* its drift (:func:`drift_rate`): the median change of delta* from one window to the next, unwrapped modulo
  the stride (a lag of one stride is no lag), per step. A policy whose phase advances at rate r_pi against
  the clip's r_ref drifts by r_pi / r_ref - 1, so its stride period is the clip's over (1 + drift).

A trajectory's steps split at each wrap of f (the evaluation env loops the clip: ``f_{t+1} < f_t``) into
segments (:func:`segments`), since the reference's own phase jumps there; windows never straddle one.
"""

from __future__ import annotations

import itertools

import numpy as np


def segments(frames: np.ndarray, alive: int) -> list[tuple[int, int]]:
    """``[(start, end), ...]`` half-open step ranges of ``frames`` [T] before ``alive`` (its first
    termination, T when none), split wherever the frame goes back (the clip wrapped)."""
    frames = np.asarray(frames)[:alive]
    cuts = [0, *(np.flatnonzero(np.diff(frames) < 0) + 1).tolist(), len(frames)]
    return [(a, b) for a, b in itertools.pairwise(cuts) if b > a]


def offset_errors(x: np.ndarray, ref: np.ndarray, frames: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """``e_t(delta)`` [O, T]: squared error of ``x`` [T, ...] against ``ref`` [N, ...] at frame
    ``clip(frames + delta, 0, N - 1)``, summed over the trailing components, for each of ``offsets`` [O]
    (steps)."""
    x, ref = np.asarray(x, np.float64), np.asarray(ref, np.float64)
    idx = np.clip(np.asarray(frames)[None, :] + np.asarray(offsets)[:, None], 0, ref.shape[0] - 1)
    sq = (x[None] - ref[idx]) ** 2
    return sq.reshape(*sq.shape[:2], -1).sum(-1)


def window_means(errors: np.ndarray, spans: list[tuple[int, int]], window: int) -> list[np.ndarray]:
    """For each span of ``spans``, the mean of ``errors`` [O, T] over each whole window of ``window`` steps
    from the span's start (a partial last window dropped), per offset: a list of arrays [O, W_span]."""
    if window < 1:
        raise ValueError(f"window = {window} steps: expected >= 1")
    means = []
    for a, b in spans:
        count = (b - a) // window
        means.append(errors[:, a : a + count * window].reshape(errors.shape[0], count, window).mean(-1))
    return means


def window_lags(errors: np.ndarray, spans: list[tuple[int, int]], window: int) -> list[np.ndarray]:
    """For each span of ``spans``, the index into the offsets (axis 0 of ``errors`` [O, T]) of least mean
    error in each whole window of ``window`` steps from the span's start (a partial last window dropped):
    a list of int arrays [W_span]."""
    return [np.argmin(m, axis=0) for m in window_means(errors, spans, window)]


def drift_rate(lags: np.ndarray, period: float, window: int) -> float:
    """Median change of the lags [W] (steps) between consecutive windows of ``window`` steps, each change
    wrapped into [-period / 2, period / 2) (``period``: the stride in steps, the lag's ambiguity), per step;
    NaN with fewer than two windows."""
    lags = np.asarray(lags, np.float64)
    if lags.size < 2:
        return float("nan")
    step = np.diff(lags)
    step = np.mod(step + period / 2.0, period) - period / 2.0
    return float(np.median(step) / window)
