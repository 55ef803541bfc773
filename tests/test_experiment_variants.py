"""Baselines and ablations differ from the full method in exactly their named components."""

import dataclasses
import json
import re
from pathlib import Path

import jax
import numpy as np
import pytest

from experiments import configs
from omnimimic_jax.core.errors import InputError
from omnimimic_jax.env import batch, config, go2
from omnimimic_jax.experiment import run as run_lib
from omnimimic_jax.experiment.config import check_settings, common_reference_labels


def _flat(tree, prefix=""):
    out = {}
    for k, v in tree.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[prefix + k] = tuple(v) if isinstance(v, list) else v
    return out


@pytest.mark.parametrize("name", sorted(configs.EXPERIMENTS))
def test_each_variant_changes_only_its_named_fields(name):
    """Against the full method, or for the tracking policies (they make labels) the paper's settings."""
    tracking = name in configs.TRACKING_CHANGES
    full = _flat(configs.to_dict(configs.paper_literal() if tracking else configs.full_method()))
    variant = _flat(configs.to_dict(configs.get(name)))
    changed = {k for k in full if full[k] != variant[k]}
    expected = dict((configs.TRACKING_CHANGES if tracking else configs.VARIANT_CHANGES).get(name, {}))
    if name != "trot_pace_canter_pronk":
        expected["name"] = name
    assert changed == set(expected), name
    for key, value in expected.items():
        assert variant[key] == value
    assert configs.from_dict(configs.to_dict(configs.get(name))) == configs.get(name)  # JSON round trip


def test_ablation_chain_adds_one_component_at_a_time():
    a, b, c, d = (configs.get(f"ablation_{x}") for x in "abcd")
    assert (a.env.command.sampler, b.env.command.sampler) == ("uniform", "doce")  # B adds DOCE
    assert (b.learner.actor, c.learner.actor) == ("dense", "smp")  # C adds SMP
    assert (c.env.episode.conditions, d.env.episode.conditions) == ((0, 1), (0, 1, 2, 3))  # D adds DMA
    assert not c.env.physics_reward.enabled and d.env.physics_reward.enabled
    apex = configs.get("apex_baseline")
    assert dataclasses.replace(apex, name="ablation_a") == a  # Table III's A is Table II's APEX
    # AMP: APEX's dense actor and uniform commands, the discriminator's style, no guidance, 10,000 its.
    amp = configs.get("amp_baseline")
    like_apex = configs.replace_fields(
        amp,
        name="apex_baseline",
        iterations=2400,
        **{"learner.style_reward": "imitation", "env.guidance.enabled": True},
    )
    assert like_apex == apex


@pytest.mark.parametrize(
    "mask, drawn",
    [((1.0, 1.0, 0.0, 0.0), {0, 1}), ((1.0, 0.0, 1.0, 0.0), {0, 2}), ((0.0, 0.0, 0.0, 1.0), {3})],
)
def test_condition_restriction_in_resets(trot_env, mask, drawn):
    episode = dataclasses.replace(trot_env["config"].episode, condition_mask=mask)
    cfg = dataclasses.replace(trot_env["config"], episode=episode)
    assert episode.conditions == tuple(sorted(drawn))
    env = go2.Go2Env(cfg, trot_env["tables"])
    dr = config.DomainRandomizationConfig()
    params = batch.make_params(jax.random.PRNGKey(0), 64, dr, trot_env["params"].progress)
    state = jax.jit(batch.batched_reset(env))(params, jax.random.split(jax.random.PRNGKey(1), 64))
    assert set(np.asarray(state.ref.condition).tolist()) == drawn


def test_a_config_saved_with_a_list_of_conditions_reads_as_its_mask():
    """Configs saved before condition_mask (every committed run's) list the conditions' indices."""
    saved = configs.to_dict(configs.get("ablation_c"))
    saved["env"]["episode"] = {k: v for k, v in saved["env"]["episode"].items() if k != "condition_mask"} | {
        "conditions": [0, 1]
    }
    cfg = configs.from_dict(saved)
    assert cfg.env.episode.condition_mask == (1.0, 1.0, 0.0, 0.0) and cfg == configs.get("ablation_c")


def test_a_config_saved_with_a_sampler_name_reads_as_its_switch():
    """Configs saved before uniform_commands name their sampler; an unknown name is refused by value."""
    for name, switch in (("apex_baseline", 1.0), ("ablation_b", 0.0)):
        saved = configs.to_dict(configs.get(name))
        command = saved["env"]["command"]
        saved["env"]["command"] = {k: v for k, v in command.items() if k != "uniform_commands"} | {
            "sampler": configs.get(name).env.command.sampler
        }
        cfg = configs.from_dict(saved)
        assert cfg.env.command.uniform_commands == switch and cfg == configs.get(name)
    saved["env"]["command"]["sampler"] = "gaussian"
    with pytest.raises(ValueError, match=r"command\.sampler = 'gaussian': expected 'doce' or 'uniform'"):
        configs.from_dict(saved)


def test_ablations_a_and_b_train_together(bank_dir):
    """A and B differ in their command sampler alone, a traced switch: one stacked program."""
    from omnimimic_jax.learn.stacked import StackedTrainer

    cfgs = [
        dataclasses.replace(configs.get(n), bank_dir=str(bank_dir), num_envs=4)
        for n in ("ablation_a", "ablation_b")
    ]
    assert [c.env.command.sampler for c in cfgs] == ["uniform", "doce"]
    assert StackedTrainer([run_lib.build_trainer(cfg) for cfg in cfgs]).num_policies == 2


@pytest.mark.parametrize("mask", [(1.0, 0.5, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0), (2.0, 1.0, 1.0, 1.0)])
def test_a_condition_mask_of_other_than_zeros_and_ones_or_of_none_is_refused(mask):
    cfg = configs.replace_fields(
        configs.get("trot_pace_canter_pronk"), **{"env.episode.condition_mask": mask}
    )
    with pytest.raises(InputError, match=r"env.episode.condition_mask = .*expected"):
        check_settings(cfg, "test")


def test_a_sampler_switch_other_than_zero_or_one_is_refused():
    cfg = configs.replace_fields(configs.get("ablation_b"), **{"env.command.uniform_commands": 0.5})
    with pytest.raises(InputError, match=r"env.command.uniform_commands = 0.5; expected 0 \(DOCE\) or 1"):
        check_settings(cfg, "test")


def test_label_variant_is_checked(bank_dir):
    cfg = dataclasses.replace(configs.get("data_r2"), bank_dir=str(bank_dir))
    with pytest.raises(InputError, match="holds label variant R3, but experiment 'data_r2' needs R2") as err:
        run_lib.build_env(cfg)
    # The remedy names a new directory, never the one holding other labels.
    assert "--variant R2 --out DIR" in str(err.value) and "--bank DIR" in str(err.value)


def test_evaluation_refuses_a_bank_of_other_labels_than_r3(bank_dir, tmp_path):
    """``evaluate --bank`` on an R1 bank: the common labels must be R3, and the remedy says so."""
    r1_dir = tmp_path / "labels_R1"
    r1_dir.mkdir()
    for path in Path(bank_dir).glob("*.npz"):
        with np.load(path, allow_pickle=False) as npz:
            data = {k: npz[k] for k in npz.files}
        data["variant"] = np.asarray("R1")
        np.savez(r1_dir / path.name, **data)
    cfg = common_reference_labels(configs.get("data_r1"), str(r1_dir))
    with pytest.raises(
        InputError, match=re.escape(f"{r1_dir}: holds label variant R1, but experiment 'data_r1' needs R3")
    ) as err:
        run_lib.build_env(cfg)
    assert "evaluate: --bank DIR" in str(err.value) and "--variant R3 --out DIR" in str(err.value)


def test_data_variants_train_together_with_the_full_method(bank_dir):
    """R1, R2 and R3 differ only in their label banks, so ``train data_r1 data_r2`` (and the full method
    beside them) is one stacked program; each on the test's R3 bank here (the check is on the settings)."""
    from omnimimic_jax.learn.stacked import StackedTrainer

    names = ("trot_pace_canter_pronk", "data_r1", "data_r2")
    cfgs = [
        dataclasses.replace(configs.get(n), bank_dir=str(bank_dir), label_variant="R3", num_envs=4)
        for n in names
    ]
    stacked = StackedTrainer([run_lib.build_trainer(cfg) for cfg in cfgs])
    # One bank here, so one copy of its tables serves the three (with their own banks they are stacked [3]).
    assert stacked.num_policies == 3 and stacked.run_axes.tables.qpos is None
    assert stacked.run_params.tables.qpos.shape == stacked.trainers[0].env.tables.qpos.shape
    # Ablation C (no DMA: conditions, physical residual and physics reward, all traced) stacks with them;
    # B, whose actor is dense, changes the program's structure and does not.
    ablation_c = dataclasses.replace(cfgs[0], env=configs.get("ablation_c").env)
    with_c = StackedTrainer([run_lib.build_trainer(cfg) for cfg in (*cfgs[1:], ablation_c)])
    assert with_c.num_policies == 3
    ablation_b = dataclasses.replace(cfgs[0], learner=configs.get("ablation_b").learner)
    with pytest.raises(ValueError, match=r"differs from trainer 0 in structural setting\(s\) learner.actor"):
        StackedTrainer([run_lib.build_trainer(cfgs[0]), run_lib.build_trainer(ablation_b)])


def test_config_view_prints_the_resolved_config_and_the_differences(capsys):
    """``python -m experiments.configs NAME [--set ...] [--json] [--diff OTHER]``."""
    tree = configs.main(["trot_pace_canter_pronk", "--set", "env.guidance.decay_base=0.99"])
    assert "  guidance:\n" in tree and "    decay_base: 0.99\n" in tree
    assert json.loads(configs.main(["apex_baseline", "--json"]))["learner"]["actor"] == "dense"
    diff = configs.main(["trot_pace_canter_pronk", "--diff", "ablation_c"]).splitlines()
    assert diff[0].split() == ["key", "trot_pace_canter_pronk", "->", "ablation_c"]
    rows = {line.split()[0]: line.split()[1:] for line in diff[1:]}
    assert set(rows) == {"name", *configs.NO_DMA}
    assert rows["env.episode.condition_mask"] == [
        "[1.0,",
        "1.0,",
        "1.0,",
        "1.0]",
        "->",
        "[1.0,",
        "1.0,",
        "0.0,",
        "0.0]",
    ]
    capsys.readouterr()


def test_paper_literal_holds_table_one():
    """``paper_literal`` is the paper's Table I, whatever the full method departs in (PAPER_DEPARTURES)."""
    paper = configs.get("paper_literal")
    g, doce, phys = paper.env.guidance, paper.env.command, paper.env.physics_reward
    assert (g.decay_base, g.decay_per, g.decay_floor) == (0.998, 100.0, 0.0)  # d_t = 0.998^(n_t / 100)
    assert (g.w_v, g.w_tau, g.w_s, g.w_f, g.gamma_tau, g.alpha_stop) == (0.12, 0.016, 0.004, 0.03, 0.05, 2000)
    assert phys.beta == (0.55, 0.08, 0.04, 0.08, 0.25, 0.02) and phys.lam == 0.2925
    assert (phys.change_gait, phys.change_start, phys.change_stop) == ("canter", 1800, 2200)
    assert (phys.rho_start, phys.rho_stop) == (700, 2000)
    assert doce.c_max == (2.0, 2.0, 1.5) and doce.curriculum_iterations == 2000
    assert paper.iterations - doce.curriculum_iterations == 400  # I_full
    assert (paper.learner.gamma_r, paper.learner.ppo.group_weights) == (0.2, (0.5, 0.5))
    assert (paper.num_envs, paper.iterations, configs.get("amp_baseline").iterations) == (4096, 2400, 10_000)
    departed = {key for key, _, _ in configs.config_differences(paper, configs.full_method())}
    assert departed == set(configs.PAPER_DEPARTURES) | {"name"}


@pytest.mark.parametrize("name", sorted(configs.EXPERIMENTS))
def test_every_named_experiment_is_inside_the_setting_ranges(name):
    check_settings(configs.get(name), name)


@pytest.mark.parametrize(
    ("override", "message"),
    [
        (
            "env.sigmas.joint_imitation=-0.01",
            r"env\.sigmas\.joint_imitation = -0\.01; expected in \(0, inf\)",
        ),
        (
            "env.sigmas.lin_vel_tracking_wide=-1",
            r"env\.sigmas\.lin_vel_tracking_wide = -1\.0; expected in \[0, inf\)",
        ),
        ("env.guidance.decay_base=1.5", r"env\.guidance\.decay_base = 1\.5; expected in \(0, 1\]"),
        ("env.guidance.decay_floor=-0.1", r"env\.guidance\.decay_floor = -0\.1; expected in \[0, 1\]"),
        (
            "env.command.c_max=2,0,1.5",
            r"env\.command\.c_max = \(2\.0, 0\.0, 1\.5\); expected each entry in \(0, inf\)",
        ),
        (
            "env.domain.friction=1.25,0.3",
            r"env\.domain\.friction = \(1\.25, 0\.3\); expected \(low, high\) with low <= high",
        ),
        ("learner.ppo.gamma=0", r"learner\.ppo\.gamma = 0\.0; expected in \(0, 1\]"),
        (
            "learner.ppo.lr_min=0.1",
            r"learner\.ppo\.lr_min = 0\.1; expected <= learner\.ppo\.lr_max \(0\.01\)",
        ),
    ],
)
def test_a_setting_outside_its_range_is_refused_with_its_name_and_range(override, message):
    cfg = configs.requested("trot_pace_canter_pronk", [override])
    with pytest.raises(InputError, match=rf"^the settings of run0: {message}$"):
        check_settings(cfg, "the settings of run0")
    # Its edge is inside: 1 is a decay base (no decay), 0 a floor (the paper) and a wide kernel (none).
    for edge in (
        "env.guidance.decay_base=1",
        "env.guidance.decay_floor=0",
        "env.sigmas.lin_vel_tracking_wide=0",
    ):
        check_settings(configs.requested("trot_pace_canter_pronk", [edge]))
