"""Policy export: round trip, refusal of corrupt exports, and the documented observation layout."""

import json

import jax.numpy as jnp
import numpy as np
import pytest

from experiments import configs
from omnimimic_jax.core import frames, observation, robot
from omnimimic_jax.policy import export_format


def _write(tmp_path, actor="smp"):
    base = configs.get("paper_literal")  # the paper's 49-entry observation
    cfg = configs.to_dict(configs.apply_overrides(base, [f"learner.actor={actor}"]))
    params = {"params": {"gate": {"kernel": np.eye(4), "bias": np.zeros(4)}, "Dense_0": {"bias": np.ones(3)}}}
    desc = export_format.policy_description(cfg, iteration=7, commit="abc1234")
    export_format.write_export(tmp_path, params, np.arange(49.0), np.ones(49), np.zeros(12), desc)
    return params


def test_round_trip(tmp_path):
    params = _write(tmp_path)
    desc, arrays = export_format.read_export(tmp_path)
    assert desc["iteration"] == 7 and desc["commit"] == "abc1234" and desc["format"] == export_format.FORMAT
    assert desc["joints"] == list(robot.JOINT_NAMES) and desc["gaits"] == ["trot", "pace", "canter", "pronk"]
    assert desc["network"]["kind"] == "smp" and desc["network"]["gamma_r"] == 0.2
    assert desc["kp"] == robot.KP and desc["control_dt"] == pytest.approx(0.02)
    back = export_format.actor_params(arrays)
    np.testing.assert_array_equal(back["params"]["gate"]["kernel"], params["params"]["gate"]["kernel"])
    np.testing.assert_array_equal(arrays["obs_mean"], np.arange(49.0, dtype=np.float32))
    assert not list(tmp_path.glob("*.tmp"))  # atomic writes leave no temporaries


def test_dense_network_is_described(tmp_path):
    _write(tmp_path, actor="dense")
    assert export_format.read_export(tmp_path)[0]["network"] == {
        "kind": "dense",
        "widths": [512, 256, 128],
        "param_prefix": "params/MLP_0",
        "activation": "elu",
        "output": "linear",
        "output_size": 12,
    }


@pytest.mark.parametrize(
    "corrupt, message",
    [
        (lambda d: d.pop("network"), "field 'network' is missing"),
        (lambda d: d.update(version=99), "field 'version' is 99"),
        (lambda d: d.update(format="other"), "field 'format' is 'other'"),
        (lambda d: d["observation"]["terms"].pop(), "sizes do not add up to 49"),
    ],
)
def test_corrupt_description_is_refused(tmp_path, corrupt, message):
    _write(tmp_path)
    desc = json.loads((tmp_path / export_format.POLICY_JSON).read_text())
    corrupt(desc)
    (tmp_path / export_format.POLICY_JSON).write_text(json.dumps(desc))
    with pytest.raises(export_format.ExportError, match=message):
        export_format.read_export(tmp_path)


def test_bad_arrays_and_missing_files_are_refused(tmp_path):
    with pytest.raises(export_format.ExportError, match=r"policy\.json: missing"):
        export_format.read_export(tmp_path)
    _write(tmp_path)
    with np.load(tmp_path / export_format.POLICY_NPZ) as f:
        arrays = dict(f)
    np.savez(tmp_path / export_format.POLICY_NPZ, **{**arrays, "obs_var": np.ones(48)})
    with pytest.raises(export_format.ExportError, match=r"'obs_var' has shape \(48,\), expected \(49,\)"):
        export_format.read_export(tmp_path)
    (tmp_path / export_format.POLICY_NPZ).write_bytes(b"PK\x03\x04truncated")
    with pytest.raises(export_format.ExportError, match=r"policy\.npz: cannot be read"):
        export_format.read_export(tmp_path)


def test_exported_iteration_of_a_run_or_an_export(tmp_path):
    run = tmp_path / "run"
    assert export_format.exported_iteration(run) is None  # nothing exported yet
    _write(run / "policy")
    assert export_format.exported_iteration(run) == 7 == export_format.exported_iteration(run / "policy")
    desc = json.loads((run / "policy" / export_format.POLICY_JSON).read_text())
    (run / "policy" / export_format.POLICY_JSON).write_text(json.dumps({**desc, "iteration": "7"}))
    with pytest.raises(
        export_format.ExportError, match=r"policy\.json: field 'iteration' is '7', expected an"
    ):
        export_format.exported_iteration(run)


def test_observation_layout_matches_the_env(trot_env):
    """Build the actor observation from raw state by the documented layout; compare with the env's
    noise-free copy (the first 49 critic entries are the clean actor terms)."""
    import jax

    reset = trot_env["reset"]
    state = reset(trot_env["params"], jax.random.split(jax.random.PRNGKey(3), 4))
    state = trot_env["step"](trot_env["params"], state, 0.3 * jnp.ones((4, 12)))
    assert sum(t.size for t in observation.ACTOR_OBS_TERMS) == observation.ACTOR_OBS_SIZE
    for i in range(4):
        qpos, qvel = np.asarray(state.data.qpos[i]), np.asarray(state.data.qvel[i])
        raw = {
            "base_ang_vel": qvel[3:6],
            "projected_gravity": np.asarray(frames.projected_gravity(jnp.asarray(qpos[3:7]))),
            "joint_pos": qpos[7:] - robot.DEFAULT_JOINT_POS,
            "joint_vel": qvel[6:],
            "last_action": np.asarray(state.last_action[i]),
            "command": np.asarray(state.command[i]),
            "gait_one_hot": np.eye(4)[0],  # the trot env's only gait
        }
        built = np.concatenate([raw[t.name] * np.asarray(t.scale) for t in observation.ACTOR_OBS_TERMS])
        np.testing.assert_allclose(built, np.asarray(state.critic_obs[i, :49]), atol=1e-5)
