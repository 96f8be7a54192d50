"""The compiled path kernel: the same paths, random numbers and decisions as
the numpy integrator (the reference), so the same radiance to rounding, on every kind of
light, material, shape and model, with either sampler; the one fallback rule to numpy and
that it is taken."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import spectral as sp
from spectral.renderer import path, path_compiled
from spectral.renderer.path import path_setup, trace_samples_numpy
from spectral.renderer.path_compiled import trace_samples_compiled
from spectral.renderer.render import render
from spectral.scene.camera import pass_sample_ids
from spectral.scene.loader import scene_from_dict
from spectral.scene.settings import SAMPLERS


@pytest.fixture(autouse=True)
def compiled_engine(monkeypatch):
    """The compiled backend even for these small renders on an empty numba cache (they
    would run on numpy): the kernel and the numpy integrator trace through the compiled
    engine's hits (a setup made with backend="numpy" below traces the numpy engine's)."""
    monkeypatch.setenv("SPECTRAL_BACKEND", "compiled")


GRID = "400:700:20"  # 16 bands: small tables, and dispersion still parts them
PRISM = sp.example_scene_path("colorchecker").parent / "prism_60.obj"
RTOL = 1e-9


@pytest.fixture(params=SAMPLERS)
def sampler(request) -> str:
    """Each sampler in turn: the kernel draws its numbers as the numpy integrator does."""
    return request.param


def with_sampler(sc, sampler):
    return replace(sc, settings=replace(sc.settings, sampler=sampler))


def icosphere_obj(tmp_path) -> str:
    """A closed mesh without normals (shaded smooth from its faces), written as OBJ."""
    import trimesh

    mesh = trimesh.creation.icosphere(subdivisions=1, radius=0.5)
    file = tmp_path / "ball.obj"
    lines = [f"v {x:.9f} {y:.9f} {z:.9f}" for x, y, z in mesh.vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in mesh.faces]
    file.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return str(file)


def cylinder_obj(tmp_path) -> str:
    """A closed 16-sided cylinder without normals, written as OBJ: smoothed across its
    sides' 22.5° edges, sharp at its caps' 90° edges (the default 30° crease)."""
    import trimesh

    mesh = trimesh.creation.cylinder(radius=0.25, height=0.4, sections=16)
    file = tmp_path / "can.obj"
    lines = [f"v {x:.9f} {y:.9f} {z:.9f}" for x, y, z in mesh.vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in mesh.faces]
    file.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return str(file)


def scene(settings=None, **tables):
    data = {"settings": {"shading": "physical", "integrator": "path", "grid": GRID}}
    data["settings"].update(settings or {})
    data["camera"] = {"position": [0, 1.2, 5], "look_at": [0, 0, 0], "fov": 45,
                      "resolution": [14, 10], "samples": 2, "seed": 11}  # fmt: skip
    data.update(tables)
    return scene_from_dict(data, "kernel.toml")


def lights_and_materials(tmp_path):
    """Point (attenuated), directional, ambient and spot (smooth and hard-edged) lights, a
    background; Phong of several exponents with and without Whitted's mirror term, a
    checker floor, a mirror, a gold conductor, clear absorbing glass, a fluorescent Post-It
    ball, transformed spheres and boxes, a smooth mesh and one smoothed below its crease
    angle."""
    return scene(
        {"max_depth": 7, "background": "colorchecker:cyan"},
        lights=[
            {"kind": "point", "position": [2, 3, 2], "spectrum": "blackbody:3000",
             "power": 300, "attenuation": [0.5, 0.1, 1.0]},
            {"kind": "directional", "direction": [-1, 1, 1], "spectrum": "cie:D65",
             "irradiance": 2},
            {"kind": "ambient", "spectrum": "cie:A", "radiance": 0.3},
            {"kind": "spot", "position": [-1.2, 2.5, 2.0], "look_at": [-1.2, 0, 0],
             "spectrum": "led:530", "power": 40, "cone_angle": 25, "falloff_start": 15},
            {"kind": "spot", "position": [1.5, 2, 1.5], "axis": [-1.1, -2.3, -0.5],
             "spectrum": "cie:F11", "intensity": 8, "cone_angle": 20, "falloff_start": 20},
        ],
        materials=[
            {"name": "plastic", "diffuse": "colorchecker:red", "specular": 0.25, "exponent": 8},
            {"name": "shiny", "diffuse": 0.2, "specular": 0.5, "exponent": 300, "mirror": 0.2},
            {"name": "floor", "diffuse": {"checker": ["constant:0.8", "colorchecker:blue"],
             "scale": 0.5}, "specular": 0.1, "exponent": 20},
            {"name": "mirror", "kind": "mirror", "mirror": "colorchecker:yellow"},
            {"name": "gold", "kind": "conductor", "ior": "Au"},
            {"name": "glass", "kind": "dielectric", "ior": 1.5, "transmittance": 0.6},
            {"name": "black", "diffuse": 0.0, "specular": 0.0},
            {"name": "pink", "fluorescence": "postit_pink", "specular": 0.04, "exponent": 30},
        ],
        objects=[
            {"kind": "sphere", "center": [-1.2, 0, 0], "radius": 0.6, "material": "plastic",
             "transform": {"scale": [1, 1.4, 0.8], "rotate": [0, 0, 20]}},
            {"kind": "box", "min": [-0.4, -0.4, -0.4], "max": [0.4, 0.4, 0.4],
             "material": "shiny",
             "transform": {"rotate": [10, 35, 0], "translate": [0.4, -0.3, 1]}},
            {"kind": "plane", "point": [0, -0.7, 0], "normal": [0, 1, 0], "material": "floor"},
            {"kind": "sphere", "center": [1.4, 0.1, -0.5], "radius": 0.5, "material": "mirror"},
            {"kind": "sphere", "center": [0.2, 0.9, -1.2], "radius": 0.45, "material": "gold"},
            {"kind": "sphere", "center": [-0.3, -0.2, 1.9], "radius": 0.35, "material": "glass"},
            {"kind": "mesh", "file": icosphere_obj(tmp_path), "material": "plastic",
             "transform": {"translate": [-0.4, 0.9, 0.2]}},
            {"kind": "mesh", "file": cylinder_obj(tmp_path), "material": "shiny",
             "transform": {"rotate": [70, 0, 20], "translate": [1.0, -0.4, 1.5]}},
            {"kind": "rectangle", "center": [0, 0, -2.5], "normal": [0, 0, 1], "up": [0, 1, 0],
             "size": [8, 4], "material": "black"},
            {"kind": "sphere", "center": [-1.1, -0.3, 1.2], "radius": 0.35, "material": "pink"},
        ],
    )  # fmt: skip


def area_lights(tmp_path):
    """Area lights on a turned rectangle, a scaled two-sided sphere and a mesh; Phong
    receivers whose lobes meet the emitters (a fluorescent Post-It among them), and a
    mirror that shows them."""
    return scene(
        {"max_depth": 6},
        materials=[
            {"name": "panel", "diffuse": 0.0, "specular": 0.0, "emission": "cie:F11",
             "radiance": 20},
            {"name": "bulb", "diffuse": 0.3, "specular": 0.0, "emission": "blackbody:2700",
             "power": 60, "two_sided": True},
            {"name": "prism", "diffuse": 0.0, "specular": 0.0, "emission": "cie:D65",
             "radiance": 5},
            {"name": "wall", "diffuse": "colorchecker:green", "specular": 0.2, "exponent": 40},
            {"name": "plastic", "diffuse": "colorchecker:orange", "specular": 0.2, "exponent": 5},
            {"name": "mirror", "kind": "mirror", "mirror": 0.9},
            {"name": "yellow", "fluorescence": "postit_yellow", "specular": 0.03, "exponent": 8},
        ],
        objects=[
            {"kind": "rectangle", "center": [0, 2, 0], "normal": [0, -1, 0], "up": [0, 0, 1],
             "size": [1.5, 1], "material": "panel", "transform": {"rotate": [15, 0, 10]}},
            {"kind": "sphere", "center": [0, 0, 0], "radius": 0.5, "material": "bulb",
             "transform": {"scale": 0.6, "translate": [1.3, 0.4, 0.3]}},
            {"kind": "mesh", "file": str(PRISM), "flat": True, "material": "prism",
             "transform": {"scale": 0.3, "translate": [-1.5, 0.6, -0.5]}},
            {"kind": "plane", "point": [0, -0.7, 0], "normal": [0, 1, 0], "material": "wall"},
            {"kind": "sphere", "center": [-0.3, -0.2, 0.4], "radius": 0.5, "material": "plastic"},
            {"kind": "sphere", "center": [0.6, 0.3, -1.2], "radius": 0.6, "material": "mirror"},
            {"kind": "sphere", "center": [-0.9, -0.4, -0.6], "radius": 0.3, "material": "yellow"},
        ],
    )  # fmt: skip


def dispersive_glass(tolerance):
    """Dispersive glass (a sphere and a prism mesh) with a hero band, beside clear glass,
    over a checker floor under a directional light and an environment."""
    return scene(
        {"max_depth": 12, "split_tolerance": tolerance},
        lights=[
            {"kind": "directional", "direction": [0.3, 1, 0.6], "spectrum": "cie:D65",
             "irradiance": 3},
            {"kind": "ambient", "spectrum": "constant:1", "radiance": 0.5},
        ],
        materials=[
            {"name": "flint", "kind": "dielectric", "ior": "N-SF11"},
            {"name": "crown", "kind": "dielectric", "ior": "N-BK7", "transmittance": 0.8},
            {"name": "clear", "kind": "dielectric", "ior": 1.33},
            {"name": "floor", "diffuse": {"checker": ["constant:0.9", "constant:0.1"],
             "scale": 0.3}, "specular": 0.0},
        ],
        objects=[
            {"kind": "sphere", "center": [-0.8, 0, 0], "radius": 0.6, "material": "flint"},
            {"kind": "mesh", "file": str(PRISM), "flat": True, "material": "crown",
             "transform": {"scale": 0.6, "translate": [0.7, -0.2, 0.5]}},
            {"kind": "sphere", "center": [0.2, 0.6, -1.0], "radius": 0.4, "material": "clear"},
            {"kind": "plane", "point": [0, -0.7, 0], "normal": [0, 1, 0], "material": "floor"},
        ],
    )  # fmt: skip


def thin_films():
    """A soap bubble (a thin_film sphere), a coated gold sphere, coated clear glass and a
    coated dispersive flint sphere, over a Phong floor under a point light and an
    environment."""
    return scene(
        {"max_depth": 8},
        lights=[
            {"kind": "point", "position": [1, 3, 2], "spectrum": "cie:D65", "intensity": 5},
            {"kind": "ambient", "spectrum": "constant:1", "radiance": 0.5},
        ],
        materials=[
            {"name": "bubble", "kind": "thin_film", "film": {"thickness_nm": 350, "ior": 1.33}},
            {"name": "gold", "kind": "conductor", "ior": "Au",
             "film": {"thickness_nm": 120, "ior": 1.45}},
            {"name": "lens", "kind": "dielectric", "ior": 1.52,
             "film": {"thickness_nm": 99.64, "ior": 1.38}},
            {"name": "flint", "kind": "dielectric", "ior": "N-SF11",
             "film": {"thickness_nm": 300, "ior": 1.38}},
            {"name": "floor", "diffuse": 0.6, "specular": 0.1, "exponent": 8},
        ],
        objects=[
            {"kind": "sphere", "center": [-0.9, 0, 0.3], "radius": 0.5, "material": "bubble"},
            {"kind": "sphere", "center": [0.9, 0, 0.3], "radius": 0.5, "material": "gold"},
            {"kind": "sphere", "center": [0.0, 0.1, 0.8], "radius": 0.35, "material": "lens"},
            {"kind": "sphere", "center": [0.0, 0.4, -0.8], "radius": 0.5, "material": "flint"},
            {"kind": "plane", "point": [0, -0.7, 0], "normal": [0, 1, 0], "material": "floor"},
        ],
    )  # fmt: skip


def test_thin_films_match_the_numpy_integrator(sampler):
    sc = thin_films()
    setup = path_setup(sc, ("spectral",), None, False, sc.camera)
    assert np.isfinite(setup.choices.film_thickness).sum() == 4
    assert setup.choices.dispersive.sum() == 1  # the coated flint takes a hero band
    assert_same(*traced_both_ways(sc, ("spectral", "rgb", "prefiltered"), sampler=sampler))


def films_in_the_light(tmp_path):
    """A graded soap bubble and a soap sheet between the lights (point, directional and an
    area panel) and the floor, a rough copper ball, a rough glass ball and a fluorescent
    Post-It ball in their shadows: every next-event estimator's shadow rays pass films."""
    return scene(
        {"max_depth": 6},
        lights=[
            {"kind": "point", "position": [0.4, 3, 0.5], "spectrum": "cie:A", "intensity": 6},
            {"kind": "directional", "direction": [-0.3, 1, 0.2], "spectrum": "cie:D65",
             "irradiance": 1.5},
            {"kind": "ambient", "spectrum": "constant:1", "radiance": 0.2},
        ],
        materials=[
            {"name": "bubble", "kind": "thin_film",
             "film": {"thickness_nm": graded(150, 900, [0, 1.2, 0], [0, 0, 0]), "ior": 1.33}},
            {"name": "sheet", "kind": "thin_film", "film": {"thickness_nm": 380, "ior": 1.4}},
            {"name": "panel", "diffuse": 0.0, "specular": 0.0, "emission": "cie:D65",
             "radiance": 6},
            {"name": "copper", "kind": "conductor", "ior": "Cu", "roughness": 0.3},
            {"name": "frosted", "kind": "dielectric", "ior": 1.5, "roughness": 0.25},
            {"name": "yellow", "fluorescence": "postit_yellow", "specular": 0.03, "exponent": 8},
            {"name": "floor", "diffuse": 0.6, "specular": 0.1, "exponent": 8},
        ],
        objects=[
            {"kind": "sphere", "center": [-0.2, 0.6, 0.2], "radius": 0.6, "material": "bubble"},
            {"kind": "rectangle", "center": [0.6, 1.4, -0.3], "normal": [0.1, 1, 0.1],
             "up": [0, 0, 1], "size": [2, 2], "material": "sheet"},
            {"kind": "rectangle", "center": [0, 2.6, 0], "normal": [0, -1, 0], "up": [0, 0, 1],
             "size": [1.2, 1], "material": "panel"},
            {"kind": "sphere", "center": [0.8, -0.45, -0.4], "radius": 0.25, "material": "copper"},
            {"kind": "sphere", "center": [0.3, -0.45, 0.6], "radius": 0.25, "material": "frosted"},
            {"kind": "sphere", "center": [-0.3, -0.5, -0.2], "radius": 0.2, "material": "yellow"},
            {"kind": "plane", "point": [0, -0.7, 0], "normal": [0, 1, 0], "material": "floor"},
        ],
    )  # fmt: skip


def test_shadows_through_films_match_the_numpy_integrator(tmp_path, sampler):
    """Shadow rays through films (point, directional and area lights; at Phong,
    fluorescent, rough metal and rough glass hits) and paths passing films straight on
    (MIS with the last vertex's pdf): the same radiance to 1e-9, every model."""
    sc = films_in_the_light(tmp_path)
    assert_same(*traced_both_ways(sc, ("spectral", "rgb", "prefiltered"), sampler=sampler))


def graded(start, stop, top, bottom):
    """A film thickness from ``start`` nm at the point ``top`` to ``stop`` nm at ``bottom``."""
    return {"gradient": [start, stop], "from": top, "to": bottom}


def graded_films():
    """:func:`thin_films` with thicknesses that vary over each surface (a draining
    bubble, gradients across a coated gold sphere, a rough coated copper sphere, coated
    clear glass and coated dispersive flint), each gradient's ends inside its object, so
    that some hits are clamped and some are between."""
    return scene(
        {"max_depth": 8},
        lights=[
            {"kind": "point", "position": [1, 3, 2], "spectrum": "cie:D65", "intensity": 5},
            {"kind": "ambient", "spectrum": "constant:1", "radiance": 0.5},
        ],
        materials=[
            {"name": "bubble", "kind": "thin_film",
             "film": {"thickness_nm": graded(120, 900, [-0.9, 0.4, 0.3], [-0.9, -0.4, 0.3]),
                      "ior": 1.33}},
            {"name": "gold", "kind": "conductor", "ior": "Au",
             "film": {"thickness_nm": graded(40, 400, [0.5, 0, 0.3], [1.3, 0.2, 0.6]),
                      "ior": 1.45}},
            {"name": "copper", "kind": "conductor", "ior": "Cu", "roughness": 0.3,
             "film": {"thickness_nm": graded(500, 100, [0.2, -0.6, -2], [0.2, 0.5, -2]),
                      "ior": 1.45}},
            {"name": "lens", "kind": "dielectric", "ior": 1.52,
             "film": {"thickness_nm": graded(60, 300, [-0.3, 0, 0.8], [0.3, 0.2, 0.8]),
                      "ior": 1.38}},
            {"name": "flint", "kind": "dielectric", "ior": "N-SF11",
             "film": {"thickness_nm": graded(700, 200, [0, 0.1, -0.8], [0, 0.8, -0.8]),
                      "ior": 1.38}},
            {"name": "floor", "diffuse": 0.6, "specular": 0.1, "exponent": 8},
        ],
        objects=[
            {"kind": "sphere", "center": [-0.9, 0, 0.3], "radius": 0.5, "material": "bubble"},
            {"kind": "sphere", "center": [0.9, 0, 0.3], "radius": 0.5, "material": "gold"},
            {"kind": "sphere", "center": [0.2, -0.1, -2], "radius": 0.6, "material": "copper"},
            {"kind": "sphere", "center": [0.0, 0.1, 0.8], "radius": 0.35, "material": "lens"},
            {"kind": "sphere", "center": [0.0, 0.4, -0.8], "radius": 0.5, "material": "flint"},
            {"kind": "plane", "point": [0, -0.7, 0], "normal": [0, 1, 0], "material": "floor"},
        ],
    )  # fmt: skip


def test_graded_films_match_the_numpy_integrator(sampler):
    """The film's thickness at each hit, in both integrators: the same paths to 1e-9."""
    sc = graded_films()
    setup = path_setup(sc, ("spectral",), None, False, sc.camera)
    assert np.count_nonzero(setup.tables.film_change) == 5
    assert_same(*traced_both_ways(sc, ("spectral", "rgb", "prefiltered"), sampler=sampler))
    constant = path_setup(thin_films(), ("spectral",), None, False, sc.camera).tables
    assert not constant.film_change.any() and not constant.film_axis.any()


def rough_conductors():
    """Rough gold, silver and coated copper (GGX α 0.05, 0.3, 0.6), a conductor whose α is
    below the mirror limit, a Phong floor, under a point, a spot and a directional light,
    an area light (rectangle) and an environment: every light the rough lobe is evaluated
    for, and BSDF samples that find the area light (multiple importance sampling)."""
    return scene(
        {"max_depth": 6},
        lights=[
            {"kind": "point", "position": [1, 3, 2], "spectrum": "cie:D65", "intensity": 5},
            {"kind": "spot", "position": [-1.5, 2.5, 1.5], "look_at": [-0.8, 0, 0],
             "spectrum": "led:530", "intensity": 6, "cone_angle": 30},
            {"kind": "directional", "direction": [-1, 1, 1], "spectrum": "cie:A",
             "irradiance": 1.5},
            {"kind": "ambient", "spectrum": "constant:1", "radiance": 0.4},
        ],
        materials=[
            {"name": "gold", "kind": "conductor", "ior": "Au", "roughness": 0.3},
            {"name": "silver", "kind": "conductor", "ior": "Ag", "roughness": 0.05},
            {"name": "copper", "kind": "conductor", "ior": "Cu", "roughness": 0.6,
             "film": {"thickness_nm": 120, "ior": 1.45}},
            {"name": "smooth", "kind": "conductor", "ior": "Al", "roughness": 1e-5},
            {"name": "panel", "diffuse": 0.0, "specular": 0.0, "emission": "cie:F11",
             "radiance": 8},
            {"name": "floor", "diffuse": 0.6, "specular": 0.1, "exponent": 8},
        ],
        objects=[
            {"kind": "sphere", "center": [-0.8, 0, 0], "radius": 0.5, "material": "gold"},
            {"kind": "sphere", "center": [0.4, 0, 0.4], "radius": 0.45, "material": "silver"},
            {"kind": "sphere", "center": [1.2, 0.1, -0.6], "radius": 0.5, "material": "copper"},
            {"kind": "sphere", "center": [-0.1, 0.6, -1.2], "radius": 0.45, "material": "smooth"},
            {"kind": "rectangle", "center": [0, 2.2, 0], "normal": [0, -1, 0], "up": [0, 0, 1],
             "size": [1.5, 1], "material": "panel"},
            {"kind": "plane", "point": [0, -0.5, 0], "normal": [0, 1, 0], "material": "floor"},
        ],
    )  # fmt: skip


def test_rough_conductors_match_the_numpy_integrator(sampler):
    sc = rough_conductors()
    setup = path_setup(sc, ("spectral",), None, False, sc.camera)
    assert np.count_nonzero(setup.tables.roughness >= path.MIN_ROUGHNESS) == 3
    assert_same(*traced_both_ways(sc, ("spectral", "rgb", "prefiltered"), sampler=sampler))


def rough_glass():
    """Rough clear glass (α 0.2, absorbing), rough dispersive flint (α 0.08: a hero band at
    each micro-normal), a glass whose α is below the mirror limit, a rough gold sphere
    seen through them, a Phong floor, under a point and a directional light, an area light
    (rectangle) and an environment: reflection's next-event estimation against BSDF
    sampling, refraction found by BSDF sampling alone, paths inside and out of rough
    glass."""
    return scene(
        {"max_depth": 8, "split_tolerance": 0.2},
        lights=[
            {"kind": "point", "position": [1, 3, 2], "spectrum": "cie:D65", "intensity": 5},
            {"kind": "directional", "direction": [-1, 1, 1], "spectrum": "cie:A",
             "irradiance": 1.5},
            {"kind": "ambient", "spectrum": "constant:1", "radiance": 0.4},
        ],
        materials=[
            {"name": "frosted", "kind": "dielectric", "ior": 1.5, "roughness": 0.2,
             "transmittance": 0.7},
            {"name": "flint", "kind": "dielectric", "ior": "SF11", "roughness": 0.08},
            {"name": "smooth", "kind": "dielectric", "ior": 1.45, "roughness": 1e-5},
            {"name": "gold", "kind": "conductor", "ior": "Au", "roughness": 0.3},
            {"name": "panel", "diffuse": 0.0, "specular": 0.0, "emission": "cie:F11",
             "radiance": 8},
            {"name": "floor", "diffuse": 0.6, "specular": 0.1, "exponent": 8},
        ],
        objects=[
            {"kind": "sphere", "center": [-0.8, 0, 0.3], "radius": 0.5, "material": "frosted"},
            {"kind": "sphere", "center": [0.4, 0, 0.6], "radius": 0.45, "material": "flint"},
            {"kind": "sphere", "center": [1.2, 0.1, -0.6], "radius": 0.5, "material": "smooth"},
            {"kind": "sphere", "center": [-0.2, 0.1, -0.8], "radius": 0.45, "material": "gold"},
            {"kind": "rectangle", "center": [0, 2.2, 0], "normal": [0, -1, 0], "up": [0, 0, 1],
             "size": [1.5, 1], "material": "panel"},
            {"kind": "plane", "point": [0, -0.5, 0], "normal": [0, 1, 0], "material": "floor"},
        ],
    )  # fmt: skip


def test_rough_glass_matches_the_numpy_integrator(sampler):
    sc = rough_glass()
    setup = path_setup(sc, ("spectral",), None, False, sc.camera)
    assert np.count_nonzero(setup.tables.roughness >= path.MIN_ROUGHNESS) == 3
    assert setup.choices.dispersive.sum() == 1  # the flint takes a hero band
    assert_same(*traced_both_ways(sc, ("spectral", "rgb", "prefiltered"), sampler=sampler))


def cornell(resolution=(12, 12), samples=2, max_depth=8):
    sc = sp.load_scene("cornell_box")
    camera = replace(sc.camera, resolution=resolution, samples=samples, seed=5)
    return replace(sc, camera=camera, settings=replace(sc.settings, max_depth=max_depth))


def traced_both_ways(sc, models=("spectral", "rgb"), sample=None, sampler="sobol"):
    """(numpy, compiled) trace_samples results of every camera sample of ``sc`` with
    ``sampler``."""
    sc = with_sampler(sc, sampler)
    camera = sc.camera
    setup = path_setup(sc, models, None, False, camera)
    assert setup.sampler == sampler
    pixels = camera.resolution[0] * camera.resolution[1]
    if sample is None:
        o, d = camera.sample_rays(0, pixels)
        sample = pass_sample_ids(np.arange(pixels), 0, camera.samples).ravel()
    else:  # a progressive pass's samples
        o, d = camera.pass_rays(0, pixels, 3, 5)
    return trace_samples_numpy(setup, o, d, sample), trace_samples_compiled(setup, o, d, sample)


def assert_same(numpy_result, compiled_result):
    (ids_a, a), (ids_b, b) = numpy_result, compiled_result
    np.testing.assert_array_equal(ids_a, ids_b)
    assert a.shape == b.shape and np.all(np.isfinite(b))
    assert np.count_nonzero(a) > 0.5 * a.size  # light reached most samples: not vacuous
    # every channel to 1e-9 of its sample's brightest: a dim sample is held as tightly as
    # a bright one (a scale over the whole image would let a dim glint's error pass)
    scale = np.abs(a).max(axis=1, keepdims=True)
    worst = float((np.abs(b - a) / np.maximum(scale, 1e-300)).max())
    assert worst < RTOL, f"a channel differs by {worst:.3g} of its sample's brightest"


def test_lights_and_materials_match_the_numpy_integrator(tmp_path, sampler):
    sc = lights_and_materials(tmp_path)
    kinds = {m.kind for m in sc.materials}
    assert kinds == {"phong", "mirror", "conductor", "dielectric"}
    assert_same(*traced_both_ways(sc, ("spectral", "rgb", "prefiltered"), sampler=sampler))


def test_area_lights_on_rectangles_spheres_and_meshes_match(tmp_path, sampler):
    models = ("spectral", "rgb", "prefiltered")
    assert_same(*traced_both_ways(area_lights(tmp_path), models, sampler=sampler))


def twenty_area_lights():
    """20 small emissive spheres over a Phong floor and a ball: a vertex draws 8 + 3·20 =
    68 random dimensions, past the 64 the counters once held per depth."""
    lamps = [{"kind": "sphere", "center": [-1.9 + 0.2 * i, 1.2 + 0.1 * (i % 3), -0.5],
              "radius": 0.08, "material": "lamp"} for i in range(20)]  # fmt: skip
    return scene(
        {"max_depth": 5},
        materials=[
            {"name": "lamp", "diffuse": 0.0, "specular": 0.0, "emission": "cie:D65",
             "radiance": 30},
            {"name": "floor", "diffuse": "colorchecker:blue", "specular": 0.2, "exponent": 10},
            {"name": "plastic", "diffuse": 0.7, "specular": 0.1, "exponent": 5},
        ],
        objects=[
            *lamps,
            {"kind": "plane", "point": [0, -0.7, 0], "normal": [0, 1, 0], "material": "floor"},
            {"kind": "sphere", "center": [0, 0, 0], "radius": 0.6, "material": "plastic"},
        ],
    )  # fmt: skip


def test_twenty_area_lights_match_the_numpy_integrator(sampler):
    sc = twenty_area_lights()
    assert len(path.area_lights(sc)) == 20
    assert_same(*traced_both_ways(sc, sampler=sampler))


@pytest.mark.parametrize("tolerance", [0.05, 2.0])
def test_dispersive_glass_with_a_hero_band_matches(tolerance, sampler):
    sc = dispersive_glass(tolerance)
    setup = path_setup(sc, ("spectral",), None, False, sc.camera)
    assert setup.choices.dispersive.sum() == 2  # the flint and the crown
    assert_same(*traced_both_ways(sc, sampler=sampler))


def test_cornell_box_matches_with_a_progressive_pass_sample_ids(sampler):
    sc = cornell()
    assert_same(*traced_both_ways(sc, sampler=sampler))
    pixels = np.arange(sc.camera.resolution[0] * sc.camera.resolution[1])
    ids = pass_sample_ids(pixels, 3, 5).ravel()  # pixel << 10 | sample: large counters
    assert_same(*traced_both_ways(sc, sample=ids, sampler=sampler))


def test_the_phong_only_kernel_traces_what_the_general_one_does(tmp_path, monkeypatch):
    """A scene of Phong materials alone runs the kernel's specialisation without the other
    kinds' branches (``non_phong`` None): the same paths, bit for bit, as the general form
    that a scene with a metal, glass or fluorescent surface runs."""
    sc = cornell((10, 8), samples=2)
    setup = path_setup(sc, ("spectral", "rgb"), None, False, sc.camera)
    assert path_compiled.kernel_form(sc) == (None, None)
    assert path_compiled.kernel_form(lights_and_materials(tmp_path)) == (None, True)
    assert path_compiled.kernel_form(sp.load_scene("fluorescent")) == (None, True)
    assert path_compiled.kernel_form(sp.load_scene("soap_bubble")) == (True, True)
    o, d = sc.camera.sample_rays(0, 80)
    sample = pass_sample_ids(np.arange(80), 0, 2).ravel()
    ids, plain = trace_samples_compiled(setup, o, d, sample)
    monkeypatch.setattr(path_compiled, "has_non_phong", lambda scene: True)
    ids_general, general = trace_samples_compiled(setup, o, d, sample)
    np.testing.assert_array_equal(ids, ids_general)
    np.testing.assert_array_equal(plain, general)
    assert np.count_nonzero(plain) > 0.5 * plain.size


@pytest.mark.parametrize("name", sp.example_scene_names())
def test_the_kernels_form_is_what_its_packed_tables_say(name):
    """has_non_phong reads the scene's materials as the kernel's packed tables do: some
    kind other than Phong's, or a fluorescent matrix."""
    from spectral.renderer.path_kernel import KIND_PHONG

    sc = sp.load_scene(name)
    setup = path_setup(sc, ("spectral",), None, False, sc.camera)
    mat = path_compiled.packed(setup)[2]
    packed = bool(np.any(mat.kind != KIND_PHONG) or np.any(mat.fluorescent >= 0))
    assert path_compiled.has_non_phong(setup.scene) == packed


def test_rendered_image_equals_the_numpy_integrators_per_pixel(monkeypatch, sampler):
    sc = with_sampler(cornell((16, 12), samples=3), sampler)
    compiled = render(sc, ("spectral", "rgb"), keep_spectra=True, progress=False)
    monkeypatch.setenv("SPECTRAL_BACKEND", "numpy")
    reference = render(sc, ("spectral", "rgb"), keep_spectra=True, progress=False)
    for model in ("spectral", "rgb"):
        a = reference.images[model].astype(np.float64)
        np.testing.assert_allclose(compiled.images[model], a, rtol=1e-6, atol=1e-6 * a.max())
    np.testing.assert_array_equal(compiled.object_id, reference.object_id)


def test_the_numpy_backend_traces_with_the_numpy_integrator(monkeypatch):
    sc = cornell((6, 6), samples=1)
    setup = path_setup(sc, ("spectral",), None, False, sc.camera, backend="numpy")
    assert setup.backend == "numpy"
    called = []

    def numpy_paths(*args, **kwargs):
        called.append(True)
        return real(*args, **kwargs)

    def refuse(*args, **kwargs):
        raise AssertionError("the compiled kernel ran")

    real = path.trace_paths
    monkeypatch.setattr(path, "trace_paths", numpy_paths)
    monkeypatch.setattr(path_compiled, "trace_samples_compiled", refuse)
    o, d = sc.camera.sample_rays(0, 36)
    _, values = path.trace_samples(setup, o, d, np.arange(36))
    assert called and values.shape == (36, sc.grid.count) and values.max() > 0


@pytest.mark.parametrize("backend", ["compiled", "numpy"])
def test_a_pixels_samples_summed_are_its_samples_rows_summed(backend):
    """trace_samples with per_pixel: each pixel's row is the sum of its samples' rows (the
    compiled kernel adds its paths into one row, split over threads at pixels only)."""
    sc = cornell((16, 16), samples=5)  # pieces of 256 rays would split pixels
    setup = path_setup(sc, ("spectral", "rgb"), None, False, sc.camera, backend=backend)
    assert setup.backend == backend
    o, d = sc.camera.sample_rays(0, 256)
    sample = np.arange(len(o))
    each_ids, each = path.trace_samples(setup, o, d, sample)
    summed_ids, summed = path.trace_samples(setup, o, d, sample, per_pixel=5)
    assert summed.shape == (256, each.shape[1]) and each.max() > 0
    np.testing.assert_array_equal(summed_ids, each_ids)
    want = each.reshape(256, 5, -1).sum(axis=1)
    np.testing.assert_allclose(summed, want, rtol=1e-12, atol=1e-300)
    if backend == "compiled":
        with pytest.raises(ValueError, match="not runs of 5 per pixel"):
            trace_samples_compiled(setup, o[:12], d[:12], sample[:12], per_pixel=5)


@pytest.mark.parametrize("backend", ["compiled", "numpy"])
def test_a_pixels_y_sums_are_its_samples_y_summed(backend):
    """trace_pixel_sums: each pixel's Σ Y and Σ Y² (Y = L·w, a progressive pass's noise
    estimate) are those of its samples' own rows; the radiance sums as trace_samples'."""
    sc = cornell((16, 16), samples=5)
    setup = path_setup(sc, ("spectral", "rgb"), None, False, sc.camera, backend=backend)
    assert setup.backend == backend
    o, d = sc.camera.sample_rays(0, 256)
    sample = np.arange(len(o))
    weights = np.linspace(0.0, 1.0, setup.tables.background.shape[-1])
    each_ids, each = path.trace_samples(setup, o, d, sample)
    ids, summed, y_sums = path.trace_pixel_sums(setup, o, d, sample, 5, weights)
    np.testing.assert_array_equal(ids, each_ids)
    y = (each @ weights).reshape(256, 5)
    assert y.max() > 0 and y_sums.shape == (256, 2)
    np.testing.assert_allclose(y_sums[:, 0], y.sum(axis=1), rtol=1e-12)
    np.testing.assert_allclose(y_sums[:, 1], (y * y).sum(axis=1), rtol=1e-12)
    np.testing.assert_allclose(summed, each.reshape(256, 5, -1).sum(axis=1), rtol=1e-12)


def test_camera_inside_glass_is_still_refused():
    sc = dispersive_glass(0.05)
    camera = replace(sc.camera, position=np.array([-0.8, 0.0, 0.1]))
    setup = path_setup(sc, ("spectral",), None, False, camera)
    o, d = camera.sample_rays(0, 4)
    with pytest.raises(sp.SpectralError, match="inside glass object"):
        trace_samples_compiled(setup, o, d, np.arange(len(o)))


def test_a_small_render_waits_for_numpy_until_the_kernel_is_compiled(monkeypatch):
    from spectral import backend

    monkeypatch.delenv("SPECTRAL_BACKEND")
    sc = cornell((6, 6), samples=1)
    monkeypatch.setattr(backend, "compiled_or_cached", lambda *dispatchers: False)
    setup = path_setup(sc, ("spectral",), None, False, sc.camera)
    assert setup.backend == "numpy"  # 36 camera samples: numpy beats the compile
    big = sc.camera.with_resolution(1024, 1024)  # 2^20 camera samples: worth the compile
    assert path_setup(sc, ("spectral",), None, False, big).backend == "compiled"
    monkeypatch.setattr(backend, "compiled_or_cached", lambda *dispatchers: True)
    # Cached kernels: compiled from the path integrator's numpy_sooner (2^13) on, whatever
    # ran before in the process (below it numpy waits for numba to be up: test_backend).
    cached = sc.camera.with_resolution(128, 64)  # 2^13 camera samples
    assert path_setup(sc, ("spectral",), None, False, cached).backend == "compiled"


def test_roulette_from_another_hit_matches_the_numpy_integrator():
    """``[settings] roulette_depth`` reaches both integrators: from the first hit on, the
    kernel still traces what the numpy integrator does, and fewer paths reach deep."""
    sc = cornell((8, 8), samples=4)
    early = replace(sc, settings=replace(sc.settings, roulette_depth=1))
    numpy_early, compiled_early = traced_both_ways(early)
    assert_same(numpy_early, compiled_early)
    _, late = traced_both_ways(replace(sc, settings=replace(sc.settings, roulette_depth=9)))
    assert not np.array_equal(compiled_early[1], late)


@pytest.mark.parametrize(
    "value, message",
    [
        (0, "expected a whole number from 1 to 1000, found 0"),
        (2.5, "expected a whole number from 1 to 1000, found 2.5"),
    ],
)
def test_a_bad_roulette_depth_is_located(value, message):
    from spectral.errors import SpectralError

    def load(**settings):
        data = {"settings": {"shading": "physical", "integrator": "path", **settings}}
        return scene_from_dict(data, "s.toml")

    assert load().settings.roulette_depth == 5
    assert load(roulette_depth=2).settings.roulette_depth == 2
    with pytest.raises(SpectralError, match=r"s\.toml: \[settings\].*roulette_depth") as info:
        load(roulette_depth=value)
    assert message in str(info.value)
    with pytest.raises(SpectralError, match='is a setting of integrator = "path"'):
        scene_from_dict({"settings": {"roulette_depth": 3}}, "s.toml")
