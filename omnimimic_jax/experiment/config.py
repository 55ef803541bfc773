"""An experiment's typed config: everything one run needs (clips, label bank, budget, env, learner),
saved as JSON beside every checkpoint and export, and overridden field by field with dotted keys.

The named experiments of the paper (the full method, its baselines and ablations) are built from this
type in ``experiments/configs.py``; the functions here are the ones every tool shares: JSON round trip
(:func:`to_dict`, :func:`from_dict`, which fills fields a saved config predates with their defaults),
``dotted.key=value`` overrides (:func:`apply_overrides`, refusing unknown keys and ill-typed values
with :class:`ConfigError`), the config saved with an export (:func:`find_config`) and the evaluation's
common reference labels (:func:`common_reference_labels`).
"""

from __future__ import annotations

import dataclasses
import json
import types
import typing
from pathlib import Path
from typing import Any

from omnimimic_jax.core.errors import InputError
from omnimimic_jax.core.settings import field_at
from omnimimic_jax.env.config import EnvConfig
from omnimimic_jax.labels.io import COMPLETED_VARIANT
from omnimimic_jax.learn.trainer import LearnerConfig

# The labels every evaluation compares against (Table IV: R1, R2 and R3 alike): DMA's completed labels.
COMMON_LABEL_VARIANT = COMPLETED_VARIANT


class ConfigError(InputError):
    """A config key, value or file that does not fit :class:`ExperimentConfig`."""


@dataclasses.dataclass(frozen=True)
class ExperimentConfig:
    name: str = "trot_pace_canter_pronk"
    motion_set: str = "trot_pace_canter_pronk"
    bank_dir: str = "motion_bank/labels"
    label_variant: str = COMPLETED_VARIANT  # the bank must hold this variant (R1 / R2 / R3, Table IV)
    num_envs: int = 4096
    iterations: int = 2400
    seed: int = 0
    checkpoint_every: int = 100  # iterations
    keep_checkpoints: int = 3
    # Every N iterations a copy of the policy export is kept under ``policy_history/iteration_NNNNN/``
    # (0: none), so that a finished run can be probed at its earlier iterations (legged_gym's model_N.pt).
    policy_history_every: int = 0
    env: EnvConfig = dataclasses.field(default_factory=EnvConfig)
    learner: LearnerConfig = dataclasses.field(default_factory=LearnerConfig)


# --- JSON ---------------------------------------------------------------------------------------------


def to_dict(cfg) -> dict[str, Any]:
    return json.loads(json.dumps(dataclasses.asdict(cfg)))


def from_dict(data: dict, cls=ExperimentConfig):
    """Rebuild a config from :func:`to_dict`'s output, refusing unknown fields; fields the data lacks (a
    config saved before they existed) take their defaults."""
    hints = typing.get_type_hints(cls)
    migrate = getattr(cls, "migrate_saved", None)  # a field renamed since the data was saved
    data = migrate(data) if migrate is not None else data
    kwargs = {}
    for key, value in data.items():
        if key not in hints:
            raise ConfigError(f"config field '{key}' is not a field of {cls.__name__}")
        kind = hints[key]
        if dataclasses.is_dataclass(kind):
            kwargs[key] = from_dict(value, kind)
        elif typing.get_origin(kind) is tuple:
            kwargs[key] = tuple(value)
        else:
            kwargs[key] = value
    return cls(**kwargs)


def flat_dict(tree: dict, prefix: str = "") -> dict[str, Any]:
    """A nested dict (as :func:`to_dict` gives) as one level of dotted keys."""
    out: dict[str, Any] = {}
    for key, value in tree.items():
        if isinstance(value, dict):
            out |= flat_dict(value, f"{prefix}{key}.")
        else:
            out[prefix + key] = value
    return out


def config_differences(a: ExperimentConfig, b: ExperimentConfig) -> list[tuple[str, Any, Any]]:
    """(dotted key, value in a, value in b) for every field where two configs differ, in field order."""
    fa, fb = flat_dict(to_dict(a)), flat_dict(to_dict(b))
    return [(k, fa.get(k), fb.get(k)) for k in fa | fb if fa.get(k) != fb.get(k)]


HISTORY_DIR = "policy_history"  # a run's kept exports, one folder an iteration (policy_history_every)


def find_config(policy_dir) -> ExperimentConfig:
    """The experiment config saved with an export: ``policy_dir/config.json`` or one level up (a run
    directory holds ``config.json`` and ``policy/``), or two for a kept export
    (``RUN/policy_history/iteration_NNNNN/``)."""
    policy_dir = Path(policy_dir)
    paths = [policy_dir / "config.json", policy_dir.parent / "config.json"]
    if policy_dir.parent.name == HISTORY_DIR:
        paths.append(policy_dir.parent.parent / "config.json")
    for path in paths:
        if path.is_file():
            return from_dict(json.loads(path.read_text()))
    raise ConfigError(
        f"{policy_dir}: no config.json here or one level up, or two for an export under {HISTORY_DIR}/ "
        "(the run's experiment config)"
    )


# --- dotted-key overrides -----------------------------------------------------------------------------


def valid_keys(cfg=None, prefix: str = "") -> list[str]:
    """Every dotted key of ``cfg`` (default: an :class:`ExperimentConfig`), nested configs expanded."""
    cfg = cfg if cfg is not None else ExperimentConfig()
    keys = []
    for f in dataclasses.fields(cfg):
        value = getattr(cfg, f.name)
        if dataclasses.is_dataclass(value):
            keys += valid_keys(value, f"{prefix}{f.name}.")
        else:
            keys.append(prefix + f.name)
    return keys


def _parse(text: str, kind, key: str):
    origin = typing.get_origin(kind)
    try:
        if kind is bool:
            if text.lower() not in ("true", "false", "1", "0"):
                raise ValueError
            return text.lower() in ("true", "1")
        if kind in (int, float, str):
            return kind(text)
        if origin is tuple:
            items = [t for t in text.strip("()[] ").split(",") if t.strip()]
            item_type = typing.get_args(kind)[0]
            return tuple(item_type(t.strip()) for t in items)
        if origin in (typing.Union, types.UnionType):
            raise ValueError
    except ValueError:
        raise ConfigError(f"--set {key}={text}: expected a value of type {kind}") from None
    raise ConfigError(f"--set {key}: fields of type {kind} cannot be set from the command line")


def _replace_text(obj, path: list[str], text: str, key: str):
    name = path[0]
    if len(path) == 1:
        kind = typing.get_type_hints(type(obj))[name]
        return dataclasses.replace(obj, **{name: _parse(text, kind, key)})
    return dataclasses.replace(obj, **{name: _replace_text(getattr(obj, name), path[1:], text, key)})


def apply_overrides(cfg: ExperimentConfig, overrides: list[str]) -> ExperimentConfig:
    """Apply ``dotted.key=value`` overrides to a frozen config (a new config is returned)."""
    for item in overrides:
        if "=" not in item:
            raise ConfigError(f"--set {item}: expected key=value")
        key, text = item.split("=", 1)
        if key not in valid_keys():
            raise ConfigError(f"--set {key}: unknown key; valid keys:\n  " + "\n  ".join(valid_keys()))
        cfg = _replace_text(cfg, key.split("."), text, key)
    return cfg


# The range of each setting that would otherwise fail late (0 envs deep in the trainer, a NaN reward
# after a compile) or silently (a kernel of negative width rewards errors, a checkpoint interval below 1
# never saves); a tuple's every entry, and a (low, high) pair's order where ORDERED says so, are checked.
# Intervals as written in math: "[1, inf)" includes 1, "(0, 1]" excludes 0.
SETTING_RANGES = {
    "num_envs": "[1, inf)",
    "iterations": "[1, inf)",
    "checkpoint_every": "[1, inf)",
    "keep_checkpoints": "[1, inf)",
    "policy_history_every": "[0, inf)",  # 0: none kept
    "env.kp": "(0, inf)",
    "env.kd": "[0, inf)",
    "env.action_scale": "(0, inf)",
    "env.episode.max_steps": "[1, inf)",
    "env.episode.phase_bins": "[1, inf)",
    "env.command.c_max": "(0, inf)",
    "env.command.resample_steps": "[1, inf)",
    "env.command.curriculum_iterations": "(0, inf)",
    "env.command.expansion_gate": "[0, 1]",
    "env.command.stand_threshold": "[0, inf)",
    "env.command.tolerance": "(0, inf)",
    "env.guidance.decay_base": "(0, 1]",
    "env.guidance.decay_per": "(0, inf)",
    "env.guidance.decay_floor": "[0, 1]",
    "env.guidance.alpha_stop": "(0, inf)",
    "env.guidance.command_gate": "[0, 1]",
    "env.imitation_command_gate": "[0, 1]",
    "env.physics_reward.sigma": "(0, inf)",
    "env.physics_reward.beta": "[0, inf)",
    "env.physics_reward.lam": "[0, inf)",
    "env.sigmas.joint_imitation": "(0, inf)",
    "env.sigmas.feet_imitation": "(0, inf)",
    "env.sigmas.orientation_imitation": "(0, inf)",
    "env.sigmas.lin_vel_tracking": "(0, inf)",
    "env.sigmas.ang_vel_tracking": "(0, inf)",
    "env.sigmas.lin_vel_tracking_wide": "[0, inf)",  # 0: the paper's single kernel
    "env.noise.level": "[0, inf)",
    "env.domain.friction": "(0, inf)",
    "env.domain.kp_factor": "(0, inf)",
    "env.domain.kd_factor": "[0, inf)",
    "env.domain.push_interval": "[0, inf)",  # 0: no pushes
    "learner.ppo.steps_per_env": "[1, inf)",
    "learner.ppo.epochs": "[1, inf)",
    "learner.ppo.minibatches": "[1, inf)",
    "learner.ppo.gamma": "(0, 1]",
    "learner.ppo.lam": "[0, 1]",
    "learner.ppo.clip": "(0, inf)",
    "learner.ppo.value_clip": "(0, inf)",
    "learner.ppo.entropy_coef": "[0, inf)",
    "learner.ppo.learning_rate": "(0, inf)",
    "learner.ppo.lr_min": "(0, inf)",
    "learner.ppo.lr_max": "(0, inf)",
    "learner.ppo.desired_kl": "(0, inf)",
    "learner.ppo.group_weights": "[0, inf)",
    "learner.ppo.init_std": "(0, inf)",
    "learner.ppo.mirror_coef": "[0, inf)",
}
ORDERED = ("env.domain.friction", "env.domain.added_mass", "env.domain.kp_factor", "env.domain.kd_factor")
INTEGER_SETTINGS = ("num_envs", "iterations", "checkpoint_every", "keep_checkpoints", "policy_history_every")
# Traced switches, 0 or 1 (each entry of a tuple): what a run of a stacked program includes or selects.
BINARY_SETTINGS = {
    "env.episode.condition_mask": "0 or 1 for each of the 4 conditions",
    "env.command.uniform_commands": "0 (DOCE) or 1 (uniform)",
}


def _inside(value: float, interval: str) -> bool:
    low, high = (float(x) for x in interval[1:-1].split(","))
    above = value > low if interval[0] == "(" else value >= low
    below = value < high if interval[-1] == ")" else value <= high
    return above and below


def check_settings(cfg: ExperimentConfig, source: str = "the config") -> None:
    """Refuse a setting of ``cfg`` outside its range (:data:`SETTING_RANGES`, :data:`ORDERED`), naming
    ``source`` (a file or the run directory it is for), the field, its value and what was expected."""

    def refuse(key, value, expected):
        raise ConfigError(f"{source}: {key} = {value!r}; expected {expected}")

    for key in INTEGER_SETTINGS:
        value = field_at(cfg, key)
        if not isinstance(value, int) or isinstance(value, bool):
            refuse(key, value, "an integer")
    for key, interval in SETTING_RANGES.items():
        value = field_at(cfg, key)
        entries = value if isinstance(value, tuple) else (value,)
        if not all(_inside(float(x), interval) for x in entries):
            refuse(key, value, f"{'each entry ' if isinstance(value, tuple) else ''}in {interval}")
    for key in ORDERED:
        low, high = field_at(cfg, key)
        if low > high:
            refuse(key, (low, high), "(low, high) with low <= high")
    for key, expected in BINARY_SETTINGS.items():
        value = field_at(cfg, key)
        if any(x not in (0, 1) for x in (value if isinstance(value, tuple) else (value,))):
            refuse(key, value, expected)
    if not any(cfg.env.episode.condition_mask):
        refuse("env.episode.condition_mask", cfg.env.episode.condition_mask, "a 1 for one condition at least")
    ppo = cfg.learner.ppo
    if ppo.lr_min > ppo.lr_max:
        refuse("learner.ppo.lr_min", ppo.lr_min, f"<= learner.ppo.lr_max ({ppo.lr_max!r})")


def replace_fields(cfg, **changes):
    """``dataclasses.replace`` along dotted paths with typed values:
    ``replace_fields(cfg, **{"env.command.uniform_commands": 1.0})``."""
    for path, value in changes.items():
        *parents, leaf = path.split(".")
        chain = [cfg]
        for name in parents:
            chain.append(getattr(chain[-1], name))
        new = dataclasses.replace(chain[-1], **{leaf: value})
        for obj, name in zip(reversed(chain[:-1]), reversed(parents), strict=True):
            new = dataclasses.replace(obj, **{name: new})
        cfg = new
    return cfg


# --- evaluation ---------------------------------------------------------------------------------------


def common_reference_labels(cfg: ExperimentConfig, bank: str | None = None) -> ExperimentConfig:
    """``cfg`` reading the evaluation's targets from the common R3 labels: the directory ``bank`` where
    given, else the config's own bank if it holds R3 labels, else the default R3 bank
    (``ExperimentConfig.bank_dir``, ``motion_bank/labels``). A data-ablation run (``data_r1``: backward
    physical labels masked; ``data_r2``: naively reversed) is so scored against the same Force / Load /
    TD targets as the full method; the kinematic fields of the three banks are the same."""
    if bank is None:
        own = cfg.label_variant == COMMON_LABEL_VARIANT
        bank = cfg.bank_dir if own else ExperimentConfig.bank_dir
    return dataclasses.replace(cfg, bank_dir=bank, label_variant=COMMON_LABEL_VARIANT)
