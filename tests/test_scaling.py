"""The scaling benchmark's arithmetic against hand-computed numbers (its end-to-end run on two forced
CPU devices is part of ``test_training.test_two_devices_shard_the_envs_and_match_one_device``)."""

import pytest

from benchmarks import scaling


def test_final_window_is_the_last_quarter_and_at_least_one_value():
    assert scaling.final_window_mean([1, 2, 3, 4, 5, 6, 7, 8]) == pytest.approx(7.5)  # mean of 7, 8
    assert scaling.final_window_mean([4.0]) == 4.0
    assert scaling.final_window_mean([1, 2, 3], fraction=0.5) == pytest.approx(2.5)  # round(1.5) = 2


def test_learning_verdict_relative_to_one_device():
    base = {"style_reward": [0.0, 0.4, 0.5, 0.5], "task_reward": [0.0, 1.0, 2.0, 2.0]}
    # Last quarter: style 0.48 vs 0.5 over a range of 0.5 (-4 %), task 2.1 vs 2.0 over 2.0 (+5 %).
    curves = {"style_reward": [0.0, 0.1, 0.2, 0.48], "task_reward": [0.0, 0.5, 1.0, 2.1]}
    v = scaling.learning_verdict(curves, base, tolerance=0.05)
    assert v["style_reward"]["relative"] == pytest.approx(-0.04)
    assert v["task_reward"]["relative"] == pytest.approx(0.05)
    assert v["at_least_as_well"] and v["style_reward"]["ok"]
    v = scaling.learning_verdict(curves, base, tolerance=0.03)
    assert not v["at_least_as_well"] and not v["style_reward"]["ok"] and v["task_reward"]["ok"]
    # A flat baseline is scaled by its mean's size; a negative one (penalties dominate): lower is worse.
    neg = {"style_reward": [0.5], "task_reward": [-2.0]}
    v = scaling.learning_verdict({"style_reward": [0.5], "task_reward": [-2.2]}, neg, tolerance=0.05)
    assert v["task_reward"]["relative"] == pytest.approx(-0.1) and not v["at_least_as_well"]
    # Near zero the range sets the scale: 0.01 below a mean of 0.01 is -1 % of a range of 1, not -100 %.
    cross = {"style_reward": [0.5], "task_reward": [-0.5, 0.0, 0.5, 0.01]}
    v = scaling.learning_verdict({"style_reward": [0.5], "task_reward": [0.0]}, cross, tolerance=0.05)
    assert v["task_reward"]["relative"] == pytest.approx(-0.01) and v["at_least_as_well"]


def test_efficiency_is_per_device_throughput_over_one_device():
    rows = [
        {"devices": 1, "per_device_steps_per_s": 400_000.0},
        {"devices": 4, "per_device_steps_per_s": 350_000.0},
    ]
    assert [r["efficiency"] for r in scaling.add_efficiency(rows)] == [1.0, 0.875]
    assert scaling.add_efficiency([{"devices": 2, "per_device_steps_per_s": 1.0}])[0]["efficiency"] is None
