"""Configs whose numeric fields are traced values: the settings a sweep may vary.

A config dataclass decorated with :func:`sweepable` is a JAX pytree. Its numeric fields (floats, ints,
tuples of them, and the on/off switches a sweep may flip, used as 0/1 factors) are the leaves: passed to
a jitted function they are traced arguments, and configs of several variants stacked with :func:`stack`
are batched by ``vmap`` with ``in_axes=0``. The fields named ``static`` are the pytree's structure
(shapes, kinds, table layout: e.g. gaits, the actor's kind, steps per env): they stay Python values even
inside ``jit``, and variants that differ in one cannot share a program (:func:`stack` refuses, naming
the field).

The same config object is used either way: ``cfg.guidance.decay_base`` is a float in a plain config and
a tracer inside the jitted iteration; code that reads settings must therefore use them as numbers
(``jnp.where``, arithmetic), never in Python ``if``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import jax
import jax.numpy as jnp
import numpy as np


def sweepable(*static: str):
    """Class decorator: register a frozen config dataclass as a pytree whose fields in ``static`` are
    structure (meta data) and all others leaves (nested sweepable configs are sub-trees)."""

    def register(cls):
        names = [f.name for f in dataclasses.fields(cls)]
        unknown = sorted(set(static) - set(names))
        if unknown:
            raise TypeError(f"sweepable({cls.__name__}): {unknown} are not fields of {cls.__name__}")
        data = [n for n in names if n not in static]
        jax.tree_util.register_dataclass(cls, data_fields=data, meta_fields=list(static))
        cls.__static_fields__ = tuple(static)
        return cls

    return register


def is_sweepable(obj) -> bool:
    return dataclasses.is_dataclass(obj) and hasattr(type(obj), "__static_fields__")


def field_at(cfg, path: str):
    """The field of a nested config at a dotted path: ``field_at(cfg, "env.guidance.decay_base")``."""
    for name in path.split("."):
        cfg = getattr(cfg, name)
    return cfg


def static_paths(cfg, prefix: str = "") -> list[str]:
    """Dotted paths of every structural field of ``cfg`` (nested configs included)."""
    out = []
    for f in dataclasses.fields(cfg):
        value = getattr(cfg, f.name)
        if f.name in type(cfg).__static_fields__:
            out.append(prefix + f.name)
        elif is_sweepable(value):
            out += static_paths(value, f"{prefix}{f.name}.")
    return out


def structural_differences(a, b, prefix: str = "") -> list[str]:
    """Dotted paths where two configs of one type differ in structure: a static field's value, or the
    length of a numeric tuple."""
    out = []
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        path = prefix + f.name
        if f.name in type(a).__static_fields__:
            if x != y:
                out.append(path)
        elif is_sweepable(x):
            out += structural_differences(x, y, path + ".")
        elif isinstance(x, tuple) and len(x) != len(y):
            out.append(path)
    return out


def _leaf(x):
    kind = np.asarray(x).dtype.kind  # Python and NumPy scalars and arrays alike
    if kind == "b":
        return np.asarray(x, dtype=np.bool_)
    if kind in "iu":
        return np.asarray(x, dtype=np.int32)
    return np.asarray(x, dtype=np.float32)


def as_arrays(cfg):
    """``cfg`` with every numeric leaf a fixed-dtype NumPy array (float32, int32, bool): the argument a
    jitted function is traced with, the same for a fresh and a restored run (no retrace)."""
    return jax.tree.map(_leaf, cfg)


def stack(cfgs: Sequence):
    """Variants' configs as one config whose leaves have a leading variant axis [K] (for ``vmap``);
    refuses variants that differ in a structural field, naming it."""
    base = cfgs[0]
    for i, other in enumerate(cfgs[1:], start=1):
        differ = structural_differences(base, other)
        if differ:
            raise ValueError(
                f"variant {i} differs from variant 0 in structural setting(s) {', '.join(differ)}: "
                "they shape the program (sizes, kinds, tables), so variants that differ in them cannot "
                "be trained as one program"
            )
    return jax.tree.map(lambda *x: np.stack([_leaf(v) for v in x]), *cfgs)


def take(stacked, index: int):
    """Variant ``index`` of a stacked config (leaves without the variant axis)."""
    return jax.tree.map(lambda x: x[index], stacked)


def factor(switch):
    """An on/off setting as a float32 0/1 factor (a Python bool or a traced one)."""
    return jnp.asarray(switch, dtype=jnp.float32)
