import numpy as np
import pytest

from omnimimic_jax.motion import csv_format
from omnimimic_jax.motion.csv_format import MotionFormatError

HEADER = ",".join(f"c{i}" for i in range(40))


def _row(quat=(0.0, 0.0, 0.0, 1.0), width=40):
    values = np.zeros(width)
    values[csv_format.BASE_HEIGHT] = 0.3
    values[36:40] = quat
    return ",".join(f"{v:g}" for v in values)


def _write(tmp_path, rows):
    path = tmp_path / "clip.csv"
    path.write_text("\n".join([HEADER, *rows]) + "\n")
    return path


def test_reads_40_and_52_field_rows(tmp_path):
    path = _write(tmp_path, [_row(width=52)] * 6 + [_row()] * 6)
    rows = csv_format.read_rows(path, 1, 11)
    assert rows.shape == (11, 40)
    assert rows[0, csv_format.BASE_HEIGHT] == 0.3


def test_wrong_column_count_names_file_and_row(tmp_path):
    rows = [_row()] * 12
    rows[7] = ",".join(["0"] * 39)
    path = _write(tmp_path, rows)
    with pytest.raises(
        MotionFormatError, match=r"clip\.csv: row 7 has 39 fields, expected one of \(40, 52\)"
    ):
        csv_format.read_rows(path, 0, 11)


def test_nan_and_text_name_row_and_column(tmp_path):
    rows = [_row()] * 12
    fields = rows[3].split(",")
    fields[21] = "nan"
    rows[3] = ",".join(fields)
    path = _write(tmp_path, rows)
    with pytest.raises(MotionFormatError, match=r"row 3, column 21 \(c21\): 'nan' is not finite"):
        csv_format.read_rows(path, 0, 11)
    fields[21] = "abc"
    rows[3] = ",".join(fields)
    path = _write(tmp_path, rows)
    with pytest.raises(MotionFormatError, match=r"row 3, column 21 \(c21\): 'abc' is not a number"):
        csv_format.read_rows(path, 0, 11)


def test_non_unit_quaternion(tmp_path):
    rows = [_row()] * 12
    rows[5] = _row(quat=(0.0, 0.0, 0.0, 0.9))
    path = _write(tmp_path, rows)
    with pytest.raises(MotionFormatError, match=r"row 5, columns 36-39 .*norm 0\.900000"):
        csv_format.read_rows(path, 0, 11)


def test_too_few_rows(tmp_path):
    path = _write(tmp_path, [_row()] * 12)
    with pytest.raises(MotionFormatError, match="give 5 frames; at least 10"):
        csv_format.read_rows(path, 0, 4)
    with pytest.raises(MotionFormatError, match="the file has only 12 data rows"):
        csv_format.read_rows(path, 0, 20)
