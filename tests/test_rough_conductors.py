"""Rough conductors (``roughness = α`` on a conductor: GGX microfacets, the one Fresnel of
spectral.optics per band): the loader's checks, and the path integrator's physics."""

from __future__ import annotations

import pytest
from conftest import run_cli

import spectral as sp
from spectral.errors import SpectralError

# --- the scene file -------------------------------------------------------------------------


def test_roughness_is_read_on_a_conductor():
    scene = sp.scene_from_dict(
        {"materials": [{"name": "g", "kind": "conductor", "ior": "Au", "roughness": 0.2},
                       {"name": "s", "kind": "conductor", "ior": "Ag"}]}
    )  # fmt: skip
    assert [m.roughness for m in scene.materials] == [0.2, 0.0]


GOLD = 'kind = "conductor"\nior = "Au"\n'
ROUGHNESS_ERRORS = [
    (GOLD + "roughness = 1.5", "key 'roughness': expected a number <= 1"),
    (GOLD + "roughness = -0.1", "key 'roughness': expected a number >= 0"),
    (GOLD + "roughness = nan", "key 'roughness': expected a finite number"),
    (GOLD + "roughness = inf", "key 'roughness': expected a finite number"),
    (GOLD + 'roughness = "rough"', "key 'roughness': expected a number, found 'rough'"),
    ('kind = "mirror"\nroughness = 0.2',
     "key 'roughness': only a conductor takes a roughness (GGX α), not a mirror"),
    ('kind = "dielectric"\nior = 1.5\nroughness = 0.2',
     "key 'roughness': only a conductor takes a roughness (GGX α), not a dielectric"),
    ('diffuse = 0.5\nroughness = 0.2',
     "key 'roughness': only a conductor takes a roughness (GGX α), not a phong; a Phong "
     "material's lobe width is its exponent"),
]  # fmt: skip


@pytest.mark.parametrize(
    ("keys", "message"), ROUGHNESS_ERRORS, ids=[m for _, m in ROUGHNESS_ERRORS]
)
def test_roughness_errors_name_the_file_material_and_key_and_exit_2(tmp_path, keys, message):
    scene = tmp_path / "bad.toml"
    scene.write_text(
        '[camera]\nresolution = [4, 3]\n[[lights]]\nkind = "directional"\ndirection = [0, 1, 0]\n'
        f'[[materials]]\nname = "m"\n{keys}\n'
    )
    out = tmp_path / "out"
    out.mkdir()
    done = run_cli("render", scene, "--out", out / "img.exr")
    assert done.returncode == 2
    assert f"{scene}: [[materials]] #1 ('m'): {message}" in done.stderr
    assert list(out.iterdir()) == []


def test_roughness_on_a_checker_material_is_refused():
    with pytest.raises(SpectralError, match=r"\[\[materials\]\] #1 \('c'\): key 'roughness'"):
        sp.scene_from_dict(
            {"materials": [{"name": "c", "roughness": 0.1,
                            "diffuse": {"checker": ["constant:0.9", "constant:0.1"]}}]}
        )  # fmt: skip
