"""The Eq. 1 QP on hand-made frames: standing balance, swing feet, failures, KKT conditions."""

import dataclasses

import numpy as np
import pytest

from omnimimic_jax.core import robot
from omnimimic_jax.labels import bank, qp


def _standing_state(dynamics):
    """Default pose with the base raised so that the lowest foot point touches the floor."""
    qpos = np.zeros(robot.NQ)
    qpos[3] = 1.0
    qpos[7:] = robot.DEFAULT_JOINT_POS
    feet = dynamics.foot_positions(qpos)
    qpos[2] = -(feet[:, 2].min() - robot.FOOT_RADIUS)
    return qpos, np.zeros(robot.NV)


def _problem(dynamics, qpos, qvel, stance, weight=bank.SEED_FORCE_WEIGHT):
    terms = bank.frame_terms(dynamics, qpos, qvel)
    return bank._problem(terms, np.asarray(stance), np.zeros(18), np.zeros((4, 3)), np.zeros(12), weight)


def test_standing_robot_gets_weight_support_and_gravity_compensation(dynamics):
    qpos, qvel = _standing_state(dynamics)
    problem = bank.seed_problem(dynamics, qpos, qvel, np.zeros(18), np.ones(4, dtype=bool))
    sol = qp.solve_frame(problem, dynamics.total_mass, where="standing")
    mg = dynamics.total_mass * robot.GRAVITY  # 15.017 kg x 9.81 = 147.317 N
    assert mg == pytest.approx(147.31677, abs=1e-4)
    np.testing.assert_allclose(sol.force.sum(axis=0), [0.0, 0.0, mg], atol=1e-6)
    np.testing.assert_allclose(sol.qacc, 0.0, atol=1e-5)  # standing still is reproduced (m/s^2, rad/s^2)
    # Torques are the gravity compensation for those foot forces: tau = g_joints - J_joints^T f.
    _mass, bias = dynamics.mass_and_bias(qpos, qvel)
    jac = problem.contact_jac.reshape(12, 18)
    np.testing.assert_allclose(sol.tau, (bias - jac.T @ sol.force.reshape(-1))[6:], atol=1e-7)
    # Symmetric stance: left and right feet carry equal vertical loads.
    np.testing.assert_allclose(sol.force[0, 2], sol.force[1, 2], rtol=1e-6)
    assert qp.dynamics_residual(problem, sol.qacc, sol.force, sol.tau) < 1e-8


def test_swing_foot_gets_zero_force_and_limits_hold(dynamics):
    qpos, qvel = _standing_state(dynamics)
    problem = _problem(dynamics, qpos, qvel, [True, True, True, False])
    sol = qp.solve_frame(problem, dynamics.total_mass)
    np.testing.assert_allclose(sol.force[3], 0.0, atol=1e-7)  # equality solved to 1e-10 m g
    assert qp.constraint_violation(problem.stance, sol.force, sol.tau, dynamics.total_mass) <= 1e-7
    assert np.all(np.abs(sol.tau) <= robot.EFFORT_LIMIT + 1e-7)
    # Friction pyramid with mu = 1 on the stance feet.
    fx, fy, fz = sol.force[:3].T
    assert np.all(fz >= -1e-9) and np.all(np.abs(fx) <= fz + 1e-7) and np.all(np.abs(fy) <= fz + 1e-7)


def test_no_stance_feet_gives_free_fall(dynamics):
    qpos, qvel = _standing_state(dynamics)
    problem = _problem(dynamics, qpos, qvel, [False] * 4)
    sol = qp.solve_frame(problem, dynamics.total_mass)
    np.testing.assert_allclose(sol.force, 0.0, atol=1e-7)
    # Whole-body centre of mass falls at g: J_com qacc (+ J_com_dot qvel = 0 at rest) = -g z.
    com_acc = dynamics.com_jacobian(qpos) @ sol.qacc
    np.testing.assert_allclose(com_acc, [0, 0, -robot.GRAVITY], atol=1e-6)


def test_failures_are_reported_with_the_frame(dynamics):
    qpos, qvel = _standing_state(dynamics)
    problem = _problem(dynamics, qpos, qvel, [True] * 4)
    bad = dataclasses.replace(problem, acc_target=np.full(18, np.nan))
    with pytest.raises(qp.LabelSolveError, match="trot reversed frame 7: non-finite input 'acc_target'"):
        qp.solve_frame(bad, dynamics.total_mass, where="trot reversed frame 7")
    moving = dataclasses.replace(problem, acc_target=np.full(18, 50.0))
    with pytest.raises(qp.LabelSolveError, match="pace forward frame 3: ProxSuite returned PROXQP_MAX_ITER"):
        qp.solve_frame(moving, dynamics.total_mass, where="pace forward frame 3", max_iter=1)


def test_kkt_conditions_checked_independently(dynamics):
    rng = np.random.default_rng(0)
    qpos, _ = _standing_state(dynamics)
    qvel = rng.normal(size=18)
    problem = dataclasses.replace(
        _problem(dynamics, qpos, qvel, [True, False, False, True], weight=1.0),
        acc_target=rng.normal(size=18) * 5,
        force_target=np.tile([300.0, -50.0, 20.0], (4, 1)),  # far outside the friction cone
        tau_target=rng.normal(size=12) * 5,
    )
    sol = qp.solve_frame(problem, dynamics.total_mass)
    data = qp.build_qp(problem, dynamics.total_mass)
    kkt = qp.kkt_residuals(data, sol.z, sol.y, sol.lam)
    assert kkt["stationarity"] < 1e-7 and kkt["equality"] < 1e-8
    assert kkt["bounds"] < 1e-8 and kkt["complementarity"] < 1e-6
    # The force targets lie outside the friction pyramid, so some inequality is active.
    assert np.any(np.abs(sol.lam) > 1e-6)
    # A perturbed point violates stationarity: the check is not vacuous.
    assert qp.kkt_residuals(data, sol.z + 1e-3, sol.y, sol.lam)["stationarity"] > 1e-4


def test_scaled_objective_is_unit_weighted(dynamics):
    qpos, qvel = _standing_state(dynamics)
    data = qp.build_qp(_problem(dynamics, qpos, qvel, [True] * 4, weight=1.0), dynamics.total_mass)
    np.testing.assert_array_equal(data.H, 2.0 * np.eye(42))
    scale = qp.variable_scale(dynamics.total_mass)
    np.testing.assert_allclose(scale[:18], [10] * 3 + [30] * 3 + [80] * 12)
    np.testing.assert_allclose(scale[18:30], dynamics.total_mass * robot.GRAVITY)
    np.testing.assert_allclose(scale[30:], robot.mean_effort_limit())
