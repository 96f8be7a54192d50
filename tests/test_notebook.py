"""docs/notebook.ipynb runs in a Jupyter kernel: the render and the spectrum show as PNGs and
the probe it prints is the probe of the same render made here."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

import spectral as sp

NOTEBOOK = Path(__file__).resolve().parent.parent / "docs" / "notebook.ipynb"


@pytest.fixture(scope="module")
def executed():
    nbformat = pytest.importorskip("nbformat", reason="nbformat is not installed (test extra)")
    nbclient = pytest.importorskip("nbclient", reason="nbclient is not installed (test extra)")
    pytest.importorskip("ipykernel", reason="ipykernel is not installed (test extra)")
    notebook = nbformat.read(NOTEBOOK, as_version=4)
    repo = str(NOTEBOOK.parent.parent)  # the kernel imports this checkout's package
    saved = os.environ.get("PYTHONPATH")
    os.environ["PYTHONPATH"] = os.pathsep.join(p for p in (repo, saved) if p)
    try:
        client = nbclient.NotebookClient(notebook, timeout=120, kernel_name="python3")
        kernel = client.setup_kernel(cwd=str(NOTEBOOK.parent))
        try:
            kernel.__enter__()
        except Exception as exc:  # no kernel here (no kernelspec, no sockets): say why
            pytest.skip(f"a Jupyter kernel cannot start here: {type(exc).__name__}: {exc}")
        try:
            for index, cell in enumerate(notebook.cells):
                client.execute_cell(cell, index)
        finally:
            kernel.__exit__(None, None, None)
    finally:
        if saved is None:
            os.environ.pop("PYTHONPATH")
        else:
            os.environ["PYTHONPATH"] = saved
    return [cell for cell in notebook.cells if cell.cell_type == "code"]


def pngs(cell) -> list[bytes]:
    import base64

    results = [o for o in cell.outputs if o.get("output_type") == "execute_result"]
    return [base64.b64decode(o["data"]["image/png"]) for o in results if "image/png" in o["data"]]


def test_the_render_and_the_spectrum_show_as_pngs(executed):
    render_cell, spectrum_cell, _ = executed
    (render_png,) = pngs(render_cell)
    (spectrum_png,) = pngs(spectrum_cell)
    assert render_png[:8] == spectrum_png[:8] == b"\x89PNG\r\n\x1a\n"
    scene = sp.load_scene(sp.example_scene_path("two_lights"))
    result = sp.render(scene, camera=scene.camera.with_resolution(32, 24), progress=False)
    assert render_png == result._repr_png_()  # the same preview as made here
    assert spectrum_png == sp.resolve("colorchecker:cyan", scene.grid)._repr_png_()


def test_the_printed_probe_is_the_probe_of_the_render(executed):
    scene = sp.load_scene(sp.example_scene_path("two_lights"))
    camera = scene.camera.with_resolution(32, 24)
    result = sp.render(scene, camera=camera, keep_spectra=True, progress=False)
    probe = result.probe(16, 18)
    printed = "".join(o.get("text", "") for o in executed[2].outputs if o.get("name") == "stdout")
    assert printed.strip() == str(probe)
    assert f"ΔE 2000 rgb vs spectral: {probe.delta_e['rgb']:.4f}" in printed
    rgb = " ".join(f"{v:.6g}" for v in result.images["rgb"][18, 16])
    assert f"rgb: linear srgb-linear {rgb}" in printed
