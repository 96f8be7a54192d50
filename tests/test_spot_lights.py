"""Spot lights (``kind = "spot"``) against hand formulas: the irradiance I·f(θ)·cos θ/r² on a
plane under a spot, in every integrator on both backends and in vertex shading; ``power``
turned into intensity so that the emitted power, integrated over the sphere, is the power
given; the loader's located errors through the command line; the light in ``spectral
render``'s output. (The compiled twin of the geometry: tests/test_twins.py; compiled =
numpy tiles and paths on scenes with spots: tests/test_tile_kernel.py,
tests/test_path_kernel.py.)"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import run_cli

import spectral as sp
from spectral.errors import SpectralError
from spectral.io.exr import read_exr
from spectral.rgbmodel.inputs import prepare
from spectral.scene.lights import beam_solid_angle

HEIGHT, INTENSITY, KD = 2.0, 3.0, 0.5  # m above the plane, W/sr on the axis, albedo
CONE, START = 30.0, 20.0  # degrees from the axis: the cone's edge, the fall-off's start
N, WIDTH = 61, 4.0  # pixels across, m: the view reaches 63° from the axis


def by_hand(theta_deg):
    """The spot's angular factor as pbrt-v4 defines it: smoothstep of cos θ from
    cos CONE (0) to cos START (1)."""
    c = np.cos(np.radians(theta_deg))
    t = np.clip((c - math.cos(math.radians(CONE))) / (
        math.cos(math.radians(START)) - math.cos(math.radians(CONE))
    ), 0, 1)  # fmt: skip
    return t * t * (3 - 2 * t)


def plane_under_a_spot(integrator="direct", shading="physical", **spot) -> dict:
    """An orthographic camera looking down on a grey plane z = 0 lit by a spot at HEIGHT
    aimed straight down (whitted: with a mirror out of view, so that whitted traces)."""
    light = {"kind": "spot", "spectrum": "constant:1", "position": [0, 0, HEIGHT],
             "look_at": [0, 0, 0], "intensity": INTENSITY if shading == "physical" else 1.0,
             "cone_angle": CONE, "falloff_start": START} | spot  # fmt: skip
    objects = [{"kind": "plane", "point": [0, 0, 0], "normal": [0, 0, 1], "material": "grey"}]
    materials = [{"name": "grey", "diffuse": KD, "specular": 0.0}]
    if integrator == "whitted":
        materials.append({"name": "mirror", "kind": "mirror"})
        objects.append({"kind": "sphere", "center": [9, 0, 1], "radius": 0.5, "material": "mirror"})
    return {
        "settings": {"shading": shading, "integrator": integrator, "grid": "400:700:20"},
        "camera": {"kind": "orthographic", "position": [0, 0, 5], "look_at": [0, 0, 0],
                   "width": WIDTH, "resolution": [N, N]},
        "lights": [light],
        "materials": materials,
        "objects": objects,
    }  # fmt: skip


def pixel_angles():
    """θ (degrees) from the spot's axis, cos θ and r (m) of every pixel's point on the plane,
    (N, N) each (the view is symmetric about the axis: the image's orientation is moot)."""
    x = (2 * (np.arange(N) + 0.5) / N - 1) * WIDTH / 2
    rho = np.hypot(*np.meshgrid(x, x))
    r = np.hypot(rho, HEIGHT)
    return np.degrees(np.arctan2(rho, HEIGHT)), HEIGHT / r, r


@pytest.mark.parametrize(
    ("integrator", "backend"),
    [("direct", "numpy"), ("direct", "compiled"), ("whitted", "numpy"), ("path", "numpy"),
     ("path", "compiled")],
)  # fmt: skip
def test_radiance_of_a_plane_under_a_spot_is_kd_over_pi_i_f_cos_over_r2(
    integrator, backend, monkeypatch
):
    """L = kd/π · I · f(θ) · cos θ / r² at every pixel: f = 1 inside the fall-off's start,
    the smoothstep in the band, 0 beyond the cone (a lone plane: no interreflection, so the
    path integrator's one sample per pixel is exact)."""
    monkeypatch.setenv("SPECTRAL_BACKEND", backend)
    scene = sp.scene_from_dict(plane_under_a_spot(integrator), "spot.toml")
    result = sp.render(scene, ("spectral", "rgb"), keep_spectra=True, progress=False)
    theta, cos, r = pixel_angles()
    i_lambda = scene.lights[0].spectrum.values  # W·sr⁻¹·nm⁻¹ on the axis
    assert i_lambda.sum() * scene.grid.step == pytest.approx(INTENSITY)
    want = KD / math.pi * by_hand(theta) * cos / r**2  # per W·sr⁻¹·nm⁻¹
    got = result.spectra.astype(np.float64) / i_lambda
    inside, beyond = theta < START - 0.5, theta > CONE + 0.5
    band = ~inside & ~beyond
    assert inside.sum() > 100 and band.sum() > 100 and beyond.sum() > 100
    np.testing.assert_allclose(got[inside], want[inside][:, None].repeat(16, 1), rtol=1e-5)
    np.testing.assert_allclose(got[band], want[band][:, None].repeat(16, 1), rtol=1e-5,
                               atol=1e-7 * want.max())  # fmt: skip
    assert np.all(result.spectra[beyond] == 0) and np.all(result.images["rgb"][beyond] == 0)


def test_spectral_shade_of_vertices_under_a_spot_is_kd_e_cos_f(tmp_path):
    """`spectral shade` (classic flavour, no attenuation): each vertex on the plane is
    kd · E · cos θ · f(θ) in linear sRGB, E the spot's colour at luminance 1."""
    theta = np.array([0.0, 10.0, START, 22.5, 25.0, 28.0, CONE, 35.0, 60.0])
    rho = HEIGHT * np.tan(np.radians(theta))
    vertices = tmp_path / "floor.txt"
    vertices.write_text("".join(f"{x:.17g} 0 0 0 0 1\n" for x in rho))
    scene = tmp_path / "spot.toml"
    scene.write_text(
        '[settings]\nshading = "classic"\n'
        '[[lights]]\nkind = "spot"\nspectrum = "led:590"\nposition = [0, 0, 2]\n'
        f"axis = [0, 0, -1]\ncone_angle = {CONE}\nfalloff_start = {START}\n"
        f'[[materials]]\nname = "grey"\ndiffuse = {KD}\nspecular = 0.0\nambient = 0.0\n'
    )
    out = tmp_path / "shaded.txt"
    done = run_cli("shade", vertices, "--scene", scene, "--out", out)
    assert done.returncode == 0, done.stderr
    loaded = sp.load_scene(scene)
    colour = loaded.projection()(KD * loaded.lights[0].spectrum.values)  # kd · E, linear
    want = colour[None] * (np.cos(np.radians(theta)) * by_hand(theta))[:, None]
    np.testing.assert_allclose(np.loadtxt(out)[:, 3:], want, rtol=1e-5, atol=1e-7)
    assert np.all(np.loadtxt(out)[theta >= CONE, 3:] == 0)


@pytest.mark.parametrize(
    ("cone", "start"), [(30, 25), (30, 30), (60, 0), (90, 45), (5, 0), (120, 100), (180, 180)]
)
def test_power_is_the_intensity_integrated_over_the_sphere(cone, start):
    """``power`` Φ (physical flavour) gives the on-axis intensity I for which ∮ I·f dω = Φ:
    the spot's own geometry (inverse square, on a sphere of radius 1 about it, its axis
    oblique) integrated numerically over cos θ; the hard edge (30, 30) to the trapezoid
    rule's error at a step (half a cell), the smooth fall-offs to 1e-7. A 180° spot is a
    point light: I = Φ/4π."""
    power = 50.0
    data = {
        "settings": {"shading": "physical"},
        "lights": [{"kind": "spot", "spectrum": "cie:A", "position": [1, 2, 3],
                    "look_at": [2, 0, 1], "power": power, "cone_angle": cone,
                    "falloff_start": start}],
    }  # fmt: skip
    light = sp.scene_from_dict(data, "spot.toml").lights[0]
    intensity = light.spectrum.integrate()  # W/sr on the axis
    mu = np.linspace(-1, 1, 400_001)  # cos θ
    tangent = np.cross(light.axis, [0, 0, 1.0])
    tangent /= np.linalg.norm(tangent)
    around = mu[:, None] * light.axis + np.sqrt(1 - mu * mu)[:, None] * tangent
    f = light.geometry(light.position + around).falloff  # r = 1: the angular factor alone
    emitted = 2 * math.pi * intensity * np.trapezoid(f, mu)  # W
    step_error = (mu[1] - mu[0]) / (1 - math.cos(math.radians(cone)))  # half a cell per Ω
    assert emitted == pytest.approx(power, rel=step_error if cone == start else 1e-7)
    if cone == 180:
        assert intensity == pytest.approx(power / (4 * math.pi), rel=1e-12)
    # pbrt-v4's closed form, and the spot is dimmer than a point light of its power never
    cosines = (math.cos(math.radians(cone)), math.cos(math.radians(start)))
    assert beam_solid_angle(*cosines) == pytest.approx(power / intensity, rel=1e-12)
    assert intensity >= power / (4 * math.pi) * (1 - 1e-12)


def test_a_spot_given_as_rgb_carries_its_power_too():
    """An RGB spot's spectrum is made at set-up: its total over the grid is the intensity
    Φ / Ω of the beam, as for a named spectrum."""
    data = {
        "settings": {"shading": "physical"},
        "lights": [{"kind": "spot", "spectrum": [1.0, 0.6, 0.2], "position": [0, 0, 1],
                    "axis": [0, 0, -1], "power": 10.0, "cone_angle": 40}],
    }  # fmt: skip
    scene = prepare(sp.scene_from_dict(data, "spot.toml"))
    light = scene.lights[0]
    assert (light.cone_angle, light.falloff_start) == (40.0, 35.0)  # pbrt's 5° default
    omega = beam_solid_angle(*light.cone_cosines)
    assert light.spectrum.integrate() == pytest.approx(10.0 / omega, rel=1e-12)


def test_classic_spots_take_intensity_and_look_at_or_axis_alike():
    def spot(**keys):
        data = {"lights": [{"kind": "spot", "position": [1, 2, 3]} | keys]}
        return sp.scene_from_dict(data, "s.toml").lights[0]

    aimed = spot(look_at=[1, 0, 3], intensity=2.0)
    np.testing.assert_array_equal(aimed.axis, [0, -1, 0])
    np.testing.assert_array_equal(spot(axis=[0, -5, 0]).axis, [0, -1, 0])
    assert aimed.attenuation == (1.0, 0.0, 0.0)  # classic: none, as a point light's
    assert (aimed.cone_angle, aimed.falloff_start) == (30.0, 25.0)  # pbrt-v4's defaults
    assert spot(axis=[0, 0, 1], cone_angle=3).falloff_start == 0.0
    with pytest.raises(SpectralError, match="key 'power': not used by a spot light"):
        spot(axis=[0, 0, 1], power=1.0)


SPOT_ERRORS = [
    ("cone_angle = 30\nfalloff_start = 31\naxis = [0, -1, 0]\nposition = [0, 2, 0]",
     "key 'falloff_start': 31° is beyond the cone_angle 30°"),
    ("cone_angle = 0\naxis = [0, -1, 0]\nposition = [0, 2, 0]",
     "key 'cone_angle': expected a number > 0"),
    ("cone_angle = 200\naxis = [0, -1, 0]\nposition = [0, 2, 0]",
     "key 'cone_angle': expected a number <= 180"),
    ("falloff_start = -1\naxis = [0, -1, 0]\nposition = [0, 2, 0]",
     "key 'falloff_start': expected a number >= 0"),
    ("axis = [0, -1, 0]", "key 'position': is required"),
    ("position = [0, 2, 0]", "key 'look_at': is required for a spot light"),
    ("position = [0, 2, 0]\ndirection = [0, -1, 0]", "key 'direction': a spot light is aimed"),
    ("position = [0, 2, 0]\nlook_at = [0, 2, 0]", "key 'look_at': must differ from the position"),
    ("position = [0, 2, 0]\nlook_at = [0, 0, 0]\naxis = [0, -1, 0]",
     "key 'axis': give only one of look_at or axis"),
    ("position = [0, 2, 0]\naxis = [0, 0, 0]", "key 'axis': a direction must not be the zero"),
]  # fmt: skip


@pytest.mark.parametrize(("keys", "message"), SPOT_ERRORS, ids=[m for _, m in SPOT_ERRORS])
def test_spot_errors_name_the_file_light_and_key_and_exit_2(tmp_path, keys, message):
    scene = tmp_path / "bad.toml"
    scene.write_text(
        '[camera]\nresolution = [4, 3]\n[[lights]]\nkind = "directional"\ndirection = [0, 1, 0]\n'
        f'[[lights]]\nkind = "spot"\n{keys}\n'
    )
    out = tmp_path / "out"
    out.mkdir()
    done = run_cli("render", scene, "--out", out / "img.exr")
    assert done.returncode == 2
    assert f"{scene}: [[lights]] #2: {message}" in done.stderr
    assert list(out.iterdir()) == []


def test_render_names_the_spot_and_lights_only_its_cone(tmp_path):
    """`spectral render` of a scene with a spot: the EXR's lights header names it, and the
    floor is lit under the spot and black beyond its cone."""
    scene = tmp_path / "spot.toml"
    scene.write_text(
        '[settings]\nshading = "physical"\n'
        '[camera]\nkind = "orthographic"\nposition = [0, 0, 5]\nlook_at = [0, 0, 0]\n'
        "width = 4.0\nresolution = [21, 21]\n"
        '[[lights]]\nkind = "spot"\nspectrum = "led:460"\nposition = [0, 0, 2]\n'
        "look_at = [0, 0, 0]\npower = 10\ncone_angle = 30\n"
        '[[materials]]\nname = "grey"\ndiffuse = 0.5\nspecular = 0.0\n'
        '[[objects]]\nkind = "plane"\npoint = [0, 0, 0]\nnormal = [0, 0, 1]\nmaterial = "grey"\n'
    )
    done = run_cli("render", scene, "--out", tmp_path / "spot.exr", "--quiet")
    assert done.returncode == 0, done.stderr
    image = read_exr(tmp_path / "spot.exr")
    assert image.attributes["spectralLights"] == "spot led:460"
    assert image.rgb[10, 10].max() > 0 and np.all(image.rgb[0, 0] == 0)
