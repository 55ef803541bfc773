"""The MJX environment on the CPU with 4 envs: shapes, long rollouts, resets, contact forces, symmetry."""

import itertools

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from omnimimic_jax.core import reflection, robot
from omnimimic_jax.env import go2


def _rollout(trot_env, steps, key=0, action_scale=0.3):
    state = trot_env["reset"](trot_env["params"], jax.random.split(jax.random.PRNGKey(key), 4))
    rng = np.random.default_rng(key)
    history = []
    for _ in range(steps):
        action = jnp.asarray(rng.uniform(-1, 1, (4, 12)) * action_scale, dtype=jnp.float32)
        state = trot_env["step"](trot_env["params"], state, action)
        history.append(state)
    return state, history


def test_shapes_and_200_steps_without_nan(trot_env):
    state, history = _rollout(trot_env, 200)
    assert state.obs.shape == (4, trot_env["env"].actor_obs_size) == (4, 49)
    assert state.critic_obs.shape == (4, go2.CRITIC_OBS_SIZE)
    assert state.reward.shape == (4, 2)
    for s in history:
        for leaf in (s.obs, s.critic_obs, s.reward, s.data.qpos, s.data.qvel):
            assert np.all(np.isfinite(np.asarray(leaf)))
    assert sum(float(s.nonfinite.sum()) for s in history) == 0.0
    # The actor observation's last 4 entries are the trot one-hot (GAITS order: trot first).
    np.testing.assert_array_equal(np.asarray(state.obs[:, -4:]), np.tile([1, 0, 0, 0], (4, 1)))
    # Time-outs and terminations are kept apart, and both end episodes.
    dones = np.stack([np.asarray(s.done) for s in history])
    term = np.stack([np.asarray(s.terminated) for s in history])
    trunc = np.stack([np.asarray(s.truncated) for s in history])
    np.testing.assert_array_equal(dones, np.maximum(term, trunc))
    assert not np.any(term * trunc)
    assert dones.sum() > 0
    # After every done the env starts a new episode.
    steps = np.stack([np.asarray(s.episode_step) for s in history])
    assert np.all(steps[dones > 0] == 0) and np.all(steps[dones == 0] > 0)


def test_reference_frames_advance_once_per_step(trot_env):
    state = trot_env["reset"](trot_env["params"], jax.random.split(jax.random.PRNGKey(5), 4))
    nxt = trot_env["step"](trot_env["params"], state, jnp.zeros((4, 12)))
    cont = np.asarray(nxt.done) == 0
    np.testing.assert_array_equal(np.asarray(nxt.ref.frame)[cont], np.asarray(state.ref.frame)[cont] + 1)
    np.testing.assert_array_equal(np.asarray(nxt.ref.condition)[cont], np.asarray(state.ref.condition)[cont])


def test_motion_transitions_chain_and_match_the_reference_at_a_reset(trot_env):
    """AMP's (s, s') of consecutive steps chain (s' of step t is s of step t+1 within an episode), and
    the first step's s of a reference start is the reference frame's features (the bank's foot points
    and the MJX feet agree; the joint noise is the only difference)."""
    from omnimimic_jax.core.observation import motion_features

    state, history = _rollout(trot_env, 30, key=3)
    for prev, nxt in itertools.pairwise(history):
        cont = np.asarray(prev.done) == 0
        np.testing.assert_allclose(
            np.asarray(nxt.motion_transition[:, 0])[cont],
            np.asarray(prev.motion_transition[:, 1])[cont],
            atol=1e-5,
        )
    tables = trot_env["tables"]
    state = trot_env["reset"](trot_env["params"], jax.random.split(jax.random.PRNGKey(11), 4))
    nxt = trot_env["step"](trot_env["params"], state, jnp.zeros((4, 12)))
    g, c, f = (np.asarray(x) for x in (state.ref.gait, state.ref.condition, state.ref.frame))
    ref = np.asarray(
        motion_features(
            tables.qpos[g, c, f], tables.qvel[g, c, f], tables.feet_heading[g, c, f].reshape(4, 12)
        )
    )
    got = np.asarray(nxt.motion_transition[:, 0])
    noise = trot_env["env"].config.episode.joint_noise
    np.testing.assert_allclose(got[:, :12], ref[:, :12], atol=noise + 1e-6)  # joints: the reset noise
    np.testing.assert_allclose(got[:, 12:34], ref[:, 12:34], atol=1e-4)  # velocities, height, gravity
    np.testing.assert_allclose(got[:, 34:], ref[:, 34:], atol=0.02)  # feet move with the noisy joints


def test_reset_balances_conditions_within_progress_bins(trot_env):
    env, tables = trot_env["env"], trot_env["tables"]
    refs = jax.vmap(lambda k: env._sample_reference(env.config, tables, k))(
        jax.random.split(jax.random.PRNGKey(7), 16_000)
    )
    cond, frame = np.asarray(refs.condition), np.asarray(refs.frame)
    assert np.all(frame < 399)  # at least one frame left to follow
    phase = np.asarray(tables.phase)[0, cond, frame]
    bins = np.minimum((phase * env.config.episode.phase_bins).astype(int), env.config.episode.phase_bins - 1)
    for b in range(env.config.episode.phase_bins):
        in_bin = bins == b
        assert in_bin.mean() == pytest.approx(1 / 8, abs=0.015)  # bins equally likely
        for c in range(4):
            assert np.mean(cond[in_bin] == c) == pytest.approx(0.25, abs=0.04)  # conditions balanced


def test_nonfinite_env_resets_alone(trot_env):
    state = trot_env["reset"](trot_env["params"], jax.random.split(jax.random.PRNGKey(9), 4))
    bad = state.replace(data=state.data.replace(qvel=state.data.qvel.at[0, 3].set(jnp.nan)))
    clean = trot_env["step"](trot_env["params"], state, jnp.zeros((4, 12)))
    out = trot_env["step"](trot_env["params"], bad, jnp.zeros((4, 12)))
    assert float(out.nonfinite[0]) == 1.0 and float(out.done[0]) == 1.0
    assert np.all(np.isfinite(np.asarray(out.data.qpos))) and np.all(np.isfinite(np.asarray(out.reward)))
    assert float(out.reward[0].sum()) == 0.0 and int(out.episode_step[0]) == 0
    np.testing.assert_array_equal(np.asarray(out.nonfinite[1:]), 0.0)
    np.testing.assert_allclose(np.asarray(out.data.qpos[1:]), np.asarray(clean.data.qpos[1:]))


def _decode_pyramid(pyramid, mu):
    """MuJoCo's pyramidal decode for condim 3 (``mju_decodePyramid``): normal = the sum of the four
    edge forces, tangent_i = mu_i (p_2i - p_2i+1); written out here as an independent reference."""
    pyramid = np.asarray(pyramid, np.float64)
    return np.array([pyramid.sum(), mu[0] * (pyramid[0] - pyramid[1]), mu[1] * (pyramid[2] - pyramid[3])])


def test_pyramid_reference_matches_mj_contact_force():
    """The reference decode equals MuJoCo C's mj_contactForce on native data (a robot settled on the
    floor, every foot in contact)."""
    m = mujoco.MjModel.from_xml_path(str(robot.SCENE_XML))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)  # the standing keyframe, dropped from 0.27 m
    d.qpos[2] = 0.27
    for _ in range(200):
        mujoco.mj_step(m, d)
    assert m.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL and d.ncon == 4
    total = np.zeros(3)
    for i in range(d.ncon):
        c = d.contact[i]
        result = np.zeros(6)
        mujoco.mj_contactForce(m, d, i, result)
        mine = _decode_pyramid(d.efc_force[c.efc_address : c.efc_address + 4], c.friction[:2])
        np.testing.assert_allclose(mine, result[:3], rtol=1e-12, atol=1e-9)
        total += result[:3] @ c.frame.reshape(3, 3)
    weight = m.body_subtreemass[0] * -m.opt.gravity[2]
    np.testing.assert_allclose(total[2], weight, rtol=0.02)  # settled: the floor carries the weight


def test_foot_forces_match_the_decoded_constraint_forces(trot_env):
    """MJX contact forces on the feet: the right slot per foot, decoded from the pyramidal constraint
    forces and rotated to the world with the contact frame (force on the foot, z up).

    The reference decodes MJX's own ``efc_force`` with the formula checked against MuJoCo C above. An
    earlier version compared with mj_contactForce on ``mjx.get_data``'s converted data (mujoco-mjx
    3.17.0 on MuJoCo 4.0.1): over 960 random-action states, 154 foot forces had a normal force off by
    up to 1 N (once by -3.7e7 N) although the converted efc rows printed equal to MJX's, and the same
    state converted again in a fresh process agreed, so that conversion is not a usable reference."""
    env = trot_env["env"]
    state, history = _rollout(trot_env, 15, key=3)
    checked = 0
    for s in history[5:]:
        for e in range(4):
            single = jax.tree.map(lambda x, e=e: x[e], s.data)
            model = env._domain_model(jax.tree.map(lambda x, e=e: x[e], trot_env["params"].domain))
            ours = np.asarray(env.foot_forces(model, single))
            contact = single._impl.contact
            efc_force = np.asarray(single._impl.efc_force)
            for foot, slot in enumerate(env.contact_slot):
                slot = int(slot)
                assert int(contact.geom[slot][1]) == env.foot_geoms[foot]
                adr = int(contact.efc_address[slot])
                if adr < 0:
                    np.testing.assert_array_equal(ours[foot], 0.0)
                    continue
                local = _decode_pyramid(efc_force[adr : adr + 4], np.asarray(contact.friction[slot]))
                world = local @ np.asarray(contact.frame[slot], np.float64)
                np.testing.assert_allclose(ours[foot], world, rtol=1e-5, atol=1e-4)
                checked += world[2] > 1.0
            np.testing.assert_allclose(ours, np.asarray(s.foot_force[e]), atol=1e-3)
    assert checked > 10  # feet were in contact
    assert np.all(np.asarray(state.foot_force)[..., 2] >= -1e-4)  # the floor only pushes


def test_mirror_symmetry_of_the_physics(trot_env):
    """Stepping the reflected state with the reflected action gives the reflected next state."""
    env = trot_env["env"]
    tables = trot_env["tables"]
    qpos = tables.qpos[0, 0, 50]
    qvel = tables.qvel[0, 0, 50]
    action = jnp.asarray(np.random.default_rng(0).uniform(-0.5, 0.5, 12), dtype=jnp.float32)
    simulate = jax.jit(
        lambda qp, qv, a: env.simulate(
            env.model,
            env._data0.replace(qpos=qp, qvel=qv),
            env.default_pose + 0.25 * a,
            20.0,
            0.5,
            jnp.zeros(12),
            0.0,
            jnp.zeros(12),
            jnp.zeros(12),
        )[0]
    )
    out = simulate(qpos, qvel, action)
    mirrored = simulate(
        reflection.reflect_qpos(qpos), reflection.reflect_qvel(qvel), reflection.reflect_joints(action)
    )
    np.testing.assert_allclose(
        np.asarray(mirrored.qpos), np.asarray(reflection.reflect_qpos(out.qpos)), atol=2e-5
    )
    np.testing.assert_allclose(
        np.asarray(mirrored.qvel), np.asarray(reflection.reflect_qvel(out.qvel)), atol=2e-3
    )
    assert float(jnp.abs(out.qvel - qvel).max()) > 0.1  # the state did move


def test_env_and_bank_loading_need_no_pinocchio():
    """The GPU machine has no Pinocchio or ProxSuite: the training stack must not import them."""
    import subprocess
    import sys

    code = (
        "import sys; import omnimimic_jax.env.go2, omnimimic_jax.env.batch, omnimimic_jax.labels.io; "
        "print('pinocchio' in sys.modules, 'proxsuite' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip().splitlines()[-1] == "False False"


def test_the_guidance_command_gate_scales_the_prior_by_command_compatibility(trot_env):
    """GuidanceConfig.command_gate = 1: the guidance torque's scale is d_t x g_cmd (a lateral command far
    from the reference's gets little guidance); 0 (the paper): d_t whatever the command."""
    import dataclasses

    from omnimimic_jax.env import guidance, schedules
    from omnimimic_jax.env.state import Progress

    env, tables = trot_env["env"], trot_env["tables"]
    state = trot_env["reset"](trot_env["params"], jax.random.split(jax.random.PRNGKey(7), 4))
    one = jax.tree.map(lambda x: x[0], state)
    ref_command = tables.command[one.ref.gait, one.ref.condition, one.ref.frame]
    progress = Progress.at(iteration=jnp.asarray(100), control_steps=jnp.asarray(2400.0))

    @jax.jit
    def scale(command, gate):
        cfg = dataclasses.replace(
            env.config, guidance=dataclasses.replace(env.config.guidance, command_gate=gate)
        )
        s = one.replace(command=command)
        sched = schedules.at(cfg, progress)
        guide = env._guidance(cfg, tables, env.model, s.data, s, 0.0, sched)
        return guide.d_t, guide.g_cmd, sched.d_t

    d_paper, _, d_t = scale(ref_command, 0.0)
    assert float(d_t) == pytest.approx(0.998**24, rel=1e-6)
    assert float(d_paper) == pytest.approx(float(d_t), rel=1e-6)
    sideways = ref_command + jnp.array([0.0, 1.5, 0.0])
    d_side_paper, _, _ = scale(sideways, 0.0)
    d_side, g_cmd, _ = scale(sideways, 1.0)
    assert float(d_side_paper) == pytest.approx(float(d_t), rel=1e-6)
    assert float(g_cmd) == pytest.approx(np.exp(-(3.0**2) / 3.0), rel=1e-5)  # (1.5 / 0.5)^2 over 3 axes
    assert float(d_side) == pytest.approx(float(d_t) * float(g_cmd), rel=1e-5)
    d_matched, g_one, _ = scale(ref_command, 1.0)
    assert float(g_one) == pytest.approx(1.0) and float(d_matched) == pytest.approx(float(d_t), rel=1e-6)
    assert float(guidance.command_weight(g_cmd, 0.0)) == 1.0


def test_each_gait_and_clip_direction_draws_its_commands_at_its_own_expansion(trot_env):
    """DOCE's p of a command draw is its gait's and clip direction's (Progress.expansion): a forward clip
    whose count is 0 gets its reference's command (p = 0), the time-reversed one at count I_c gets a
    full-box draw (p = 1); by default both counts are the iteration."""
    from omnimimic_jax.env import doce, schedules
    from omnimimic_jax.env.go2 import condition_signs
    from omnimimic_jax.env.state import Progress

    env, tables = trot_env["env"], trot_env["tables"]
    state = trot_env["reset"](trot_env["params"], jax.random.split(jax.random.PRNGKey(3), 4))
    ref = jax.tree.map(lambda x: x[0], state.ref)
    i_c = env.config.command.curriculum_iterations
    counts = jnp.zeros((4, 2)).at[:, 1].set(i_c)
    sched = schedules.at(env.config, Progress.at(500.0, 12_000.0, counts))
    key = jax.random.PRNGKey(11)
    for condition in range(4):
        r = ref.replace(condition=jnp.asarray(condition))
        drawn = np.asarray(env._draw_command(env.config, tables, key, r, sched))
        s_x, s_r = (int(x) for x in np.asarray(condition_signs(condition)))
        c_ref = tables.command[r.gait, r.condition, r.frame]
        p = 0.0 if s_x > 0 else 1.0
        expected = np.asarray(doce.doce_command(key, c_ref, s_x, s_r, p, env.config.command.c_max))
        if np.linalg.norm(expected[:2]) < env.config.command.stand_threshold:
            expected[:2] = 0.0
        np.testing.assert_allclose(drawn, expected, rtol=1e-6, atol=1e-7)
        if s_x > 0:  # p = 0: the reference's own command
            np.testing.assert_allclose(drawn, np.asarray(c_ref), atol=1e-6)
