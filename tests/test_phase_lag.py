"""phase_lag: a trajectory's lag behind its clip, on hand-made signals with a known lag and cadence."""

import numpy as np
import pytest

from omnimimic_jax.evaluation import phase_lag


def test_segments_split_at_the_wrap_and_stop_at_the_termination():
    frames = np.array([7, 8, 9, 0, 1, 2, 3])
    assert phase_lag.segments(frames, alive=7) == [(0, 3), (3, 7)]
    assert phase_lag.segments(frames, alive=5) == [(0, 3), (3, 5)]
    assert phase_lag.segments(frames, alive=2) == [(0, 2)]
    assert phase_lag.segments(frames, alive=0) == []


def test_offset_errors_sum_the_components_and_clip_at_the_clip_ends():
    ref = np.array([[0.0, 0.0], [1.0, 2.0], [2.0, 4.0]])  # N = 3 frames, 2 components
    x = np.array([[1.0, 2.0], [1.0, 2.0]])  # T = 2 steps, both equal to frame 1
    frames = np.array([0, 2])
    e = phase_lag.offset_errors(x, ref, frames, np.array([-1, 0, 1]))
    # Offset -1 looks up frames (0 clipped, 1): errors 1 + 4 and 0; offset 0 frames (0, 2): 5 and 1 + 4;
    # offset +1 frames (1, 2 clipped): 0 and 5.
    np.testing.assert_allclose(e, [[5.0, 0.0], [5.0, 5.0], [0.0, 5.0]])


def cyclic(period: float, steps: int) -> np.ndarray:
    """[steps, 2]: (sin, cos) of a phase of ``period`` steps."""
    t = np.arange(steps, dtype=np.float64)
    return np.stack([np.sin(2 * np.pi * t / period), np.cos(2 * np.pi * t / period)], -1)


def test_a_constant_lag_is_found_in_every_window():
    period, steps = 20, 200
    ref = cyclic(period, steps)
    frames = np.arange(40, 160)
    offsets = np.arange(-10, 10)
    x = ref[frames - 3]  # at each step the policy is where the clip was 3 frames before: 3 steps behind
    e = phase_lag.offset_errors(x, ref, frames, offsets)
    (lags,) = phase_lag.window_lags(e, [(0, len(frames))], window=period)
    assert lags.shape == (6,)
    np.testing.assert_array_equal(offsets[lags], -3)
    assert phase_lag.drift_rate(offsets[lags], period, period) == 0.0


def test_a_slower_cadence_drifts_at_its_rate_and_unwraps_across_the_stride():
    period, window = 20, 20
    frames = np.arange(0, 400)
    ref = cyclic(period, 400)
    # The policy's phase advances at 0.95 of the clip's: its lag grows by 1 step a window (20 steps).
    x = cyclic(period / 0.95, 400)
    offsets = np.arange(-10, 10)
    e = phase_lag.offset_errors(x, ref, frames, offsets)
    (lags,) = phase_lag.window_lags(e, [(0, 400)], window)
    lag = offsets[lags]
    # Mid-window lag of window k: -0.05 (20 k + 9.5) steps; it wraps past -10 into +10 after ~10 windows.
    np.testing.assert_allclose(lag[:8], np.round(-0.05 * (20 * np.arange(8) + 9.5)), atol=1)
    assert lag.max() - lag.min() > period / 2  # the raw lags wrapped around the stride
    drift = phase_lag.drift_rate(lag, period, window)
    assert drift == pytest.approx(-0.05, abs=1e-12)
    assert period / (1.0 + drift) == pytest.approx(period / 0.95)


def test_only_whole_windows_count_and_bad_windows_are_refused():
    e = np.zeros((3, 10))
    e[2, :] = -1.0  # the third offset is best everywhere
    assert [w.tolist() for w in phase_lag.window_lags(e, [(0, 7), (7, 10)], window=3)] == [[2, 2], [2]]
    assert [w.size for w in phase_lag.window_lags(e, [(0, 2)], window=3)] == [0]
    with pytest.raises(ValueError, match="window = 0"):
        phase_lag.window_lags(e, [(0, 10)], window=0)
    assert np.isnan(phase_lag.drift_rate(np.array([1]), 20, 20))


def test_window_means_are_each_offsets_mean_over_whole_windows_per_span():
    """[O, W] per span: the hand-computed means of 3-step windows, the partial window dropped; the lags are
    their argmin."""
    e = np.arange(20, dtype=float).reshape(2, 10)  # offset 0: 0..9, offset 1: 10..19
    e[1, 3:6] = -1.0
    means = phase_lag.window_means(e, [(0, 7), (7, 10)], window=3)
    np.testing.assert_allclose(means[0], [[1.0, 4.0], [11.0, -1.0]])
    np.testing.assert_allclose(means[1], [[8.0], [18.0]])
    lags = phase_lag.window_lags(e, [(0, 7), (7, 10)], window=3)
    assert [w.tolist() for w in lags] == [[0, 1], [0]]
    assert phase_lag.window_means(e, [(0, 2)], window=3)[0].shape == (2, 0)
