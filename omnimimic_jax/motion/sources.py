"""Where the motion clips are, which clips a motion set uses, and whether the files are the published ones.

The clip directory is searched in this order, and the first that holds every file of the requested set
wins:

1. the directory given on the command line (``--motion-dir``);
2. the environment variable ``OMNIMIMIC_MOTION_DIR``;
3. ``motion_bank/sources/`` in this repository (git-ignored; put a copy there);
4. ``../shared/motions/apex`` beside this repository.

When none does, :class:`MotionDataNotFound` lists every place and why it was rejected, with the upstream
URL. A file whose SHA-256 differs from the published one (``motion_bank/manifest.toml``) is reported with
a :class:`ChecksumMismatch` warning (the data may have been edited on purpose, so it is not refused).
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
import tomllib
import warnings
from pathlib import Path

from omnimimic_jax.core.errors import InputError
from omnimimic_jax.core.observation import GAITS

REPO_ROOT = Path(__file__).resolve().parents[2]
MANIFEST_PATH = REPO_ROOT / "motion_bank" / "manifest.toml"
ENV_VAR = "OMNIMIMIC_MOTION_DIR"


class MotionDataNotFound(InputError, FileNotFoundError):
    """No candidate directory holds the clip files of a motion set."""


class ChecksumMismatch(UserWarning):
    """A clip file differs from the published one."""


class ManifestError(InputError):
    """The manifest is malformed: the message names the file, the entry and the field."""


@dataclasses.dataclass(frozen=True)
class ClipSpec:
    """One clip of a motion set: ``rows`` are inclusive 0-based data rows of ``file``."""

    gait: str
    file: str
    first_row: int
    last_row: int

    @property
    def num_frames(self) -> int:
        return self.last_row - self.first_row + 1


@dataclasses.dataclass(frozen=True)
class MotionSet:
    name: str
    description: str
    clips: tuple[ClipSpec, ...]
    fps: float
    velocity_frame: str
    url: str
    checksums: dict[str, str]

    @property
    def files(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(c.file for c in self.clips))

    def fingerprint(self) -> str:
        """Hash of the set's definition (files, rows, gaits, published checksums): stored in label banks."""
        text = "|".join(
            f"{c.gait}:{c.file}:{c.first_row}:{c.last_row}:{self.checksums.get(c.file, '')}"
            for c in self.clips
        )
        return hashlib.sha256(f"{self.name}|{self.fps}|{text}".encode()).hexdigest()


def available_sets(manifest_path: Path = MANIFEST_PATH) -> tuple[str, ...]:
    return tuple(_read_manifest(manifest_path).get("sets", {}))


def load_motion_set(name: str, manifest_path: Path = MANIFEST_PATH) -> MotionSet:
    """Parse motion set ``name`` from the manifest, checking every field."""
    raw = _read_manifest(manifest_path)
    sets = raw.get("sets", {})
    if name not in sets:
        raise ManifestError(
            f"{manifest_path}: no motion set '{name}'; available: {', '.join(sets) or 'none'}"
        )
    source = raw.get("source", {})
    for key in ("url", "fps", "velocity_frame"):
        if key not in source:
            raise ManifestError(f"{manifest_path}: [source] lacks the field '{key}'")
    entry = sets[name]
    clips = []
    for i, c in enumerate(entry.get("clips", [])):
        where = f"{manifest_path}: sets.{name}.clips[{i}]"
        for key in ("gait", "file", "rows"):
            if key not in c:
                raise ManifestError(f"{where} lacks the field '{key}'")
        if c["gait"] not in GAITS:
            raise ManifestError(f"{where}.gait = '{c['gait']}': expected one of {GAITS}")
        rows = c["rows"]
        if not (
            isinstance(rows, list)
            and len(rows) == 2
            and all(isinstance(r, int) for r in rows)
            and 0 <= rows[0] < rows[1]
        ):
            raise ManifestError(f"{where}.rows = {rows!r}: expected [first, last] with 0 <= first < last")
        clips.append(ClipSpec(c["gait"], c["file"], rows[0], rows[1]))
    if not clips:
        raise ManifestError(f"{manifest_path}: sets.{name} has no clips")
    gaits = [c.gait for c in clips]
    if len(set(gaits)) != len(gaits):
        raise ManifestError(f"{manifest_path}: sets.{name} names a gait twice: {gaits}")
    return MotionSet(
        name=name,
        description=entry.get("description", ""),
        clips=tuple(clips),
        fps=float(source["fps"]),
        velocity_frame=source["velocity_frame"],
        url=source["url"],
        checksums=dict(raw.get("checksums", {})),
    )


def candidate_dirs(cli_dir: str | Path | None = None) -> list[tuple[str, Path | None]]:
    """The search order as (label, path); path is None where the source is not set."""
    env = os.environ.get(ENV_VAR)
    return [
        ("--motion-dir", Path(cli_dir) if cli_dir else None),
        (f"${ENV_VAR}", Path(env) if env else None),
        ("motion_bank/sources", REPO_ROOT / "motion_bank" / "sources"),
        ("../shared/motions/apex", REPO_ROOT.parent / "shared" / "motions" / "apex"),
    ]


def resolve_motion_dir(motion_set: MotionSet, cli_dir: str | Path | None = None) -> Path:
    """The first candidate directory holding every file of ``motion_set``; see the module docstring. A
    directory given explicitly (``cli_dir``, ``--motion-dir``) is the only one looked in: a typo there
    must not fall back to another copy of the data silently."""
    if cli_dir:
        path = Path(cli_dir)
        if not path.is_dir():
            raise MotionDataNotFound(f"--motion-dir {path}: no such directory")
        missing = [f for f in motion_set.files if not (path / f).is_file()]
        if missing:
            raise MotionDataNotFound(
                f"--motion-dir {path}: motion set '{motion_set.name}' needs {', '.join(missing)} there "
                f"(relative to the directory, as in the APEX data's imitation_data/; {motion_set.url})"
            )
        return path
    looked = []
    for label, path in candidate_dirs(cli_dir):
        if path is None:
            looked.append(f"  {label}: not set")
            continue
        missing = [f for f in motion_set.files if not (path / f).is_file()]
        if not missing:
            return path
        looked.append(f"  {label} = {path}: missing {', '.join(missing)}")
    raise MotionDataNotFound(
        f"motion set '{motion_set.name}' needs {', '.join(motion_set.files)}, found in none of:\n"
        + "\n".join(looked)
        + f"\nGet the files (MIT license, keep its LICENSE beside them) from\n  {motion_set.url}\n"
        "keeping their sub-folders, and put them in motion_bank/sources/ or point "
        f"${ENV_VAR} or --motion-dir at them. Their SHA-256 checksums are in motion_bank/manifest.toml."
    )


def sha256_file(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def verify_checksums(motion_set: MotionSet, motion_dir: Path) -> dict[str, bool]:
    """Compare each file of the set with its published SHA-256; warn on every mismatch.

    Returns ``{file: matches}`` (a file without a published checksum counts as a mismatch).
    """
    result = {}
    for f in motion_set.files:
        expected = motion_set.checksums.get(f)
        actual = sha256_file(motion_dir / f)
        result[f] = actual == expected
        if not result[f]:
            warnings.warn(
                f"{motion_dir / f}: SHA-256 {actual} differs from the published "
                f"{expected or '(none listed)'} in {MANIFEST_PATH.name}",
                ChecksumMismatch,
                stacklevel=2,
            )
    return result


def _read_manifest(path: Path) -> dict:
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError as err:
        raise ManifestError(f"motion manifest not found at {path}") from err
    except tomllib.TOMLDecodeError as err:
        raise ManifestError(f"{path}: not valid TOML: {err}") from err
