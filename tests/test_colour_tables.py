"""The table cache (spectral.colour_tables): every table equals colour-science's, later
processes read it without importing colour-science, and a damaged or unwritable cache
still gives the same numbers."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import numpy as np
import pytest
from conftest import REPO

from spectral import colour_tables as tables
from spectral.spectra.spectrum import WavelengthGrid


@pytest.fixture
def fresh_cache(tmp_path, monkeypatch):
    """A cache folder of the test's own, read afresh (and the process's left as it was)."""
    monkeypatch.setenv("SPECTRAL_CACHE_DIR", str(tmp_path / "cache"))
    tables._stored.cache_clear()
    yield tmp_path / "cache"
    tables._stored.cache_clear()


@pytest.mark.parametrize("source", ["exported", "read back"])
def test_every_table_is_colour_sciences(colour, fresh_cache, source):
    assert not tables.table_file().exists()
    if source == "read back":  # from the file, as every later process reads them
        tables.cmfs_table("cie1931")
        tables._stored.cache_clear()
    for name, full in tables.OBSERVERS.items():
        ours, theirs = tables.cmfs_table(name), colour.MSDS_CMFS[full]
        assert np.array_equal(ours.wavelengths, theirs.wavelengths)
        assert np.array_equal(ours.values, theirs.values)
    lef = colour.colorimetry.SDS_LEFS_PHOTOPIC[tables.PHOTOPIC]
    assert np.array_equal(tables.photopic_table().values, lef.values)
    assert tables.illuminant_names() == list(colour.SDS_ILLUMINANTS)
    for name, sd in colour.SDS_ILLUMINANTS.items():
        ours = tables.illuminant_table(name)
        assert np.array_equal(ours.wavelengths, sd.wavelengths), name
        assert np.array_equal(ours.values, sd.values), name
    patches = colour.SDS_COLOURCHECKERS[tables.COLORCHECKER]
    assert list(tables.colorchecker_tables()) == list(patches)
    for name, table in tables.colorchecker_tables().items():
        assert np.array_equal(table.values, patches[name].values), name
    assert tables.rgb_space_names() == list(colour.RGB_COLOURSPACES)
    for name, space in colour.RGB_COLOURSPACES.items():
        ours = tables.rgb_space(name)
        assert np.array_equal(ours.matrix_from_xyz, space.matrix_XYZ_to_RGB), name
        assert ours.white_xy == tuple(float(v) for v in space.whitepoint)
        assert ours.white_name == space.whitepoint_name
        assert np.array_equal(ours.primaries_xy, np.ravel(space.primaries))
        white = tables.white_table(ours.white_name, ours.white_xy)
        if space.whitepoint_name in colour.SDS_ILLUMINANTS:
            expected = colour.SDS_ILLUMINANTS[space.whitepoint_name]
        else:
            expected = colour.sd_CIE_illuminant_D_series(np.asarray(space.whitepoint))
        assert np.array_equal(white.values, expected.values), name
    assert tables.table_file().exists()  # exported on first use


def test_the_srgb_curve_is_colour_sciences_to_1e_7(colour, fresh_cache):
    from spectral.colorimetry.spaces import colour_space

    srgb = colour_space("srgb")
    rng = np.random.default_rng(3)
    linear = np.concatenate([rng.uniform(-6, 6, 20000), np.geomspace(1e-9, 5, 20000)])
    linear = np.concatenate([linear, [0.0, 0.0031308, 1.0, 4.95, 7.0]])
    expected = np.sign(linear) * colour.models.eotf_inverse_sRGB(np.abs(linear))
    np.testing.assert_allclose(srgb.encode(linear), expected, rtol=0, atol=1e-7)
    encoded = np.linspace(-2.5, 2.5, 40001)
    expected = np.sign(encoded) * colour.models.eotf_sRGB(np.abs(encoded))
    np.testing.assert_allclose(srgb.decode(encoded), expected, rtol=1e-7, atol=1e-9)


def test_a_damaged_file_is_made_again(fresh_cache, colour):
    tables.cmfs_table("cie1931")
    path = tables.table_file()
    path.write_bytes(b"not a table file")
    tables._stored.cache_clear()
    bars = tables.cmfs_table("cie1931").values
    assert np.array_equal(bars, colour.MSDS_CMFS[tables.OBSERVERS["cie1931"]].values)
    with np.load(path) as stored:  # written whole again
        assert set(stored.files) == {"data", "index"}


def test_an_unwritable_cache_gives_the_same_tables(tmp_path, monkeypatch, colour):
    blocked = tmp_path / "file"
    blocked.write_text("a file where the folder would go")
    monkeypatch.setenv("SPECTRAL_CACHE_DIR", str(blocked / "cache"))
    tables._stored.cache_clear()
    try:
        assert tables.illuminant_names() == list(colour.SDS_ILLUMINANTS)
        tables.remember("k", {"a": 1})  # left alone, no error
        assert tables.remembered("k") is None
    finally:
        tables._stored.cache_clear()


def test_light_quality_is_remembered_as_computed(fresh_cache):
    from spectral.analysis.photometry import light_quality
    from spectral.spectra.library import resolve

    light = resolve("cie:F11", WavelengthGrid(380, 780, 5), "emission")
    first = light_quality(light, "test")
    assert list((fresh_cache / "remembered").glob("*.json"))
    again = light_quality(light, "test")
    assert again == first and first.cri_ra is not None
    assert first.cct_k == pytest.approx(4000, abs=30)  # F11: a 4000 K triphosphor lamp


def test_formula_spectra_are_remembered_exactly(fresh_cache, colour):
    from spectral.spectra.library import resolve

    grid = WavelengthGrid(380, 780, 5)
    for name in ("blackbody:3000", "led:450:25"):
        first = resolve(name, grid, "emission").values
        again = resolve(name, grid, "emission").values  # from the remembered file
        assert np.array_equal(first, again), name
    shape = colour.SpectralShape(380, 780, 5)
    planck = colour.sd_blackbody(3000, shape, c1=2 * np.pi * 6.62607015e-34 * 299792458.0**2,
                                 c2=6.62607015e-34 * 299792458.0 / 1.380649e-23)  # fmt: skip
    np.testing.assert_allclose(resolve("blackbody:3000", grid).values, planck.values, rtol=1e-12)


NO_COLOUR = """
import sys
import time
from spectral.cli import main
status = main(sys.argv[1:])
heavy = sorted(m for m in ("colour", "scipy.interpolate", "matplotlib") if m in sys.modules)
print("IMPORTED", ",".join(heavy) or "-")
sys.exit(status)
"""


@pytest.mark.parametrize(
    "command",
    [
        ["light", "cie:A"],
        ["spectra", "show", "cie:D65"],
        ["spectra", "show", "colorchecker:18"],
        ["light", "blackbody:3000"],
        ["light", "led:450"],
    ],
)
def test_a_second_command_imports_no_colour_science(command, tmp_path):
    env = dict(os.environ, SPECTRAL_CACHE_DIR=str(tmp_path / "cache"), PYTHONWARNINGS="ignore")
    runs = [
        subprocess.run(
            [sys.executable, "-c", NO_COLOUR, *command],
            cwd=REPO,
            env=env,
            capture_output=True,
            text=True,
            timeout=120,
        )
        for _ in range(2)
    ]
    assert [r.returncode for r in runs] == [0, 0], runs[0].stderr
    first, second = (r.stdout.rsplit("IMPORTED ", 1) for r in runs)
    assert "colour" in first[1]  # the first exported the tables (and the light's metrics)
    assert second[1].strip() == "-"  # the second read them
    assert second[0] == first[0]  # the same output, to the last digit


def test_the_index_names_every_array(fresh_cache):
    tables.cmfs_table("cie1931")
    with np.load(tables.table_file()) as stored:
        index = json.loads(str(stored["index"]))
        size = stored["data"].size
    ends = [offset + int(np.prod(shape)) for offset, shape in index["arrays"].values()]
    assert max(ends) == size


def test_import_spectral_is_light_and_every_name_resolves():
    code = (
        "import sys, spectral\n"
        "heavy = [m for m in ('numba', 'scipy', 'colour', 'matplotlib', 'OpenEXR') "
        "if m in sys.modules]\n"
        "print(','.join(heavy) or '-')\n"
        "missing = [n for n in spectral.__all__ if getattr(spectral, n, None) is None]\n"
        "print(','.join(missing) or '-')\n"
    )
    run = subprocess.run(
        [sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=120
    )
    assert run.returncode == 0, run.stderr
    assert run.stdout.split() == ["-", "-"]  # nothing heavy at import; every name there


@pytest.mark.parametrize("damage", ["truncated", "one bit flipped", "zip magic only", "layout"])
def test_a_truncated_or_altered_file_is_made_again(fresh_cache, colour, damage):
    """Regression: a truncated file or one with a bad CRC raised zipfile.BadZipFile (caught
    by nothing) in every later command until the file was deleted by hand."""
    tables.cmfs_table("cie1931")
    path = tables.table_file()
    good = path.read_bytes()
    if damage == "truncated":
        path.write_bytes(good[: len(good) // 2])
    elif damage == "one bit flipped":
        path.write_bytes(good[:1000] + bytes([good[1000] ^ 1]) + good[1001:])
    elif damage == "zip magic only":
        path.write_bytes(b"PK\x03\x04" + bytes(100))
    else:  # a whole .npz of another layout
        with path.open("wb") as stream:
            np.savez(stream, data=np.zeros(3), index=np.array(json.dumps({"names": {}})))
    tables._stored.cache_clear()
    bars = tables.cmfs_table("cie1931").values
    assert np.array_equal(bars, colour.MSDS_CMFS[tables.OBSERVERS["cie1931"]].values)
    assert path.read_bytes() == good  # written whole again


def test_no_home_directory_caches_nothing_and_gives_the_same_tables(monkeypatch, colour):
    """Regression: with no HOME and a user without a passwd entry (a container's), Path.home()
    raised RuntimeError and every command that needed a table failed."""
    import pwd

    for name in ("SPECTRAL_CACHE_DIR", "XDG_CACHE_HOME", "HOME"):
        monkeypatch.delenv(name, raising=False)

    def no_entry(uid):
        raise KeyError(uid)

    monkeypatch.setattr(pwd, "getpwuid", no_entry)
    tables._stored.cache_clear()
    try:
        assert tables.cache_folder() is None and tables.table_file() is None
        assert tables.illuminant_names() == list(colour.SDS_ILLUMINANTS)
        tables.remember("k", {"a": 1})  # nowhere to keep it: left alone
        assert tables.remembered("k") is None
    finally:
        tables._stored.cache_clear()


def test_cache_files_get_the_umask_mode_and_no_temporary_stays(fresh_cache, monkeypatch):
    """mkstemp makes files 0600: another user (or a cluster's worker under another uid)
    sharing SPECTRAL_CACHE_DIR could not read them. They get the umask's mode; a write cut
    short (Ctrl-C in np.savez) leaves no temporary."""
    old = os.umask(0o022)
    try:
        tables.cmfs_table("cie1931")
        tables.remember("k", {"a": 1})
    finally:
        os.umask(old)
    assert oct(tables.table_file().stat().st_mode & 0o777) == "0o644"
    remembered = fresh_cache / "remembered" / "k.json"
    assert oct(remembered.stat().st_mode & 0o777) == "0o644"

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    tables.table_file().unlink()
    tables._stored.cache_clear()
    monkeypatch.setattr(np, "savez", interrupted)
    with pytest.raises(KeyboardInterrupt):
        tables.cmfs_table("cie1931")
    assert sorted(p.name for p in fresh_cache.iterdir()) == ["remembered"]


def test_keys_name_the_split_between_wavelengths_and_values():
    a = tables.spectrum_key("k", np.array([1.0, 2.0, 3.0]), np.array([4.0, 5.0]))
    b = tables.spectrum_key("k", np.array([1.0, 2.0]), np.array([3.0, 4.0, 5.0]))
    assert a != b


def test_remembered_light_quality_follows_the_packages_own_settings(fresh_cache, monkeypatch):
    """Regression: the key named only colour-science's version, so a changed DUV_LIMIT (the
    package's rule, not colour-science's) still read the old answer from the cache."""
    from spectral.analysis import photometry
    from spectral.spectra.library import resolve

    light = resolve("cie:F11", WavelengthGrid(380, 780, 5), "emission")
    assert photometry.light_quality(light).cct_k == pytest.approx(3998.6, abs=0.1)
    monkeypatch.setattr(photometry, "DUV_LIMIT", 1e-9)
    stricter = photometry.light_quality(light)
    assert stricter.cct_k is None and "not a white light" in stricter.notes["cct_k"]


def test_a_remembered_file_of_another_shape_is_made_again(fresh_cache, colour):
    from spectral.spectra.library import resolve

    grid = WavelengthGrid(380, 780, 5)
    first = resolve("blackbody:3000", grid).values
    (path,) = (fresh_cache / "remembered").glob("*.json")
    path.write_text(json.dumps({"values": [1.0, 2.0]}))
    assert np.array_equal(resolve("blackbody:3000", grid).values, first)
    path.write_text("[]")
    assert np.array_equal(resolve("blackbody:3000", grid).values, first)


def test_colour_sciences_illuminants_are_evenly_spaced_and_finite(fresh_cache):
    """spectra.library.source_data takes an illuminant's grid from its first step: true of
    every table colour-science ships (an upgrade that breaks it fails here)."""
    for name in tables.illuminant_names():
        table = tables.illuminant_table(name)
        steps = np.diff(table.wavelengths)
        assert np.all(steps == steps[0]) and steps[0] > 0, name
        assert np.all(np.isfinite(table.values)), name


def test_submodules_stay_attributes_of_the_package():
    """The eager __init__ made ``spectral.units``, ``spectral.io``... attributes (every
    import bound them); the lazy one imports them on first use, and a public name is never
    shadowed by a submodule of the same name."""
    code = (
        "import spectral\n"
        "print(spectral.units.PLANCK_J_S == spectral.PLANCK_J_S, spectral.io.__name__)\n"
        "print(hasattr(spectral, 'no_such_module'), hasattr(spectral, '_private'))\n"
        "print(spectral.render.__module__, callable(spectral.render))\n"
    )
    run = subprocess.run(
        [sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=120
    )
    assert run.returncode == 0, run.stderr
    assert run.stdout.split() == [
        "True", "spectral.io", "False", "False", "spectral.renderer.render", "True"
    ]  # fmt: skip


def test_a_new_export_removes_only_what_no_install_has_read_for_a_month(fresh_cache):
    """Several installs may share a cache (each its own colour-science): making this
    install's tables removes the files and remembered results not read for UNUSED_DAYS,
    and keeps the recently read ones of another version; reading a file marks it used."""
    fresh_cache.mkdir(parents=True)
    (fresh_cache / "remembered").mkdir()
    month = tables.UNUSED_DAYS * 86400
    now = time.time()
    stale = fresh_cache / "colour-science-0.4.1-tables-1.npz"
    other = fresh_cache / "colour-science-0.4.9-tables-2-00000000.npz"
    old_result = fresh_cache / "remembered" / "old.json"
    for path, age in ((stale, month + 60), (other, 3600), (old_result, month + 60)):
        path.write_text("{}")
        os.utime(path, (now - age, now - age))
    tables.cmfs_table("cie1931")  # exports this install's file
    assert tables.table_file().exists() and other.exists()
    assert not stale.exists() and not old_result.exists()
    # a result read 2 days ago is marked used when read again
    tables.remember("k", {"a": 1})
    kept = fresh_cache / "remembered" / "k.json"
    os.utime(kept, (now - 2 * 86400, now - 2 * 86400))
    assert tables.remembered("k") == {"a": 1}
    assert kept.stat().st_mtime > now - 60


def test_the_cache_names_carry_a_hash_of_the_code_that_makes_them():
    """An edit of colour_tables.py that forgets to raise FORMAT still makes new tables."""
    name = tables.table_file().name
    assert name.endswith(f"-tables-{tables.FORMAT}-{tables.code_digest()}.npz")
    assert len(tables.code_digest()) == 8 and int(tables.code_digest(), 16) >= 0
