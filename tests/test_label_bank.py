"""The label bank of the default set: physics, reflection, variants, files and the device lookup."""

import jax
import numpy as np
import pytest

from omnimimic_jax.core import reflection, robot
from omnimimic_jax.labels import bank, io, qp
from omnimimic_jax.motion import augment
from omnimimic_jax.motion import clip as clip_lib

GAITS = ("trot", "pace", "canter", "pronk")


@pytest.mark.parametrize("gait", GAITS)
def test_forward_seeds_balance_vertical_momentum(gait, default_bank, default_set, dynamics):
    """Over whole strides the mean total vertical foot force equals m g within 5 %."""
    clip = default_set.clips[gait]
    td = clip_lib.touchdowns(clip.contact[:, clip_lib.PHASE_FOOT])
    strides = slice(td[0], td[-1])
    fz = default_bank[gait]["foot_force"][0, strides, :, 2].sum(axis=-1)
    mg = dynamics.total_mass * robot.GRAVITY
    assert fz.mean() / mg == pytest.approx(1.0, abs=0.05)


@pytest.mark.parametrize("gait", GAITS)
def test_every_condition_satisfies_its_own_dynamics(gait, default_bank):
    arrays = default_bank[gait]
    assert arrays["valid"].all()
    assert arrays["dynamics_residual"].max() <= qp.DYNAMICS_TOL
    assert arrays["constraint_violation"].max() <= qp.VIOLATION_TOL
    assert (arrays["solver_status"] == 1).all()
    swing = ~arrays["contact"]
    assert np.abs(arrays["foot_force"][swing]).max() < 1e-6


def test_reflected_labels_satisfy_the_reflected_dynamics(default_bank, default_set, dynamics):
    """Recompute M, h, J in the reflected states here, independently of the bank's own check."""
    arrays = default_bank["canter"]
    _fwd, _rev, refl, rev_refl = augment.four_conditions(default_set.clips["canter"])
    for cond, clip in ((2, refl), (3, rev_refl)):
        for t in range(0, clip.num_frames, 37):
            mass, bias = dynamics.mass_and_bias(clip.qpos[t], clip.qvel[t])
            jac = dynamics.foot_jacobians(clip.qpos[t], offset_world=bank.CONTACT_OFFSET).reshape(12, 18)
            gen = jac.T @ arrays["foot_force"][cond, t].reshape(-1)
            gen[6:] += arrays["tau"][cond, t]
            lhs = mass @ arrays["qacc"][cond, t] + bias - dynamics.passive_force(clip.qvel[t])
            assert np.linalg.norm(lhs - gen) < 1e-4
    np.testing.assert_allclose(
        arrays["foot_force"][2], reflection.reflect_feet_vectors(arrays["foot_force"][0]), atol=1e-12
    )
    np.testing.assert_allclose(arrays["tau"][3], reflection.reflect_joints(arrays["tau"][1]), atol=1e-12)
    np.testing.assert_allclose(
        arrays["load_share"][2], reflection.reflect_feet_scalars(arrays["load_share"][0]), atol=1e-14
    )
    np.testing.assert_array_equal(
        arrays["contact_change"][3], reflection.reflect_feet_scalars(arrays["contact_change"][1])
    )


def test_completion_is_needed_because_damping_breaks_time_reversibility(default_set, dynamics):
    """Naively reversed labels (R2) miss the reversed dynamics by the doubled damping torque."""
    clip = default_set.clips["trot"]
    r2 = bank.build_gait_bank(dynamics, clip, variant="R2")
    r3 = bank.build_gait_bank(dynamics, clip, variant="R3")
    joint_speed = np.abs(clip.qvel[:, 6:]).max()
    assert r3["dynamics_residual"][1].max() <= qp.DYNAMICS_TOL
    # Damping 0.1 N m s/rad flips sign: residual about 2 x 0.1 x |qdot|, far above the 1e-4 bar.
    assert r2["dynamics_residual"][1].max() > 0.1 * joint_speed
    np.testing.assert_allclose(r2["foot_force"][1], r2["foot_force"][0][::-1], atol=0)
    assert r2["valid"].all()  # accepted as they are: that is the R2 ablation
    assert 0.0 < np.abs(r3["foot_force"][1] - r3["foot_force"][0][::-1]).mean() < 5.0
    r1 = bank.build_gait_bank(dynamics, clip, variant="R1")
    assert r1["valid"][[0, 2]].all() and not r1["valid"][[1, 3]].any()
    assert (r1["confidence"][[1, 3]] == 0).all()


def test_derived_events(default_bank, dynamics):
    arrays = default_bank["trot"]
    shares = arrays["load_share"]
    total = shares.sum(axis=-1)
    loaded = arrays["foot_force"][..., 2].sum(-1) > 0.05 * dynamics.total_mass * robot.GRAVITY
    np.testing.assert_allclose(total[loaded], 1.0, atol=1e-9)
    # Impulses only at valid touchdowns, equal to 0.1 s of force after the touchdown.
    c, t, j = np.argwhere(arrays["touchdown_valid"])[0]
    np.testing.assert_allclose(
        arrays["touchdown_impulse"][c, t, j], arrays["foot_force"][c, t : t + 5, j].sum(0) / 50.0
    )
    assert (arrays["contact_change"][arrays["touchdown_valid"]] == 1).all()
    assert np.all((arrays["confidence"] >= 0) & (arrays["confidence"] <= 1))
    # Completed labels' confidence is lower where the reversed kinematics needed larger corrections.
    assert arrays["confidence"][1].mean() < arrays["confidence"][0].mean()


def _meta(dynamics, set_fingerprint, gait="trot"):
    return io.bank_metadata(gait, "trot_pace_canter_pronk", set_fingerprint, dynamics.model_hash())


def test_files_round_trip_and_refuse_other_inputs(tmp_path, default_bank, default_set, dynamics):
    fp = default_set.motion_set.fingerprint()
    for g in GAITS:
        io.write_bank(io.bank_path(tmp_path, g), default_bank[g], _meta(dynamics, fp, g))
    assert not list(tmp_path.glob("*.tmp"))
    data = io.read_bank(tmp_path / "trot.npz", dynamics.model_hash(), fp)
    np.testing.assert_array_equal(data["foot_force"], default_bank["trot"]["foot_force"])
    assert data["foot_force"].dtype == np.float64 and str(data["variant"]) == "R3"
    with pytest.raises(io.LabelBankError, match="built from a robot model with SHA-256"):
        io.read_bank(tmp_path / "trot.npz", model_hash="0" * 64)
    with pytest.raises(
        io.LabelBankError, match="built from motion set 'trot_pace_canter_pronk' with another"
    ):
        io.read_bank(tmp_path / "trot.npz", motion_set_fingerprint="abc")
    with pytest.raises(io.LabelBankError, match="no label bank here; build it with `make labels`"):
        io.read_bank(tmp_path / "gallop.npz")
    broken = {k: v for k, v in default_bank["trot"].items() if k != "tau"}
    with pytest.raises(io.LabelBankError, match=r"refusing to write a bank without \['tau'\]"):
        io.write_bank(tmp_path / "bad.npz", broken, _meta(dynamics, fp))
    np.savez(tmp_path / "bad.npz", **broken, **_meta(dynamics, fp))
    with pytest.raises(io.LabelBankError, match="field 'tau' is missing"):
        io.read_bank(tmp_path / "bad.npz")
    wrong = dict(default_bank["trot"], tau=default_bank["trot"]["tau"][:, :-1])
    np.savez(tmp_path / "bad.npz", **wrong, **_meta(dynamics, fp))
    with pytest.raises(
        io.LabelBankError, match=r"field 'tau' has shape \(4, 399, 12\), expected \(4, 400, 12\)"
    ):
        io.read_bank(tmp_path / "bad.npz")

    device = io.load_device_bank(GAITS, tmp_path, dynamics.model_hash(), fp)
    assert (
        device.frames.foot_force.shape == (4, 4, 411, 4, 3) and device.frames.foot_force.dtype == np.float32
    )
    np.testing.assert_array_equal(np.asarray(device.num_frames), [400, 400, 411, 400])
    assert not np.asarray(device.frames.valid)[0, :, 400:].any()  # trot padded past its 400 frames

    lookup = jax.jit(io.lookup)
    frame = lookup(device, 2, 1, 123)  # canter, reversed, frame 123
    np.testing.assert_allclose(
        np.asarray(frame.foot_force), default_bank["canter"]["foot_force"][1, 123], rtol=1e-6, atol=1e-4
    )
    assert int(frame.source_frame) == 411 - 1 - 123
    last = lookup(device, 0, 0, 10_000)  # clipped to trot's last frame
    np.testing.assert_allclose(
        np.asarray(last.tau), default_bank["trot"]["tau"][0, 399], rtol=1e-6, atol=1e-5
    )


def test_label_differences_pool_the_components_on_backward_stance_feet():
    """R2-vs-R3 label differences by hand: 2 frames, yaw 0 (heading = world), stance on feet 0 and 1,
    one touchdown valid in both banks; the forward conditions (0, 2) differ wildly and must not count."""
    from omnimimic_jax.labels.bank_agreement import label_differences

    c, n = 4, 2
    qpos = np.zeros((c, n, 19))
    qpos[..., 3] = 1.0  # identity orientation (w, x, y, z)
    contact = np.zeros((c, n, 4), bool)
    contact[..., :2] = True
    a = {
        "qpos": qpos,
        "valid": np.ones((c, n), bool),
        "contact": contact,
        "foot_force": np.zeros((c, n, 4, 3)),
        "load_share": np.full((c, n, 4), 0.25),
        "touchdown_valid": np.zeros((c, n, 4), bool),
        "touchdown_impulse": np.zeros((c, n, 4, 3)),
    }
    b = {k: np.array(v, copy=True) for k, v in a.items()}
    b["foot_force"][..., 0] = 3.0  # +3 N along x on every foot
    b["foot_force"][[0, 2]] = 1e3
    b["load_share"][..., :2] = [0.35, 0.15]  # stance feet off by 0.1; the swing feet are not scored
    b["load_share"][..., 2:] = 0.9
    a["touchdown_valid"][:, 0, 0] = True
    b["touchdown_valid"][:, 0, 0] = True
    b["touchdown_impulse"][:, 0, 0] = [0.0, 0.3, 0.4]  # |.| = 0.5 N s
    b["touchdown_impulse"][[0, 2]] = 9.0
    d = label_differences(a, b)
    # x, y, z pooled as samples: sqrt(mean(9, 0, 0)) = sqrt(3) N and sqrt(0.25 / 3) N s, not 3 and 0.5.
    assert d["force_rmse"] == pytest.approx(np.sqrt(3.0))
    assert d["load_rmse"] == pytest.approx(0.1)
    assert d["td_rmse"] == pytest.approx(np.sqrt(0.25 / 3.0))
