"""artifacts/diagnostics/lateral/reflection_probe.py: its stride-window matching on hand-made poses."""

import importlib.util
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
PROBES = REPO / "artifacts/diagnostics/lateral"
sys.path.insert(0, str(PROBES))  # the probe imports its neighbours (shipped, phase_probe) as the script does
spec = importlib.util.spec_from_file_location("reflection_probe", PROBES / "reflection_probe.py")
reflection_probe = importlib.util.module_from_spec(spec)
spec.loader.exec_module(reflection_probe)


def test_a_pose_shifted_within_half_a_stride_matches_and_its_reflection_does_not():
    """A rollout that is the clip two frames late is matched at zero error once its offset is searched,
    and at the per-joint offset of 0.1 rad (squared error 12 x 0.01 a frame) against a copy moved by 0.1;
    a window short of a whole stride is dropped, and each span is windowed from its own start."""
    n, stride = 40, 8
    clip = np.sin(np.arange(n)[:, None] * 2 * np.pi / stride + np.arange(12)[None, :])
    moved = clip + 0.1
    frames = np.arange(2, n)  # the rollout's reference frames
    pose = clip[frames - 2]  # two frames behind the clip
    offsets = np.arange(-(stride // 2), stride - stride // 2)
    spans = [(0, 20), (20, 38)]  # 2 + 2 whole windows; 4 and 2 steps left over
    own = reflection_probe.window_errors(pose, clip, frames, spans, stride, offsets)
    other = reflection_probe.window_errors(pose, moved, frames, spans, stride, offsets)
    assert own.shape == other.shape == (4,)
    np.testing.assert_allclose(own, 0.0, atol=1e-12)
    np.testing.assert_allclose(other, 12 * 0.01, rtol=1e-9)
    unsearched = reflection_probe.window_errors(pose, clip, frames, spans, stride, np.zeros(1, int))
    assert (unsearched > 0.1).all()  # without the offset search the lag is an error
    assert reflection_probe.window_errors(pose, clip, frames, [(0, 5)], stride, offsets).size == 0
