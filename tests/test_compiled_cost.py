"""benchmarks.compiled_cost: XLA's flops and bytes of a phase, one run against K variants (compile only)."""

import json

import jax.numpy as jnp
import numpy as np

from benchmarks import compiled_cost


def test_compiled_cost_counts_a_matmul_by_hand():
    a, b = jnp.ones((8, 16)), jnp.ones((16, 4))
    cost = compiled_cost.compiled_cost(jnp.matmul, a, b)
    assert cost["flops"] == 2 * 8 * 16 * 4  # a multiply and an add per term
    # reads both operands and writes the result once, 4 bytes each (f32), at the least
    assert cost["bytes"] >= 4 * (8 * 16 + 16 * 4 + 8 * 4)


def test_a_sweep_update_does_k_times_one_runs_work(tmp_path, bank_dir, capsys):
    out = tmp_path / "cost.json"
    args = ["--experiment", "tracking_trot", "--envs", "4", "--sweep", "2", "--all-batched"]
    result = compiled_cost.main([*args, "--bank", str(bank_dir), "--out", str(out)])
    one, shared, batched = result["rows"]
    assert (one["variants"], shared["variants"], shared["settings"], batched["settings"]) == (
        1,
        2,
        "shared",
        "all batched",
    )
    # vmap over the policy axis neither duplicates nor drops arithmetic: 2 variants, twice one update
    np.testing.assert_allclose(shared["flops"], 2 * one["flops"], rtol=0.01)
    np.testing.assert_allclose(shared["flops_per_variant_over_one"], shared["flops"] / (2 * one["flops"]))
    assert json.loads(out.read_text())["rows"][2] == batched
    assert "K = 2 (all batched)" in capsys.readouterr().out
