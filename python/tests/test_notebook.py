"""The example notebook runs and its own check (frames against analyze, 1e-9) holds."""

from __future__ import annotations

from pathlib import Path

import nbformat
from nbclient import NotebookClient

ROOT = Path(__file__).resolve().parents[2]


def test_the_kinetic_energy_notebook_runs(tmp_path):
    nb = nbformat.read(ROOT / "examples" / "kinetic-energy-vs-phase.ipynb", as_version=4)
    NotebookClient(nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}).execute()
    out = "".join(
        o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
    )
    assert "largest relative difference" in out
