"""artifacts/diagnostics/lateral/pair_rule.py: the clock pair's rule on hand-made measurements."""

import importlib.util
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

spec = importlib.util.spec_from_file_location(
    "pair_rule", REPO / "artifacts/diagnostics/lateral/pair_rule.py"
)
pair_rule = importlib.util.module_from_spec(spec)
spec.loader.exec_module(pair_rule)


def measured(**changes):
    m = {
        "run": "v0",
        "grid9": 0.2,
        "qualitative": 8,
        "trot_forward_ratio": {1.0: 1.0},
        "reference": {"q": 0.25, "h": 0.03, "x_ee": 0.05},
        "reference_early": {"q": 0.26, "h": 0.035, "x_ee": 0.055},
        "trot_lag": {"forward": 0.03, "reversed": 0.05},
    }
    return {**m, **changes}


def test_a_variant_at_the_bars_on_both_exports_is_a_candidate_scored_by_their_mean():
    v = pair_rule.verdicts(measured())
    assert v["clock_candidate"] is True and v["clock_locks_trot"] is True
    # (0.25 + 4 * 0.05 + 0.26 + 4 * 0.055) / 2
    assert v["clock_score"] == pytest.approx(0.465)


@pytest.mark.parametrize(
    "changes",
    [
        {"reference_early": {"q": 0.264, "h": 0.03, "x_ee": 0.05}},  # the earlier export misses q
        {"reference": {"q": 0.25, "h": 0.03, "x_ee": 0.058}},  # the final one misses x_ee
        {"grid9": 0.3},
        {"qualitative": 7},
        {"trot_forward_ratio": {1.0: 0.79}},
    ],
)
def test_one_missed_bar_on_either_export_is_no_candidate(changes):
    assert pair_rule.verdicts(measured(**changes))["clock_candidate"] is False


def test_missing_files_leave_the_verdicts_unmeasured_and_a_slow_trot_unlocked():
    m = measured()
    del m["reference_early"], m["trot_lag"]
    v = pair_rule.verdicts(m)
    assert v["clock_candidate"] is None and v["clock_score"] is None and v["clock_locks_trot"] is None
    assert pair_rule.verdicts(measured(trot_lag={"forward": 0.03}))["clock_locks_trot"] is False
    assert (
        pair_rule.verdicts(measured(trot_lag={"forward": 0.03, "reversed": 0.051}))["clock_locks_trot"]
        is False
    )
