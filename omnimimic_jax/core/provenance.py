"""Which code produced a result: the git commit, for benchmark rows, exports and run configs."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

_REPO = Path(__file__).resolve().parents[2]


def commit() -> str:
    """Short commit of the working tree; ``$OMNIMIMIC_COMMIT`` wins (set it where no ``.git`` travels, e.g.
    on a GPU machine that receives a copy of the tree), "+dirty" marks uncommitted changes."""
    if os.environ.get("OMNIMIMIC_COMMIT"):
        return os.environ["OMNIMIMIC_COMMIT"]
    try:
        git = ["git", "-C", str(_REPO)]
        head = subprocess.run(
            [*git, "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            [*git, "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return head + ("+dirty" if dirty else "")
