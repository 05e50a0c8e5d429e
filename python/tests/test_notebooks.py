"""The lecture's notebooks (notebooks/*.ipynb) run top to bottom and make their images."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from conftest import REPO

NOTEBOOKS = sorted((REPO / "notebooks").glob("*.ipynb"))


def test_every_demonstration_has_a_notebook():
    names = {p.stem.split("-", 1)[1] for p in NOTEBOOKS}
    assert {"ambient", "diffuse", "attenuation", "depth-cue", "specular", "mirror", "shading", "ambient-field", "dataset"} <= names


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs_and_shows_images(path: Path):
    nbformat = pytest.importorskip("nbformat")
    from nbclient import NotebookClient

    nb = nbformat.read(path, as_version=4)
    assert all(not c.get("outputs") for c in nb.cells if c.cell_type == "code"), "outputs are not committed"
    NotebookClient(nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(path.parent)}}).execute()
    images = [
        o
        for c in nb.cells
        if c.cell_type == "code"
        for o in c.get("outputs", [])
        if "image/png" in o.get("data", {})
    ]
    widgets = [
        o
        for c in nb.cells
        for o in c.get("outputs", [])
        if "application/vnd.jupyter.widget-view+json" in o.get("data", {})
    ]
    errors = [o for c in nb.cells for o in c.get("outputs", []) if o.get("output_type") == "error"]
    assert not errors
    # A widget's image lives in the widget, not the output: test_widget_browser looks at it.
    assert images or widgets, f"{path.name} shows no image"
    for o in images:
        import base64

        png = base64.b64decode(o["data"]["image/png"])
        assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 1000
