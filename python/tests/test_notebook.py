"""The example notebook runs from top to bottom (nbclient), so that it cannot rot."""

from __future__ import annotations

import os
from pathlib import Path

import nbformat
from conftest import ROOT
from nbclient import NotebookClient


def test_tour_notebook_executes(tmp_path: Path) -> None:
    path = ROOT / "python" / "examples" / "tour.ipynb"
    notebook = nbformat.read(path, as_version=4)
    os.environ["SHAPECUBE_ROOT"] = str(ROOT)
    client = NotebookClient(notebook, timeout=600, kernel_name="python3",
                            resources={"metadata": {"path": str(path.parent)}})
    client.execute()
    outputs = [o for cell in notebook.cells if cell.cell_type == "code" for o in cell.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    assert any("image/png" in o.get("data", {}) for o in outputs), "no figure was drawn"
    nbformat.write(notebook, tmp_path / "tour.executed.ipynb")
