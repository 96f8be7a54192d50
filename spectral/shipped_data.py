"""The functions that find the data shipped with the package (spectra, metals' and
glasses' indices, cameras' sensitivities; the example scenes)."""

from __future__ import annotations

from importlib import resources
from pathlib import Path


def data_dir() -> Path:
    """Folder of the data shipped with the package: ``spectral/data`` in an installed wheel
    (pyproject.toml force-includes the repository's ``spectra/`` there), else the
    repository's ``spectra/`` (a checkout or an editable install). The one place that
    finds it: :mod:`spectral.spectra.library`, :mod:`spectral.optics` and
    :mod:`spectral.sensor` read their tables from here."""
    packaged = Path(str(resources.files("spectral"))) / "data"
    if packaged.is_dir():
        return packaged
    return Path(__file__).resolve().parents[1] / "spectra"


def example_scenes_dir() -> Path:
    """The folder of the example scenes shipped in the package."""
    return Path(str(resources.files("spectral"))) / "scenes"


def example_scene_stems() -> list[str]:
    """The example scenes' names (their files' stems), sorted."""
    return sorted(p.stem for p in example_scenes_dir().glob("*.toml"))


def shipped_label(path: Path) -> str:
    """``path`` (inside :func:`data_dir`) as the package names it, with no install path:
    relative to the folder that holds the package, e.g. ``spectral/data/metals`` in an
    installed wheel, ``spectra/metals`` in a checkout. A path outside it is returned
    whole."""
    root = Path(str(resources.files("spectral"))).resolve().parent
    try:
        return Path(path).resolve().relative_to(root).as_posix()
    except ValueError:
        return str(path)
