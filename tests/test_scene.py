"""TOML scenes: validation that names the file, table, key and value, suggestions for typos,
flavour-specific light amounts and the physical flavour's energy check; sizes' lower
bounds, example scenes by name."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import write_text

import spectral as sp
from spectral import (
    DEFAULT_GRID,
    Quantity,
    SpectralError,
    WavelengthGrid,
    default_scene,
    load_scene,
    scene_from_dict,
)
from spectral.rgbmodel import prepare

GOOD = """
[settings]
grid = {start = 400, stop = 700, step = 10}
observer = "cie1964"
space = "ACEScg"
shading = "classic"

[view]
direction = [0, 0, 2]

[[lights]]
kind = "directional"
spectrum = "cie:D65"
direction = [1, 1, 2]
intensity = 0.8

[[lights]]
kind = "point"
spectrum = "blackbody:3000"
position = [0, 2, 2]
attenuation = [1, 0.1, 0.01]

[[lights]]
kind = "ambient"
spectrum = "cie:F11"
intensity = 0.1

[[materials]]
name = "red"
diffuse = "colorchecker:red"
specular = 0.2
exponent = 30

[[materials]]
name = "gold"
diffuse = "gold"
specular = "metal"
ambient = 0.05
"""


def test_load_a_good_scene(tmp_path):
    path = write_text(tmp_path / "scene.toml", GOOD)
    scene = load_scene(path)
    assert scene.source == str(path)
    assert scene.grid == WavelengthGrid(400, 700, 10)
    assert scene.settings.observer == "cie1964"
    assert scene.settings.space == "ACEScg"
    np.testing.assert_allclose(scene.view, [0, 0, 1])  # normalised
    kinds = [li.kind for li in scene.lights]
    assert kinds == ["directional", "point", "ambient"]
    np.testing.assert_allclose(scene.lights[0].direction, np.array([1, 1, 2]) / np.sqrt(6))
    assert scene.lights[1].attenuation == (1.0, 0.1, 0.01)
    # classic: each light is scaled to luminance Y = intensity
    projection = scene.projection("xyz")
    for light, y in zip(scene.lights, (0.8, 1.0, 0.1), strict=True):
        assert projection(light.spectrum)[1] == pytest.approx(y, rel=1e-12)
    red, gold = scene.materials
    assert red.exponent == 30 and not red.metal
    np.testing.assert_array_equal(red.ambient.values, red.diffuse.values)  # ka = kd by default
    np.testing.assert_allclose(red.specular.values, 0.2)
    assert gold.metal and gold.exponent == 20
    np.testing.assert_allclose(gold.ambient.values, 0.05)
    assert scene.material_index("gold") == 1


def test_grid_as_string_and_override(tmp_path):
    path = write_text(tmp_path / "s.toml", '[settings]\ngrid = "400:700:1"\n')
    assert load_scene(path).grid.count == 301
    assert load_scene(path, grid=DEFAULT_GRID).grid == DEFAULT_GRID


def test_default_scene():
    scene = default_scene()
    assert [li.kind for li in scene.lights] == ["directional"]
    assert scene.lights[0].spectrum.name == "cie:D65"
    assert scene.materials[0].diffuse.name == "colorchecker:red"
    np.testing.assert_allclose(scene.view, [0, 0, 1])
    assert default_scene(WavelengthGrid(400, 700, 1)).grid.count == 301


def test_relative_csv_in_scene_folder(tmp_path):
    write_text(tmp_path / "paint.csv", "wavelength_nm,reflectance\n380,0.3\n780,0.6\n")
    path = write_text(tmp_path / "s.toml", '[[materials]]\nname = "paint"\ndiffuse = "paint.csv"\n')
    scene = load_scene(path)
    assert scene.materials[0].diffuse.quantity is Quantity.REFLECTANCE
    assert scene.materials[0].diffuse.values[0] == pytest.approx(0.3 + 0.3 * 20 / 400)


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"setings": {}}, "unknown table [setings] (did you mean 'settings' or 'sensor'?)"),
        ({"light": []}, "unknown table [light] (did you mean 'lights'?)"),
        (
            {"settings": {"grdi": "400:700:5"}},
            "[settings]: unknown key 'grdi' (did you mean 'grid'?)",
        ),
        ({"settings": {"grid": {"start": 400, "stp": 5}}}, "unknown key 'stp' (did you mean"),
        ({"settings": {"shadng": "physical"}}, "unknown key 'shadng' (did you mean 'shading'"),
        (
            {"view": {"direcion": [0, 0, 1]}},
            "[view]: unknown key 'direcion' (did you mean 'direction'?)",
        ),
        (
            {"lights": [{"kind": "directional", "direction": [0, 0, 1], "intensty": 2}]},
            "[[lights]] #1: unknown key 'intensty' (did you mean 'intensity'?)",
        ),
        (
            {"lights": [{"kind": "point", "position": [0, 0, 1], "atenuation": [1, 0, 0]}]},
            "unknown key 'atenuation' (did you mean 'attenuation'?)",
        ),
        (
            {"lights": [{"kind": "directional", "direction": [0, 0, 1], "nmae": "key"}]},
            "unknown key 'nmae' (did you mean 'name'?)",
        ),
        (
            {"materials": [{"name": "a", "ambiant": 0.1}]},
            "[[materials]] #1 ('a'): unknown key 'ambiant' (did you mean 'ambient'?)",
        ),
        (
            {"materials": [{"name": "a", "difuse": 0.1}]},
            "unknown key 'difuse' (did you mean 'diffuse'?)",
        ),
        (
            {"materials": [{"name": "a", "exponant": 3}]},
            "unknown key 'exponant' (did you mean 'exponent'?)",
        ),
    ],
)
def test_unknown_keys_and_tables_are_named_with_suggestions(data, message):
    with pytest.raises(SpectralError) as info:
        scene_from_dict(data, "scene.toml")
    text = str(info.value)
    assert text.startswith("scene.toml")
    assert message in text


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"settings": {"observer": "cie1913"}}, "key 'observer': expected one of cie1931, cie1964"),
        ({"settings": {"shading": 3}}, "key 'shading': expected a string, found 3"),
        ({"settings": {"space": "srgbb"}}, "key 'space': unknown colour space"),
        ({"settings": {"grid": "400:700"}}, "key 'grid'"),
        ({"settings": {"grid": {"start": 700, "stop": 400, "step": 5}}}, "key 'grid'"),
        ({"settings": {"grid": {"start": "400"}}}, "key 'start': expected a number"),
        ({"view": {"direction": [0, 0, 0]}}, "key 'direction': a direction must not be the zero"),
        ({"view": {"direction": [0, 1]}}, "key 'direction': expected three numbers"),
        ({"lights": {"kind": "point"}}, "[[lights]] must be an array of tables"),
        ({"lights": [{"direction": [0, 0, 1]}]}, "key 'kind': is required"),
        (
            {"lights": [{"kind": "laser"}]},
            "key 'kind': expected one of directional, point, spot, ambient",
        ),
        ({"lights": [{"kind": "directional"}]}, "key 'direction': is required"),
        ({"lights": [{"kind": "point"}]}, "key 'position': is required"),
        ({"lights": [{"kind": "directional", "direction": "up"}]}, "expected three numbers"),
        (
            {"lights": [{"kind": "directional", "direction": [0, 0, 1], "intensity": "2"}]},
            "key 'intensity': expected a number, found '2'",
        ),
        (
            {"lights": [{"kind": "directional", "direction": [0, 0, 1], "intensity": -1}]},
            "key 'intensity': expected a number >= 0",
        ),
        (
            {"lights": [{"kind": "directional", "direction": [0, 0, 1], "spectrum": "cie:D66"}]},
            "key 'spectrum': unknown CIE illuminant 'cie:D66' (did you mean 'cie:D65'",
        ),
        (
            {"lights": [{"kind": "directional", "direction": [0, 0, 1], "spectrum": 5}]},
            "key 'spectrum': expected a spectrum name or [r, g, b]",
        ),
        (
            {
                "lights": [
                    {"kind": "directional", "direction": [0, 0, 1], "spectrum": "colorchecker:2"}
                ]
            },
            "emission spectrum is expected",
        ),
        (
            {"lights": [{"kind": "point", "position": [0, 0, 1], "attenuation": [0, 0, 0]}]},
            "key 'attenuation': expected [a, b, c] >= 0, not all zero",
        ),
        (
            {"lights": [{"kind": "point", "position": [0, 0, 1], "attenuation": [1, -1, 0]}]},
            "key 'attenuation'",
        ),
        ({"materials": [{"diffuse": 0.5}]}, "key 'name': is required"),
        (
            {"materials": [{"name": "a", "diffuse": 1.5}]},
            "key 'diffuse': expected a reflectance in [0, 1]",
        ),
        (
            {"materials": [{"name": "a", "diffuse": [0.5, 0.2]}]},
            "key 'diffuse': expected a spectrum name",
        ),
        (
            {"materials": [{"name": "a", "diffuse": [1.2, 0, 0]}]},
            "RGB components must lie in [0, 1]",
        ),
        ({"materials": [{"name": "a", "diffuse": "cie:A"}]}, "a reflectance is expected here"),
        (
            {"materials": [{"name": "a", "specular": True}]},
            "key 'specular': expected a spectrum name",
        ),
        ({"materials": [{"name": "a", "exponent": "x"}]}, "key 'exponent': expected a number"),
        ({"materials": [{"name": "a", "exponent": -2}]}, "key 'exponent': expected a number >= 0"),
        ({"materials": [{"name": "a"}, {"name": "a"}]}, "material name 'a' is used twice"),
    ],
)
def test_wrong_types_and_missing_keys(data, message):
    with pytest.raises(SpectralError) as info:
        scene_from_dict(data, "scene.toml")
    assert message in str(info.value)
    assert str(info.value).startswith("scene.toml")


@pytest.mark.parametrize(
    ("table", "typo", "key"),
    [
        ('kind = "sphere"\nradus = 0.45\nmaterial = "m"', "radus", "radius"),
        ('kind = "sphere"\nradius = 0.45\nmaterail = "m"', "materail", "material"),
        ('knd = "sphere"\nradius = 0.45\nmaterial = "m"', "knd", "kind"),
        ('kind = "box"\nmin = [0, 0, 0]\nmx = [1, 1, 1]\nmaterial = "m"', "mx", "max"),
    ],
)
def test_a_misspelt_required_key_is_named_as_unknown_first(tmp_path, table, typo, key):
    path = write_text(
        tmp_path / "typo.toml", f'[[materials]]\nname = "m"\n\n[[objects]]\n{table}\n'
    )
    with pytest.raises(SpectralError) as info:
        load_scene(path)
    assert str(info.value).startswith(
        f"{path}: [[objects]] #1: unknown key '{typo}' (did you mean '{key}'?); "
        f"key '{key}' is required"
    )


def test_a_missing_key_beside_a_known_one_of_similar_name_is_only_missing(tmp_path):
    """ior_rgb is a key of a dielectric of its own, not a misspelling of ior."""
    path = write_text(
        tmp_path / "glass.toml",
        '[[materials]]\nname = "glass"\nkind = "dielectric"\nior_rgb = 1.5\n',
    )
    with pytest.raises(SpectralError) as info:
        load_scene(path)
    assert str(info.value) == (
        f"{path}: [[materials]] #1 ('glass'): key 'ior': is required (a number, a glass or "
        "metal name, or a CSV file)"
    )


def test_light_amount_keys_per_flavour():
    def light(shading, kind, **amount):
        geometry = {
            "directional": {"direction": [0, 0, 1]},
            "point": {"position": [0, 0, 1]},
            "ambient": {},
        }[kind]
        return scene_from_dict(
            {
                "settings": {"shading": shading},
                "lights": [{"kind": kind, "spectrum": "constant:1"} | geometry | amount],
            },
            "s.toml",
        ).lights[0]

    # classic: intensity only
    for kind in ("directional", "point", "ambient"):
        light("classic", kind, intensity=2.0)
        for other in ("power", "irradiance", "radiance"):
            with pytest.raises(SpectralError, match=f"key '{other}': not used by a {kind} light"):
                light("classic", kind, **{other: 1.0})
    # physical: irradiance (directional), power or intensity (point), radiance (ambient)
    flat = DEFAULT_GRID.count * DEFAULT_GRID.step  # nm covered by a flat spectrum
    d = light("physical", "directional", irradiance=610.0)
    assert d.spectrum.quantity is Quantity.ENERGY
    np.testing.assert_allclose(d.spectrum.values, 610.0 / flat)
    p = light("physical", "point", power=4 * np.pi)
    np.testing.assert_allclose(p.spectrum.integrate(), 1.0)  # I = Φ / 4π
    assert p.attenuation == (0.0, 0.0, 1.0)  # inverse square by default
    i = light("physical", "point", intensity=3.0)
    np.testing.assert_allclose(i.spectrum.integrate(), 3.0)
    a = light("physical", "ambient", radiance=2.0)
    np.testing.assert_allclose(a.spectrum.integrate(), 2.0)
    with pytest.raises(
        SpectralError,
        match="key 'intensity': not used by a directional light in "
        "the physical flavour; expected irradiance",
    ):
        light("physical", "directional", intensity=1.0)
    with pytest.raises(SpectralError, match="give only one of intensity or power"):
        light("physical", "point", power=1.0, intensity=1.0)
    with pytest.raises(SpectralError, match="expected radiance"):
        light("physical", "ambient", irradiance=1.0)


def test_physical_energy_check():
    def material(**keys):
        return scene_from_dict(
            {"settings": {"shading": "physical"}, "materials": [{"name": "m"} | keys]}, "s.toml"
        )

    material(diffuse=0.7, specular=0.3)  # exactly 1 is allowed
    with pytest.raises(SpectralError) as info:
        material(diffuse=0.8, specular=0.5)
    assert "s.toml: [[materials]] #1 ('m'): diffuse + specular = 1.3" in str(info.value)
    assert "energy conservation" in str(info.value)
    with pytest.raises(SpectralError, match=r"= 1\.09 at 620 nm"):
        material(diffuse="colorchecker:white 9.5", specular=0.2)
    # a metal's reflectance is all specular: gold passes on its own
    metal = material(diffuse="gold", specular="metal").materials[0]
    assert metal.diffuse.values.max() == 0 and metal.specular.values.max() > 0.9
    # the classic flavour does not enforce it
    scene_from_dict({"materials": [{"name": "m", "diffuse": 0.8, "specular": 0.5}]})


def test_rgb_light_and_material():
    # the RGB stays as given at load; its spectra are made at render/shade set-up
    scene = prepare(
        scene_from_dict(
            {
                "lights": [
                    {
                        "kind": "directional",
                        "spectrum": [1.0, 0.5, 0.25],
                        "direction": [0, 0, 1],
                        "intensity": 2.0,
                    }
                ],
                "materials": [
                    {"name": "m", "diffuse": [0.2, 0.4, 0.6], "specular": [0.1, 0.1, 0.1]}
                ],
            }
        )
    )
    light = scene.lights[0]
    np.testing.assert_allclose(light.rgb, [2.0, 1.0, 0.5])  # the RGB model uses the given RGB
    # the spectral model's light is upsampled; its colour, brightness included, is the given
    # RGB times the intensity (to the white's imbalance on 400–700 nm, < 0.5 %)
    colour = scene.projection()(light.spectrum)
    np.testing.assert_allclose(colour, [2.0, 1.0, 0.5], rtol=5e-3)
    red = prepare(
        scene_from_dict(
            {"lights": [{"kind": "directional", "spectrum": [1, 0, 0], "direction": [0, 0, 1]}]}
        )
    ).lights[0]
    np.testing.assert_allclose(scene.projection()(red.spectrum), [1, 0, 0], atol=5e-3)
    m = scene.materials[0]
    np.testing.assert_array_equal(m.diffuse_rgb, [0.2, 0.4, 0.6])
    np.testing.assert_allclose(
        scene.projection().reflectance_rgb(m.diffuse), [0.2, 0.4, 0.6], atol=1e-3
    )


def test_load_scene_file_errors(tmp_path):
    with pytest.raises(SpectralError, match="cannot read scene file"):
        load_scene(tmp_path / "missing.toml")
    bad = write_text(tmp_path / "bad.toml", "[settings\ngrid = 1\n")
    with pytest.raises(SpectralError, match=r"bad\.toml: invalid TOML"):
        load_scene(bad)
    unknown = write_text(tmp_path / "typo.toml", '[[materials]]\nname = "a"\nexponet = 3\n')
    with pytest.raises(SpectralError) as info:
        load_scene(unknown)
    assert str(info.value).startswith(str(unknown))
    assert "'exponet'" in str(info.value) and "did you mean 'exponent'" in str(info.value)
    with pytest.raises(SpectralError, match="unknown material 'rde' \\(did you mean 'red'"):
        load_scene(write_text(tmp_path / "g.toml", GOOD)).material_index("rde")


def test_extrapolate_setting_lets_a_scene_use_the_full_cie_range():
    from spectral.scene.loader import scene_from_dict

    data = {
        "settings": {"grid": "360:830:5", "extrapolate": "hold"},
        "lights": [{"kind": "directional", "spectrum": "cie:F11", "direction": [0, 0, 1]}],
        "materials": [{"name": "c", "diffuse": "colorchecker:cyan"}],
    }
    scene = scene_from_dict(data)
    cyan = scene.materials[0].diffuse.values
    # ColorChecker data covers 380–780 nm: held constant beyond (first 5 samples = 380's).
    assert np.all(cyan[:5] == cyan[4]) and np.all(cyan[-11:] == cyan[-11])
    data["settings"]["extrapolate"] = "error"
    with pytest.raises(SpectralError, match=r"380–780 nm.*extrapolate"):
        scene_from_dict(data)


def test_max_depth_has_one_default_per_integrator_in_code_and_in_files():
    """Settings made in code and scene files read without max_depth take the same default
    (8 for direct and whitted, 16 for path), from one table."""
    from spectral.scene.settings import DEFAULT_MAX_DEPTH, Settings

    assert DEFAULT_MAX_DEPTH == {"direct": 8, "whitted": 8, "path": 16}
    for integrator, depth in DEFAULT_MAX_DEPTH.items():
        assert Settings(integrator=integrator).max_depth == depth
        loaded = scene_from_dict({"settings": {"integrator": integrator, "shading": "physical"}})
        assert loaded.settings.max_depth == depth
    assert Settings(integrator="path", max_depth=3).max_depth == 3


@pytest.mark.parametrize(
    ("geometry", "message"),
    [
        ('kind = "sphere"\nradius = 1e-300', "key 'radius': expected a number >= 1e-09"),
        ('kind = "rectangle"\nsize = [1e-300, 1]', "key 'size': expected a width and height in"),
        ('kind = "box"\nmin = [0, 0, 0]\nmax = [1, 1e-300, 1]', "by 1e-09 at least"),
    ],
)
def test_sizes_below_the_smallest_are_refused(tmp_path, geometry, message):
    from spectral.errors import SpectralError
    from spectral.scene.loader import load_scene

    text = (
        f'[[materials]]\nname = "grey"\ndiffuse = 0.5\n[[objects]]\n{geometry}\nmaterial = "grey"\n'
    )
    (tmp_path / "s.toml").write_text(text)
    with pytest.raises(SpectralError, match=message):
        load_scene(tmp_path / "s.toml")
    # The smallest size is accepted.
    ok = text.replace("1e-300", "1e-9")
    (tmp_path / "s.toml").write_text(ok)
    assert len(load_scene(tmp_path / "s.toml").objects) == 1


def test_spectrum_material_ambient_is_kd_plus_ks_in_the_physical_flavour(tmp_path):
    from spectral.scene.loader import load_scene, spectrum_material

    doc = " ".join(spectrum_material.__doc__.split())
    assert "ka = kd + ks in the physical one" in doc and "ka = kd)" not in doc
    scene = tmp_path / "p.toml"
    scene.write_text(
        '[settings]\nshading = "physical"\n[[lights]]\nkind = "directional"\n'
        'spectrum = "cie:D65"\ndirection = [0, 0, 1]\nirradiance = 1.0\n'
    )
    material = spectrum_material(load_scene(scene), "colorchecker:red", specular=0.2)
    np.testing.assert_allclose(material.ambient.values, material.diffuse.values + 0.2)


def test_load_scene_takes_an_example_name_from_any_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    scene = sp.load_scene("two_lights")
    assert scene.source == "two_lights" and scene.camera is not None and scene.objects
    assert len(scene.lights) == len(sp.load_scene(sp.example_scene_path("two_lights")).lights)
    with pytest.raises(SpectralError, match=r"no such file \(did you mean 'two_lights'"):
        sp.load_scene("two_light")
