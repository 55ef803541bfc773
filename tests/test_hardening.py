"""Bad input gets one clear error that names the file and the field, and nothing is lost (#45).

One test per probe of the hardening issue (a failed start then ``--continue``, an explicit motion
directory that is wrong, damaged label banks, checkpoints and portable states, malformed ``policy.json``
fields, out-of-range ``play`` options), a fuzz list of malformed exports, banks and CSV files, and the
entry points' one-line ``error:`` output with exit status 1.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from experiments import configs, inspect_labels, make_labels, play, train
from omnimimic_jax.core import robot
from omnimimic_jax.core.errors import InputError
from omnimimic_jax.experiment import progress
from omnimimic_jax.experiment import run as run_lib
from omnimimic_jax.labels import io as label_io
from omnimimic_jax.learn import checkpoint
from omnimimic_jax.motion import csv_format, sources
from omnimimic_jax.policy import export_format

REPO = Path(__file__).resolve().parents[1]
SHIPPED = REPO / "assets" / "policies" / "trot_pace_canter_pronk"
NAME = "trot_pace_canter_pronk"


def _damage(path: Path, how: str) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 3] if how == "truncate" else np.random.default_rng(0).bytes(4096))


def _bank_copy(bank_dir: Path, tmp_path: Path) -> Path:
    copy = tmp_path / "bank"
    shutil.copytree(bank_dir, copy)
    return copy


# --- runs: a failed start, damaged checkpoints and portable states -------------------------------


def test_a_run_that_failed_to_start_is_not_continued(tmp_path, bank_dir, capsys):
    bad = _bank_copy(bank_dir, tmp_path)
    _damage(bad / "pace.npz", "truncate")
    args = [NAME, "--num-envs", "4", "--iterations", "1", "--runs-dir", str(tmp_path / "runs"), "--continue"]
    with pytest.raises(label_io.LabelBankError, match=r"pace\.npz: not a readable \.npz label bank"):
        train.main([*args, "--bank", str(bad)])
    assert not list((tmp_path / "runs").glob(f"{NAME}/*/config.json"))  # nothing to be taken for a run
    # A run that opened but never checkpointed: --continue starts a new one beside it, leaving it as it is.
    stale = tmp_path / "runs" / NAME / "2026-01-01_00-00-00"
    stale.mkdir(parents=True)
    (stale / "config.json").write_text(json.dumps(configs.to_dict(configs.get(NAME))))
    plan = train._plan(NAME, train._parse_args([*args, "--bank", str(bank_dir)]))
    assert plan.run_dir != stale and not plan.resume and plan.finished is None
    assert "has no checkpoint to continue from: starting a new run" in capsys.readouterr().out
    assert (stale / "config.json").is_file()
    with pytest.raises(SystemExit, match=r"no checkpoint or portable\.npz there to resume from"):
        train._plan(NAME, train._parse_args([NAME, "--resume", str(stale)]))


@pytest.fixture(scope="module")
def two_checkpoints(tmp_path_factory, bank_dir):
    """A 2-iteration run checkpointed at 1 and 2 (4 envs), copied fresh by each test that damages it."""
    runs = tmp_path_factory.mktemp("hardening_runs")
    common = ["--num-envs", "4", "--iterations", "2", "--bank", str(bank_dir), "--runs-dir", str(runs)]
    train.main([NAME, *common, "--set", "checkpoint_every=1"])
    (run,) = (runs / NAME).iterdir()
    return run


def test_a_damaged_checkpoint_is_skipped_for_the_previous_one(two_checkpoints, tmp_path, bank_dir, capsys):
    run = tmp_path / "run"
    shutil.copytree(two_checkpoints, run)
    metadata = run / "checkpoints" / "2" / "state" / "_METADATA"
    metadata.write_text("garbage")
    # A garbage step beyond the target is not taken for the run's end either.
    (run / "checkpoints" / "9").mkdir()
    (run / "checkpoints" / "9" / "junk").write_text("x")
    assert checkpoint.saved_iteration(run) == 2
    train.main([NAME, "--resume", str(run), "--iterations", "3", "--bank", str(bank_dir)])
    out = capsys.readouterr().out
    assert f"{run / 'checkpoints' / '2'}: not readable" in out and "trying an older one" in out
    assert f"resumed {run} at iteration 1" in out and "it     3/3" in out
    (run / "metrics.jsonl").unlink()  # a finished run whose metrics are gone still answers
    assert train.main([NAME, "--resume", str(run), "--iterations", "3"])["iteration"] == 3.0


def test_no_readable_checkpoint_and_a_damaged_portable_state_name_the_files(two_checkpoints, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(two_checkpoints, run)
    manager = checkpoint.RunCheckpoints(run / "checkpoints")
    for step in (1, 2):
        (run / "checkpoints" / str(step) / "state" / "_METADATA").write_text("garbage")
    trainer = run_lib.build_trainer(configs.from_dict(json.loads((run / "config.json").read_text())))
    fresh = trainer.init(__import__("jax").random.PRNGKey(0))
    with pytest.raises(checkpoint.CheckpointError, match=f"{run / 'checkpoints'}: no readable checkpoint"):
        manager.restore_readable(fresh)
    manager.close()
    _damage(run / checkpoint.PORTABLE_FILE, "random")
    with pytest.raises(checkpoint.CheckpointError, match=r"portable\.npz: not a readable portable state"):
        checkpoint.read_portable(run / checkpoint.PORTABLE_FILE, fresh)
    shutil.rmtree(run / "checkpoints")
    with pytest.raises(checkpoint.CheckpointError, match=r"portable\.npz: not a readable portable state"):
        checkpoint.saved_iteration(run)


def test_a_finished_run_carried_without_its_state_is_finished_not_restarted(
    two_checkpoints, tmp_path, capsys
):
    """sweep.sh packs a finished variant's export without its state: train sees it has ended by its
    export, and refuses by name to train it further."""
    runs = tmp_path / "runs"
    run = runs / NAME / two_checkpoints.name
    shutil.copytree(two_checkpoints, run)
    shutil.rmtree(run / "checkpoints")
    (run / checkpoint.PORTABLE_FILE).unlink()
    assert checkpoint.saved_iteration(run) is None and progress.trained_iteration(run) == 2
    assert progress.finished(runs, NAME)
    for args in (
        ["--resume", str(run)],
        ["--continue", "--runs-dir", str(runs), "--num-envs", "4", "--set", "checkpoint_every=1"],
    ):
        plan = train._plan(NAME, train._parse_args([NAME, *args]))
        assert plan.run_dir == run and plan.finished["iteration"] == 2.0
        assert f"{run} has finished: iteration 2 of 2" in capsys.readouterr().out
    with pytest.raises(
        SystemExit, match=r"its policy export is at iteration 2 of 3, but neither checkpoints/"
    ):
        train._plan(NAME, train._parse_args([NAME, "--resume", str(run), "--iterations", "3"]))
    assert sorted(p.name for p in (runs / NAME).iterdir()) == [run.name]  # no new run beside it


# --- labels and motions -------------------------------------------------------------------------


def test_an_explicit_motion_dir_that_is_wrong_overwrites_nothing(tmp_path):
    out = tmp_path / "labels"
    out.mkdir()
    (out / "trot.npz").write_bytes(b"the user's bank")
    for where in (tmp_path / "does_not_exist", tmp_path):
        with pytest.raises(sources.MotionDataNotFound, match=f"--motion-dir {where}"):
            make_labels.main(["--motion-dir", str(where), "--out", str(out), "--workers", "1"])
    assert (out / "trot.npz").read_bytes() == b"the user's bank"


@pytest.mark.parametrize("how", ["truncate", "random"])
def test_a_damaged_bank_names_its_file(bank_dir, tmp_path, how):
    bad = _bank_copy(bank_dir, tmp_path)
    _damage(bad / "canter.npz", how)
    with pytest.raises(label_io.LabelBankError) as err:
        label_io.read_bank(bad / "canter.npz")
    message = str(err.value)
    assert str(bad / "canter.npz") in message and "make labels" in message and "pickle" not in message


def test_inspect_labels_checks_every_bank_before_writing(bank_dir, tmp_path):
    bad = _bank_copy(bank_dir, tmp_path)
    _damage(bad / "pronk.npz", "truncate")
    out = tmp_path / "plots"
    with pytest.raises(label_io.LabelBankError, match=r"pronk\.npz"):
        inspect_labels.main(["--bank", str(bad), "--out", str(out)])
    assert not out.exists() or not list(out.glob("*.png"))


# --- exports and play ---------------------------------------------------------------------------


def _edit(desc: dict, path: str, value) -> dict:
    *parents, leaf = path.split(".")
    node = desc
    for p in parents:
        node = node[p]
    if value == _DELETE:
        del node[leaf]
    else:
        node[leaf] = value
    return desc


_DELETE = "<field removed>"  # a value no field may take: the edit deletes the field
BAD_DESCRIPTIONS = [
    ("kp", _DELETE, "field 'kp' is missing"),
    ("kp", -40.0, "field 'kp' is -40.0, expected a finite number > 0"),
    ("kp", float("nan"), "field 'kp' is nan"),
    ("kp", "20", "field 'kp' is '20'"),
    ("kd", -0.5, "field 'kd' is -0.5, expected a finite number >= 0"),
    ("kd", True, "field 'kd' is True"),
    ("control_dt", "fast", "field 'control_dt' is 'fast'"),
    ("control_dt", 0.0, "field 'control_dt' is 0.0"),
    ("action_scale", _DELETE, "field 'action_scale' is missing"),
    ("joints", list(reversed(robot.JOINT_NAMES)), "field 'joints' is .* expected the robot's joint order"),
    ("joints", list(robot.JOINT_NAMES[:11]), "field 'joints'"),
    ("default_joint_pos", [0.0] * 11, "field 'default_joint_pos' .* a list of 12 finite numbers"),
    ("default_joint_pos", [0.0] * 11 + ["x"], "field 'default_joint_pos'"),
    ("effort_limit", [23.7] * 11 + [0.0], "field 'effort_limit' .* 12 positive finite numbers"),
    ("gaits", ["trot", "gallop"], "field 'gaits' is .* distinct gaits of"),
    ("gaits", [], "field 'gaits' is \\[\\]"),
    ("gaits", ["trot", "trot"], "field 'gaits'"),
    ("command", _DELETE, "field 'command' is missing"),
    ("command.max_abs", [2.0, 2.0], "field 'command.max_abs'"),
    ("command.max_abs", [2.0, -2.0, 1.5], "field 'command.max_abs'"),
    ("network.kind", "rnn", "field 'network.kind' is 'rnn'"),
    ("observation.size", "49", "field 'observation' needs an integer 'size'"),
    ("format", "onnx", "field 'format' is 'onnx'"),
    ("version", 99, "field 'version' is 99"),
]


@pytest.fixture
def export_copy(tmp_path) -> Path:
    copy = tmp_path / "policy"
    shutil.copytree(SHIPPED, copy, ignore=shutil.ignore_patterns("README.md"))
    return copy


@pytest.mark.parametrize(
    "field, value, message",
    BAD_DESCRIPTIONS,
    ids=[f"{i}-{f}" for i, (f, _, _) in enumerate(BAD_DESCRIPTIONS)],
)
def test_malformed_policy_json_fields_are_refused_by_name(export_copy, field, value, message):
    path = export_copy / export_format.POLICY_JSON
    path.write_text(json.dumps(_edit(json.loads(path.read_text()), field, value)))
    with pytest.raises(export_format.ExportError, match=message) as err:
        export_format.read_export(export_copy)
    assert str(path) in str(err.value)


@pytest.mark.parametrize(
    "content, message",
    [("{", "not valid JSON"), ("[1, 2]", "expected a JSON object"), ("", "not valid JSON")],
)
def test_a_policy_json_that_is_no_object_is_refused(export_copy, content, message):
    (export_copy / export_format.POLICY_JSON).write_text(content)
    with pytest.raises(export_format.ExportError, match=message):
        export_format.read_export(export_copy)


@pytest.mark.parametrize("how", ["truncate", "random"])
def test_a_damaged_policy_npz_is_refused(export_copy, how):
    _damage(export_copy / export_format.POLICY_NPZ, how)
    with pytest.raises(
        export_format.ExportError, match=r"policy\.npz: cannot be read .*export the run again"
    ):
        export_format.read_export(export_copy)


@pytest.mark.parametrize(
    "options, message",
    [
        (["--command", "nan", "0", "0"], "--command: vx = nan is outside"),
        (["--command", "0", "inf", "0"], "--command: vy = inf is outside"),
        (
            ["--command", "50", "0", "0"],
            r"--command: vx = 50.0 is outside this policy's command range \[-2.0, 2.0\]",
        ),
        (["--seconds", "0"], "--seconds 0.0: expected a duration"),
        (["--seconds", "-1"], "--seconds -1.0"),
        (["--seconds", "nan"], "--seconds nan"),
        (["--video", "out.avi"], "--video out.avi: expected a .gif or .mp4 path"),
        (["--video", "/does/not/exist/out.gif"], "the directory /does/not/exist does not exist"),
        (["--reference-lead", "-1"], "--reference-lead -1.0: .*policy.json has no 'reference_lead' term"),
    ],
)
def test_play_refuses_bad_options_before_anything_runs(options, message, monkeypatch):
    import omnimimic_jax.policy.native as native

    monkeypatch.setattr(native, "NativeSim", None)  # nothing may be simulated or rendered
    with pytest.raises(InputError, match=message):
        play.main([str(SHIPPED), "--headless", *options])


def test_play_mp4_without_ffmpeg_is_refused_up_front(tmp_path, monkeypatch):
    import omnimimic_jax.policy.native as native

    monkeypatch.setattr(native, "NativeSim", None)
    monkeypatch.setattr(play.shutil, "which", lambda name: None)
    with pytest.raises(InputError, match=r"writing \.mp4 needs ffmpeg"):
        play.main([str(SHIPPED), "--video", str(tmp_path / "out.mp4")])


# --- malformed CSV motion files (fuzz, with the exports above and the banks) ----------------------


def _csv(rows: list[list[str]]) -> str:
    header = ",".join(f"c{i}" for i in range(40))
    return "\n".join([header, *(",".join(r) for r in rows)]) + "\n"


_ROW = ["0"] * 36 + ["0", "0", "0", "1"]  # zero pose, unit quaternion (x, y, z, w)
BAD_CSV = [
    ("", "empty file"),
    (_csv([]), "the file has only 0 data rows"),
    (_csv([_ROW[:39]] * csv_format.MIN_FRAMES), "row 0 has 39 fields"),
    (_csv([["x", *_ROW[1:]]] * csv_format.MIN_FRAMES), "row 0, column 0 .*'x' is not a number"),
    (_csv([["nan", *_ROW[1:]]] * csv_format.MIN_FRAMES), "row 0, column 0 .*'nan' is not finite"),
    (_csv([[*_ROW[:36], "0", "0", "0", "2"]] * csv_format.MIN_FRAMES), "columns 36-39 .*norm 2.000000"),
]


@pytest.mark.parametrize("text, message", BAD_CSV)
def test_malformed_motion_csv_is_refused_with_its_file(tmp_path, text, message):
    path = tmp_path / "clip.csv"
    path.write_text(text)
    with pytest.raises(csv_format.MotionFormatError, match=message) as err:
        csv_format.read_rows(path, 0, csv_format.MIN_FRAMES - 1)
    assert str(path) in str(err.value)


# --- the entry points: one line, exit 1 ---------------------------------------------------------


def test_entry_points_print_one_error_line_and_exit_1(tmp_path):
    cases = [
        [sys.executable, "-m", "experiments.play", str(SHIPPED), "--headless", "--command", "nan", "0", "0"],
        [sys.executable, "-m", "experiments.export", str(tmp_path / "no_run"), str(tmp_path / "out")],
    ]
    for argv in cases:
        done = subprocess.run(argv, cwd=REPO, capture_output=True, text=True, timeout=300)
        lines = [line for line in done.stderr.splitlines() if line.strip() and "warp" not in line]
        assert done.returncode == 1, done.stderr
        assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in done.stderr, (
            done.stderr
        )
    assert not (REPO / "MUJOCO_LOG.TXT").exists()


def test_a_policy_of_fewer_gaits_keeps_the_gait_code_of_all_four(export_copy):
    """Three of the four gaits listed (the probe that used to end in a broadcast error): the export
    loads, and the NumPy actor builds the env's 4-entry one-hot code for each listed gait."""
    from omnimimic_jax.policy.deploy import NumpyPolicy

    path = export_copy / export_format.POLICY_JSON
    path.write_text(json.dumps(_edit(json.loads(path.read_text()), "gaits", ["trot", "pace", "canter"])))
    policy = NumpyPolicy.load(export_copy)
    np.testing.assert_array_equal(policy.gait_one_hot("pace"), [0.0, 1.0, 0.0, 0.0])
    sensed = (np.zeros(3), [1, 0, 0, 0], policy.default_joint_pos, np.zeros(12), np.zeros(12), [1, 0, 0])
    obs = policy.observation(*sensed, "canter", cycle_progress=0.0)  # the shipped export has the clip clock
    assert obs.shape == (51,) and policy.act(obs).shape == (12,)
    with pytest.raises(ValueError, match="gait 'pronk': this policy knows"):
        policy.gait_one_hot("pronk")


def test_a_headless_play_that_falls_exits_with_an_error(monkeypatch):
    import omnimimic_jax.policy.native as native

    monkeypatch.setattr(native.NativeSim, "fallen", lambda self: True)
    with pytest.raises(SystemExit, match=r"the robot fell at 0\.00 s \(trot"):
        play.main([str(SHIPPED), "--headless", "--seconds", "0.2"])
