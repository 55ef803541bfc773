"""Where a compiled XLA program moves its memory: each top-level instruction's bytes from the optimized HLO.

``Compiled.cost_analysis()`` gives one "bytes accessed" total; a sweep's update moves 11 % more of it per
variant than a solo run's on an H100 (``benchmarks/RESULTS.md``), and the total cannot say which
instructions do. This reads ``Compiled.as_text()``: every instruction of the entry computation and of the
computations it runs as control flow (while bodies and conditions, conditional branches, called
computations such as the GPU's command buffers), not those fused into a fusion or applied by a
reduction, with the bytes of its result and of its operands (each once per instruction, as a kernel
reads its inputs and writes its output; a loop body counts once, as in ``cost_analysis``). Views that
move nothing (parameters, constants, tuples, bitcasts, get-tuple-element) and the control-flow
instructions themselves count 0. Grouped by kind (the opcode; a fusion by its kind and, for a custom
fusion or a library call, its name or target) so that two programs can be compared kind by kind.
"""

from __future__ import annotations

import re
from collections import defaultdict
from typing import NamedTuple

DTYPE_BYTES = {
    "pred": 1, "s8": 1, "u8": 1, "s16": 2, "u16": 2, "f16": 2, "bf16": 2,
    "s32": 4, "u32": 4, "f32": 4, "s64": 8, "u64": 8, "f64": 8, "c64": 8, "c128": 16,
}  # fmt: skip
FREE = {"parameter", "constant", "tuple", "get-tuple-element", "bitcast", "while", "conditional", "call"}
_SHAPE = re.compile(r"\b(" + "|".join(DTYPE_BYTES) + r")\[([\d,]*)\]")
_HEADER = re.compile(r"^(ENTRY\s+)?%?([\w.\-]+)\s*\(.*\)\s*->.*\{\s*$")
_INSTRUCTION = re.compile(r"^\s*(ROOT\s+)?%?([\w.\-]+)\s*=\s*(.+?)\s+([\w\-]+)\((.*)$")
_CONTROL = re.compile(r"\b(?:body|condition|true_computation|false_computation)=%?([\w.\-]+)")
_BRANCHES = re.compile(r"branch_computations=\{([^}]*)\}")
_TO_APPLY = re.compile(r"\bto_apply=%?([\w.\-]+)")
_TARGET = re.compile(r'custom_call_target="([^"]+)"')
_FUSION_KIND = re.compile(r"\bkind=(\w+)")
_FUSION_NAME = re.compile(r'"kind":"(__[\w$]+)"')  # a custom fusion's own kind: __triton_gemm, __cublas...
_OP_NAME = re.compile(r'op_name="([^"]+)"')


class Instruction(NamedTuple):
    name: str
    kind: str  # opcode; "fusion:kLoop", "fusion:kCustom:__triton_gemm", "custom-call:__cublas$gemm", ...
    bytes: int  # its result's and its operands' bytes
    op_name: str  # the JAX operation it came from (metadata), "" if none


def shape_bytes(text: str) -> int:
    """Bytes of every array shape written in ``text`` (``f32[4,3]`` is 48; a tuple sums its parts)."""
    total = 0
    for dtype, dims in _SHAPE.findall(text):
        n = 1
        for d in filter(None, dims.split(",")):
            n *= int(d)
        total += DTYPE_BYTES[dtype] * n
    return total


def _computations(hlo_text: str) -> tuple[dict[str, list[str]], str]:
    """The module's computations by name (their instruction lines) and the entry's name."""
    blocks: dict[str, list[str]] = {}
    entry, current = "", None
    for line in hlo_text.splitlines():
        header = _HEADER.match(line)
        if header:
            current = header.group(2)
            blocks[current] = []
            entry = current if header.group(1) else entry
        elif line.strip() == "}":
            current = None
        elif current is not None:
            blocks[current].append(line)
    if not entry:
        raise ValueError("no ENTRY computation in the HLO text")
    return blocks, entry


def instructions(hlo_text: str) -> list[Instruction]:
    """Every instruction that runs as a kernel or library call at the top level of the program."""
    blocks, entry = _computations(hlo_text)
    result_bytes: dict[str, int] = {}
    parsed: dict[str, list] = {}
    for name, lines in blocks.items():
        parsed[name] = []
        for line in lines:
            m = _INSTRUCTION.match(line)
            if m:
                result_bytes[m.group(2)] = shape_bytes(m.group(3))
                parsed[name].append(m)
    out, todo, seen = [], [entry], set()
    while todo:
        comp = todo.pop()
        if comp in seen or comp not in parsed:
            continue
        seen.add(comp)
        for m in parsed[comp]:
            name, result, opcode, rest = m.group(2), m.group(3), m.group(4), m.group(5)
            todo += _CONTROL.findall(rest)
            if opcode == "call":  # a called computation runs its own kernels (the GPU's command buffers)
                todo += _TO_APPLY.findall(rest)
            for branches in _BRANCHES.findall(rest):
                todo += [b.strip().lstrip("%") for b in branches.split(",") if b.strip()]
            if opcode in FREE:
                continue
            operands = rest.split(")", 1)[0]
            moved = shape_bytes(result) + sum(
                result_bytes.get(o.strip().lstrip("%"), 0) for o in operands.split(",") if o.strip()
            )
            kind = opcode
            if opcode == "fusion":
                fusion_kind, custom = _FUSION_KIND.search(rest), _FUSION_NAME.search(rest)
                kind = f"fusion:{fusion_kind.group(1) if fusion_kind else '?'}"
                kind += f":{custom.group(1)}" if custom else ""
            target = _TARGET.search(rest)
            if target:
                kind = f"{opcode}:{target.group(1)}"
            op_name = _OP_NAME.search(rest)
            out.append(Instruction(name, kind, moved, op_name.group(1) if op_name else ""))
    return out


def bytes_by_kind(hlo_text: str) -> dict[str, dict]:
    """``{kind: {"count": n, "bytes": total}}`` over :func:`instructions`, largest first."""
    totals: dict[str, dict] = defaultdict(lambda: {"count": 0, "bytes": 0})
    for ins in instructions(hlo_text):
        totals[ins.kind]["count"] += 1
        totals[ins.kind]["bytes"] += ins.bytes
    return dict(sorted(totals.items(), key=lambda kv: -kv[1]["bytes"]))
