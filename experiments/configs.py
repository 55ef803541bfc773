"""Named experiments: one typed, frozen config each, saved as JSON beside every checkpoint.

``trot_pace_canter_pronk`` is the full method (DOCE + SMP + DMA, 4096 envs, 2400 iterations): the paper's
settings (Table I, the config types' defaults) with the ``PAPER_DEPARTURES`` our measurements chose;
``paper_literal`` is the paper's settings alone. The baselines and ablations of the paper's Tables II-IV
(``apex_baseline``, ``ablation_a`` .. ``ablation_d``, ``data_r1`` .. ``data_r3``) change only the fields
listed in ``VARIANT_CHANGES`` from the full method, so they share its departures; the tracking policies
that make tracked labels (``TRACKING_CHANGES``) are built on ``paper_literal`` instead. Override
any field from the command line with ``--set dotted.key=value`` (e.g. ``--set
env.command.uniform_commands=1``, ``--set learner.ppo.learning_rate=5e-4``); unknown keys and ill-typed
values are refused with the valid keys.
"""

from __future__ import annotations

import dataclasses
import json

from omnimimic_jax.core.errors import InputError
from omnimimic_jax.core.settings import field_at
from omnimimic_jax.experiment.config import (  # noqa: F401 - the config type and its tools, re-exported
    ExperimentConfig,
    apply_overrides,
    config_differences,
    find_config,
    flat_dict,
    from_dict,
    replace_fields,
    to_dict,
    valid_keys,
)

# Where the full method departs from the paper's literal settings (issue #43): dotted key -> our value.
# With the paper's settings our policy does not step sideways (assets/policies at dd99fbe: Grid-9^3 0.628,
# vy agreement 58 %); with these it does, on two seeds (full budget, one H100, 0a9c16e / 7a49ac9):
# Grid-9^3 0.177 / 0.177 (paper 0.288), grid agreement vx / vy / wz 90.4 / 91.2 / 87.8 and 91.2 / 91.5 /
# 86.9 %, q / h / x_ee 0.166 / 0.023 / 0.035 and 0.178 / 0.024 / 0.038 (paper 0.263 / 0.036 / 0.057),
# qualitative 8/8. Each was added by a controlled full-budget pair, one change against the run before it
# (artifacts/diagnostics/lateral/README.md); paper_literal keeps the paper's value of each.
PAPER_DEPARTURES: dict = {
    # APEX's own prior decay, d_t = 0.99^(n_t / 100) (0.09 at 2,400, where the paper's 0.998 leaves 0.32):
    # alone it follows the whole box in trot, pace and canter (Grid-9^3 0.628 -> 0.258, qualitative 8/8).
    "env.guidance.decay_base": 0.99,
    # d_t decays toward 0.5, not 0: the prior keeps each clip's cadence (pronk hops at its clip's 0.50 s,
    # correlation +0.57 / +0.73 against -0.13 / -0.31 without a floor; Grid-9^3 0.183 with both gates).
    "env.guidance.decay_floor": 0.5,
    # DOCE expands each gait and clip direction only in iterations where its planar gain reaches 0.6, as
    # legged_gym's curriculum grows a range only while it is tracked: the forward clips keep their
    # lateral range instead of being carried past what they follow.
    "env.command.expansion_gate": 0.6,
    # The guidance torque is weighted by Eq. 2's command compatibility g_cmd, so the clip's prior does
    # not hold a forward gait on the commands it cannot serve. With the expansion gate it turns the floor
    # run's forward trot from 0.04 of a 1 m/s lateral command (qualitative 0/8) to 1.09 (8/8); at 0.5
    # forward trot and pronk fall back to 0.11.
    "env.guidance.command_gate": 1.0,
    # The actor sees its clip's cycle progress (sin / cos; the export carries each gait's stride period):
    # every gait strides on its clip's clock (trot |lag| <= 0.024 s), q / x_ee 0.263 / 0.061 -> 0.143 /
    # 0.030, but alone it loses the sideways steps (Grid-9^3 0.183 -> 0.451, qualitative 4/8).
    "env.actor_clip_clock": True,
    # The joint and feet imitation terms are scaled by 1 - 0.5 (1 - g_cmd): they no longer penalize a
    # forward clip's sideways step at full weight, which gives back what the clock lost (Grid-9^3 0.451 ->
    # 0.177, qualitative 8/8) at q / x_ee 0.166 / 0.035; at 1 (not 0.5) tracking is better still (0.120,
    # >= 90 % on every axis) and fidelity worse (0.217 / 0.047; reversed trot off its clock).
    "env.imitation_command_gate": 0.5,
}


def paper_literal() -> ExperimentConfig:
    """The paper's settings as its Table I (and Sec. IV where the table is silent) gives them."""
    return ExperimentConfig(name="paper_literal")


def full_method() -> ExperimentConfig:
    """DOCE + SMP + DMA (the paper's variant D) with ``PAPER_DEPARTURES``."""
    return replace_fields(ExperimentConfig(), **PAPER_DEPARTURES)


# What each variant changes relative to the full method (tests compare the configs field by field).
NO_DMA = {
    "env.episode.condition_mask": (1.0, 1.0, 0.0, 0.0),  # forward and time-reversed references only
    "env.guidance.physical_residual": False,  # kinematic prior only (no physical labels)
    "env.physics_reward.enabled": False,
}
UNIFORM_COMMANDS = {"env.command.uniform_commands": 1.0}
DENSE_ACTOR = {"learner.actor": "dense"}
VARIANT_CHANGES = {
    "ablation_a": {**NO_DMA, **UNIFORM_COMMANDS, **DENSE_ACTOR},  # Table III: A
    "ablation_b": {**NO_DMA, **DENSE_ACTOR},  # B = A + DOCE
    "ablation_c": {**NO_DMA},  # C = B + SMP (parameter-matched)
    # APEX in the paper's comparison is variant A (Table III's row A repeats Table II's APEX row): the same
    # prior decay and budget as the full method (APEX's own code decays faster, 0.99 per 100 steps).
    "apex_baseline": {**NO_DMA, **UNIFORM_COMMANDS, **DENSE_ACTOR},
    # AMP (Peng et al. 2021): the style group's reward is a discriminator's score over reference
    # transitions (omnimimic_jax/learn/amp.py documents every setting); no torque guidance; the paper's
    # 10,000 iterations.
    "amp_baseline": {
        **NO_DMA,
        **UNIFORM_COMMANDS,
        **DENSE_ACTOR,
        "env.guidance.enabled": False,
        "learner.style_reward": "amp",
        "iterations": 10_000,
    },
    # Not in the paper: the upper bound of command following in our env and PPO (#43). The style group's
    # advantage is weighted 0 (its critic still trains), no torque guidance, no physics reward, commands
    # uniform over the full box from the first iteration: nothing competes with the task group.
    "task_only": {
        **UNIFORM_COMMANDS,
        "env.guidance.enabled": False,
        "env.physics_reward.enabled": False,
        "learner.ppo.group_weights": (0.0, 1.0),
    },
    # Not in the paper: the full method whose actor also sees its base linear velocity (observation
    # 52 = 49 + 3, noise 0.1 m/s), as legged_gym's and MuJoCo Playground's joystick policies do; the
    # paper's actor cannot sense a lateral velocity, so it can follow c_y only open loop (#43).
    "trot_pace_canter_pronk_lin_vel_obs": {"env.actor_base_lin_vel": True},
    # Not in the paper: the full method whose actor also sees the reference's reflection sign s_r
    # (observation 52 = 51 + 1): the reflection-trained policies blend a canter's two leads, which the
    # actor cannot tell apart at one observation (#48, artifacts/diagnostics/table3_interim_1988).
    "trot_pace_canter_pronk_reference_lead": {"env.actor_reference_lead": True},
    # Table IV: R1 masks backward physical supervision, R2 naively reversed labels; R3 = D.
    "data_r1": {"label_variant": "R1", "bank_dir": "motion_bank/labels_R1"},
    "data_r2": {"label_variant": "R2", "bank_dir": "motion_bank/labels_R2"},
    # The full method without its departures: the paper's value of each departed key.
    "paper_literal": {key: field_at(paper_literal(), key) for key in PAPER_DEPARTURES},
}


# Tracking policies for tracked forward labels (omnimimic_jax/tracking/tracked_seeds.py), one per
# source clip, built on the paper's settings (paper_literal), not the full method's: they make labels,
# so the lateral departures (PAPER_DEPARTURES) do not reach them. The forward clip only, commands = the
# reference's, the reference frame in the observation, the dense actor, APEX's faster prior decay (the
# policy is recorded without it), no labels used (physical residual and physics reward off), nominal
# dynamics (no randomization, pushes or observation noise): the recorded forces and torques are the
# nominal robot's.
def _tracking(gait: str) -> dict:
    return {
        "env.gaits": (gait,),
        "env.episode.condition_mask": (1.0, 0.0, 0.0, 0.0),  # the forward clip only
        "env.command.follow_reference": True,
        "env.command.stand_threshold": 0.0,  # slow reference frames are tracked, not stood still
        "env.reference_observation": True,
        "env.guidance.physical_residual": False,
        "env.guidance.decay_base": 0.99,
        "env.physics_reward.enabled": False,
        "env.domain.enabled": False,
        "env.noise.level": 0.0,
        "learner.actor": "dense",
        # One clip needs fewer samples than the four-gait omnidirectional task: 2048 envs x 24 steps per
        # iteration (49k) keep the 1000 iterations (d_t = 0.99^240 = 0.09 at the end), and the four runs
        # trained together (experiments.train with four NAMEs) are one program of 8192 envs: about
        # 0.31 s per iteration on an H100 if it costs what the full method's 8192-env iteration does
        # (benchmarks/RESULTS.md), so the 1000 iterations fit one GPU command (estimated, unmeasured).
        "num_envs": 2048,
        "iterations": 1000,
    }


TRACKING_GAITS = ("trot", "pace", "canter", "pronk")
TRACKING_CHANGES = {f"tracking_{gait}": _tracking(gait) for gait in TRACKING_GAITS}


def _variant(name: str, base=full_method, changes: dict = VARIANT_CHANGES, of: str = "The full method"):
    def make() -> ExperimentConfig:
        return replace_fields(base(), name=name, **changes[name])

    make.__doc__ = f"{of} with {changes[name]}."
    return make


EXPERIMENTS = {
    "trot_pace_canter_pronk": full_method,
    "ablation_d": lambda: dataclasses.replace(full_method(), name="ablation_d"),  # D = the full method
    "data_r3": lambda: dataclasses.replace(full_method(), name="data_r3"),  # R3 = the full method
    **{name: _variant(name) for name in VARIANT_CHANGES},
    **{
        name: _variant(name, paper_literal, TRACKING_CHANGES, "The paper's settings")
        for name in TRACKING_CHANGES
    },
}


def get(name: str) -> ExperimentConfig:
    if name not in EXPERIMENTS:
        raise InputError(f"unknown experiment '{name}'; available: {', '.join(sorted(EXPERIMENTS))}")
    return EXPERIMENTS[name]()


# --- what a command line asks for ----------------------------------------------------------------


def requested(name: str, overrides=(), **fields) -> ExperimentConfig:
    """The named experiment with ``--set`` style ``overrides`` and top-level ``fields`` (those given as
    None are left as the experiment has them): what a command line asks for."""
    cfg = apply_overrides(get(name), list(overrides))
    return dataclasses.replace(cfg, **{k: v for k, v in fields.items() if v is not None})


# --- the command line: a resolved config, or the fields where two differ ----------------------------


def _tree_lines(tree: dict, indent: int = 0) -> list[str]:
    lines = []
    for key, value in tree.items():
        if isinstance(value, dict):
            lines.append(f"{'  ' * indent}{key}:")
            lines += _tree_lines(value, indent + 1)
        else:
            lines.append(f"{'  ' * indent}{key}: {json.dumps(value)}")
    return lines


def main(argv: list[str] | None = None) -> str:
    """``python -m experiments.configs NAME [--set KEY=VALUE ...] [--json] [--diff OTHER]``: print the
    resolved config of an experiment (a readable tree, or JSON), or the fields where OTHER differs."""
    import argparse

    parser = argparse.ArgumentParser(description="Print a named experiment's resolved config.")
    parser.add_argument("name", metavar="NAME", help=f"experiment: {', '.join(sorted(EXPERIMENTS))}")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a field")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a tree")
    parser.add_argument(
        "--diff", metavar="OTHER", help="print only the fields where experiment OTHER differs"
    )
    args = parser.parse_args(argv)
    cfg = requested(args.name, args.set)
    if args.diff:
        rows = config_differences(cfg, get(args.diff))
        width = max([len(k) for k, _, _ in rows] + [3])
        text = "\n".join(
            [f"{'key':{width}s}  {args.name}  ->  {args.diff}"]
            + [f"{k:{width}s}  {json.dumps(x)}  ->  {json.dumps(y)}" for k, x, y in rows]
        )
    elif args.json:
        text = json.dumps(to_dict(cfg), indent=1)
    else:
        text = "\n".join(_tree_lines(to_dict(cfg)))
    print(text)
    return text


if __name__ == "__main__":
    from experiments import cli

    cli.run(main)
