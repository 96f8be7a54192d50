"""Scenes: settings, view, lights, materials, camera and objects, from TOML files,
validated once at load.

Tables and keys (unknown keys are errors, so typos are never silently ignored)::

    [settings]    grid = {start = 400, stop = 700, step = 5} (or "400:700:5")
                  observer = "cie1931" | "cie1964"; space = "srgb-linear"
                  shading = "classic" | "physical"; shadows = false
                  extrapolate = "error" | "hold" | "zero"  (where the grid leaves data)
                  integrator = "direct" | "whitted" | "path"; max_depth = 8 (whitted),
                  16 (path); samples, seed (path: as [camera] samples, seed);
                  split_tolerance = 0.05 (degrees; whitted's dispersion groups)
                  sampler = "sobol" | "independent" (path: the paths' random numbers,
                            spectral.renderer.sampler); roulette_depth = 5 (path: the
                            hit from which Russian roulette plays)
                  background = "black" | [r, g, b] | SPECTRUM (a reflectance is seen under
                               the space's white at luminance 1; an emission is scaled to
                               luminance 1)
    [view]        direction = [0, 0, 1]              # towards the viewer (at infinity)
    [[lights]]    kind = "directional" | "point" | "spot" | "ambient"
                  spectrum = NAME or [r, g, b]
                  direction = [x, y, z] (directional: towards the light)
                  position = [x, y, z] (point, spot)
                  spot: look_at = [x, y, z] (a point on its axis) or axis = [x, y, z] (from
                        the light into the scene); cone_angle = 30 (degrees from the axis,
                        beyond which no light), falloff_start = cone_angle − 5 (degrees,
                        where the smooth fall-off to the cone's edge begins)
                  classic:  intensity = 1.0            (luminance Y of the light)
                  physical: irradiance = W/m² (directional), power = W or intensity = W/sr
                            (point; spot: on its axis), radiance = W·sr⁻¹·m⁻² (ambient)
                  attenuation = [a, b, c]   (1/(a + b r + c r²); classic (1, 0, 0),
                                             physical (0, 0, 1), point and spot lights)
    [[materials]] name = "..."; diffuse = NAME or [r, g, b]
                  specular = NAME or number or "metal"; ambient = NAME or number
                  (default: classic kd; physical the albedo kd + ks, a metal's
                  reflectance); exponent = 20; emission = NAME (an area light, path
                  integrator) with radiance = W·sr⁻¹·m⁻² or power = W, two_sided = false;
                  fluorescence = "postit_pink" | "matrix.csv" (a measured reradiation
                  matrix: its diagonal is the diffuse reflectance, so no diffuse key;
                  keep_noise = false) | {excitation = SPEC, emission = SPEC,
                  quantum_yield = Φ} (with diffuse as its diagonal): direct integrator
    [camera]      see spectral.scene.camera;   [[objects]]  see spectral.scene.shapes
    [sensor]      a camera sensor instead of the CIE observer: see spectral.sensor.parameters
                  (its optics, f_number, exposure_s, …, are [camera] keys:
                  spectral.sensor.optics)

Light spectra are scaled at load time to the flavour's units:
- classic: luminance Y = ``intensity`` (the rendering projection's Y, flat spectrum 1 → Y 1);
  a light given as [r, g, b] has that colour times ``intensity`` in both models;
- physical: the spectrum's shape carries the given total over the grid: directional
  irradiance W·m⁻²·nm⁻¹, point radiant intensity W·sr⁻¹·nm⁻¹ (``power``/4π when a power is
  given), a spot's on its axis (``power`` over its beam's solid angle,
  :func:`spectral.scene.lights.beam_solid_angle`), ambient radiance W·sr⁻¹·m⁻²·nm⁻¹.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..colorimetry.observer import OBSERVER_NAMES, check_grid, luminance
from ..colorimetry.projection import Projection
from ..errors import SpectralError, suggest
from ..io.png import DisplayOptions
from ..optics.ior import RefractiveIndex, parse_ior
from ..sensor.optics import CameraOptics
from ..sensor.parameters import Sensor, parse_sensor
from ..shipped_data import example_scene_stems, example_scenes_dir
from ..spectra.bispectral import Reradiation, measured_reradiation, reradiation_from_spectra
from ..spectra.library import colorchecker_names, resolve
from ..spectra.spectrum import DEFAULT_GRID, Quantity, Spectrum, WavelengthGrid
from ..validate import (
    COORDINATE_LIMIT,
    Table,
    boolean,
    load_toml,
    numbers,
    rgb_value,
    unit_rows,
)
from .camera import Camera, parse_camera
from .display import parse_display
from .lights import (
    DEFAULT_CONE_ANGLE,
    DEFAULT_FALLOFF_WIDTH,
    LIGHT_KINDS,
    LIGHT_LIMIT,
    POSITIONED_KINDS,
    GivenRGB,
    Light,
    beam_solid_angle,
    check_attenuation_gain,
    check_light_peak,
    cone_cosines,
    emission_measure,
    emission_quantity,
)
from .materials import (
    FILM_KINDS,
    MATERIAL_KINDS,
    ROUGH_KINDS,
    Checker,
    FilmGradient,
    Material,
    ThinFilm,
    finish_material,
    refuse_films,
)
from .settings import (
    DEFAULT_MAX_DEPTH,
    DEFAULT_ROULETTE_DEPTH,
    DEFAULT_SPLIT_TOLERANCE_DEG,
    INTEGRATORS,
    SAMPLERS,
    Settings,
)
from .shapes import Mesh, Plane, SceneObject, parse_object


@dataclass(frozen=True, eq=False)
class Scene:
    """
    Lights and materials with their settings; ``view`` points towards the viewer.

    Made by :func:`load_scene`, :func:`scene_from_dict` or :func:`default_scene`, which
    validate every table. ``grid`` is the settings' wavelength grid;
    :meth:`projection` its projection to a colour space; :meth:`material_index` a
    material's row by name; :meth:`light_spectrum` the sum of its lights' spectra.

    Parameters
    ----------
    settings : Settings, optional
        The ``[settings]`` table: grid, observer, space, shading flavour, integrator, ...
    view : numpy.ndarray, optional
        Unit vector towards the viewer (at infinity), (3,); default (0, 0, 1).
    lights : tuple of Light, optional
        The ``[[lights]]``.
    materials : tuple of Material, optional
        The ``[[materials]]`` (then the checker textures' twins).
    source : str, optional
        Where the scene came from (a path or ``<built-in>``), for messages.
    camera : Camera, optional
        The ``[camera]``; None when the scene has none.
    objects : tuple of SceneObject, optional
        The ``[[objects]]`` (spheres, planes, meshes, ...).
    background : Spectrum, optional
        What rays that hit nothing see, in the flavour's unit; None is black.
    background_rgb : numpy.ndarray, optional
        The RGB model's background (3,) when the user gave RGB.
    notes : tuple of str, optional
        Warnings found at load.
    sensor : Sensor, optional
        The camera sensor of a ``[sensor]`` table; None: the CIE observer.
    display : DisplayOptions, optional
        The ``[display]`` table: how previews look unless the command says otherwise.

    Examples
    --------
    >>> import spectral as sp
    >>> scene = sp.load_scene(sp.example_scene_path("colorchecker"))
    >>> print(scene.grid)
    400–700 nm step 5 nm
    >>> len(scene.lights), len(scene.materials), len(scene.objects)
    (2, 25, 25)
    >>> scene.settings.shading, scene.settings.integrator, scene.camera.resolution
    ('classic', 'direct', (640, 480))
    >>> scene.material_index("dark skin"), scene.light_spectrum().shape
    (1, (61,))
    >>> scene.projection().space.name
    'srgb-linear'
    """

    settings: Settings = field(default_factory=Settings)
    view: NDArray[np.float64] = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    lights: tuple[Light, ...] = ()
    materials: tuple[Material, ...] = ()
    source: str = "<built-in>"
    camera: Camera | None = None
    objects: tuple[SceneObject, ...] = ()
    background: Spectrum | None = None
    """What rays that hit nothing see, in the flavour's unit; None is black."""
    background_rgb: NDArray[np.float64] | None = None
    """The RGB model's background when the user gave RGB."""
    notes: tuple[str, ...] = ()
    """Warnings found at load (the command line prints them as notes on stderr)."""
    sensor: Sensor | None = None
    """The camera sensor of a ``[sensor]`` table (None: the CIE observer)."""
    display: DisplayOptions = field(default_factory=DisplayOptions)
    """The ``[display]`` table (:mod:`spectral.scene.display`): exposure, adaptation, tone
    and transform of previews (fields not given None); EXRs never follow it."""

    @property
    def grid(self) -> WavelengthGrid:
        return self.settings.grid

    def projection(self, space: str | None = None) -> Projection:
        """The projection of this scene's grid and observer to ``space`` (default: its own)."""
        return Projection.create(self.grid, self.settings.observer, space or self.settings.space)

    def light_spectrum(self) -> NDArray[np.float64]:
        """The scene's light as one spectrum, (Nλ,): the sum of the spectra of every light
        (point, directional, ambient) and every area light's emission, each in its own unit
        (intensity, irradiance, radiance per nm), of a prepared scene (RGB the user gave
        made into spectra, :func:`spectral.rgbmodel.inputs.prepare`). What a camera is
        white balanced under and a prefiltered model's surfaces are seen under; only its
        shape matters there, and with lights of different spectra the sum weights each by
        its amount as given, so the surfaces are exact under none of them."""
        total = np.zeros(self.grid.count)
        for light in self.lights:
            total = total + light.spectrum.values
        for material in self.materials:
            if material.emission is not None:
                total = total + material.emission.values
        return total

    def material_index(self, name: str) -> int:
        for i, m in enumerate(self.materials):
            if m.name == name:
                return i
        names = [m.name for m in self.materials]
        raise SpectralError(
            f"{self.source}: unknown material {name!r}{suggest(name, names)}; "
            f"the scene has {', '.join(map(repr, names)) or 'none'}"
        )

    def with_materials(self, materials: tuple[Material, ...]) -> Scene:
        return replace(self, materials=materials)


TOP_LEVEL = (
    "settings", "view", "lights", "materials", "camera", "objects", "sensor", "display"
)  # fmt: skip


def example_scene_names() -> list[str]:
    """
    Names of the example scenes shipped with the package.

    ``coated_lens``, ``colorchecker``, ``colorchecker_camera``, ``cornell_box``,
    ``fluorescent``, ``glass_spheres``, ``metal_plastic``, ``metals``, ``prism``,
    ``rough_glass``, ``rough_metals``, ``soap_bubble``, ``spot_lights``, ``two_lights``.

    Returns
    -------
    list of str
        The names, sorted; :func:`example_scene_path` and :func:`load_scene` take them.

    Examples
    --------
    >>> import spectral as sp
    >>> sp.example_scene_names()  # doctest: +NORMALIZE_WHITESPACE
    ['coated_lens', 'colorchecker', 'colorchecker_camera', 'cornell_box', 'fluorescent',
     'glass_spheres', 'metal_plastic', 'metals', 'prism', 'rough_glass', 'rough_metals',
     'soap_bubble', 'spot_lights', 'two_lights']
    """
    return example_scene_stems()


def example_scene_path(name: str) -> Path:
    """
    Path of the example scene called ``name``.

    Parameters
    ----------
    name : str
        One of :func:`example_scene_names`.

    Returns
    -------
    pathlib.Path
        The scene's TOML file in the installed package.

    Raises
    ------
    SpectralError
        If there is no example scene by that name (the message suggests the nearest).

    Examples
    --------
    >>> import spectral as sp
    >>> sp.example_scene_path("colorchecker").name
    'colorchecker.toml'
    >>> sp.example_scene_path("colorcheker")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    spectral.errors.SpectralError: unknown example scene 'colorcheker' (did you mean ...?)
    """
    path = example_scenes_dir() / f"{name}.toml"
    if not path.is_file():
        names = example_scene_names()
        raise SpectralError(f"unknown example scene {name!r}{suggest(name, names)}")
    return path


def scene_file(scene: str | Path) -> Path:
    """The TOML file of ``scene``: a path, or the name of an example scene (when no such
    file exists); a missing file is an error that names the examples."""
    path = Path(scene)
    if path.exists():
        return path
    examples = example_scene_names()
    if str(scene) in examples:
        return example_scene_path(str(scene))
    raise SpectralError(
        f"{path}: cannot read scene file: no such file{suggest(str(scene), examples)}; "
        f"the example scenes are {', '.join(examples)}"
    )


def scene_name(scene: str | Path) -> str:
    """
    The name ``scene`` is recorded under (``Scene.source``, an EXR's ``spectralScene``).

    An example's name for an example (its name, or the absolute path of its file in the
    package, as :func:`example_scene_path` gives it), so no install path is recorded;
    any other path as given (a relative path stays relative).

    Parameters
    ----------
    scene : str or pathlib.Path
        A scene file, or the name of an example scene.

    Returns
    -------
    str
        The example's name, or ``str(scene)``.

    Examples
    --------
    >>> import spectral as sp
    >>> from spectral.scene.loader import scene_name
    >>> scene_name(sp.example_scene_path("cornell_box")), scene_name("cornell_box")
    ('cornell_box', 'cornell_box')
    >>> scene_name("scenes/mine.toml")
    'scenes/mine.toml'
    """
    path = Path(scene)
    if path.is_absolute() and path.suffix == ".toml":
        example = example_scenes_dir() / path.name
        if example.is_file() and path.is_file() and path.samefile(example):
            return path.stem
    return str(scene)


def read_scene_data(scene: str | Path) -> tuple[dict[str, Any], Path]:
    """The TOML tables of ``scene`` (a path or an example's name) and the file read."""
    path = scene_file(scene)
    return load_toml(path), path


def load_scene(path: str | Path, grid: WavelengthGrid | None = None) -> Scene:
    """
    Read and validate a TOML scene file, or an example scene by name.

    ``load_scene("colorchecker")`` loads the example; errors name the file, table, key
    and value. ``grid`` overrides the file's ``[settings] grid``. The scene's ``source``
    is ``path`` as given, or the example's name for an example's file
    (:func:`scene_name`). Relative file names in the scene are looked up in its folder.

    Parameters
    ----------
    path : str or pathlib.Path
        A TOML scene file, or the name of an example scene.
    grid : WavelengthGrid, optional
        Overrides the file's ``[settings] grid``; default None (the file's).

    Returns
    -------
    Scene
        The validated scene.

    Raises
    ------
    SpectralError
        If the file is missing, too large or not TOML, or any table, key or value is
        invalid (unknown keys too), or ``grid`` leaves the observer's or a spectrum's data.

    Examples
    --------
    >>> import spectral as sp
    >>> scene = sp.load_scene(sp.example_scene_path("colorchecker"))
    >>> [m.name for m in scene.materials][:3]
    ['floor', 'dark skin', 'light skin']
    >>> coarse = sp.load_scene("colorchecker", grid=sp.WavelengthGrid(400.0, 700.0, 10.0))
    >>> coarse.source, coarse.grid.count, coarse.materials[1].diffuse.values.shape
    ('colorchecker', 31, (31,))
    >>> sp.load_scene(sp.example_scene_path("cornell_box")).source  # not the install path
    'cornell_box'
    """
    data, file = read_scene_data(path)
    return scene_from_dict(data, scene_name(path), file.parent, grid=grid)


def scene_from_dict(
    data: dict[str, Any],
    source: str = "<scene>",
    base_dir: Path | None = None,
    grid: WavelengthGrid | None = None,
) -> Scene:
    """
    Build a validated :class:`Scene` from TOML-shaped data.

    ``grid`` overrides the settings' grid. Relative file names are looked up in
    ``base_dir``. The tables and keys are those of a scene file (see the module notes);
    unknown ones are errors.

    Parameters
    ----------
    data : dict
        The scene as TOML would parse it: ``settings``, ``view``, ``lights`` (a list),
        ``materials`` (a list), ``camera``, ``objects`` (a list), ``sensor``.
    source : str, optional
        Where the data came from, for messages and ``Scene.source``; default
        ``"<scene>"``.
    base_dir : pathlib.Path, optional
        Folder relative file names (CSV spectra, meshes) are looked up in; default None.
    grid : WavelengthGrid, optional
        Overrides the settings' grid; default None.

    Returns
    -------
    Scene
        The validated scene.

    Raises
    ------
    SpectralError
        If a table, key or value is unknown or invalid; the message names the table and key.

    Examples
    --------
    A red diffuse sphere under D65, seen by an 8×6 camera:

    >>> import spectral as sp
    >>> scene = sp.scene_from_dict({
    ...     "lights": [{"kind": "directional", "spectrum": "cie:D65", "direction": [0, 1, 1]}],
    ...     "materials": [{"name": "red", "diffuse": "colorchecker:red", "specular": 0.1}],
    ...     "camera": {"position": [0, 0, 4], "look_at": [0, 0, 0], "resolution": [8, 6]},
    ...     "objects": [{"kind": "sphere", "center": [0, 0, 0], "radius": 1,
    ...                  "material": "red"}],
    ... })
    >>> scene.materials[0].diffuse.name, scene.camera.resolution, len(scene.objects)
    ('colorchecker:red', (8, 6), 1)
    >>> sp.scene_from_dict({"light": []})  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    spectral.errors.SpectralError: <scene>: unknown table [light] (did you mean 'lights'?); ...
    """
    for key in data:
        if key not in TOP_LEVEL:
            raise SpectralError(
                f"{source}: unknown table [{key}]{suggest(key, TOP_LEVEL)}; "
                f"expected {', '.join(TOP_LEVEL)}"
            )
    st = Table(data.get("settings", {}), f"{source}: [settings]")
    settings = _settings(st)
    if grid is not None:
        settings = replace(settings, grid=grid)
    try:  # here, not deep in the first projection, so that the message names the field
        check_grid(settings.grid, settings.observer)
    except SpectralError as exc:
        if grid is not None:
            raise SpectralError(f"{source}: grid override {grid.label}: {exc}") from None
        raise st.error("grid", str(exc)) from None
    background, background_rgb = _background(st, settings, base_dir)
    sampling = _path_sampling(st, settings)
    st.finish()
    vt = Table(data.get("view", {}), f"{source}: [view]")
    view = vt.vector("direction", [0.0, 0.0, 1.0], unit=True)
    vt.finish()

    raw_lights = data.get("lights", [])
    if not isinstance(raw_lights, list):
        raise SpectralError(f"{source}: [[lights]] must be an array of tables")
    lights = tuple(
        _light(Table(item, f"{source}: [[lights]] #{i + 1}"), settings, base_dir)
        for i, item in enumerate(raw_lights)
    )
    raw_materials = data.get("materials", [])
    if not isinstance(raw_materials, list):
        raise SpectralError(f"{source}: [[materials]] must be an array of tables")
    materials: list[Material] = []
    twins: list[Material] = []
    for i, item in enumerate(raw_materials):
        material, twin = _material(
            Table(item, f"{source}: [[materials]] #{i + 1}"), settings, base_dir
        )
        if any(m.name == material.name for m in materials):
            raise SpectralError(
                f"{source}: [[materials]] #{i + 1}: material name {material.name!r} is used twice"
            )
        materials.append(material)
        twins.append(twin)
    # Checker twins follow the scene's own materials, so object material indices stay put;
    # their names must stay the twins' own (objects and white_patch name materials).
    own = [m.name for m in materials]
    for i, twin in enumerate(twins):
        if twin is not None and twin.name in own:
            raise SpectralError(
                f"{source}: [[materials]] #{own.index(twin.name) + 1}: material name "
                f"{twin.name!r} is the name of the second colour of material "
                f"{own[i]!r}'s checker; expected another name"
            )
    for i, twin in enumerate(twins):
        if twin is not None:
            checker = Checker(len(materials), materials[i].checker.scale)
            materials[i] = replace(materials[i], checker=checker)
            materials.append(twin)
    camera = None
    if "camera" in data:
        camera = parse_camera(data["camera"], source, settings.grid, base_dir, settings.extrapolate)
    sensor = None
    if "sensor" in data:
        sensor = parse_sensor(
            data["sensor"], source, settings.grid, settings.shading, base_dir,
            settings.extrapolate, [m.name for m in materials],  # type: ignore[arg-type]
        )  # fmt: skip
        if camera is not None and camera.optics is None:
            camera = replace(camera, optics=CameraOptics())
    if camera is not None and sampling:
        for key in sampling:
            if key in data["camera"]:
                raise st.error(key, f"give {key} in [settings] or in [camera], not both")
        camera = replace(camera, **sampling)
    raw_objects = data.get("objects", [])
    if not isinstance(raw_objects, list):
        raise SpectralError(f"{source}: [[objects]] must be an array of tables")
    names = [m.name for m in materials]
    objects = tuple(
        parse_object(item, f"{source}: [[objects]] #{i + 1}", names, base_dir)
        for i, item in enumerate(raw_objects)
    )
    objects = _patch_labels(objects, [isinstance(o, dict) and "name" in o for o in raw_objects],
                            materials)  # fmt: skip
    materials = _emitters_power(materials, objects, source)
    refuse_films(materials, objects, settings.integrator)
    notes = _check_object_materials(objects, materials, source, settings)
    # A measured matrix's dropped noise is said, unless keep_noise = false says it was chosen.
    chosen = {i for i, item in enumerate(raw_materials)
              if isinstance(item, dict) and item.get("keep_noise") is False}  # fmt: skip
    notes += tuple(
        f"{m.where}: key 'fluorescence': {m.fluorescence.dropped}"
        for i, m in enumerate(materials[: len(raw_materials)])
        if m.fluorescence is not None and m.fluorescence.dropped and i not in chosen
    )
    display = DisplayOptions()
    if "display" in data:
        camera_exposure = isinstance(data.get("camera"), dict) and "exposure" in data["camera"]
        display = parse_display(
            data["display"], source, settings.grid, settings.observer, camera_exposure
        )
    return Scene(
        settings,
        view,
        lights,
        tuple(materials),
        source,
        camera,
        objects,
        background,
        background_rgb,
        notes,
        sensor,
        display,
    )


CHART = "colorchecker:"
"""The spectrum names of the ColorChecker's patches start so (``colorchecker:dark skin``)."""


def _patch_labels(
    objects: tuple[SceneObject, ...], named: list[bool], materials: list[Material]
) -> tuple[SceneObject, ...]:
    """Objects labelled by the chart patch they show, ``patch 18 (cyan)``, as the chart
    numbers them (not by their place in ``[[objects]]``): an object the scene does not name
    whose material's diffuse colour is a ColorChecker patch that no other such object
    shows. Others keep their label (``sphere 3 (red)``), infinite planes too (``plane 1
    (floor)``: a background, left out of ΔE headlines by its label)."""
    patches = colorchecker_names()

    def patch(obj: SceneObject) -> str | None:
        if type(obj) is Plane:  # a rectangle is a bounded plane, and no background
            return None
        diffuse = materials[obj.material].diffuse
        name = getattr(diffuse, "name", "") or ""
        found = name.removeprefix(CHART) if name.startswith(CHART) else None
        return found if found in patches else None

    shown = [patch(obj) if not given else None for obj, given in zip(objects, named, strict=True)]
    relabelled = []
    for obj, found in zip(objects, shown, strict=True):
        if found is not None and shown.count(found) == 1:
            obj = replace(obj, label=f"patch {patches.index(found) + 1} ({found})")
        relabelled.append(obj)
    return tuple(relabelled)


def _check_object_materials(
    objects, materials: list[Material], source: str, settings: Settings
) -> tuple[str, ...]:
    """Refuse a checker texture on a shape without surface coordinates and a glass mesh
    that is not closed (refraction cannot tell its inside); notes (warnings) for mirrors,
    metals and glass that the direct integrator cannot follow, and each mesh's shading
    when the scene did not choose it (:class:`~spectral.scene.shapes.Mesh` ``note``)."""
    notes = []
    if settings.integrator == "direct":
        used = sorted({obj.material for obj in objects})
        specular = [materials[m].name for m in used if materials[m].specular_ray]
        if specular:
            notes.append(
                f"{source}: materials {', '.join(map(repr, specular))} reflect or refract, "
                "which the direct integrator does not follow (mirrors, metals and glass show "
                'their local term only: black); set [settings] integrator = "whitted"'
            )
    for i, obj in enumerate(objects):
        material = materials[obj.material]
        where = f"{source}: [[objects]] #{i + 1}"
        if isinstance(obj, Mesh) and obj.note:
            notes.append(f"{where}: {obj.note}")
        if material.checker is not None and not isinstance(obj, Plane):
            raise SpectralError(
                f"{where}: material {material.name!r} has a checker texture, which needs a "
                "plane or a rectangle"
            )
        if material.kind == "dielectric" and isinstance(obj, Mesh) and not obj.closed:
            # Media are tracked per ray by entering and leaving faces: a hole lets a ray
            # leave the glass unseen, so every later hit would be wrong.
            raise SpectralError(
                f"{where} ({obj.label!r}): the mesh of dielectric {material.name!r} is not "
                "closed (watertight); refraction needs a closed surface: close the mesh or "
                "give it another material"
            )
    return tuple(notes)


def _background(
    st: Table, settings: Settings, base_dir: Path | None
) -> tuple[Spectrum | None, NDArray[np.float64] | None]:
    """``background``: "black", [r, g, b] (kept as given), a reflectance (kept: it is seen
    under the space's white, made at set-up by :func:`spectral.rgbmodel.prepare`) or an
    emission spectrum (scaled to luminance 1)."""
    value = st.raw("background", "black")
    if value == "black":
        return None, None
    grid = settings.grid
    rgb = rgb_value(value)
    if rgb is not None:
        if np.any((rgb < 0) | (rgb > 1)):
            raise st.error("background", f"RGB components must lie in [0, 1], found {list(rgb)}")
        return None, rgb
    if not isinstance(value, str):
        raise st.error("background", f'expected "black", [r, g, b] or a spectrum, found {value!r}')
    try:  # flat constants and undeclared CSVs are read as reflectances here
        return resolve(value, grid, "reflectance", base_dir, settings.extrapolate), None
    except SpectralError:
        spectrum = _spectrum_value(st, "background", value, settings, "emission", base_dir)
    y = luminance(spectrum.values, grid, settings.observer)
    if y <= 0:
        raise st.error("background", f"{value!r} has no luminance on the grid {grid}")
    return spectrum.scaled(1.0 / y, Quantity.RELATIVE), None


def _settings(st: Table) -> Settings:
    grid_value = st.raw("grid", None)
    if grid_value is None:
        grid = DEFAULT_GRID
    elif isinstance(grid_value, str):
        try:
            grid = WavelengthGrid.parse(grid_value)
        except SpectralError as exc:
            raise st.error("grid", str(exc)) from None
    else:
        gt = Table(grid_value, f"{st.where} grid")
        try:
            grid = WavelengthGrid(
                gt.number("start", 400.0), gt.number("stop", 700.0), gt.number("step", 5.0)
            )
        except SpectralError as exc:
            raise st.error("grid", str(exc)) from None
        gt.finish()
    observer = st.string("observer", "cie1931", OBSERVER_NAMES)
    space = st.string("space", "srgb-linear")
    # Only the name is checked here, so the error names the field; the loader makes no
    # colour (spectral.rgbmodel does, at set-up).
    from ..colorimetry.spaces import colour_space

    try:
        colour_space(space)
    except SpectralError as exc:
        raise st.error("space", str(exc)) from None
    shading = st.string("shading", "classic", ("classic", "physical"))
    shadows = boolean(st, "shadows", False)
    extrapolate = st.string("extrapolate", "error", ("error", "hold", "zero"))
    integrator = st.string("integrator", "direct", INTEGRATORS)
    if integrator == "path" and shading != "physical":
        raise st.error(
            "integrator",
            'the path integrator needs shading = "physical": the classic Phong is not '
            "energy-conserving (its lobe is not normalised, kd + ks may exceed 1), so its "
            'paths would gain light at every bounce; set shading = "physical"',
        )
    max_depth = check_hit_number(
        st.number("max_depth", DEFAULT_MAX_DEPTH[integrator]), f"{st.where}: key 'max_depth'"
    )
    tolerance = st.number("split_tolerance", DEFAULT_SPLIT_TOLERANCE_DEG, minimum=0.0, maximum=10)
    for key in ("sampler", "roulette_depth"):
        if st.has(key) and integrator != "path":
            raise st.error(key, 'is a setting of integrator = "path"')
    sampler = st.string("sampler", "sobol", SAMPLERS)
    roulette = check_hit_number(
        st.number("roulette_depth", DEFAULT_ROULETTE_DEPTH), f"{st.where}: key 'roulette_depth'"
    )
    return Settings(
        grid,
        observer,
        space,
        shading,  # type: ignore[arg-type]
        shadows,
        extrapolate,
        integrator,  # type: ignore[arg-type]
        max_depth,
        tolerance,
        sampler,
        roulette,
    )


def _path_sampling(st: Table, settings: Settings) -> dict[str, int]:
    """The path integrator's ``samples`` (camera rays, hence paths, per pixel) and
    ``seed`` of its random numbers: the camera's own (:mod:`spectral.scene.camera`), which
    these set; only the path integrator takes them here."""
    from .camera import check_samples, check_seed

    out: dict[str, int] = {}
    for key in ("samples", "seed"):
        if not st.has(key):
            continue
        if settings.integrator != "path":
            raise st.error(key, 'is a setting of integrator = "path"; give it in [camera]')
        value = st.raw(key)
        check = check_samples if key == "samples" else check_seed
        out[key] = check(value, f"{st.where}: key {key!r}")
    return out


MAX_DEPTH_LIMIT = 1000
"""Largest ``max_depth``: a Whitted path of more surface hits is a mistake (and would run
for a long time)."""


def check_hit_number(value: object, where: str) -> int:
    """``value`` as a surface hit's number along a path (``max_depth``, ``roulette_depth``: a
    whole number from 1 to :data:`MAX_DEPTH_LIMIT`); else a SpectralError naming ``where``."""
    number = isinstance(value, int | float) and not isinstance(value, bool)
    if number and math.isfinite(value) and value == int(value) and 1 <= value <= MAX_DEPTH_LIMIT:
        return int(value)
    found = f"{value:g}" if number else repr(value)
    raise SpectralError(
        f"{where}: expected a whole number from 1 to {MAX_DEPTH_LIMIT}, found {found}"
    )


def _spectrum_value(
    t: Table, key: str, value: Any, settings: Settings, role: str, base_dir: Path | None
) -> Spectrum:
    try:
        return resolve(value, settings.grid, role, base_dir, settings.extrapolate)  # type: ignore[arg-type]
    except SpectralError as exc:
        raise t.error(key, str(exc)) from None


FLAVOUR_AMOUNT = {
    ("classic", "directional"): ("intensity",),
    ("classic", "point"): ("intensity",),
    ("classic", "spot"): ("intensity",),
    ("classic", "ambient"): ("intensity",),
    ("physical", "directional"): ("irradiance",),
    ("physical", "point"): ("power", "intensity"),
    ("physical", "spot"): ("power", "intensity"),
    ("physical", "ambient"): ("radiance",),
}


AMOUNT_KEYS = ("intensity", "power", "irradiance", "radiance")


def _light(t: Table, settings: Settings, base_dir) -> Light:
    if not t.has("kind"):
        raise t.missing("kind", f"one of {', '.join(LIGHT_KINDS)}")
    kind = t.string("kind", choices=LIGHT_KINDS)
    grid = settings.grid
    raw = t.raw("spectrum", "cie:D65")
    rgb = rgb_value(raw)
    if rgb is not None:
        if np.any(rgb < 0):
            raise t.error("spectrum", f"RGB components must be >= 0, found {list(rgb)}")
        shape = None  # made from the RGB at set-up (spectral.rgbmodel)
    elif isinstance(raw, str):
        shape = _spectrum_value(t, "spectrum", raw, settings, "emission", base_dir)
    else:
        raise t.error("spectrum", f"expected a spectrum name or [r, g, b], found {raw!r}")
    name = shape.name if shape is not None else f"rgb:{list(rgb)}"
    cone = _spot_cone(t) if kind == "spot" else (180.0, 180.0)

    allowed = FLAVOUR_AMOUNT[(settings.shading, kind)]
    given = [k for k in AMOUNT_KEYS if t.has(k)]
    for key in given:
        if key not in allowed:
            raise t.error(
                key,
                f"not used by a {kind} light in the {settings.shading} flavour; "
                f"expected {' or '.join(allowed)}",
            )
    if len(given) > 1:
        raise t.error(given[1], f"give only one of {' or '.join(given)}")
    amount_key = given[0] if given else allowed[0]
    amount = t.number(amount_key, 1.0, minimum=0.0)

    spectrum = rgb_input = None
    if settings.shading == "classic":
        # An RGB light's spectrum has the colour (and luminance) of its RGB: zero only for
        # black, which is tested here, before the spectrum is made.
        y = rgb.max() if shape is None else emission_measure(shape, "classic", settings.observer)
        if y <= 0:
            raise t.error("spectrum", f"{name!r} has no luminance on the grid {grid}")
        if shape is not None:  # a named spectrum is scaled to Y = intensity
            factor = amount / y
            check_light_peak(t, amount_key, amount, shape, factor)
            spectrum = shape.scaled(factor, emission_quantity("classic"))
        else:
            rgb_input = GivenRGB(rgb, amount_key, amount, amount, t.where)
    else:
        observer = settings.observer
        total = rgb.max() if shape is None else emission_measure(shape, "physical", observer)
        if total <= 0:
            raise t.error("spectrum", f"{name!r} has no power on the grid {grid}")
        shown = t.data[amount_key] if given else amount
        if amount_key == "power" and kind == "point":
            amount = amount / (4 * math.pi)  # isotropic point source: I = Φ / 4π
        elif amount_key == "power":  # a spot: I = Φ / its beam's solid angle
            amount = amount / beam_solid_angle(*cone_cosines(*cone))
        if shape is not None:
            check_light_peak(t, amount_key, shown, shape, amount / total)
            spectrum = shape.scaled(amount / total, emission_quantity("physical"))
        else:
            rgb_input = GivenRGB(rgb, amount_key, amount, shown, t.where)

    direction = position = axis = None
    default_att = (1.0, 0.0, 0.0) if settings.shading == "classic" else (0.0, 0.0, 1.0)
    attenuation = default_att
    if kind == "directional":
        direction = t.vector("direction", None, unit=True)
    elif kind in POSITIONED_KINDS:
        position = t.vector("position", None)
        if kind == "spot":
            axis = _spot_axis(t, position)
        att = numbers(t, "attenuation", 3, list(default_att))
        if min(att) < 0 or sum(att) == 0:
            raise t.error(
                "attenuation", f"expected [a, b, c] >= 0, not all zero; found {list(att)}"
            )
        attenuation = (att[0], att[1], att[2])
        if spectrum is not None:  # an RGB light's is checked when its spectrum is made
            check_attenuation_gain(t, spectrum, attenuation)
    label = t.string("name") if t.has("name") else t.where.rsplit(": ", 1)[-1]
    t.used.add("name")  # optional but known: a typo of it gets a suggestion
    t.finish()
    return Light(
        kind, spectrum, direction, position, attenuation, None, label, rgb_input,
        axis=axis, cone_angle=cone[0], falloff_start=cone[1],
    )  # fmt: skip


def _spot_cone(t: Table) -> tuple[float, float]:
    """A spot light's (``cone_angle``, ``falloff_start``), degrees: 0 < cone_angle <= 180,
    0 <= falloff_start <= cone_angle (default cone_angle − 5°, at least 0; pbrt-v4's
    ``coneangle`` and ``coneangle − conedeltaangle``)."""
    cone_angle = t.number("cone_angle", DEFAULT_CONE_ANGLE, positive=True, maximum=180.0)
    default_start = max(cone_angle - DEFAULT_FALLOFF_WIDTH, 0.0)
    falloff_start = t.number("falloff_start", default_start, minimum=0.0)
    if falloff_start > cone_angle:
        raise t.error(
            "falloff_start",
            f"{falloff_start:g}° is beyond the cone_angle {cone_angle:g}°; expected "
            "0 <= falloff_start <= cone_angle (the fall-off begins inside the cone)",
        )
    return cone_angle, falloff_start


def _spot_axis(t: Table, position: NDArray[np.float64]) -> NDArray[np.float64]:
    """A spot light's unit axis, from the light into the scene: ``axis`` as given, or
    towards ``look_at`` (one of them is required)."""
    if t.has("direction"):
        raise t.error(
            "direction",
            "a spot light is aimed by look_at = [x, y, z] (a point on its axis) or "
            "axis = [x, y, z] (from the light into the scene); direction is a directional "
            "light's, towards the light",
        )
    if t.has("look_at") and t.has("axis"):
        raise t.error("axis", "give only one of look_at or axis")
    if t.has("axis"):
        return t.vector("axis", None, unit=True)
    if not t.has("look_at"):
        raise t.error(
            "look_at",
            "is required for a spot light ([x, y, z], a point on its axis), "
            "or axis = [x, y, z] (from the light into the scene)",
        )
    offset = t.vector("look_at", None) - position
    if not offset.any():
        raise t.error("look_at", f"must differ from the position {position.tolist()}")
    return unit_rows(offset[None])[0]


def _coefficient(
    t: Table, key: str, default: Any, settings: Settings, base_dir
) -> tuple[Spectrum | None, NDArray[np.float64] | None]:
    """A reflectance given as a spectrum name, a number or [r, g, b] (kept as given: its
    spectrum is made at set-up by :func:`spectral.rgbmodel.prepare`)."""
    value = t.raw(key, default)
    grid = settings.grid
    rgb = rgb_value(value)
    if rgb is not None:
        if np.any((rgb < 0) | (rgb > 1)):
            raise t.error(key, f"RGB components must lie in [0, 1], found {list(rgb)}")
        return None, rgb
    if isinstance(value, int | float) and not isinstance(value, bool):
        if not (0 <= value <= 1):
            raise t.error(key, f"expected a reflectance in [0, 1], found {value}")
        return Spectrum.constant(value, grid), None
    if isinstance(value, str):
        return _spectrum_value(t, key, value, settings, "reflectance", base_dir), None
    raise t.error(key, f"expected a spectrum name, a number or [r, g, b], found {value!r}")


def _material(t: Table, settings: Settings, base_dir) -> tuple[Material, Material | None]:
    """A ``[[materials]]`` entry, and the twin material holding the second colour of a
    checker texture (None without one)."""
    if not t.has("name"):
        raise t.missing("name", "a string")
    name = t.string("name")
    kind = t.string("kind", "phong", MATERIAL_KINDS)
    if t.has("roughness") and kind not in ROUGH_KINDS:
        lobe = "; a Phong material's lobe width is its exponent" if kind == "phong" else ""
        raise SpectralError(
            f"{t.where} ({name!r}): key 'roughness': only a conductor or a dielectric takes "
            f"a roughness (GGX α), not a {kind}{lobe}"
        )
    if kind != "phong":
        t.where = f"{t.where} ({name!r})"
        return _specular_material(t, kind, name, settings, base_dir), None
    raw = t.data.get("diffuse")
    if not isinstance(raw, dict):
        t.where = f"{t.where} ({name!r})"
        return _phong_material(t, name, settings, base_dir), None
    if t.has("fluorescence"):
        raise SpectralError(
            f"{t.where} ({name!r}): key 'diffuse': a fluorescent material has one diffuse "
            "reflectance, not a checker"
        )
    # A checker: the same coefficients with each diffuse colour (its twin takes the second).
    ct = Table(raw, f"{t.where} ({name!r}): key 'diffuse'")
    colours = ct.raw("checker")
    if not (isinstance(colours, list) and len(colours) == 2):
        raise ct.error("checker", f"expected two diffuse colours [A, B], found {colours!r}")
    scale = ct.number("scale", 1.0, positive=True, maximum=COORDINATE_LIMIT)
    ct.finish()
    where = t.where
    first = Table(dict(t.data, diffuse=colours[0]), f"{where} ({name!r}) checker colour 1")
    second = Table(dict(t.data, diffuse=colours[1]), f"{where} ({name!r}) checker colour 2")
    material = _phong_material(first, name, settings, base_dir)
    twin = _phong_material(second, f"{name} (checker)", settings, base_dir)
    return replace(material, checker=Checker(-1, scale)), twin


def _ior(t: Table, settings: Settings, base_dir) -> RefractiveIndex:
    """The ``ior`` of a conductor or dielectric, checked over the scene's grid."""
    if not t.has("ior"):
        raise t.missing("ior", "a number, a glass or metal name, or a CSV file")
    return parse_ior(
        t.raw("ior"),
        f"{t.where}: key 'ior'",
        base_dir,
        settings.extrapolate,  # type: ignore[arg-type]
        settings.grid.wavelengths,
    )


def _specular_material(t: Table, kind: str, name: str, settings: Settings, base_dir) -> Material:
    """A mirror, conductor or dielectric: no local Phong term (zero coefficients)."""
    grid = settings.grid
    zero = Spectrum(grid, np.zeros(grid.count), Quantity.REFLECTANCE, "constant:0")
    mirror = mirror_rgb = ior = ior_rgb = transmittance = transmittance_rgb = film = None
    if t.has("film") or kind == "thin_film":
        if kind not in FILM_KINDS:
            raise t.error("film", f"a film coats a conductor or a dielectric, not a {kind}")
        film = _film(t, settings, base_dir)
    if kind == "mirror":
        mirror, mirror_rgb = _coefficient(t, "mirror", 1.0, settings, base_dir)
    elif kind != "thin_film":
        ior = _ior(t, settings, base_dir)
    roughness = t.number("roughness", 0.0, minimum=0.0, maximum=1.0)  # kinds checked above
    if kind == "dielectric" and film is not None and roughness > 0:
        raise t.error("roughness", "a rough dielectric takes no film (a coated glass is smooth)")
    if kind == "dielectric":
        if ior.is_conductor:
            raise t.error("ior", f'{ior.name!r} absorbs (k > 0): a metal; use kind = "conductor"')
        # The rule of a number and a Sellmeier form, for a table too: no glass has n < 1.
        n = ior.n(grid.wavelengths)
        if not np.all(n >= 1.0):
            at = int(np.argmin(n >= 1.0))
            raise t.error(
                "ior",
                f"{ior.name!r} gives n = {n[at]:.6g} at {grid.wavelengths[at]:g} nm; a "
                "dielectric needs n ≥ 1 there (no glass has n < 1)",
            )
        if t.has("ior_rgb"):
            ior_rgb = t.number("ior_rgb", minimum=1.0)
        if t.has("transmittance"):
            transmittance, transmittance_rgb = _coefficient(
                t, "transmittance", None, settings, base_dir
            )
    t.finish()
    return Material(
        name, zero, zero, zero, 0.0, False, None, None, None, kind,
        mirror, mirror_rgb, ior, ior_rgb, transmittance, None, transmittance_rgb, t.where,
        film=film, roughness=roughness,
    )  # fmt: skip


MAX_FILM_NM = 1e6
"""The thickest film taken, nm (1 mm): far beyond any coherent film (its fringes are
finer than any grid), so a larger value is a mistake."""


FILM_GRADIENT_FORM = "{gradient = [D₀, D₁], from = [x, y, z], to = [x, y, z]}"
"""How a film thickness that varies over the surface is written (nm; world points)."""


def _film(t: Table, settings: Settings, base_dir) -> ThinFilm:
    """``film = {thickness_nm = D, ior = N}``: a thin film of D nm (0 to 1 mm) and index
    N (a number, a glass, a Sellmeier form or a CSV, as any ``ior``; real, n ≥ 1). D may
    vary over the surface: ``{gradient = [D₀, D₁], from = P₀, to = P₁}``, D₀ nm at the
    world point P₀ and D₁ at P₁, linear between (:func:`_film_gradient`)."""
    if not t.has("film"):
        raise t.missing("film", "{thickness_nm = D, ior = N} for a thin_film material")
    ft = Table(t.raw("film"), f"{t.where}: key 'film'")
    if not ft.has("thickness_nm"):
        raise ft.missing("thickness_nm", f"the film's thickness in nm, or {FILM_GRADIENT_FORM}")
    raw = ft.raw("thickness_nm")
    gradient = None
    if isinstance(raw, dict):
        thickness, gradient = _film_gradient(Table(raw, f"{ft.where}: key 'thickness_nm'"))
    elif isinstance(raw, int | float) and not isinstance(raw, bool):
        thickness = ft.number("thickness_nm", minimum=0.0, maximum=MAX_FILM_NM)
    else:
        raise ft.error(
            "thickness_nm",
            f"expected a thickness in nm or a gradient {FILM_GRADIENT_FORM}, found {raw!r}",
        )
    if not ft.has("ior"):
        raise ft.missing("ior", "the film's refractive index: a number, a glass or a CSV")
    ior = _ior(ft, settings, base_dir)
    if ior.is_conductor:
        raise ft.error("ior", f"{ior.name!r} absorbs (k > 0); a film's index is a dielectric's")
    n = ior.n(settings.grid.wavelengths)
    if not np.all(n >= 1.0):
        at = int(np.argmin(n >= 1.0))
        raise ft.error(
            "ior", f"{ior.name!r} gives n = {n[at]:.6g} at {settings.grid.wavelengths[at]:g} "
            "nm; a film needs n ≥ 1",
        )  # fmt: skip
    ft.finish()
    return ThinFilm(thickness, ior, gradient)


def _film_gradient(gt: Table) -> tuple[float, FilmGradient]:
    """``{gradient = [D₀, D₁], from = P₀, to = P₁}``: the thickness D₀ (nm, 0 to 1 mm) at
    the world point P₀ and D₁ at P₁ (P₁ ≠ P₀), as the film's thickness at P₀ and its
    :class:`~spectral.scene.materials.FilmGradient`."""
    if not gt.has("gradient"):
        raise gt.missing("gradient", "[D₀, D₁], the thicknesses in nm at 'from' and at 'to'")
    values = gt.raw("gradient")
    if not (
        isinstance(values, list)
        and len(values) == 2
        and all(isinstance(v, int | float) and not isinstance(v, bool) for v in values)
    ):
        raise gt.error("gradient", f"expected two thicknesses in nm [D₀, D₁], found {values!r}")
    for v in values:
        if not (math.isfinite(v) and 0.0 <= v <= MAX_FILM_NM):
            raise gt.error(
                "gradient",
                f"expected thicknesses from 0 to {MAX_FILM_NM:g} nm, found {values!r}",
            )
    start, stop = gt.vector("from"), gt.vector("to")
    span = stop - start
    # the axis is the span over its squared length: that length must not vanish
    if not (span @ span > 0.0 and np.all(np.isfinite(span / (span @ span)))):
        raise gt.error(
            "to", f"must differ from 'from' {start.tolist()} (the gradient runs between them)"
        )
    gt.finish()
    return float(values[0]), FilmGradient(float(values[1]), start, stop)


def _phong_material(t: Table, name: str, settings: Settings, base_dir) -> Material:
    t.used.update(("name", "kind"))
    fluorescence = None
    if t.has("fluorescence") and isinstance(t.data["fluorescence"], str):
        # A measured matrix holds the diffuse reflectance: its diagonal.
        if t.has("diffuse"):
            raise t.error(
                "diffuse",
                "a measured fluorescence matrix holds the diffuse reflectance (its diagonal); "
                "leave diffuse out",
            )
        fluorescence = _measured_fluorescence(t, settings, base_dir)
        diffuse, diffuse_rgb = fluorescence.reflectance(), None
    else:
        diffuse, diffuse_rgb = _coefficient(t, "diffuse", "constant:0.8", settings, base_dir)
        if t.has("fluorescence"):
            fluorescence = _fluorophore(t, diffuse, diffuse_rgb, settings, base_dir)
    if t.has("keep_noise") and not (
        t.has("fluorescence") and isinstance(t.data["fluorescence"], str)
    ):
        raise t.error("keep_noise", 'is a setting of a measured matrix, fluorescence = "NAME"')
    metal = t.has("specular") and t.data["specular"] == "metal"
    if metal and fluorescence is not None:
        raise t.error(
            "specular", "a metal has no diffuse body to fluoresce; give specular a number"
        )
    if metal:
        t.raw("specular")
        specular, specular_rgb = diffuse, diffuse_rgb
    else:
        specular, specular_rgb = _coefficient(t, "specular", 0.2, settings, base_dir)
    if t.has("ambient"):
        ambient, ambient_rgb = _coefficient(t, "ambient", None, settings, base_dir)
    else:
        ambient, ambient_rgb = diffuse, diffuse_rgb  # the usual choice ka = kd
    mirror = mirror_rgb = None
    if t.has("mirror"):  # Whitted's reflective term kr, added to the local term
        mirror, mirror_rgb = _coefficient(t, "mirror", None, settings, base_dir)
    exponent = t.number("exponent", 20.0, minimum=0.0)
    emission, power, two_sided = _emission(t, settings, base_dir)
    # optional but known: a typo gets a suggestion
    t.used.update(("ambient", "mirror", "fluorescence", "keep_noise"))
    t.finish()
    material = Material(
        name, diffuse, specular, ambient, exponent, metal, diffuse_rgb, specular_rgb,
        ambient_rgb, "phong", mirror, mirror_rgb, where=t.where,
        ambient_default=not t.has("ambient"), emission=emission, two_sided=two_sided,
        emission_power=power, fluorescence=fluorescence,
    )  # fmt: skip
    # Given RGB waits for its spectra: spectral.rgbmodel applies the same rules then.
    return material if material.pending else finish_material(material, settings)


def _measured_fluorescence(t: Table, settings: Settings, base_dir) -> Reradiation:
    """``fluorescence = "NAME"``: a shipped matrix or a CSV, with ``keep_noise``."""
    keep_noise = boolean(t, "keep_noise", False)
    try:
        return measured_reradiation(
            t.raw("fluorescence"), settings.grid, keep_noise,
            settings.extrapolate, base_dir,  # type: ignore[arg-type]
        )  # fmt: skip
    except SpectralError as exc:
        raise t.error("fluorescence", str(exc)) from None


FLUOROPHORE_KEYS = ("excitation", "emission", "quantum_yield")


def _fluorophore(t: Table, diffuse, diffuse_rgb, settings: Settings, base_dir) -> Reradiation:
    """``fluorescence = {excitation = SPEC, emission = SPEC, quantum_yield = Φ}``: a matrix
    built from spectra (:func:`reradiation_from_spectra`) with ``diffuse`` as its
    diagonal."""
    raw = t.raw("fluorescence")
    if not isinstance(raw, dict):
        raise t.error(
            "fluorescence",
            'expected a matrix name or CSV ("postit_pink") or a table {excitation = SPEC, '
            f"emission = SPEC, quantum_yield = Φ}}, found {raw!r}",
        )
    if diffuse_rgb is not None:
        raise t.error(
            "diffuse", "the diagonal of a fluorescent material: give it as a spectrum or number"
        )
    ft = Table(raw, f"{t.where}: key 'fluorescence'")
    for key in FLUOROPHORE_KEYS:
        if not ft.has(key):
            what = "a number in [0, 1]" if key == "quantum_yield" else "a spectrum name"
            raise ft.missing(key, what)
    excitation = _absorbed_fraction(ft, settings, base_dir)
    value = ft.raw("emission")
    if not isinstance(value, str):
        raise ft.error("emission", f"expected a spectrum name or CSV file, found {value!r}")
    emission = _spectrum_value(ft, "emission", value, settings, "emission", base_dir)
    quantum_yield = ft.number("quantum_yield", minimum=0.0, maximum=1.0)
    ft.finish()
    return reradiation_from_spectra(excitation, emission, quantum_yield, diffuse, ft.where)


def _absorbed_fraction(ft: Table, settings: Settings, base_dir) -> Spectrum:
    """A fluorophore's ``excitation``: a number, or any spectrum name whose values are the
    absorbed fraction in [0, 1] (a shape such as ``0.8*led:350:30`` too: its peak is 0.8);
    the range is checked when the matrix is built."""
    value = ft.raw("excitation")
    if isinstance(value, int | float) and not isinstance(value, bool):
        if not 0 <= value <= 1:
            raise ft.error("excitation", f"expected a fraction in [0, 1], found {value}")
        return Spectrum.constant(value, settings.grid).scaled(1.0, Quantity.REFLECTANCE)
    if not isinstance(value, str):
        raise ft.error("excitation", f"expected a spectrum name or a number, found {value!r}")
    shape = _spectrum_value(ft, "excitation", value, settings, "any", base_dir)
    return Spectrum(settings.grid, shape.values, Quantity.REFLECTANCE, shape.name)


def _emission(t: Table, settings: Settings, base_dir) -> tuple[Spectrum | None, float | None, bool]:
    """An area light's ``emission = SPECTRUM`` with ``radiance`` (W·sr⁻¹·m⁻² over the
    grid, default 1) or ``power`` (W from all the material's objects), ``two_sided``
    (default false): (radiance spectrum scaled to ``radiance``, or to 1 when a power
    waits for the area; the power; two-sidedness)."""
    t.used.update(("emission", "radiance", "power", "two_sided"))
    if not t.has("emission"):
        for key in ("radiance", "power", "two_sided"):
            if t.has(key):
                raise t.error(key, "is a setting of an emitter; give emission = SPECTRUM too")
        return None, None, False
    if settings.shading != "physical":
        raise t.error("emission", 'area lights need shading = "physical" (radiometric units)')
    raw = t.raw("emission")
    if not isinstance(raw, str):
        raise t.error("emission", f"expected a spectrum name or CSV file, found {raw!r}")
    shape = _spectrum_value(t, "emission", raw, settings, "emission", base_dir)
    if not np.all(np.isfinite(shape.values)) or np.any(shape.values < 0):
        raise t.error("emission", f"{raw!r} has negative or non-finite values on the grid")
    total = shape.integrate()
    if not total > 0:
        raise t.error("emission", f"{raw!r} has no power on the grid {settings.grid}")
    if t.has("radiance") and t.has("power"):
        raise t.error("power", "give only one of radiance or power")
    power = t.number("power", minimum=0.0) if t.has("power") else None
    radiance = 1.0 if power is not None else t.number("radiance", 1.0, minimum=0.0)
    check_light_peak(t, "radiance", radiance, shape, radiance / total)
    two_sided = boolean(t, "two_sided", False)
    return shape.scaled(radiance / total, Quantity.ENERGY), power, two_sided


def _emitters_power(materials: list[Material], objects, source: str) -> list[Material]:
    """Every emitting object checked (a rectangle, sphere or mesh of non-zero area), and
    the materials whose emitters were given a ``power`` turned to radiance: L = Φ/(π·A)
    for the objects' total area A (2π·A when two-sided: Lambertian emitters)."""
    from .lights import emitter_area

    area = [0.0] * len(materials)
    for i, obj in enumerate(objects):
        if materials[obj.material].emission is not None:
            area[obj.material] += emitter_area(obj, f"{source}: [[objects]] #{i + 1}")
    out = list(materials)
    for m, material in enumerate(materials):
        if material.emission_power is None:
            continue
        if area[m] <= 0:
            raise SpectralError(f"{material.where}: power needs an object of this material")
        sides = 2.0 if material.two_sided else 1.0
        radiance = material.emission_power / (sides * math.pi * area[m])
        peak = float(material.emission.values.max()) * radiance
        if not peak <= LIGHT_LIMIT:
            raise SpectralError(
                f"{material.where}: key 'power': {material.emission_power:g} W on "
                f"{area[m]:.3g} m² peaks at {peak:.3g} per nm, above {LIGHT_LIMIT:g}"
            )
        out[m] = replace(material, emission=material.emission.scaled(radiance), emission_power=None)
    return out


def spectrum_material(scene: Scene, name: str, specular: float = 0.2) -> Material:
    """A plastic of diffuse colour the reflectance spectrum ``name`` (specular ``specular``,
    unitless), validated as a ``[[materials]]`` entry of ``scene`` is (so the physical
    flavour's energy check applies). Its ambient coefficient is the default of materials:
    ka = kd in the classic flavour, ka = kd + ks in the physical one (under uniform light a
    surface reflects kd plus the specular lobe's albedo, at most ks)."""
    t = Table({"name": name, "diffuse": name, "specular": specular}, f"material {name!r}")
    return _material(t, scene.settings, None)[0]


DEFAULT_SCENE: dict[str, Any] = {
    "lights": [{"kind": "directional", "spectrum": "cie:D65", "direction": [1.0, 1.0, 2.0]}],
    "materials": [
        {"name": "colorchecker", "diffuse": "colorchecker:red", "specular": 0.2, "exponent": 20}
    ],
}


def default_scene(grid: WavelengthGrid = DEFAULT_GRID) -> Scene:
    """
    The built-in scene (what ``spectral shade`` uses without ``--scene``).

    One D65 directional light, the viewer along +z, a ColorChecker red plastic; see
    :func:`default_scene_text`. It has no camera and no objects: it shades points.

    Parameters
    ----------
    grid : WavelengthGrid, optional
        The scene's wavelength grid; default :data:`DEFAULT_GRID`.

    Returns
    -------
    Scene
        The built-in scene, ``source`` ``"<built-in scene>"``.

    Examples
    --------
    >>> import spectral as sp
    >>> scene = sp.default_scene()
    >>> [light.kind for light in scene.lights], [m.name for m in scene.materials]
    (['directional'], ['colorchecker'])
    >>> scene.view.tolist(), scene.camera, scene.objects
    ([0.0, 0.0, 1.0], None, ())
    >>> sp.default_scene(sp.WavelengthGrid(400.0, 700.0, 10.0)).grid.count
    31
    """
    return scene_from_dict(DEFAULT_SCENE, "<built-in scene>", grid=grid)


def default_scene_text(grid: WavelengthGrid = DEFAULT_GRID) -> str:
    """One line saying what the built-in scene holds (from :data:`DEFAULT_SCENE` itself)."""
    (light,) = DEFAULT_SCENE["lights"]
    (m,) = DEFAULT_SCENE["materials"]
    settings = Settings(grid=grid)
    return (
        f"one {light['kind']} {light['spectrum']} light of luminance 1 towards "
        f"{light['direction']}, viewer along +z, material {m['name']!r} (diffuse "
        f"{m['diffuse']}, specular {m['specular']}, exponent {m['exponent']}); "
        f"{settings.shading} Phong, {grid}, {settings.space}"
    )
