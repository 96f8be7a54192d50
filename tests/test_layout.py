"""The package layout: lights own their geometry (one function for shading
and shadow rays), the old flat modules are gone, one function finds the shipped data."""

from __future__ import annotations

import importlib.util
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import spectral as sp
from spectral import SpectralError, SurfacePoints, geometric_factors, scene_from_dict
from spectral.scene.lights import Light, LightGeometry

REPO = Path(__file__).resolve().parent.parent
COARSE = sp.WavelengthGrid(400, 700, 20)


def two_light_scene(**settings):
    return scene_from_dict(
        {
            "settings": {"grid": "400:700:20", **settings},
            "lights": [
                {"kind": "directional", "spectrum": "cie:D65", "direction": [0, 0, 1]},
                {
                    "kind": "point",
                    "spectrum": "cie:A",
                    "position": [0, 3, 4],
                    "attenuation": [1, 0.5, 0.25],
                },
                {"kind": "ambient", "spectrum": "cie:D65", "intensity": 0.1},
            ],
            "materials": [{"name": "m", "diffuse": 0.5, "specular": 0.2, "exponent": 8}],
        }
    )


# --- lights own their geometry ------------------------------------------------------------


def test_point_light_geometry_is_direction_distance_and_attenuation():
    scene = two_light_scene()
    point = scene.lights[1]
    at = np.array([[0.0, 0.0, 0.0], [0.0, 3.0, 0.0], [0.0, 3.0, 4.0]])
    geometry = point.geometry(at)
    np.testing.assert_allclose(geometry.distance, [5.0, 4.0, 0.0])
    np.testing.assert_allclose(geometry.direction[:2], [[0, 0.6, 0.8], [0, 0, 1]])
    # 1/(a + b r + c r²) with (1, 0.5, 0.25): r = 5 → 1/9.75, r = 4 → 1/7, r = 0 → 1
    np.testing.assert_allclose(geometry.falloff, [1 / 9.75, 1 / 7, 1.0])
    # the physical flavour's default 1/r²: infinite at the light itself counts as nothing
    physical = replace(point, attenuation=(0.0, 0.0, 1.0)).geometry(at)
    np.testing.assert_allclose(physical.falloff, [1 / 25, 1 / 16, 0.0])


def test_directional_light_geometry_is_one_direction_at_infinity():
    light = two_light_scene().lights[0]
    geometry = light.geometry(np.zeros((4, 3)))
    assert geometry.direction.shape == (3,)
    np.testing.assert_array_equal(geometry.direction, [0, 0, 1])
    assert geometry.distance == math.inf and geometry.falloff == 1.0


def test_ambient_light_has_no_geometry():
    ambient = two_light_scene().lights[2]
    with pytest.raises(SpectralError, match="ambient light has no direction"):
        ambient.geometry(np.zeros((1, 3)))


def test_shading_and_shadow_rays_both_ask_the_light(monkeypatch):
    """Moving a light by its geometry alone moves both its shading and its shadow rays."""
    from spectral.renderer.raycast import visibility

    scene = scene_from_dict(
        {
            "settings": {"grid": "400:700:20", "shadows": True},
            "lights": [
                {"kind": "point", "spectrum": "cie:D65", "position": [0, 0, 10]},
            ],
            "materials": [{"name": "m", "diffuse": 0.5}],
            "camera": {"position": [0, 0, 20], "look_at": [0, 0, 0], "resolution": [8, 6]},
            "objects": [{"kind": "sphere", "center": [0, 0, 5], "radius": 1, "material": "m"}],
        }
    )
    position = np.zeros((1, 3))
    normal = np.array([[0.0, 0.0, 1.0]])
    points = SurfacePoints(position, normal, np.zeros(1, dtype=np.intp))
    assert not visibility(scene, position, normal, 1e-6)[0, 0]  # the sphere is in between
    before = geometric_factors(points, scene).diffuse[0, 0]

    real = Light.geometry

    def halfway(self, at):  # the same direction, the light only 2 units away, half as bright
        g = real(self, at)
        return LightGeometry(g.direction, np.full(len(at), 2.0), g.falloff * 0.5)

    monkeypatch.setattr(Light, "geometry", halfway)
    assert visibility(scene, position, normal, 1e-6)[0, 0]  # nothing within 2 units
    assert geometric_factors(points, scene).diffuse[0, 0] == pytest.approx(before * 0.5)


def test_geometric_factors_of_a_point_light_by_hand():
    scene = two_light_scene()
    at = np.array([[0.0, 0.0, 0.0]])
    points = SurfacePoints(at, np.array([[0.0, 0.0, 1.0]]), np.zeros(1, dtype=np.intp))
    factors = geometric_factors(points, scene)
    # directional along the normal: cos 1; point light at (0, 3, 4): cos 0.8 × 1/9.75
    np.testing.assert_allclose(factors.diffuse[:, 0], [1.0, 0.8 / 9.75])


# --- the layout ---------------------------------------------------------------------------

OLD_MODULES = (
    "spectrum",
    "library",
    "_colour",
    "observer",
    "camera",
    "objects",
    "shading",
    "fileio",
    "exr",
    "vertices",
    "image",
    "preview",
    "compare",
    "photometry",
    "plots",
)


@pytest.mark.parametrize("name", OLD_MODULES)
def test_old_flat_modules_are_gone(name):
    assert importlib.util.find_spec(f"spectral.{name}") is None
    assert not (REPO / "spectral" / f"{name}.py").exists()


def test_renderer_scene_and_cli_are_packages():
    for name in ("renderer", "scene", "cli"):
        assert not (REPO / "spectral" / f"{name}.py").exists()
        assert (REPO / "spectral" / name / "__init__.py").is_file()


def test_every_public_name_is_importable():
    for name in sp.__all__:
        assert getattr(sp, name) is not None, name
    assert callable(sp.render)  # not shadowed by the renderer package


def test_one_function_finds_the_shipped_data():
    from spectral.optics import data_dir as optics_data
    from spectral.spectra.library import data_dir, shipped_dir

    assert data_dir() == REPO / "spectra"  # a checkout: the repository's folder
    assert shipped_dir() == data_dir() == optics_data()
    assert (data_dir() / "metals").is_dir() and (data_dir() / "glasses").is_dir()


# --- one film exit ------------------------------------------------------------------------


def film_scene():
    return scene_from_dict(
        {
            "settings": {"grid": "400:700:20", "background": "cie:A"},
            "lights": [
                {"kind": "point", "spectrum": "cie:F11", "position": [2, 3, 6]},
                {"kind": "ambient", "spectrum": "cie:D65", "intensity": 0.2},
            ],
            "materials": [{"name": "m", "diffuse": "colorchecker:cyan", "specular": 0.3}],
            "camera": {"position": [0, 0, 8], "look_at": [0, 0, 0], "resolution": [16, 12]},
            "objects": [{"kind": "sphere", "center": [0, 0, 0], "radius": 2, "material": "m"}],
        }
    )


def doubling_projection(monkeypatch) -> None:
    """Every colour that leaves through Projection comes out twice as bright."""
    from spectral.colorimetry.projection import Projection

    real = Projection.__call__
    monkeypatch.setattr(Projection, "__call__", lambda self, values: 2 * real(self, values))


@pytest.mark.parametrize("backend", ["numpy", "compiled"])
@pytest.mark.parametrize("path", ["fast", "reference"])
def test_every_colour_of_a_render_leaves_through_the_projection(monkeypatch, path, backend):
    """A projection that doubles every colour doubles both models' images, background
    included: no way from spectra to colour bypasses it, on either backend."""
    monkeypatch.setenv("SPECTRAL_BACKEND", backend)
    scene = film_scene()
    before = sp.render(scene, ("spectral", "rgb"), path=path, progress=False).images
    doubling_projection(monkeypatch)
    after = sp.render(scene, ("spectral", "rgb"), path=path, progress=False).images
    for model in ("spectral", "rgb"):
        assert before[model].max() > 0
        np.testing.assert_array_equal(after[model], 2 * before[model])


def test_vertex_shading_leaves_through_the_projection(monkeypatch):
    scene = film_scene()
    points = SurfacePoints(
        np.zeros((2, 3)), np.array([[0.0, 0.0, 1.0], [0.6, 0.0, 0.8]]), np.zeros(2, np.intp)
    )
    before = {m: sp.shade(points, scene, m) for m in ("spectral", "rgb")}
    reference = sp.shade(points, scene, "spectral", "reference")
    doubling_projection(monkeypatch)
    for model in ("spectral", "rgb"):
        np.testing.assert_array_equal(sp.shade(points, scene, model), 2 * before[model])
    np.testing.assert_array_equal(sp.shade(points, scene, "spectral", "reference"), 2 * reference)


# --- the loader keeps what the user wrote; rgbmodel makes the RGB model's inputs ----------

SCENE_DIR = REPO / "spectral" / "scene"
COLOUR_MAKING = {"Projection", "rgb_to_reflectance", "white_spectrum", "_upsample", "prepare"}


def _imports(path: Path) -> set[tuple[str, str]]:
    """(module, name) of every import in ``path`` outside ``if TYPE_CHECKING:`` blocks."""
    import ast

    tree = ast.parse(path.read_text())
    typing_only = _architecture().typing_only(tree)
    found = set()
    for node in ast.walk(tree):
        if id(node) in typing_only:
            continue
        if isinstance(node, ast.ImportFrom):
            found |= {(node.module or "", alias.name) for alias in node.names}
        elif isinstance(node, ast.Import):
            found |= {(alias.name, "") for alias in node.names}
    return found


@pytest.mark.parametrize("path", sorted(SCENE_DIR.glob("*.py")), ids=lambda p: p.name)
def test_the_scene_package_makes_no_colour(path):
    """The scene keeps what the user wrote: it projects nothing, and builds only the
    render's exit (Scene.projection: a Projection of its grid, observer and space)."""
    for module, name in _imports(path):
        if (path.name, module.lstrip("."), name) == (
            "loader.py",
            "colorimetry.projection",
            "Projection",
        ):
            continue
        assert not module.lstrip(".").startswith(("rgbmodel", "colorimetry.upsampling")), module
        assert not module.lstrip(".").startswith("colorimetry.projection"), (module, name)
        assert name not in COLOUR_MAKING, (module, name)
        if module.lstrip(".") == "colorimetry.spaces":
            assert name == "colour_space"  # [settings] space: the name is checked at load


def test_rgb_is_kept_at_load_and_made_into_spectra_at_set_up():
    from spectral.rgbmodel import prepare

    scene = scene_from_dict(
        {
            "settings": {"grid": "400:700:20", "background": "colorchecker:white 9.5"},
            "lights": [{"kind": "directional", "spectrum": [1, 0.5, 0.25], "direction": [0, 0, 1]}],
            "materials": [{"name": "m", "diffuse": [0.2, 0.4, 0.6], "specular": 0.1}],
        }
    )
    light, material = scene.lights[0], scene.materials[0]
    assert light.spectrum is None and light.rgb is None
    np.testing.assert_array_equal(light.given.rgb, [1, 0.5, 0.25])
    assert material.diffuse is None and material.specular.values[0] == 0.1
    np.testing.assert_array_equal(material.diffuse_rgb, [0.2, 0.4, 0.6])
    assert scene.background.quantity is sp.Quantity.REFLECTANCE  # as the user named it

    made = prepare(scene)
    assert prepare(scene) is made and prepare(made) is made  # once per scene
    np.testing.assert_allclose(scene.projection()(made.lights[0].spectrum), [1, 0.5, 0.25], 5e-3)
    np.testing.assert_array_equal(made.lights[0].rgb, [1, 0.5, 0.25])
    np.testing.assert_allclose(
        scene.projection().reflectance_rgb(made.materials[0].diffuse), [0.2, 0.4, 0.6], atol=1e-3
    )
    # a reflectance background is seen under the space's white at luminance 1
    assert made.background.quantity is sp.Quantity.RELATIVE
    assert scene.projection().xyz(made.background)[1] == pytest.approx(0.9, rel=0.05)


def test_rgb_optics_coefficients_are_made_at_set_up_too():
    from spectral.rgbmodel import prepare

    scene = scene_from_dict(
        {
            "settings": {"grid": "400:700:20"},
            "materials": [
                {"name": "mirror", "kind": "mirror", "mirror": [0.9, 0.5, 0.2]},
                {"name": "glass", "kind": "dielectric", "ior": 1.5, "transmittance": [1, 1, 0.5]},
            ],
        }
    )
    mirror, glass = scene.materials
    assert mirror.mirror is None and mirror.specular_ray and glass.transmittance is None
    made = prepare(scene).materials
    colour = scene.projection().reflectance_rgb
    np.testing.assert_allclose(colour(made[0].mirror), [0.9, 0.5, 0.2], atol=2e-3)
    np.testing.assert_allclose(colour(made[1].transmittance), [1, 1, 0.5], atol=2e-3)


def test_errors_found_when_rgb_spectra_are_made_name_the_scene_entry():
    one = SurfacePoints(np.zeros((1, 3)), np.array([[0.0, 0.0, 1.0]]), np.zeros(1, np.intp))
    bright = scene_from_dict(
        {
            "lights": [
                {
                    "kind": "directional",
                    "spectrum": [1, 1, 1],
                    "direction": [0, 0, 1],
                    "intensity": 1e25,
                }
            ],
            "materials": [{"name": "m"}],
        },
        "s.toml",
    )
    with pytest.raises(SpectralError, match=r"^s\.toml: \[\[lights\]\] #1: key 'intensity': "):
        sp.shade(one, bright)
    hot = scene_from_dict(
        {
            "settings": {"shading": "physical"},
            "lights": [{"kind": "directional", "direction": [0, 0, 1]}],
            "materials": [{"name": "m", "diffuse": [0.9, 0.9, 0.9], "specular": 0.5}],
        },
        "p.toml",
    )
    with pytest.raises(SpectralError, match=r"^p\.toml: \[\[materials\]\] #1 \('m'\): diffuse \+"):
        sp.shade(one, hot)


def test_one_cli_module_per_command():
    import argparse

    from spectral.cli import build_parser

    commands = {"demo", "render", "compare", "view", "spectra", "light", "shade", "compile"}
    (sub,) = [a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)]
    assert set(sub.choices) == commands
    for name in commands:
        module = importlib.import_module(f"spectral.cli.{name}")
        assert callable(module.add_parser)


# --- the import graph: layers that only import downwards ----------------------------------


def _architecture():
    """scripts/draw_architecture.py: the layer table and the import graph it draws."""
    import importlib
    import sys

    sys.path.insert(0, str(REPO / "scripts"))
    try:
        return importlib.import_module("draw_architecture")
    finally:
        sys.path.remove(str(REPO / "scripts"))


UPWARD: set[tuple[str, str]] = set()
"""(importing module, imported module) pairs allowed to point up a layer: each a lazy import
for start-up time, with a comment saying so (at most 3)."""


def test_the_import_graph_has_no_cycles():
    graph = _architecture().import_graph(REPO)
    edges: dict[str, set[str]] = {}
    for a, b in graph:
        edges.setdefault(a, set()).add(b)
    state: dict[str, int] = {}
    cycles = []

    def visit(node: str, trail: list[str]) -> None:
        state[node] = 1
        for nxt in sorted(edges.get(node, ())):
            if state.get(nxt) == 1:
                cycles.append([*trail[trail.index(nxt) :], nxt])
            elif nxt not in state:
                visit(nxt, [*trail, nxt])
        state[node] = 2

    for node in sorted(edges):
        if node not in state:
            visit(node, [node])
    assert cycles == []


def test_the_layers_import_only_downwards():
    arch = _architecture()
    layer = {room: i for i, rooms in enumerate(arch.LAYERS) for room in rooms}
    graph = arch.import_graph(REPO)
    rooms = {arch.room(m) for pair in graph for m in pair}
    assert rooms <= set(layer), rooms - set(layer)  # every room has its layer
    upward = {
        (a, b): lazy for (a, b), lazy in graph.items() if layer[arch.room(a)] < layer[arch.room(b)]
    }
    assert set(upward) == UPWARD and len(UPWARD) <= 3
    assert all(upward.values())  # each a lazy import


def test_no_module_imports_a_private_name_of_another():
    import ast

    for path in (REPO / "spectral").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if not isinstance(node, ast.ImportFrom):
                continue
            if not (node.level or (node.module or "").startswith("spectral")):
                continue
            names = [a.name for a in node.names if a.name.startswith("_")]
            names += [part for part in (node.module or "").split(".") if part.startswith("_")]
            private = [n for n in names if n not in ("__version__", "_version")]
            assert not private, (path.name, node.module, private)
