"""Relighting a direct render (spectral/renderer/relight.py): the per-pixel factors rebuild
the render, a light given another spectrum gives the render made under it, and renders
that cannot be relit say why. The page's script does the same sums
(tests/test_view_page.py holds it to these renders in a browser)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import spectral as sp
from spectral.demo import scene_under
from spectral.renderer.relight import (
    light_factors,
    relight_problem,
    relight_spectra,
    render_relighting,
)
from spectral.renderer.tables import channel_tables
from spectral.scene.lights import light_under

SIZE = (24, 16)


def close(relit: np.ndarray, rendered: np.ndarray, rtol: float = 1e-5) -> float:
    """The largest error of ``relit`` relative to ``rendered`` (and to 1e-6 of its peak, so
    that channels near zero are held to the image's scale)."""
    scale = np.abs(rendered) + 1e-6 * np.abs(rendered).max()
    worst = float(np.max(np.abs(relit - rendered) / scale))
    assert worst < rtol, worst
    return worst


def example(name: str, samples: int = 1, models=("spectral", "rgb"), light: str | None = None):
    scene = sp.load_scene(sp.example_scene_path(name))
    if light is not None:
        scene = scene_under(sp.example_scene_path(name), light)
    camera = scene.camera.with_resolution(*SIZE).with_samples(samples)
    return sp.render(scene, models, camera=camera, progress=False)


def under(result, relighting, name: str) -> dict:
    """The result's images relit with every light under ``name``."""
    k = relighting.names.index(name)
    return relighting.relit(result.images, dict.fromkeys(range(len(relighting.lights)), k))


@pytest.mark.parametrize(
    ("scene", "samples", "models"),
    [
        ("colorchecker", 1, ("spectral", "rgb")),
        ("two_lights", 4, ("spectral", "rgb")),
        ("spot_lights", 1, ("spectral", "rgb")),
        ("fluorescent", 1, ("spectral", "rgb", "rgb-reduced", "rgb-d65")),
    ],
    ids=["colorchecker D65", "two lights, 4 samples", "spot lights", "fluorescent, physical"],
)
def test_relit_under_cie_a_is_the_render_under_cie_a(scene, samples, models):
    result = example(scene, samples, models)
    relighting = render_relighting(result)
    assert relighting.models == models
    # Each light as rendered: the images themselves, bit for bit.
    same = relighting.relit(result.images, {i: li.rendered for i, li in
                                            enumerate(relighting.lights)})  # fmt: skip
    for model in models:
        np.testing.assert_array_equal(same[model], result.images[model])
    relit = under(result, relighting, "cie:A")
    made = example(scene, samples, models, light="cie:A")  # render --light cie:A
    for model in models:
        close(relit[model], made.images[model])


def test_the_factors_rebuild_the_whole_render():
    """Σ w·A + Σ_l (D̄·P^d + S̄·P^s) + the background's share: the image, every pixel."""
    result = example("two_lights", samples=4)
    scene, factors = result.scene, light_factors(result.scene, result.camera)
    pixel = factors.pixel()
    hit_share = np.bincount(pixel, factors.weight, SIZE[0] * SIZE[1])
    for model, group in (("spectral", "projected"), ("rgb", "rgb")):
        tables = channel_tables(scene, group, scene.projection()).phong
        m = factors.material
        colour = factors.weight[:, None] * tables.ambient[m]
        for light in range(factors.diffuse.shape[0]):
            colour += factors.diffuse[light][:, None] * tables.diffuse[m, light]
            colour += factors.specular[light][:, None] * tables.specular[m, light]
        image = np.zeros((SIZE[0] * SIZE[1], 3))
        np.add.at(image, pixel, colour)
        background = channel_tables(scene, group, scene.projection()).seen_background()
        image += (1 - hit_share)[:, None] * background
        close(image.reshape(SIZE[1], SIZE[0], 3), result.images[model].astype(np.float64))
    # Every camera sample is counted once: the shares of a pixel add up to at most 1.
    assert hit_share.max() <= 1 + 1e-12 and set(np.unique(factors.count)) >= {1, 2}


def test_a_light_under_another_spectrum_is_the_loaders():
    for name in ("colorchecker", "two_lights", "spot_lights", "fluorescent"):
        scene = sp.load_scene(sp.example_scene_path(name))
        loaded = scene_under(sp.example_scene_path(name), "blackbody:3000")
        shape = sp.resolve("blackbody:3000", scene.grid, "emission",
                           extrapolate=scene.settings.extrapolate)  # fmt: skip
        for light, expected in zip(scene.lights, loaded.lights, strict=True):
            relit = light_under(light, shape, scene.settings.shading, scene.settings.observer)
            np.testing.assert_allclose(relit.spectrum.values, expected.spectrum.values,
                                       rtol=1e-12, atol=0)  # fmt: skip
            assert relit.kind == light.kind
            assert relit.spectrum.quantity == expected.spectrum.quantity


def test_a_light_given_as_rgb_keeps_its_amount():
    scene = sp.scene_from_dict({
        "settings": {"shading": "physical"},
        "lights": [{"kind": "point", "spectrum": [1.0, 0.5, 0.2], "position": [0, 0, 3],
                    "power": 2.0}],
        "materials": [{"name": "grey", "diffuse": 0.5, "specular": 0.0}],
        "objects": [{"kind": "sphere", "center": [0, 0, 0], "radius": 1, "material": "grey"}],
        "camera": {"position": [0, 0, 4], "look_at": [0, 0, 0], "resolution": list(SIZE)},
    })  # fmt: skip
    result = sp.render(scene, progress=False)
    relighting = render_relighting(result)
    (light,) = relighting.lights
    assert light.rendered == -1 and light.spectrum == "RGB as given"
    relit = under(result, relighting, "cie:D65")
    named = sp.scene_from_dict({
        "settings": {"shading": "physical"},
        "lights": [{"kind": "point", "spectrum": "cie:D65", "position": [0, 0, 3], "power": 2.0}],
        "materials": [{"name": "grey", "diffuse": 0.5, "specular": 0.0}],
        "objects": [{"kind": "sphere", "center": [0, 0, 0], "radius": 1, "material": "grey"}],
        "camera": {"position": [0, 0, 4], "look_at": [0, 0, 0], "resolution": list(SIZE)},
    })  # fmt: skip
    made = sp.render(named, progress=False)
    for model in ("spectral", "rgb"):
        close(relit[model], made.images[model])


def test_the_offered_spectra_are_the_cie_illuminants_blackbodies_and_leds():
    offered = relight_spectra()
    families = {family for family, _ in offered}
    assert families == {"CIE illuminant", "blackbody", "LED"}
    names = [name for _, name in offered]
    assert {"cie:D65", "cie:A", "cie:F11", "blackbody:2856", "led:460"} <= set(names)
    result = example("two_lights")
    relighting = render_relighting(result)
    # The scene's own lights first; a spectrum the grid cannot hold is left out.
    assert relighting.names[:3] == ("led:460", "cie:A", "cie:D65")
    assert relighting.spectra.shape == (len(relighting.names), result.scene.grid.count)
    np.testing.assert_allclose(relighting.spectra.max(axis=1), 1.0)
    assert [li.rendered for li in relighting.lights] == [0, 1, 2]


def test_renders_that_bounce_light_cannot_be_relit():
    glass = sp.load_scene(sp.example_scene_path("glass_spheres"))
    assert "whitted integrator" in relight_problem(glass)
    cornell = sp.load_scene(sp.example_scene_path("cornell_box"))
    assert "path integrator" in relight_problem(cornell)
    # A whitted scene without mirrors or glass renders through direct: it can be relit.
    plain = sp.load_scene(sp.example_scene_path("colorchecker"))
    whitted = replace(plain, settings=replace(plain.settings, integrator="whitted"))
    assert relight_problem(whitted) is None
    with pytest.raises(sp.SpectralError, match="cannot be relit: whitted integrator"):
        render_relighting(sp.render(glass, camera=glass.camera.with_resolution(8, 6)
                                    .with_samples(1), progress=False))  # fmt: skip
