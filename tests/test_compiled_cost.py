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
    args = ["--experiment", "tracking_trot", "--envs", "4", "--sweep", "2", "--all-batched", "--by-kind", "3"]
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
    printed = capsys.readouterr().out
    assert "K = 2 (all batched)" in printed
    # by kind: the instructions' bytes of the program, and per K the kinds that exceed K x one run's
    solo_total = sum(t["bytes"] for t in one["bytes_by_kind"].values())
    assert solo_total > 0 and sum(t["bytes"] for t in shared["bytes_by_kind"].values()) > solo_total
    assert printed.count("x one run") >= 3  # three kinds under each K = 2 row


def test_hlo_bytes_counts_a_matmul_and_a_loop_body_by_hand():
    import jax

    from benchmarks import hlo_bytes

    assert hlo_bytes.shape_bytes("(f32[4,3]{1,0}, s32[], pred[2])") == 48 + 4 + 2
    compiled = jax.jit(lambda a, b: jnp.tanh(a @ b)).lower(jnp.ones((64, 32)), jnp.ones((32, 16))).compile()
    kinds = [(ins.kind, ins.bytes) for ins in hlo_bytes.instructions(compiled.as_text())]
    # the product reads a [64, 32] and b [32, 16] and writes [64, 16], f32, whether or not tanh fuses into it
    assert max(b for _, b in kinds) >= 4 * (64 * 32 + 32 * 16 + 64 * 16)
    assert sum(b for _, b in kinds) <= 4 * (64 * 32 + 32 * 16 + 3 * 64 * 16)  # at most one tanh pass more

    def loop(x):
        return jax.lax.fori_loop(0, 3, lambda i, y: jnp.sin(y) @ y, x)

    loop_text = jax.jit(loop).lower(jnp.ones((8, 8))).compile().as_text()
    body = hlo_bytes.instructions(loop_text)
    # the body's product counts once (as cost_analysis counts a loop body): 3 x [8, 8] f32 at most per op
    products = [ins for ins in body if "dot_general" in ins.op_name]
    assert products and all(ins.bytes <= 3 * 4 * 64 for ins in products)
    totals = hlo_bytes.bytes_by_kind(loop_text)
    assert sum(t["bytes"] for t in totals.values()) == sum(ins.bytes for ins in body)


def test_hlo_bytes_follows_calls_and_skips_what_is_fused():
    from benchmarks import hlo_bytes

    text = """HloModule m
%fused (q: f32[4]) -> f32[4] {
  %q = f32[4]{0} parameter(0)
  ROOT %n = f32[4]{0} negate(%q)
}
%buffer (p: f32[4]) -> f32[4] {
  %p = f32[4]{0} parameter(0)
  %e = f32[4]{0} exponential(%p)
  ROOT %f = f32[4]{0} fusion(%e), kind=kLoop, calls=%fused
}
ENTRY %main (a: f32[4]) -> f32[4] {
  %a = f32[4]{0} parameter(0)
  ROOT %c = f32[4]{0} call(%a), to_apply=%buffer
}
"""
    found = {(ins.name, ins.kind, ins.bytes) for ins in hlo_bytes.instructions(text)}
    # the called computation's two kernels, 16 bytes in and 16 out each; the fused negate is the fusion's
    assert found == {("e", "exponential", 32), ("f", "fusion:kLoop", 32)}


def test_a_sweep_update_moves_no_more_memory_a_variant_than_a_solo_run(bank_dir):
    """At the paper's 4,096 envs (compiled on abstract arrays, never run): each minibatch step gathers
    its own samples (``trainer.minibatch_at``), so the policy axis of a sweep needs no transpose of the
    sample set before the minibatch scan. With one shuffled [M, size, ...] copy an epoch, K = 2 moved
    1.016 x a solo run's bytes a variant on this CPU (benchmarks/RESULTS.md); now about 1.000."""
    result = compiled_cost.main(["--envs", "4096", "--sweep", "2", "--bank", str(bank_dir)])
    one, two = result["rows"]
    assert two["bytes_per_variant_over_one"] < 1.005
    np.testing.assert_allclose(two["flops"], 2 * one["flops"], rtol=0.001)
