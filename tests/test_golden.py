"""The refactor's golden runs (#47): the full method, the APEX baseline and a tracking config, 3
fixed-seed iterations of 4 envs on the CPU, reproduce the recorded numbers (``tests/data/golden_runs.json``,
written by ``tests/golden.py``). First recorded at commit 6215463, before the library took over assembly
and the env step became stages; recorded again when the PPO KL became cancellation-free (its only numeric
change since: on one machine, 6215463 and 265fe20 gave the same numbers). Tolerances: what float32 gives
on other CPUs with the same code (AVX2 against AVX-512 codegen: metrics within 5.3e-6, parameter sums
within 1.7e-5 relative), with a margin; a changed computation or one flipped step of the adaptive
learning rate moves them by orders of magnitude more (a flip moved APEX's second KL by 28 %)."""

from __future__ import annotations

import json
from pathlib import Path

import golden
import pytest

GOLDEN = json.loads((Path(__file__).parent / "data" / "golden_runs.json").read_text())


@pytest.mark.parametrize("name", golden.GOLDEN_EXPERIMENTS)
def test_golden_run_is_reproduced(name, bank_dir):
    expected = GOLDEN["runs"][name]
    got = golden.golden_run(name, str(bank_dir))
    for it, (e, g) in enumerate(zip(expected["metrics"], got["metrics"], strict=True)):
        for key in golden.METRICS:
            assert g[key] == pytest.approx(e[key], rel=2e-5, abs=1e-7), f"{name} iteration {it + 1}: {key}"
    assert got["param_sums"].keys() == expected["param_sums"].keys()
    for leaf, value in expected["param_sums"].items():
        assert got["param_sums"][leaf] == pytest.approx(value, rel=1e-4, abs=1e-5), f"{name}: {leaf}"
