"""benchmarks.kernel_time: the device time of a compiled iteration by instruction, phase and kind, one run
against K variants (the CPU's trace here; the figures that matter come from the GPU)."""

import json

import jax
import jax.numpy as jnp
import pytest

import benchmarks
from benchmarks import kernel_time

HLO = """HloModule m
%fused (q: f32[4]) -> f32[4] {
  %q = f32[4]{0} parameter(0)
  ROOT %n = f32[4]{0} negate(%q)
}
%body (s: f32[4]) -> f32[4] {
  %s = f32[4]{0} parameter(0)
  ROOT %loop_negate_fusion.3 = f32[4]{0} fusion(%s), kind=kLoop, calls=%fused, \
metadata={op_name="jit(iteration)/vmap(rollout)/while/body/neg"}
}
ENTRY %main (a: f32[4]) -> f32[4] {
  %a = f32[4]{0} parameter(0)
  %while.7 = f32[4]{0} while(%a), condition=%body, body=%body
  %sort.2 = f32[4]{0} sort(%while.7), dimensions={0}, metadata={op_name="jit(iteration)/update/sort"}
  ROOT %copy.1 = f32[4]{0} copy(%sort.2)
}
"""


def test_attribute_names_phase_kind_and_primitive_and_skips_loops():
    # two iterations: the loop's body kernel (named as a GPU kernel is, '.' as '_'), a sort, a copy
    # without op name, the loop itself (a thunk around its body on the CPU) and a kernel of no instruction
    seconds = {"loop_negate_fusion_3": 0.004, "sort.2": 0.010, "copy.1": 0.002, "while.7": 0.5}
    seconds["memset"] = 0.001
    rows = kernel_time.attribute(seconds, HLO, iterations=2)
    assert [r["name"] for r in rows] == ["sort.2", "loop_negate_fusion_3", "copy.1", "memset"]
    by_name = {r["name"]: r for r in rows}
    assert by_name["sort.2"] == {
        "name": "sort.2",
        "seconds": 0.005,
        "kind": "sort",
        "phase": "update",
        "primitive": "sort",
        "op_name": "jit(iteration)/update/sort",
    }
    fusion = by_name["loop_negate_fusion_3"]
    assert (fusion["kind"], fusion["phase"], fusion["primitive"]) == ("fusion:kLoop", "rollout", "neg")
    assert (by_name["copy.1"]["phase"], by_name["memset"]["kind"]) == ("other", "kernel")
    assert kernel_time.totals(rows, "phase") == pytest.approx(
        {"update": 0.005, "rollout": 0.002, "other": 0.0015}
    )


def test_a_command_buffers_event_is_its_own_unattributed_kind_and_phase():
    seconds = {"sort.2": 0.010, "command_buffer_911": 0.084}
    rows = {r["name"]: r for r in kernel_time.attribute(seconds, HLO, iterations=2)}
    buffer = rows["command_buffer_911"]
    assert (buffer["seconds"], buffer["kind"], buffer["phase"]) == (0.042, "command-buffer", "command-buffer")
    assert rows["sort.2"]["phase"] == "update"


def test_command_buffers_go_off_unless_the_caller_set_the_flag():
    assert kernel_time.without_command_buffers("") == "--xla_gpu_enable_command_buffer="
    flags = "--xla_gpu_triton_gemm_any=true"
    assert kernel_time.without_command_buffers(flags) == f"{flags} --xla_gpu_enable_command_buffer="
    mine = "--xla_gpu_enable_command_buffer=FUSION"
    assert kernel_time.without_command_buffers(mine) == mine


def test_excess_against_k_times_one_run_by_hand():
    one = {"by_phase": {"rollout": 0.10, "update": 0.05}}
    four = {"by_phase": {"rollout": 0.24, "update": 0.22, "other": 0.01}}
    # update 0.22 against 0.20 (+0.02), other 0.01 against 0 (+0.01), rollout 0.24 against 0.40 (-0.16)
    rows = benchmarks.excess(four["by_phase"], one["by_phase"], 4)
    assert [name for name, _, _ in rows] == ["update", "other", "rollout"]
    values = [value for _, *pair in rows for value in pair]
    assert values == pytest.approx([0.22, 0.20, 0.01, 0.0, 0.24, 0.40])


def test_profile_traces_a_compiled_function_by_named_scope():
    def fn(state, run):
        with jax.named_scope("rollout"):
            x = jnp.tanh(state @ state.T) * run
        with jax.named_scope("update"):
            y = jnp.sort(x, axis=1)
        return state + y[:, :1], y.sum()

    row = kernel_time.profile(fn, jnp.ones((256, 256)), jnp.float32(0.5), iterations=2, top=3)
    assert row["wall_s"] > 0 and row["kernel_s"] > 0 and row["kernels"] >= 2
    assert {"rollout", "update"} <= set(row["by_phase"])
    assert sum(row["by_phase"].values()) == pytest.approx(row["kernel_s"])
    assert len(row["top"]) == min(3, row["kernels"])


def test_one_run_against_two_variants_end_to_end(tmp_path, bank_dir, capsys, monkeypatch):
    monkeypatch.setenv("XLA_FLAGS", "")  # main sets it; this gives it back after the test
    out = tmp_path / "kernels.json"
    args = ["--experiment", "tracking_trot", "--envs", "4", "--sweep", "2", "--iterations", "1", "--top", "4"]
    result = kernel_time.main([*args, "--bank", str(bank_dir), "--out", str(out)])
    one, two = result["rows"]
    assert (one["variants"], two["variants"]) == (1, 2)
    for row in (one, two):
        # the iteration's three phases all ran kernels, and every kernel is in one phase
        assert {"rollout", "advantage", "update"} <= set(row["by_phase"])
        assert sum(row["by_phase"].values()) == pytest.approx(row["kernel_s"])
        assert len(row["top"]) == 4
    assert two["over_one"] == pytest.approx(two["wall_s"] / one["wall_s"])
    assert json.loads(out.read_text())["rows"][1]["by_kind"] == two["by_kind"]
    assert result["xla_flags"].endswith("--xla_gpu_enable_command_buffer=")
    printed = capsys.readouterr().out
    assert "K = 2: wall" in printed and "against 2 x one run" in printed
