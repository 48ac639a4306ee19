"""Notebook figures (issue 28, item 4): in a real Jupyter kernel, started by nbclient from this interpreter, the
figures of :func:`tlsph.viz.view.view_figure` and :func:`~tlsph.viz.view.compare_figure` display as image/png
without ``%matplotlib inline`` (their ``_repr_png_``), where a plain matplotlib Figure shows only its text repr
(so the kernel does not render figures by itself). The notebook runs a short 1D SPH run in the kernel.

Slow: the kernel's start-up and its own import of numba and the solver (compiled there or read from numba's
cache) take some seconds; ``make test-slow`` runs it."""

from __future__ import annotations

import base64
import json
import sys

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")

KERNEL = "tlsph-test-python3"  # a kernel spec of this interpreter, in a JUPYTER_PATH of the test's own
PNG = b"\x89PNG\r\n\x1a\n"


def _kernel_spec(root) -> None:
    spec = root / "kernels" / KERNEL
    spec.mkdir(parents=True)
    (spec / "kernel.json").write_text(json.dumps({
        "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
        "display_name": "tlsph test (this interpreter)", "language": "python"}))


def _outputs(cell) -> list[dict]:
    return [o for o in cell.outputs if o.get("output_type") in ("execute_result", "display_data")]


@pytest.mark.slow
def test_view_and_compare_figures_display_as_png_in_a_kernel(tmp_path, monkeypatch):
    jupyter = tmp_path / "jupyter"
    _kernel_spec(jupyter)
    monkeypatch.setenv("JUPYTER_PATH", str(jupyter))
    monkeypatch.setenv("JUPYTER_RUNTIME_DIR", str(tmp_path / "runtime"))
    monkeypatch.setenv("IPYTHONDIR", str(tmp_path / "ipython"))
    monkeypatch.setenv("NUMBA_NUM_THREADS", "2")
    run_dir = tmp_path / "run"
    cells = [
        "import tlsph\nfrom tlsph.viz import view\n"
        f"res = tlsph.run('sph-1d-101', {{'geometry.n_x': 51, 'output.end_time': 0.5, 'output.times': [0.25, 0.5], "
        f"'output.report_time': 0.5}}, out={str(run_dir)!r})\nres.summary['status']",
        "view.view_figure(res)",
        "view.compare_figure([res], 'eps')",
        "from matplotlib.figure import Figure\nFigure(figsize=(2, 2))",  # control: no magic renders a Figure
    ]
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(c) for c in cells])
    nb.metadata["kernelspec"] = {"name": KERNEL, "display_name": KERNEL, "language": "python"}
    client = nbclient.NotebookClient(nb, kernel_name=KERNEL, timeout=300,
                                     resources={"metadata": {"path": str(tmp_path)}})
    client.execute()

    run, fig_view, fig_compare, control = nb.cells
    assert any("'complete'" in o["data"].get("text/plain", "") for o in _outputs(run)), run.outputs
    for cell in (fig_view, fig_compare):
        outs = _outputs(cell)
        assert len(outs) == 1, cell.outputs
        data = outs[0]["data"]
        assert "image/png" in data, data.keys()
        png = base64.b64decode(data["image/png"])
        assert png[:8] == PNG and len(png) > 20_000
        width = int.from_bytes(png[16:20], "big")
        assert width > 1000  # the whole figure at its dpi, not a thumbnail
    plain = _outputs(control)
    assert plain and "image/png" not in plain[0]["data"] and "<Figure size" in plain[0]["data"]["text/plain"]
    assert (run_dir / "summary.json").is_file()
