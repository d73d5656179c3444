"""A notebook user's session in a real Jupyter kernel (nbclient + ipykernel)."""

from __future__ import annotations

from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")

pytestmark = pytest.mark.fmu


def _outputs(cell: dict) -> list[dict]:
    return [o for o in cell["outputs"] if o["output_type"] in ("execute_result",
                                                               "display_data")]


def test_notebook_runs_a_scenario_and_shows_metrics_and_one_figure(fmu_dir: Path,
                                                                   tmp_path: Path) -> None:
    cells = [
        "import matplotlib, twodof\n"
        "backend_after_import = matplotlib.get_backend()\n"
        f"result = twodof.run('qube_pd_step', cases=['pd'], fmus=r'{fmu_dir}')\n"
        "result.metrics",
        "result.plot()",
        "backend_after_import",
    ]
    notebook = nbformat.v4.new_notebook()
    notebook.cells = [nbformat.v4.new_code_cell(source) for source in cells]
    client = nbclient.NotebookClient(notebook, timeout=120, kernel_name="python3",
                                     resources={"metadata": {"path": str(tmp_path)}})
    client.execute()
    metrics, plot, backend = (_outputs(c) for c in notebook.cells)
    # the metrics table renders as a DataFrame with its units
    assert "text/html" in metrics[0]["data"]
    assert "settling_time" in metrics[0]["data"]["text/plain"]
    assert " rad.s " in metrics[0]["data"]["text/plain"]
    # the figure is shown exactly once, as an image (pyplot keeps no second copy)
    assert [o for o in plot if "image/png" in o["data"]] == plot and len(plot) == 1
    # importing twodof left the kernel's inline backend alone
    assert "inline" in backend[0]["data"]["text/plain"]
