import shutil
import warnings
from pathlib import Path

import pytest

from omnimimic_jax.motion import sources

DEFAULT = "trot_pace_canter_pronk"


def test_manifest_sets_and_the_default_segments():
    assert set(sources.available_sets()) >= {DEFAULT, "long_clips"}
    ms = sources.load_motion_set(DEFAULT)
    rows = {c.gait: (c.first_row, c.last_row) for c in ms.clips}
    assert rows == {"pace": (0, 399), "pronk": (400, 799), "trot": (800, 1199), "canter": (1200, 1610)}
    assert ms.files == ("gait_switch/amble_pronk_pace_trot_canter.csv",)
    long = sources.load_motion_set("long_clips")
    assert all(c.num_frames == 1000 for c in long.clips)  # last discontinuous row dropped
    assert ms.fingerprint() != long.fingerprint()


def test_unknown_set_and_malformed_manifest(tmp_path):
    with pytest.raises(sources.ManifestError, match="no motion set 'nope'; available: "):
        sources.load_motion_set("nope")
    bad = tmp_path / "manifest.toml"
    bad.write_text(
        '[source]\nurl = "u"\nfps = 50.0\nvelocity_frame = "body"\n'
        '[sets.s]\nclips = [{ gait = "gallop", file = "a.csv", rows = [0, 20] }]\n'
    )
    with pytest.raises(sources.ManifestError, match=r"sets\.s\.clips\[0\]\.gait = 'gallop'"):
        sources.load_motion_set("s", bad)
    bad.write_text(
        '[source]\nurl = "u"\nfps = 50.0\nvelocity_frame = "body"\n'
        '[sets.s]\nclips = [{ gait = "trot", file = "a.csv", rows = [5, 2] }]\n'
    )
    with pytest.raises(sources.ManifestError, match=r"rows = \[5, 2\]"):
        sources.load_motion_set("s", bad)
    bad.write_text("not = [toml")
    with pytest.raises(sources.ManifestError, match="not valid TOML"):
        sources.load_motion_set("s", bad)


def test_missing_data_error_lists_every_place_and_the_url(tmp_path, monkeypatch):
    ms = sources.load_motion_set(DEFAULT)
    monkeypatch.setenv(sources.ENV_VAR, str(tmp_path / "env_dir"))
    monkeypatch.setattr(sources, "REPO_ROOT", tmp_path / "repo")
    with pytest.raises(sources.MotionDataNotFound) as err:
        sources.resolve_motion_dir(ms, None)
    text = str(err.value)
    for where in ("--motion-dir", sources.ENV_VAR, "motion_bank/sources", "../shared/motions/apex"):
        assert where in text
    assert str(tmp_path / "env_dir") in text and "missing gait_switch/" in text
    assert ms.url in text


def test_an_explicit_motion_dir_never_falls_back(tmp_path, monkeypatch):
    """``--motion-dir`` that does not exist, or lacks the files, is refused by name even where another
    candidate holds the data (make_labels used to fall back silently and overwrite the bank)."""
    ms = sources.load_motion_set(DEFAULT)
    env = tmp_path / "env"
    (env / "gait_switch").mkdir(parents=True)
    (env / ms.files[0]).write_text("x")
    monkeypatch.setenv(sources.ENV_VAR, str(env))
    with pytest.raises(
        sources.MotionDataNotFound, match=f"--motion-dir {tmp_path / 'nowhere'}: no such directory"
    ):
        sources.resolve_motion_dir(ms, tmp_path / "nowhere")
    (tmp_path / "empty").mkdir()
    with pytest.raises(
        sources.MotionDataNotFound, match=f"--motion-dir {tmp_path / 'empty'}: .* needs {ms.files[0]}"
    ):
        sources.resolve_motion_dir(ms, tmp_path / "empty")


def test_search_order_cli_then_env(tmp_path, monkeypatch):
    ms = sources.load_motion_set(DEFAULT)
    cli, env = tmp_path / "cli", tmp_path / "env"
    for root in (cli, env):
        (root / "gait_switch").mkdir(parents=True)
        (root / ms.files[0]).write_text("x")
    monkeypatch.setenv(sources.ENV_VAR, str(env))
    assert sources.resolve_motion_dir(ms, cli) == cli
    assert sources.resolve_motion_dir(ms, None) == env


def test_checksum_mismatch_is_reported(tmp_path, default_set):
    ms = default_set.motion_set
    assert default_set.checksums_ok == {ms.files[0]: True}
    copy = tmp_path / ms.files[0]
    copy.parent.mkdir(parents=True)
    shutil.copy(Path(default_set.motion_dir) / ms.files[0], copy)
    with open(copy, "a") as fh:
        fh.write("\n")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = sources.verify_checksums(ms, tmp_path)
    assert result == {ms.files[0]: False}
    assert any(
        issubclass(w.category, sources.ChecksumMismatch) and str(copy) in str(w.message) for w in caught
    )
