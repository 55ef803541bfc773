"""The analysis notebooks run top to bottom on the CPU against the committed artifacts and a label bank
(about 35 s for the three), and are stored without outputs."""

from __future__ import annotations

import json
from pathlib import Path

import nbclient
import nbformat
import pytest

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("*.ipynb"))


def test_the_three_notebooks_exist_without_outputs():
    assert [p.name for p in NOTEBOOKS] == ["labels.ipynb", "policy.ipynb", "rewards.ipynb"]
    for path in NOTEBOOKS:
        cells = json.loads(path.read_text())["cells"]
        assert all(not c.get("outputs") for c in cells if c["cell_type"] == "code"), f"{path}: outputs stored"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs(path, bank_dir, tmp_path, monkeypatch):
    monkeypatch.setenv("OMNIMIMIC_LABEL_BANK", str(bank_dir))
    monkeypatch.setenv("NOTEBOOK_OUT", str(tmp_path))
    book = nbformat.read(path, as_version=4)
    nbclient.NotebookClient(
        book, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(path.parent)}}
    ).execute()
    text = "".join(o.get("text", "") for c in book.cells if c.cell_type == "code" for o in c.outputs)
    expected = {
        "labels": "recomputed residual",
        "rewards": "stepping 4 cm sideways costs",
        "policy": "all-gait agreement (vx, vy, wz) %",
    }[path.stem]
    assert expected in text
