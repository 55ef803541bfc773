"""The APEX motion-file format: column layout and a validating reader.

50 Hz, one row per 0.02 s. Columns (0-based): 0-2 base linear velocity, 3-5 base angular velocity
(body frame in the files this project uses), 6-17 joint angles (FL, FR, RL, RR x hip, thigh, calf),
18-20 nominal command, 21 base height (world z), 22-33 feet relative to the base in the heading frame,
34-35 base x, y (world), 36-39 base quaternion in the order (x, y, z, w). 52-column rows add 40-51,
world-frame feet. Rows of 40 and 52 fields may be mixed in one file.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from omnimimic_jax.core.errors import InputError

NUM_BASE_COLUMNS = 40
ALLOWED_WIDTHS = (40, 52)
LIN_VEL = slice(0, 3)
ANG_VEL = slice(3, 6)
JOINT_POS = slice(6, 18)
NOMINAL_COMMAND = slice(18, 21)
BASE_HEIGHT = 21
FEET_HEADING = slice(22, 34)
BASE_XY = slice(34, 36)
QUAT_XYZW = slice(36, 40)
QUAT_NORM_TOLERANCE = 1e-3
MIN_FRAMES = 10  # central differences and a stride estimate need a few frames


class MotionFormatError(InputError):
    """A motion file breaks the format: the message names the file, the row and the column."""


def read_rows(path: Path, first_row: int, last_row: int) -> np.ndarray:
    """Rows ``first_row..last_row`` (inclusive, 0-based, header excluded) as float64 ``[N, 40]``.

    Validates the field count, finiteness and the unit quaternion of every selected row.
    """
    path = Path(path)
    if last_row - first_row + 1 < MIN_FRAMES:
        raise MotionFormatError(
            f"{path}: rows {first_row}-{last_row} give {last_row - first_row + 1} frames; "
            f"at least {MIN_FRAMES} are needed"
        )
    with open(path, newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader, None)
        if header is None:
            raise MotionFormatError(f"{path}: empty file")
        values = []
        for data_row, fields in enumerate(reader):
            if data_row < first_row:
                continue
            if data_row > last_row:
                break
            values.append(_parse_row(path, data_row, fields, header))
    if len(values) < last_row - first_row + 1:
        raise MotionFormatError(
            f"{path}: rows {first_row}-{last_row} requested, but the file has only "
            f"{first_row + len(values)} data rows"
        )
    rows = np.array(values, dtype=np.float64)
    norms = np.linalg.norm(rows[:, QUAT_XYZW], axis=1)
    bad = np.flatnonzero(np.abs(norms - 1.0) > QUAT_NORM_TOLERANCE)
    if bad.size:
        r = first_row + int(bad[0])
        raise MotionFormatError(
            f"{path}: row {r}, columns 36-39 (quaternion x, y, z, w): norm {norms[bad[0]]:.6f}, "
            f"expected 1 within {QUAT_NORM_TOLERANCE}"
        )
    return rows


def _parse_row(path: Path, data_row: int, fields: list[str], header: list[str]) -> list[float]:
    if len(fields) not in ALLOWED_WIDTHS:
        raise MotionFormatError(
            f"{path}: row {data_row} has {len(fields)} fields, expected one of {ALLOWED_WIDTHS}"
        )
    out = []
    for col, text in enumerate(fields[:NUM_BASE_COLUMNS]):
        name = header[col] if col < len(header) else "?"
        try:
            value = float(text)
        except ValueError:
            raise MotionFormatError(
                f"{path}: row {data_row}, column {col} ({name}): {text!r} is not a number"
            ) from None
        if not np.isfinite(value):
            raise MotionFormatError(f"{path}: row {data_row}, column {col} ({name}): {text!r} is not finite")
        out.append(value)
    return out
