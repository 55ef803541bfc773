"""The NumPy actor against the JAX actor, without JAX in the deployment path."""

import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from experiments import configs
from omnimimic_jax.core import robot
from omnimimic_jax.core.observation import ACTOR_OBS_SIZE
from omnimimic_jax.learn import networks, normalizer
from omnimimic_jax.policy import export_format
from omnimimic_jax.policy.deploy import NumpyPolicy


@pytest.mark.parametrize("kind", ["smp", "dense"])
def test_numpy_actor_matches_the_jax_actor(tmp_path, kind):
    actor = networks.make_actor(kind)
    k1, k2, k3, k4 = jax.random.split(jax.random.PRNGKey(4), 4)
    params = actor.init(k1, jnp.zeros((1, ACTOR_OBS_SIZE)))
    # Perturbed weights (the output layers start near zero) so every branch and the gate matter.
    params = jax.tree.map(lambda x: x + 0.05 * jax.random.normal(k2, x.shape), params)
    stats = normalizer.RunningStats(
        mean=0.3 * jax.random.normal(k3, (ACTOR_OBS_SIZE,)),
        var=jnp.exp(jax.random.normal(k4, (ACTOR_OBS_SIZE,))),
        count=jnp.asarray(10.0),
    )
    cfg = configs.apply_overrides(configs.get("paper_literal"), [f"learner.actor={kind}"])
    desc = export_format.policy_description(configs.to_dict(cfg), iteration=1, commit="test")
    export_format.write_export(tmp_path, params, stats.mean, stats.var, jnp.zeros(12), desc)
    policy = NumpyPolicy.load(tmp_path)
    obs = 2.0 * np.random.default_rng(0).normal(size=(64, ACTOR_OBS_SIZE))
    obs[:, -4:] = np.eye(4)[np.arange(64) % 4]
    expected = np.asarray(actor.apply(params, normalizer.normalize(stats, jnp.asarray(obs, jnp.float32))))
    assert np.abs(expected).max() > 0.5  # a non-trivial output
    np.testing.assert_allclose(policy.act(obs), expected, atol=1e-5)


def test_observation_targets_and_torque(tmp_path):
    actor = networks.make_actor("smp")
    params = actor.init(jax.random.PRNGKey(0), jnp.zeros((1, ACTOR_OBS_SIZE)))
    desc = export_format.policy_description(configs.to_dict(configs.get("paper_literal")), 1, "test")
    export_format.write_export(tmp_path, params, np.zeros(49), np.ones(49), np.zeros(12), desc)
    policy = NumpyPolicy.load(tmp_path)
    q = robot.DEFAULT_JOINT_POS + 0.1
    obs = policy.observation(
        [0.4, 0, 0], [1, 0, 0, 0], q, np.full(12, 2.0), np.zeros(12), [1.0, -0.5, 0.8], "canter"
    )
    np.testing.assert_allclose(obs[:3], [0.1, 0, 0])  # 0.25 x rad/s
    np.testing.assert_allclose(obs[3:6], [0, 0, -1])  # upright: gravity straight down
    np.testing.assert_allclose(obs[6:18], 0.1)
    np.testing.assert_allclose(obs[18:30], 0.1)  # 0.05 x 2 rad/s
    np.testing.assert_allclose(obs[42:45], [2.0, -1.0, 0.2])
    np.testing.assert_array_equal(obs[45:], [0, 0, 1, 0])
    target = policy.joint_targets(np.full(12, 1.0))
    np.testing.assert_allclose(target, robot.DEFAULT_JOINT_POS + 0.25)
    tau = policy.pd_torque(target, robot.DEFAULT_JOINT_POS, np.zeros(12))
    np.testing.assert_allclose(tau, 5.0)  # 20 N m/rad x 0.25 rad, inside the limits
    assert np.all(policy.pd_torque(target + 10.0, q, np.zeros(12)) == robot.EFFORT_LIMIT)
    with pytest.raises(ValueError, match="gait 'gallop'"):
        policy.gait_one_hot("gallop")


def test_deployment_path_imports_no_jax(tmp_path):
    code = (
        "import sys; import omnimimic_jax.policy.deploy, omnimimic_jax.policy.export_format; "
        "assert 'jax' not in sys.modules, sorted(m for m in sys.modules if m.startswith('jax'))"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
