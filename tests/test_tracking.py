"""Tracked forward labels: frame selection, the rollout recorder (shapes, units, a standing robot's forces),
validity of tracked forward labels in the bank, the tracking experiments end to end (tiny, CPU) and the
report's arithmetic."""

import dataclasses
import json

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from experiments import configs, make_labels, record_tracking, tracking_report, train
from omnimimic_jax.core import frames, robot
from omnimimic_jax.env import go2
from omnimimic_jax.env.config import evaluation_config
from omnimimic_jax.env.state import Reference
from omnimimic_jax.evaluation.rollout import rollout
from omnimimic_jax.experiment import run as run_lib
from omnimimic_jax.experiment.config import ConfigError
from omnimimic_jax.labels import bank as label_bank
from omnimimic_jax.labels import io as label_io
from omnimimic_jax.tracking import report as tracking_report_lib
from omnimimic_jax.tracking import tracked_seeds


def test_select_frames_takes_the_latest_settled_live_start():
    starts = np.array([0, 4, 8])
    t, k, n = 12, 3, 12
    frame = starts[None, :] + np.arange(t)[:, None]
    done = np.zeros((t, k))
    # The rollout started at 4 ends at its step 3 (frame 7): that step's record is the next episode's
    # reset state, so frame 7 is not measured from it.
    done[3, 1] = 1.0
    records = {"frame": frame, "done": done, "value": frame * 10 + np.arange(k)[None, :]}
    out, used = tracked_seeds.select_frames(records, starts, n, settle=2)
    # Frames 0-5: only start 0 is settled (start 4 needs frame >= 6); frame 6: start 4; frames 7-9:
    # start 4 has ended, start 8 is unsettled -> start 0; frames 10-11: start 8.
    np.testing.assert_array_equal(used, [0, 0, 0, 0, 0, 0, 4, 0, 0, 0, 8, 8])
    np.testing.assert_array_equal(out["value"], np.arange(n) * 10 + np.array([0] * 6 + [1, 0, 0, 0, 2, 2]))
    done[:, 0] = 0
    done[2, 0] = 1.0  # start 0 ends at frame 2: frames 2, 3 and 7 have no live rollout
    with pytest.raises(RuntimeError, match=r"fell before frames \[2, 3, 7\] \(3 of 12\)"):
        tracked_seeds.select_frames(records, starts, n, settle=2)


def _recording_env(trot_env, start=None):
    config = dataclasses.replace(evaluation_config(trot_env["config"], start), step_mean_foot_force=True)
    return go2.Go2Env(config, trot_env["tables"])


def test_recorder_shapes_units_and_a_standing_robot_carries_its_weight(trot_env):
    """From a standing start with zero actions (the PD holds the default pose), after 1.5 s the recorded
    vertical forces add up to m g within 2 % and the robot stays put; every array has the bank's shape."""
    env = _recording_env(trot_env, start="standing")
    n = 2
    refs = Reference(
        gait=jnp.zeros(n, jnp.int32), condition=jnp.zeros(n, jnp.int32), frame=jnp.zeros(n, jnp.int32)
    )
    rec = rollout(
        env,
        lambda obs: jnp.zeros((obs.shape[0], 12)),
        refs,
        jnp.zeros((n, 3)),
        75,
        record=tracked_seeds.tracking_record,
    )
    rec = jax.device_get(rec)
    shapes = {
        "qpos": (19,),
        "qvel": (18,),
        "qacc": (18,),
        "tau": (12,),
        "force": (4, 3),
        "force_heading": (4, 3),
        "contact": (4,),
        "jacobian_heading": (4, 3, 12),
        "tracking_rmse": (),
    }
    for key, shape in shapes.items():
        assert rec[key].shape == (75, n, *shape), key
        assert np.all(np.isfinite(rec[key])), key
    mg = env.total_mass * robot.GRAVITY
    total_fz = rec["force"][-1, :, :, 2].sum(-1)
    np.testing.assert_allclose(total_fz, mg, rtol=0.02)
    assert np.all(rec["contact"][-1] == 1.0) and np.all(rec["done"] == 0)
    # Nearly at rest (the PD still creeps: joints settle at ~0.6 rad/s^2 after 1.5 s), and the joint
    # torques are the gravity-holding torques (< 10 N m).
    assert np.abs(rec["qacc"][-1]).max() < 1.0 and np.abs(rec["qacc"][-1, :, :3]).max() < 0.2
    assert np.abs(rec["tau"][-1]).max() < 10.0
    # A standing frame's heading-frame forces equal the world ones up to the yaw (zero here).
    np.testing.assert_allclose(rec["force_heading"][-1, :, :, 2], rec["force"][-1, :, :, 2], atol=1e-3)
    # The training env keeps only the step-end force: recording in it is refused.
    with pytest.raises(ValueError, match="recording_config"):
        rollout(
            trot_env["env"],
            lambda obs: jnp.zeros((obs.shape[0], 12)),
            refs,
            jnp.zeros((n, 3)),
            1,
            record=tracked_seeds.tracking_record,
        )


def test_recorded_forces_are_the_steps_impulse(trot_env):
    """The recorded foot forces are each control step's contact impulse / dt: with them the robot's
    linear momentum P = (M(q) qdot)[:3] (MuJoCo's free joint: world-frame translation) obeys
    P' - P = dt (sum_j f_j - m g e_z). Zero actions from four reference frames, 15 steps each (landings
    and stumbles): the median vertical residual is below 0.005 N s (0.2 % of m g dt = 2.95 N s) and a
    tenth of the step-end sample's (which misses touchdowns inside the step). The largest residuals
    (up to 0.8 N s at a landing with fast joints) are the Euler step's discretization of P, not forces."""
    env = _recording_env(trot_env)

    def record(env, state, nxt):
        out = tracked_seeds.tracking_record(env, state, nxt)
        return {
            **out,
            "force_end": nxt.foot_force,
            "qpos_before": state.data.qpos,
            "qvel_before": state.data.qvel,
            "impulse_before": state.impulse_accum,
            "impulse": nxt.impulse_accum,
            "timer_before": state.impulse_timer,
            "window_start": env.tables.touchdown_valid[state.ref.gait, state.ref.condition, state.ref.frame],
            "yaw": frames.quat_yaw(nxt.data.qpos[:, 3:7]),
        }

    n = 4
    refs = Reference(
        gait=jnp.zeros(n, jnp.int32), condition=jnp.zeros(n, jnp.int32), frame=jnp.array([0, 50, 100, 150])
    )
    rec = jax.device_get(
        rollout(env, lambda obs: jnp.zeros((obs.shape[0], 12)), refs, jnp.zeros((n, 3)), 16, record=record)
    )
    assert not rec["done"].any()
    model, data = env.mj_model, mujoco.MjData(env.mj_model)

    def momentum(qpos, qvel):
        data.qpos[:], data.qvel[:] = qpos, qvel
        mujoco.mj_forward(model, data)
        out = np.zeros(model.nv)
        mujoco.mj_mulM(model, data, out, qvel)
        return out[:3]

    dt, weight = env.config.control_dt, env.total_mass * robot.GRAVITY
    residual = {"force": [], "force_end": []}
    for k in range(n):
        for t in range(1, 16):
            change = momentum(rec["qpos"][t, k], rec["qvel"][t, k])
            change -= momentum(rec["qpos_before"][t, k], rec["qvel_before"][t, k])
            for key, values in residual.items():
                values.append(change[2] + weight * dt - rec[key][t, k, :, 2].sum() * dt)
    median = {key: float(np.median(np.abs(values))) for key, values in residual.items()}
    assert median["force"] < 0.005 and median["force_end"] > 10 * median["force"], median
    # The touchdown impulse (the TD metric's, the physics reward's) adds up these forces: a window starts
    # at f dt and adds f dt per step while open (heading frame of the robot after the step).
    start = rec["window_start"][..., None] > 0.5
    open_ = rec["timer_before"][..., None] > 0
    step_end_heading = frames.world_to_heading(rec["force_end"], rec["yaw"][..., None])
    for force_heading, expect_equal in ((rec["force_heading"], True), (step_end_heading, False)):
        f_dt = force_heading * dt
        expected = np.where(start, f_dt, rec["impulse_before"] + f_dt * open_)
        assert start.any() and np.allclose(rec["impulse"], expected, atol=1e-4) == expect_equal


def test_tracked_forward_labels_are_valid_when_finite(default_set, default_bank, dynamics):
    """Measured forces need not solve Eq. 1 at the reference states: a tracked seed is valid when finite,
    while the same numbers as inverse-dynamics seeds fail the dynamics check."""
    clip, ref = default_set.clips["pronk"], default_bank["pronk"]
    n = clip.num_frames
    force = ref["foot_force"][0] + np.array([0.0, 0.0, 3.0]) * ref["contact"][0][..., None]
    common = {"qacc": ref["qacc"][0], "force": force, "tau": ref["tau"][0], "tracking_rmse": np.full(n, 0.02)}
    common |= {"solve_time_s": np.zeros(n), "iterations": np.zeros(n, dtype=np.int32)}
    tracked = label_bank.build_gait_bank(
        dynamics, clip, label_bank.ForwardSeeds(**common, source="tracked"), "R2"
    )
    as_id = label_bank.build_gait_bank(
        dynamics, clip, label_bank.ForwardSeeds(**common, source="inverse_dynamics"), "R2"
    )
    assert tracked["valid"][0].all() and tracked["valid"][2].all()
    stance = ref["contact"][0].any(-1)
    assert not as_id["valid"][0][stance].any()  # 3 N per stance foot breaks the dynamics residual
    assert (
        tracked["dynamics_residual"][0][stance].min() > label_bank.label_qp.DYNAMICS_TOL
    )  # kept as a diagnostic


def test_tracking_experiment_trains_and_records_on_the_cpu(tmp_path, bank_dir, capsys):
    cfg = configs.get("tracking_trot")
    assert cfg.env.reference_observation and cfg.env.gaits == ("trot",) and cfg.learner.actor == "dense"
    with pytest.raises(ValueError, match=r"tracking policies use learner\.actor = 'dense'"):
        run_lib._new_trainer(
            dataclasses.replace(
                cfg, bank_dir=str(bank_dir), learner=configs.get("trot_pace_canter_pronk").learner
            )
        )
    args = ["tracking_trot", "--num-envs", "4", "--iterations", "1", "--bank", str(bank_dir)]
    train.main([*args, "--runs-dir", str(tmp_path / "runs")])
    (run,) = (tmp_path / "runs" / "tracking_trot").iterdir()
    desc = json.loads((run / "policy" / "policy.json").read_text())
    assert desc["observation"]["size"] == 49 + 46 + 1
    out = tmp_path / "seeds"
    # An untrained policy stumbles within tens of frames: 80 starts, 5 frames apart, still cover the clip.
    record_tracking.main([str(run), "--out", str(out), "--starts", "80", "--settle", "0"])
    assert "trot:" in capsys.readouterr().out
    with np.load(out / "trot.npz") as npz:
        assert npz["force"].shape == (400, 4, 3) and npz["tau"].shape == (400, 12)
        assert str(npz["meta_policy_iteration"]) == "1"
        assert str(npz["meta_policy_budget"]) == "1 iterations x 4 envs"
        assert np.all(npz["start_frame"] <= np.arange(400))  # each frame measured by an earlier start
    read = make_labels.read_tracked_seeds(out / "trot.npz", 400)  # the bank's reader accepts the file
    assert read.source == "tracked" and np.all(read.tracking_rmse >= 0)


def test_report_arithmetic_on_hand_made_banks(tmp_path, default_bank, default_set, dynamics):
    ref = default_bank["trot"]
    id_arrays = dict(ref)
    tracked = {k: np.array(v, copy=True) for k, v in ref.items()}
    tracked["foot_force"][0, ..., 2] += 2.0  # forward: +2 N in z on every foot and frame
    tracked["tau"][0] += 0.5
    tracked["foot_force"][1, ..., 0] += 1.0  # backward: +1 N along x
    tracked["load_share"][1] += 0.01
    tracked["touchdown_impulse"][1, ..., 1] -= 0.1
    # Reversed accelerations: none corrected in the ID bank; in the tracked one the base's x by
    # 10 m/s^2 * 0.5 sqrt(6) (scaled RMS over the base's 6: e_base = 0.5 -> factor e^-1) and every joint
    # by 80 rad/s^2 * 0.25 (e_joint = 0.25 -> factor e^-1).
    id_arrays["qacc"] = np.array(ref["qacc"], copy=True)
    id_arrays["qacc"][1] = ref["qacc_kinematic"][1]
    tracked["qacc"][1] = ref["qacc_kinematic"][1]
    tracked["qacc"][1, :, 0] += 10.0 * 0.5 * np.sqrt(6.0)
    tracked["qacc"][1, :, 6:] += 80.0 * 0.25
    meta = label_io.bank_metadata(
        "trot", "trot_pace_canter_pronk", default_set.motion_set.fingerprint(), dynamics.model_hash()
    )
    for name, arrays, source in (("id", id_arrays, "inverse_dynamics"), ("tr", tracked, "tracked")):
        label_io.write_bank(
            label_io.bank_path(tmp_path / name, "trot"), arrays, meta | {"seed_source": source}
        )
    seed_dir = tmp_path / "seeds"
    tracked_seeds.write_seeds(
        seed_dir, "trot", {"tracking_rmse": np.linspace(0.0, 0.2, 400)}, {"policy": "x"}
    )
    # A tracking run of 20 iterations: rewards i / 100, 2 failures in 96 env steps from iteration 11 on.
    run = tmp_path / "run"
    run.mkdir()
    (run / "config.json").write_text(json.dumps(configs.to_dict(configs.get("tracking_trot"))))
    rows = [
        {
            "iteration": i,
            "env_steps": 96,
            "terminations": 2 * (i > 10),
            "style_reward": i / 100,
            "task_reward": -i / 100,
            "lin_vel_error": 0.0,
            "yaw_rate_error": 0.0,
            "action_std": 1.0,
            "style/joint_imitation": i / 200,
        }
        for i in range(1, 21)
    ]
    (run / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    args = ["--seed-dir", str(seed_dir), "--id-bank", str(tmp_path / "id"), "--tracked-bank"]
    report = tracking_report.main([*args, str(tmp_path / "tr"), "--gaits", "trot", "--runs", str(run)])
    r = report["gaits"]["trot"]
    assert r["tracking_rmse"]["mean"] == pytest.approx(0.1) and r["tracking_rmse"]["max"] == pytest.approx(
        0.2
    )
    # Force and TD pool x, y, z as samples: an error on one axis only is divided by sqrt(3).
    assert r["forward"]["force_rmse_N"] == pytest.approx(2.0 / np.sqrt(3.0))
    assert r["forward"]["torque_rmse_Nm"] == pytest.approx(0.5)
    assert r["backward"]["force_rmse_N"] == pytest.approx(1.0 / np.sqrt(3.0))
    assert r["backward"]["load_rmse"] == pytest.approx(0.01)
    assert r["backward"]["td_rmse_Ns"] == pytest.approx(0.1 / np.sqrt(3.0))
    factors = r["backward"]["confidence_factors"]
    assert factors["inverse_dynamics"] == pytest.approx({"base": 1.0, "joint": 1.0})
    assert factors["tracked"] == pytest.approx({"base": np.exp(-1.0), "joint": np.exp(-1.0)})
    text = (seed_dir / "tracking_report.md").read_text()
    assert "| trot | 0.1000 / 0.2000 | 1.15 | 0.500 |" in text
    assert "| 1.000, 0.368 | 1.000, 0.368 |" in text
    assert r["seeds_from"] == {"policy": "x"} and "- trot: x (iteration ? of ?" in text
    # The last tenth (iterations 19 and 20) of the run's curves, and its plot.
    t = report["training"]["trot"]
    assert (t["iterations"], t["last"], t["run"]) == (20, 2, str(run))
    assert t["style_reward"] == pytest.approx(0.195) and t["style/joint_imitation"] == pytest.approx(0.0975)
    assert "| trot | 20 | 0.1950 | 0.0975 | -0.1950 |" in text
    curves = tracking_report_lib.training_curves(rows)
    np.testing.assert_allclose(curves["failures_per_100_steps"][[9, 10]], [0.0, 200 / 96])
    assert (seed_dir / "tracking_curves.png").stat().st_size > 10_000
    (run / "config.json").write_text(json.dumps(configs.to_dict(configs.get("trot_pace_canter_pronk"))))
    with pytest.raises(
        ConfigError, match=r"env\.gaits = \['trot', 'pace', 'canter', 'pronk'\]; expected one"
    ):
        tracking_report_lib.run_gait(run)
