"""Strip from the device wheels what the GPU machine never imports, so that the working tree that
travels to it (64 MiB with the wheels, the label bank and the clips) keeps room for carried states.

    python experiments/jobs/slim_wheels.py [WHEEL_DIR]     (default .whl; `make device-wheels` runs it)

MJX's wheel holds 6.5 MB of test models (``mujoco/mjx/test_data/``) beside 0.7 MB of code. Each wheel of
``WHEEL_DIR`` is rewritten without the files under :data:`STRIPPED`, and their lines are dropped from its
``RECORD``, so pip installs it as a consistent wheel; the rewrite is atomic (a temporary file, then a
rename), and a wheel with nothing to strip is left as it is.
"""

from __future__ import annotations

import os
import sys
import tempfile
import zipfile
from pathlib import Path

STRIPPED = ("mujoco/mjx/test_data/",)  # folders inside wheels that no import of ours reaches


def _stripped(name: str) -> bool:
    return name.startswith(STRIPPED)


def slim_wheel(wheel: Path) -> int:
    """Rewrite ``wheel`` without the files under :data:`STRIPPED`; returns the bytes saved (0: untouched)."""
    with zipfile.ZipFile(wheel) as src:
        entries = src.infolist()
        if not any(_stripped(e.filename) for e in entries):
            return 0
        before = wheel.stat().st_size
        fd, tmp = tempfile.mkstemp(dir=wheel.parent, suffix=".whl.tmp")
        os.close(fd)
        try:
            with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as dst:
                for entry in entries:
                    if _stripped(entry.filename):
                        continue
                    data = src.read(entry)
                    if entry.filename.endswith(".dist-info/RECORD"):
                        lines = data.decode().splitlines(keepends=True)
                        data = "".join(line for line in lines if not _stripped(line)).encode()
                    dst.writestr(entry, data)
            os.replace(tmp, wheel)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
    return before - wheel.stat().st_size


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    folder = Path(args[0] if args else ".whl")
    wheels = sorted(folder.glob("*.whl"))
    if not wheels:
        raise SystemExit(f"slim_wheels: no wheels in {folder}; run ../shared/tools/device-wheels.sh first")
    for wheel in wheels:
        saved = slim_wheel(wheel)
        if saved:
            print(f"{wheel.name}: {saved / 1e6:.1f} MB of {', '.join(STRIPPED)} stripped")
    print(f"{folder}: {sum(w.stat().st_size for w in wheels) / 1e6:.1f} MB in {len(wheels)} wheels")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
