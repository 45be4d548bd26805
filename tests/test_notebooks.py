"""Every notebook of notebooks/ runs top to bottom and draws its figures inline; the
committed notebooks hold their outputs and are what ``build_notebooks.py`` writes."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

FOLDER = Path(__file__).resolve().parents[1] / "notebooks"
NOTEBOOKS = sorted(FOLDER.glob("*.ipynb"))


def _outputs(nb) -> list[dict]:
    return [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]


def _images(nb) -> int:
    return sum("image/png" in o.get("data", {}) for o in _outputs(nb))


def _builder():
    spec = importlib.util.spec_from_file_location("build_notebooks", FOLDER / "build_notebooks.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_executes_and_draws_figures(path, tmp_path):
    nbformat = pytest.importorskip("nbformat", reason="nbformat not installed")
    nbclient = pytest.importorskip("nbclient", reason="nbclient not installed")
    pytest.importorskip("ipykernel", reason="ipykernel not installed")
    nb = nbformat.read(path, as_version=4)
    for cell in nb.cells:  # run from a clean slate, not from the committed outputs
        if cell.cell_type == "code":
            cell.outputs, cell.execution_count = [], None
    client = nbclient.NotebookClient(
        nb, timeout=120, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
    )
    client.execute()  # raises CellExecutionError naming the failing cell
    assert not [o for o in _outputs(nb) if o.get("output_type") == "error"]
    assert _images(nb) >= 1, f"{path.name} drew no inline figure"
    assert "matplotlib.use" not in "".join(c.source for c in nb.cells)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_committed_notebook_holds_its_outputs(path):
    nbformat = pytest.importorskip("nbformat", reason="nbformat not installed")
    nb = nbformat.read(path, as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert all(c.execution_count is not None for c in code), "a cell was never executed"
    assert _images(nb) >= 1 and not [o for o in _outputs(nb) if o.get("output_type") == "error"]
    # the sources are the builder's (edit the builder, then run it)
    cells = _builder().NOTEBOOKS[path.stem]
    assert [c.source for c in nb.cells] == [c.source for c in cells]


def test_there_are_four_notebooks_and_the_viewer_is_shown_inline():
    assert [p.stem for p in NOTEBOOKS] == list(_builder().NOTEBOOKS)
    assert len(NOTEBOOKS) >= 4
    statics = (FOLDER / "01_statics_and_workspace.ipynb").read_text()
    assert "jupyter_cell" in statics and "len(viewer.static_html())" not in statics
