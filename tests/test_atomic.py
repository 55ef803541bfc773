"""omnimimic_jax.core.atomic.write_folder: a folder written whole, or not at all."""

import pytest

from omnimimic_jax.core.atomic import write_folder


def test_a_folder_is_written_whole_replaces_the_old_one_and_a_failure_leaves_it_as_it_was(tmp_path):
    source = tmp_path / "weights.npz"
    source.write_bytes(b"weights")
    dest = tmp_path / "out" / "policy"
    assert write_folder(dest, {"policy.npz": source, "sub/policy.json": b"{}"}) == dest
    assert {str(p.relative_to(dest)) for p in dest.rglob("*") if p.is_file()} == {
        "policy.npz",
        "sub/policy.json",
    }
    assert (dest / "policy.npz").read_bytes() == b"weights" and (
        dest / "sub/policy.json"
    ).read_bytes() == b"{}"
    write_folder(dest, {"README.md": b"card"})  # replaces what it held: the old files go
    assert [p.name for p in dest.iterdir()] == ["README.md"]
    with pytest.raises(FileNotFoundError):
        write_folder(dest, {"new.md": b"x", "policy.npz": tmp_path / "missing.npz"})
    assert [p.name for p in dest.iterdir()] == ["README.md"]  # as it was
    assert [p.name for p in dest.parent.iterdir()] == ["policy"]  # no staging folder left behind
