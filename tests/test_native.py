"""Native-MuJoCo sim-to-sim loop and the play entry point with the shipped policy (CPU, NumPy)."""

import numpy as np
import pytest

from experiments import play
from omnimimic_jax.core import robot
from omnimimic_jax.policy.deploy import NumpyPolicy
from omnimimic_jax.policy.native import NativeSim

SHIPPED = robot.ASSET_DIR.parent / "policies" / "trot_pace_canter_pronk"


@pytest.fixture(scope="module")
def sim():
    return NativeSim(NumpyPolicy.load(SHIPPED))


def test_standing_start_and_one_control_step(sim):
    sim.reset()
    feet = sim.data.site_xpos[[sim.model.site(n).id for n in robot.FOOT_SITES], 2]
    np.testing.assert_allclose(feet.min(), robot.FOOT_RADIUS, atol=1e-9)
    np.testing.assert_allclose(sim.data.qpos[7:], robot.DEFAULT_JOINT_POS)
    assert sim.model.opt.iterations == 100 and np.isclose(sim.model.opt.timestep, robot.PHYSICS_DT)
    t0 = sim.data.time
    action = sim.control_step([0.5, 0.0, 0.0], "trot")
    assert action.shape == (12,) and np.all(np.isfinite(action))
    assert np.isclose(sim.data.time - t0, robot.CONTROL_DT)  # 4 physics steps of 5 ms
    np.testing.assert_array_equal(sim.last_action, action)
    np.testing.assert_allclose(np.abs(sim.data.ctrl) <= robot.EFFORT_LIMIT, True)
    assert sim.base_velocity().shape == (3,) and not sim.fallen()


def test_shipped_policy_walks_forward_in_native_mujoco(sim):
    sim.reset()
    result = play.run_headless(sim, [1.0, 0.0, 0.0], "trot", steps=150)
    assert not sim.fallen()
    assert 0.5 < result["mean_velocity"][0] < 1.5  # it moves forward at about the command


def test_play_cli_headless(capsys):
    play.main([str(SHIPPED), "--gait", "pace", "--seconds", "1", "--headless"])
    assert "control loop" in capsys.readouterr().out
    with pytest.raises(ValueError, match="gait 'gallop'"):
        play.main([str(SHIPPED), "--gait", "gallop", "--seconds", "1", "--headless"])
