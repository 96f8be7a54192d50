"""What ``spectral view`` shows: a render's files found from its stem or named one by one,
read and checked to belong together.

A render ``NAME`` (the ``--out NAME.exr`` it was made with) has up to four images: the two
models' RGB EXRs (``NAME.spectral-model.exr``, ``NAME.rgb-model.exr``; a one-model render
writes ``NAME.exr``), the camera's processed image (``NAME.camera.exr``) and the spectral
EXR (``NAME.spectrum.exr``); a ``stats.json`` of ``spectral compare`` may come with them.
Files are grouped into renders by that stem; a group's files must be of one render (size,
scene, grid, object ids, and the spectral EXR's RGB preview equal to the spectral model).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..errors import SpectralError
from ..io.exr import parse_band_name, read_exr
from ..io.naming import EARLIER_NAMES
from .compare import LoadedRender, check_finite, load_render, same_space

if TYPE_CHECKING:
    from ..renderer.relight import Relighting

MODELS = ("spectral", "rgb", "camera")
"""The colour images a render may have, in the order the page lists them."""

MODEL_SUFFIXES = {
    "spectral": ".spectral-model.exr",
    "rgb": ".rgb-model.exr",
    "camera": ".camera.exr",
    "spectrum": ".spectrum.exr",
}
"""The file of each image of a render ``NAME`` (``spectrum``: the wavelength image)."""

STATS_FILE = "stats.json"
"""What ``spectral compare --out FOLDER`` writes its report as."""

STATS_MAX_BYTES = 64 * 1024 * 1024


@dataclass(frozen=True, eq=False)
class SpectralCube:
    """A render's spectral EXR: ``spectra`` (H, W, Nλ) float32 band values (W·sr⁻¹·m⁻²·nm⁻¹
    where ``units`` says so, else unitless) at ``wavelengths_nm`` (Nλ,) nm."""

    source: str
    spectra: NDArray[np.float32]
    wavelengths_nm: NDArray[np.float64]
    units: str
    preview: NDArray[np.float32] | None = None
    """(H, W, 3) the RGB channels written beside the bands (the spectral model), or None."""


@dataclass(frozen=True, eq=False)
class ViewRender:
    """One render's images for the page: ``images`` per model (``spectral``, ``rgb``,
    ``camera``; a file of another tool: its file name), each read as ``spectral compare``
    reads it, the spectral ``cube`` when there is one, and for a direct render made in
    memory (``render --view``, a notebook) its ``relighting``."""

    name: str
    images: dict[str, LoadedRender]
    cube: SpectralCube | None = None
    attributes: dict = field(default_factory=dict)
    """The header attributes of its first image (scene, lights, flavour, integrator)."""
    relighting: Relighting | None = None
    """What the page relights the render with (a render in memory, direct-lit), or None."""
    relight_note: str | None = None
    """What the page says when a render in memory is not relit (None: it is, or it is
    files)."""


def render_stem(path: Path) -> tuple[str, str | None]:
    """(stem, role) of a render file's name: ``two_lights.rgb-model.exr`` → ("two_lights",
    "rgb"); the earlier names too; a plain ``NAME.exr`` → ("NAME", None)."""
    name = path.name
    suffixes = dict(MODEL_SUFFIXES)
    earlier = {EARLIER_NAMES[s]: role for role, s in MODEL_SUFFIXES.items() if s in EARLIER_NAMES}
    for suffix, role in [*((s, r) for r, s in suffixes.items()), *earlier.items()]:
        if name.lower().endswith(suffix) and len(name) > len(suffix):
            return name[: -len(suffix)], role
    return path.stem, None


def find_render_files(arguments: Sequence[str | Path]) -> dict[Path, dict[str, Path]]:
    """The files of each render named in ``arguments``, by stem: {stem path: {role: file}}.

    An argument naming a file is that file (an EXR, or a ``stats.json`` of ``spectral
    compare``, role ``stats``); a folder is its ``stats.json``; anything else is a render's
    stem (``NAME`` or ``NAME.exr``, as given to ``--out``), for which every file of
    :data:`MODEL_SUFFIXES` (or its earlier name) that exists is taken. A SpectralError
    names an argument that finds nothing, or two files of one role."""
    groups: dict[Path, dict[str, Path]] = {}
    for argument in arguments:
        path = Path(argument)
        if path.is_dir():
            path = path / STATS_FILE
            if not path.is_file():
                raise SpectralError(
                    f"{argument}: a folder without {STATS_FILE}; expected a render's files, its "
                    "stem (NAME as given to --out) or the folder of spectral compare --out"
                )
        if path.is_file():
            if path.suffix.lower() == ".json":
                _add(groups, path.parent / "stats", "stats", path)
                continue
            if path.suffix.lower() != ".exr":
                raise SpectralError(
                    f"{path}: expected an EXR of a render, its stem, or a {STATS_FILE}"
                )
            stem, role = render_stem(path)
            _add(groups, path.with_name(stem), role or _role_of(path), path)
            continue
        if path.suffix.lower() == ".json":
            raise SpectralError(
                f"{argument}: no such file; expected the {STATS_FILE} of spectral compare --out "
                "(or leave it out: the page computes compare's statistics itself)"
            )
        stem = path.with_suffix("") if path.suffix.lower() == ".exr" else path
        found = {}
        for role, suffix in MODEL_SUFFIXES.items():
            candidate = stem.with_name(stem.name + suffix)
            earlier = stem.with_name(stem.name + EARLIER_NAMES.get(suffix, suffix))
            for file in (candidate, earlier):
                if file.is_file():
                    found[role] = file
                    break
        if not found:
            listed = ", ".join(stem.name + s for s in MODEL_SUFFIXES.values())
            raise SpectralError(
                f"{argument}: no such file, and no render of that name: expected {listed} "
                f"(or NAME.exr of a one-model render) in {str(stem.parent)!r}"
            )
        for role, file in found.items():
            _add(groups, stem, role, file)
    return groups


def _role_of(path: Path) -> str:
    """The role of an EXR not named by our scheme: "spectrum" for one with spectral bands,
    else its ``spectralModel``, else "image"."""
    from ..io.exr import read_exr_channels

    channels, attributes = read_exr_channels(path)
    if any(parse_band_name(name) is not None for name in channels):
        return "spectrum"
    model = attributes.get("spectralModel")
    return model if model in MODELS else "image"


def _add(groups: dict, stem: Path, role: str, path: Path) -> None:
    files = groups.setdefault(stem, {})
    if role == "stats":
        files.setdefault("stats", [])
        files["stats"].append(path)
        return
    known = files.get(role)
    if known is not None and known.resolve() != path.resolve():
        raise SpectralError(
            f"{path}: a second {role} image of the render {stem.name!r} (the first: {known}); "
            "expected one file per image"
        )
    files[role] = path


@dataclass(frozen=True, eq=False)
class ViewInputs:
    """The renders to show, and the ``spectral compare`` reports given with them."""

    renders: tuple[ViewRender, ...]
    stats: tuple[tuple[str, dict], ...] = ()
    """(file, report) of each stats.json given."""


def load_view(arguments: Sequence[str | Path]) -> ViewInputs:
    """Read every render ``arguments`` name (:func:`find_render_files`), checked: each
    group's files belong to one render (:func:`check_cube`), all images have one size and
    one colour space (the page wipes between them), no pixel is NaN or infinite."""
    groups = find_render_files(arguments)
    stats_files = [f for files in groups.values() for f in files.get("stats", ())]
    renders = []
    space = None
    for stem, files in groups.items():
        images_files = {role: f for role, f in files.items() if role != "stats"}
        if not images_files:
            continue
        images: dict[str, LoadedRender] = {}
        for role in (*MODELS, "image"):
            if role in images_files:
                loaded = load_render(images_files[role], project_to=space)
                images[role if role != "image" else images_files[role].name] = loaded
                space = space or loaded.space
        cube = None
        if "spectrum" in images_files:
            cube, projected = read_cube(images_files["spectrum"], space)
            space = space or projected.space
            if "spectral" in images:
                check_cube(cube, projected, images["spectral"])
            else:  # the spectral model is the projection of the bands
                images = {"spectral": projected, **images}
        renders.append(ViewRender(stem.name, images, cube, _first(images).attributes))
    if not renders:
        raise SpectralError(
            f"{', '.join(map(str, arguments))}: no image to show; a {STATS_FILE} needs the "
            "renders it compares"
        )
    check_together(renders)
    return ViewInputs(tuple(renders), tuple((str(f), read_stats(f)) for f in stats_files))


def _first(images: dict[str, LoadedRender]) -> LoadedRender:
    return next(iter(images.values()))


def read_cube(path: Path, space) -> tuple[SpectralCube, LoadedRender]:
    """A spectral EXR as its cube and as ``spectral compare`` reads it (projected to colour
    in ``space``, else its declared space); its band values checked finite."""
    image = read_exr(path)
    if image.spectra is None:
        raise SpectralError(
            f"{path}: no spectral channels (S0.<λ>nm); expected the render's spectral EXR "
            "(spectral render --spectral-exr)"
        )
    check_finite(image.spectra, str(path), [f"{w:g} nm" for w in image.wavelengths_nm])
    units = (
        "W·sr⁻¹·m⁻²·nm⁻¹ (spectral radiance)"
        if image.attributes.get("emissiveUnits")
        else "unitless (classic Phong)"
    )
    cube = SpectralCube(str(path), image.spectra, image.wavelengths_nm, units, image.rgb)
    return cube, load_render(path, project_to=space)


def check_cube(cube: SpectralCube, projected: LoadedRender, spectral: LoadedRender) -> None:
    """A SpectralError unless the spectral EXR ``cube`` is of the render whose spectral
    model is ``spectral``: the same size, scene and grid (by their header attributes), the
    same object ids, and its RGB preview (the spectral model's image, written beside the
    bands) equal to the spectral model's pixels (to half-float precision)."""
    source, other = cube.source, spectral.source
    h, w = cube.spectra.shape[:2]
    if spectral.rgb.shape[:2] != (h, w):
        raise SpectralError(
            f"{source} is {w}x{h} but {other} is {spectral.rgb.shape[1]}x"
            f"{spectral.rgb.shape[0]}; expected the spectral EXR of the same render"
        )
    for key, what in (("spectralScene", "scene"), ("spectralGrid", "grid"),
                      ("spectralShading", "shading flavour")):  # fmt: skip
        mine, theirs = projected.attributes.get(key), spectral.attributes.get(key)
        if mine is not None and theirs is not None and mine != theirs:
            raise SpectralError(
                f"{source}: {what} {mine!r} ({key}), but {other} is of {what} {theirs!r}; "
                "expected the spectral EXR of the same render"
            )
    grid = spectral.attributes.get("spectralGrid")
    if isinstance(grid, str) and not _grid_matches(grid, cube.wavelengths_nm):
        wl = cube.wavelengths_nm
        raise SpectralError(
            f"{source}: {wl.size} bands {wl[0]:g}–{wl[-1]:g} nm, but {other} was rendered on "
            f"the grid {grid}; expected the spectral EXR of the same render"
        )
    if (
        projected.object_id is not None
        and spectral.object_id is not None
        and not np.array_equal(projected.object_id, spectral.object_id)
    ):
        raise SpectralError(
            f"{source}: its object ids differ from {other}'s; expected the spectral EXR of "
            "the same render"
        )
    if cube.preview is not None:
        preview = cube.preview.astype(np.float64)
        atol = 1e-6 * max(1e-30, _peak(spectral))
        close = np.isclose(preview, spectral.rgb, rtol=1e-3, atol=atol)
        if not close.all():
            y, x, _ = (int(i) for i in np.argwhere(~close)[0])
            raise SpectralError(
                f"{source}: its RGB preview at x={x}, y={y} is {preview[y, x].tolist()}, but "
                f"{other} has {spectral.rgb[y, x].tolist()} there; expected the spectral EXR "
                "of the same render (same camera, lights and samples)"
            )


def _peak(render: LoadedRender) -> float:
    return float(np.max(np.abs(render.rgb))) if render.rgb.size else 1.0


def _grid_matches(label: str, wavelengths: NDArray[np.float64]) -> bool:
    """Whether the bands ``wavelengths`` (nm) are those of the grid ``START:STOP:STEP``."""
    from ..spectra.spectrum import WavelengthGrid

    try:
        grid = WavelengthGrid.parse(label)
    except SpectralError:
        return True  # not our label: nothing to hold the bands to
    return grid.count == wavelengths.size and np.allclose(
        grid.wavelengths, wavelengths, rtol=0, atol=1e-6
    )


def check_together(renders: Sequence[ViewRender]) -> None:
    """A SpectralError unless all images of ``renders`` have one size and one colour space,
    and the images of each render one scene and the same object ids."""
    first = _first(renders[0].images)
    h, w = first.rgb.shape[:2]
    for render in renders:
        own = _first(render.images)
        for image in render.images.values():
            if image.rgb.shape[:2] != (h, w):
                raise SpectralError(
                    f"{image.source} is {image.rgb.shape[1]}x{image.rgb.shape[0]} but "
                    f"{first.source} is {w}x{h}; expected images of the same size (the page "
                    "wipes between them)"
                )
            if not same_space(image.space, first.space):
                raise SpectralError(
                    f"{image.source} is in {image.space.name!r} but {first.source} in "
                    f"{first.space.name!r}; expected images in the same space (render again "
                    "with --space)"
                )
            mine = image.attributes.get("spectralScene")
            theirs = own.attributes.get("spectralScene")
            if mine is not None and theirs is not None and mine != theirs:
                raise SpectralError(
                    f"{image.source}: scene {mine!r}, but {own.source} is of scene {theirs!r}; "
                    f"expected the files of one render under the name {render.name!r}"
                )
            if (
                image.object_id is not None
                and own.object_id is not None
                and not np.array_equal(image.object_id, own.object_id)
            ):
                raise SpectralError(
                    f"{image.source}: its object ids differ from {own.source}'s; expected the "
                    f"files of one render under the name {render.name!r}"
                )


def read_stats(path: Path) -> dict:
    """A ``spectral compare`` report (``stats.json``), checked to be one."""
    from ..files import read_text

    text = read_text(path, STATS_FILE, STATS_MAX_BYTES)
    try:
        report = json.loads(text)
    except ValueError as exc:
        raise SpectralError(f"{path}: not JSON ({exc})") from None
    needed = ("a", "b", "metric", "stats")
    if not isinstance(report, dict) or any(k not in report for k in needed):
        raise SpectralError(
            f"{path}: expected the report of spectral compare (keys {', '.join(needed)})"
        )
    return report
