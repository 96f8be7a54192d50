"""Saving renders: RGB EXRs per model, the spectral EXR, PNG previews, ΔE between models,
the camera's files — the use case above :mod:`spectral.io` (the file formats) and
:mod:`spectral.analysis` (ΔE statistics, figures) that turns a render into its outputs."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO

import numpy as np
from numpy.typing import NDArray

from ._version import __version__
from .analysis.compare import (
    EMITTERS_KEY,
    DeltaEStats,
    delta_e_scale,
    scale_pixels,
    select_objects,
)
from .analysis.figures import write_comparison_png
from .colorimetry.adaptation import adaptation, light_white
from .colorimetry.difference import delta_e
from .errors import SpectralError
from .files import OutputSet, output_set
from .io.exr import (
    EMISSIVE_UNITS,
    check_values,
    write_bispectral_exr,
    write_rgb_exr,
    write_spectral_exr,
)
from .io.naming import model_outputs
from .io.png import (
    DELTA_E_RANGE,
    Display,
    DisplayOptions,
    auto_exposure,
    choose_display,
    far_outside_gamut,
    write_png,
)
from .renderer.render import RenderResult, integrator_name
from .scene.loader import Scene

DARK_PREVIEW_EV = 4.0
"""A preview is called dark when its 99th percentile of Y is more than 4 EV below 1."""

# What the values of a render are, per shading flavour (the ``spectralUnits`` attribute).
VALUE_UNITS = {
    "classic": "unitless (classic Phong: a light of intensity 1 has luminance Y = 1)",
    "physical": "W.m^-2.sr^-1.nm^-1 (spectral radiance; RGB and XYZ weighted by ybar/sum ybar)",
}
BISPECTRAL_UNITS = (
    "dimensionless: D[out, in] per excitation band (reflected + reradiated light = D @ E, "
    "no d-lambda); preview: the matrix under the output space's white, white = 1"
)
"""The ``spectralUnits`` of a bispectral EXR."""


def render_attributes(result: RenderResult, model: str, path: str) -> dict[str, str]:
    """String attributes saying what produced an image (stored in every EXR header): the
    model, path, flavour, integrator (the one that ran: ``whitted`` without specular
    materials is ``direct``), observer, grid, the scene as it was named (``spectralScene``),
    its lights (``spectralLights``: kind and spectrum of each) and the values' unit."""
    scene = result.scene
    emitters = emitting_objects(scene)
    return {
        "spectralModel": model,
        "spectralPath": path if model == "spectral" else "rgb",
        "spectralShading": scene.settings.shading,
        "spectralIntegrator": integrator_name(scene),
        "spectralObserver": scene.settings.observer,
        "spectralGrid": scene.grid.label,
        "spectralScene": scene.source,
        "spectralLights": ", ".join(f"{kind} {name}" for kind, name in scene_lights(scene)),
        "spectralUnits": VALUE_UNITS[scene.settings.shading],
        "software": f"spectral {__version__}",
    } | (
        {EMITTERS_KEY: ",".join(map(str, emitters))}
        if (emitters := emitting_objects(scene))
        else {}
    )


def emitting_objects(scene) -> tuple[int, ...]:
    """The ids (indices into ``scene.objects``) of the objects that are area lights."""
    return tuple(
        i
        for i, obj in enumerate(scene.objects)
        if scene.materials[obj.material].emission is not None
    )


def declare_render_outputs(
    outputs: OutputSet,
    out: Path,
    models: tuple[str, ...],
    spectral_exr: Path | None = None,
    png: Path | None = None,
    bispectral_exr: Path | None = None,
    view: Path | None = None,
) -> dict[str, Path]:
    """Declare the files :func:`save_render` writes in ``outputs`` (checked now: names,
    folders, no two the same, none an input); return the EXR path per model."""
    targets = model_outputs(out, models)
    for model, target in targets.items():
        outputs.file(target, "--out" if len(targets) == 1 else f"--out ({model} model)", (".exr",))
    if spectral_exr is not None:
        outputs.file(spectral_exr, "--spectral-exr", (".exr",))
    if png is not None:
        outputs.file(png, "--png", (".png",))
    if bispectral_exr is not None:
        outputs.file(bispectral_exr, "--bispectral-exr", (".exr",))
    if view is not None:
        outputs.file(view, "--view", (".html", ".htm"))
    return targets


def scene_lights(scene) -> list[tuple[str, str]]:
    """(kind, spectrum name) of every light of ``scene``: its ``[[lights]]``, then its area
    emitters (materials with an ``emission``) as kind "area"."""
    lights = [(light.kind, light.spectrum.name) for light in scene.lights]
    emitters = [m.emission.name for m in scene.materials if m.emission is not None]
    return lights + [("area", name) for name in dict.fromkeys(emitters)]


def light_names(result: RenderResult) -> str:
    """The scene's light spectra by name, each once, e.g. "led:460, cie:A, cie:D65"."""
    return ", ".join(dict.fromkeys(name for _, name in scene_lights(result.scene)))


def render_title(result: RenderResult, display: Display) -> str:
    """A figure title naming the scene, its lights and how the preview shows them."""
    scene = Path(result.scene.source).name
    return f"{scene} · lights {light_names(result) or 'none'} · {display.describe()}"


def scene_white(scene, space: str, where: str = "--adapt-to scene") -> NDArray[np.float64]:
    """XYZ of the scene's light as one colour (any scale): its lights' and area lights'
    summed spectrum (:meth:`~spectral.scene.loader.Scene.light_spectrum`, of a prepared
    scene), or, with neither, its background (an environment's light); a SpectralError
    naming ``where`` when it has none (:func:`check_scene_light`) or it has no luminance."""
    check_scene_light(scene, where)
    projection = scene.projection(space)
    white = np.zeros(3)
    if scene.lights or _emitters(scene):
        white = projection.xyz(scene.light_spectrum())
    if not white[1] > 0 and scene.background is not None:
        white = projection.xyz(scene.background.values)
    if not white[1] > 0:
        raise SpectralError(f"{where}: {scene.source}: the scene's light has no luminance")
    return white


def check_scene_light(scene, where: str = "--adapt-to scene") -> None:
    """A SpectralError naming ``where`` unless ``scene`` has a light, an area light or a
    background to adapt to (checked before a render: RGB lights have no spectrum yet)."""
    if not (scene.lights or _emitters(scene) or scene.background is not None):
        raise SpectralError(
            f"{where}: {scene.source} has no light to adapt to (no light, area light or background)"
        )


def _emitters(scene) -> bool:
    return any(m.emission is not None for m in scene.materials)


MODEL_TITLES = {
    "spectral": "spectral", "rgb": "RGB", "rgb-d65": "RGB (D65 appearance)",
    "rgb-reduced": "RGB (reduced matrix)", "prefiltered": "prefiltered RGB",
}  # fmt: skip

AGREEMENT_DELTA_E = 0.5
"""Below this ΔE 2000 everywhere the two models look the same; the map says so."""


def agreement_note(result: RenderResult, de: NDArray[np.float64]) -> str:
    """Why the ΔE map ``de`` (H, W) is black, when it is (every object pixel below
    :data:`AGREEMENT_DELTA_E`): the models agree, and, when every light is the output
    space's white, that this is why (the RGB model's colours are exact under it); else
    ``""``."""
    hit = result.object_id >= 0
    values = de[hit] if hit.any() else de.ravel()
    finite = values[np.isfinite(values)]
    if finite.size == 0 or finite.max() >= AGREEMENT_DELTA_E:
        return ""
    top = float(finite.max())
    note = "the models agree:\n" + (
        f"ΔE 2000 at most {top:.2g}" if top > 0 else "ΔE 2000 is 0 everywhere"
    )
    space = result.space
    projection = result.scene.projection(space.name)
    spectra = [light.spectrum.values for light in result.scene.lights]
    spectra += [m.emission.values for m in result.scene.materials if m.emission is not None]
    white = np.asarray(space.white_xy, dtype=np.float64)
    if spectra and all(_is_white(projection.xyz(v), white) for v in spectra):
        note += (
            f"\n(the light is {space.name}'s white,\n{space.white_name}: "
            "the RGB model\nis exact under it)"
        )
    return note


def _is_white(xyz: NDArray[np.float64], white_xy: NDArray[np.float64]) -> bool:
    """Whether XYZ ``xyz`` has the chromaticity ``white_xy`` (x, y) to 0.001."""
    total = float(np.sum(xyz))
    return total > 0 and bool(np.all(np.abs(xyz[:2] / total - white_xy) < 1e-3))


def preview_metadata(result: RenderResult, display: Display, title: str) -> dict[str, str]:
    """The PNG text chunks of a render's preview: its ``title``, the software, the scene as
    the user named it, its lights (kind and spectrum), the models and the display."""
    lights = "; ".join(f"{kind} {name}" for kind, name in scene_lights(result.scene))
    return {
        "Title": title,
        "Software": f"spectral {__version__}",
        "Source": Path(result.scene.source).name,
        "spectral:scene": Path(result.scene.source).name,
        "spectral:lights": lights or "none",
        "spectral:models": ", ".join(result.images),
        "spectral:display": display.describe(),
        "spectral:space": result.space.name,
    }


def adapt_to_words(scene: Scene) -> tuple[str, ...]:
    """What ``--adapt-to`` takes for a render of ``scene`` besides any light's spectrum
    name: ``none``, ``scene`` and the spectrum names of the scene's lights (each once)."""
    lights = dict.fromkeys(li.spectrum.name for li in scene.lights if li.spectrum is not None)
    return ("none", "scene", *lights)


def check_adapt_to(options: DisplayOptions | None, scene: Scene) -> None:
    """Raise a SpectralError, before any render, for an ``--adapt-to`` (over the scene's
    ``[display]``) that names no light (suggesting ``scene`` for ``sceen``), or ``scene``
    for a scene without light (:func:`check_scene_light`)."""
    adapt_to = (options or DisplayOptions()).over(scene.display).adapt_to
    if adapt_to == "scene":
        check_scene_light(scene)
    elif adapt_to != "none":
        words = adapt_to_words(scene)
        light_white(adapt_to, scene.grid, scene.settings.observer, words)


def render_display(result: RenderResult, options: DisplayOptions | None = None) -> Display:
    """How to show ``result``'s previews: ``options`` over the scene's ``[display]``
    (:meth:`~spectral.io.png.DisplayOptions.over`): the exposure given or the camera's (or
    chosen from the spectral image's object pixels), tone curve, and ``adapt_to``'s
    adaptation ("scene": from :func:`scene_white`, else a light's spectrum name)."""
    scene = result.scene
    options = (options or DisplayOptions()).over(scene.display)
    cat = None
    if options.adapt_to == "scene":
        white = scene_white(scene, result.space.name)
        cat = adaptation(white, result.space, options.cat, light_names(result))
    elif options.adapt_to != "none":
        observer = scene.settings.observer
        white = light_white(options.adapt_to, scene.grid, observer, adapt_to_words(scene))
        cat = adaptation(white, result.space, options.cat, options.adapt_to)
    image = result.images.get("spectral", next(iter(result.images.values())))
    hit = result.object_id >= 0
    return choose_display(
        options, image, result.space, result.camera.exposure_ev, hit if hit.any() else None, cat
    )


def preview_notes(result: RenderResult, display: Display | None = None) -> list[str]:
    """Lines saying which lights, and what share of each model's pixels, are far outside
    the output space's gamut (a channel below −5 % of the luminance: previews desaturate
    them towards their luminance, EXRs keep them), and when the preview at ``display``'s
    exposure is dark (its 99th percentile of Y below 1/16: e.g. physical renders)."""
    space = result.space
    notes = []
    projection = result.scene.projection(space.name)
    for light in result.scene.lights:
        colour = projection(light.spectrum.values)
        if far_outside_gamut(colour, space):
            notes.append(
                f"note: light {light.label} ({light.spectrum.name}) is far outside the "
                f"{space.name} gamut: linear RGB {np.array2string(colour, precision=3)}"
            )
    shares = {m: float(np.mean(far_outside_gamut(im, space))) for m, im in result.images.items()}
    if any(shares.values()):
        which = ", ".join(f"{share:.1%} ({model} model)" for model, share in shares.items())
        notes.append(
            f"note: pixels far outside the {space.name} gamut (a channel below −5 % of the "
            f"luminance): {which}; previews mix them with grey of their luminance, EXRs "
            "keep them"
        )
    if display is not None and not display.auto:
        hit = result.object_id >= 0
        image = result.images.get("spectral", next(iter(result.images.values())))
        needed, level = auto_exposure(image, space, 99.0, hit if hit.any() else None)
        if level > 0 and needed - display.exposure_ev > DARK_PREVIEW_EV:
            notes.append(
                f"note: the preview is dark (99th percentile of Y {level:.3g} at "
                f"{display.exposure_ev:+.2f} EV); --auto-exposure would use {needed:+.2f} EV"
            )
    return notes


def headline_scale(
    result: RenderResult,
    objects: Sequence[str] | None = None,
    exclude: Sequence[str] | None = None,
) -> float | None:
    """The factor both images of a physical-flavour ΔE are multiplied by
    (:func:`~spectral.analysis.compare.delta_e_scale`): over the spectral (else first)
    image's pixels of the headline objects (``objects`` less ``exclude``, as the ΔE
    statistics take them) that do not see a light; None for the classic flavour (Y = 1 is
    its white)."""
    if result.scene.settings.shading != "physical":
        return None
    names = [obj.label for obj in result.scene.objects]
    chosen = select_objects(names, objects, exclude)
    where = scale_pixels(result.object_id, chosen, emitting_objects(result.scene))
    image = result.images.get("spectral", next(iter(result.images.values())))
    return delta_e_scale(image, result.space, where)


PHOTON_BUDGET_ATTRIBUTE = "spectralPhotonBudget"
"""The EXR header attribute holding the photon budget (a JSON list, one object per
fluorescent material in view: :meth:`~spectral.analysis.photon_budget.PhotonBudget.as_dict`)."""


def fluorescence_budget(result: RenderResult) -> tuple[list, dict[str, str]]:
    """The photon budget of the fluorescent materials ``result``'s camera sees
    (:func:`~spectral.analysis.photon_budget.photon_budget`; none without fluorescence)
    and the header attribute that states it (empty without one)."""
    if not any(m.fluorescence is not None for m in result.scene.materials):
        return [], {}
    import json

    from .analysis.photon_budget import photon_budget

    budget = photon_budget(result)
    if not budget:
        return [], {}
    return budget, {PHOTON_BUDGET_ATTRIBUTE: json.dumps([b.as_dict() for b in budget])}


@dataclass(frozen=True)
class SavedRender:
    """What :func:`save_render` wrote, and the models' ΔE 2000 when both were rendered:
    ``delta_e`` per pixel (H, W), ``stats`` over the object pixels (the background never
    counts; None when no object is seen); ``display``: how the PNG showed the render
    (None without a PNG)."""

    files: tuple[Path, ...]
    delta_e: NDArray[np.float64] | None
    stats: DeltaEStats | None
    display: Display | None = None
    delta_e_scale: float | None = None
    """Physical flavour: the factor both images were multiplied by before the ΔE
    (:func:`~spectral.analysis.compare.delta_e_scale`); None for classic renders (Y = 1
    is their white)."""
    camera_delta_e: NDArray[np.float64] | None = None
    """With a sensor and the spectral model: ΔE 2000 per pixel (H, W) of the camera's
    processed image against the observer's (spectral model) image, on ``delta_e_scale``."""
    capture: object | None = None
    """With a sensor: the :class:`~spectral.sensor.capture.Capture` written."""
    camera_matrix_delta_e: NDArray[np.float64] | None = None
    """As ``camera_delta_e``, for the capture's ``matrix_only`` image (the expected electrons
    through the balance and the matrix: no mosaic, no noise): the matrix's own share."""
    photon_budget: tuple = ()
    """With fluorescent materials in view: each one's
    :class:`~spectral.analysis.photon_budget.PhotonBudget` over its pixels (also in every
    EXR header written, ``spectralPhotonBudget``)."""
    models_delta_e: dict[str, NDArray[np.float64]] = field(default_factory=dict)
    """With the spectral model: the ΔE 2000 per pixel (H, W) of every other model rendered
    (``rgb``, ``rgb-d65``, ``rgb-reduced``, ``prefiltered``; in the render's order) against
    it, on ``delta_e_scale``; ``delta_e`` is its ``rgb`` entry."""


def save_render(
    result: RenderResult,
    out: Path,
    path: str = "fast",
    spectral_exr: Path | None = None,
    png: Path | None = None,
    half: bool = False,
    display: DisplayOptions | None = None,
    progress: bool | None = False,
    objects: Sequence[str] | None = None,
    exclude: Sequence[str] | None = None,
    noise: bool = True,
    sensor_seed: int | None = None,
    bispectral_exr: Path | None = None,
    view: Path | None = None,
) -> SavedRender:
    """
    Write the render's EXRs (and optional spectral EXR and PNG preview).

    Write the render's EXRs (and optional spectral EXR and PNG preview); with a sensor
    (``result.photons``) also the camera's raw, photons and processed image
    (:mod:`spectral.io.camera`; noise drawn unless ``noise`` is False, from ``sensor_seed``,
    default the camera's seed).

    With both models, the PNG is the comparison figure (spectral | RGB | ΔE 2000 map, the
    map's colour bar from 0 to ``display.vmax``, default :data:`DELTA_E_RANGE`), titled
    with the scene, its lights and the display settings. ``display`` sets the preview's
    exposure, tone curve and adaptation (:func:`render_display`). The files appear
    together, or (on an error) none of them; within an active
    :class:`~spectral.files.OutputSet` they join it. ``progress``: bars for the ΔE and
    the spectral EXR's writing (None: on a terminal). A physical-flavour ΔE is computed
    on the scale set by the headline objects (``objects`` less ``exclude``, as
    :func:`~spectral.analysis.compare.select_objects` picks them).

    One EXR per model is written next to ``out``: ``NAME.spectral-model.exr``,
    ``NAME.rgb-model.exr``, ...

    Parameters
    ----------
    result : RenderResult
        The render.
    out : pathlib.Path
        The EXR path the per-model file names are made from.
    path : str, optional
        The spectral model's evaluation, recorded in the spectral EXR's header
        (``spectralPath``); default ``"fast"``.
    spectral_exr : pathlib.Path, optional
        Also write the spectral EXR (needs ``keep_spectra``); default None.
    png : pathlib.Path, optional
        Also write the PNG preview, or the comparison figure with both models; default
        None.
    half : bool, optional
        Write half-float EXRs; default False (float32).
    display : DisplayOptions, optional
        The preview's exposure, tone curve, adaptation and ΔE bar top.
    progress : bool or None, optional
        Bars for the ΔE and the spectral EXR; None: on a terminal. Default False.
    objects, exclude : sequence of str, optional
        The headline objects for the physical-flavour ΔE scale.
    noise : bool, optional
        Draw the sensor's noise (with a ``[sensor]``); default True.
    sensor_seed : int, optional
        Seed of the sensor's noise; default None (the camera's seed).
    bispectral_exr : pathlib.Path, optional
        Also write the bispectral EXR: each pixel's first hit's reradiation matrix
        (:func:`spectral.analysis.bispectral_image.bispectral_image`,
        :func:`spectral.io.exr.write_bispectral_exr`); default None.
    view : pathlib.Path, optional
        Also write the comparison page of ``spectral view`` (HTML) of the files written,
        opening with the preview's exposure and tone; default None.

    Returns
    -------
    SavedRender
        ``files`` written, and with both models ``delta_e`` (H, W) per pixel and ``stats``
        (:class:`DeltaEStats`) over the object pixels.

    Raises
    ------
    SpectralError
        If a file cannot be written, or an option does not fit the render (e.g. a spectral
        EXR without kept spectra); nothing is left behind then.

    Examples
    --------
    Two lights of different spectra: the models differ by up to about 11 ΔE.

    >>> import tempfile
    >>> from pathlib import Path
    >>> import spectral as sp
    >>> scene = sp.load_scene(sp.example_scene_path("two_lights"))
    >>> result = sp.render(scene, camera=scene.camera.with_resolution(8, 6), progress=False)
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     saved = sp.save_render(result, Path(folder) / "two_lights.exr")
    ...     names = sorted(file.name for file in saved.files)
    >>> names
    ['two_lights.rgb-model.exr', 'two_lights.spectral-model.exr']
    >>> saved.delta_e.shape, saved.stats.line()
    ((6, 8), 'mean 0.840  p95 5.733  max 11.506')
    """
    with output_set() as outputs:
        targets = declare_render_outputs(
            outputs, out, tuple(result.images), spectral_exr, png, bispectral_exr, view
        )
        camera_targets = None
        if result.photons is not None:
            from .io.camera import declare_camera_outputs

            camera_targets = declare_camera_outputs(outputs, out, png)
        return _save_render(
            result, targets, path, spectral_exr, png, half, display, progress, objects, exclude,
            camera_targets, noise, sensor_seed, bispectral_exr, view,
        )  # fmt: skip


def models_delta_e(
    result: RenderResult,
    scale: float | None = None,
    progress: bool | None = False,
    model: str = "rgb",
) -> NDArray[np.float64]:
    """The ΔE 2000 (H, W) of ``model`` (default the RGB model; any model the render holds)
    against the spectral model, both multiplied by ``scale`` first (physical flavour:
    :func:`headline_scale`; None: as they are)."""
    pair = result.images["spectral"], result.images[model]
    if scale is not None:
        pair = pair[0] * scale, pair[1] * scale
    return delta_e(*pair, result.space, progress=progress)


def write_preview(
    png: Path | BinaryIO,
    result: RenderResult,
    shown: Display,
    de: NDArray[np.float64] | None,
    display: DisplayOptions | None = None,
) -> None:
    """The render's PNG preview, shown as ``shown`` says (:func:`render_display`): with
    the ΔE map ``de``, the comparison figure spectral | RGB | ΔE 2000 (the bar's top
    ``display.vmax``, default :data:`DELTA_E_RANGE`); else the first model's image, titled.
    ``png`` is a file (written atomically) or a binary stream."""
    models = tuple(result.images)
    look = {"tone": shown.tone, "adaptation": shown.adaptation}
    if de is not None:
        vmax = display.vmax if display and display.vmax is not None else DELTA_E_RANGE
        write_comparison_png(
            png,
            [result.images["spectral"], result.images["rgb"]],
            de,
            result.space,
            shown.exposure_ev,
            titles=["spectral model", "RGB model", "ΔE 2000"],
            max_delta_e=vmax,
            title=render_title(result, shown),
            map_note=agreement_note(result, de),
            metadata=preview_metadata(result, shown, render_title(result, shown)),
            **look,
        )
    else:
        title = f"{MODEL_TITLES[models[0]]} model · {render_title(result, shown)}"
        write_png(
            png,
            result.images[models[0]],
            result.space,
            shown.exposure_ev,
            title=title,
            metadata=preview_metadata(result, shown, title),
            **look,
        )


def _save_render(
    result,
    targets,
    path,
    spectral_exr,
    png,
    half,
    display,
    progress=False,
    objects=None,
    exclude=None,
    camera_targets=None,
    noise=True,
    sensor_seed=None,
    bispectral_exr=None,
    view=None,
) -> SavedRender:
    from .memory import require_memory
    from .renderer.render import render_memory

    models = tuple(result.images)
    h, w = result.object_id.shape
    bands = result.scene.grid.count
    keep = spectral_exr is not None
    need = render_memory(w, h, bands, models, keep, half=half, png=png is not None,
                         sensor=camera_targets is not None,
                         bispectral=bispectral_exr is not None)  # fmt: skip
    # The images are held already; what writing them needs comes on top.
    require_memory(need.saving, f"writing a {w}x{h} render", "write fewer or smaller outputs")
    object_names = [obj.label for obj in result.scene.objects]
    budget, budget_attribute = fluorescence_budget(result)
    # Check everything before writing anything, so that a bad value (NaN, beyond half
    # float) in one output never leaves the others behind.
    for model, target in targets.items():
        check_values(result.images[model], f"{target}: RGB image", half)
    if spectral_exr is not None:
        if result.spectra is None:
            raise SpectralError("a spectral EXR needs the render's spectra (keep_spectra=True)")
        check_values(result.spectra, f"{spectral_exr}: spectral image", half)
    shot = None
    if camera_targets is not None:  # the camera's capture, made (and checked) before writing
        from .sensor.capture import capture

        shot = capture(result, noise, sensor_seed)
        check_values(shot.processed, f"{camera_targets['camera']}: camera image", False)
    bispectral = None
    if bispectral_exr is not None:  # made (and checked) before anything is written
        from .analysis.bispectral_image import bispectral_image

        bispectral = bispectral_image(result)
        check_values(bispectral[0], f"{bispectral_exr}: matrices", half)
        check_values(bispectral[2], f"{bispectral_exr}: RGB preview", half)
    shown = render_display(result, display) if png is not None else None
    files = []
    for model, target in targets.items():
        write_rgb_exr(
            target,
            result.images[model],
            result.space,
            render_attributes(result, model, path) | budget_attribute,
            half=half,
            object_id=result.object_id,
            object_names=object_names,
        )
        files.append(target)
    de = stats = scale = None
    others = [m for m in models if m != "spectral"] if "spectral" in models else []
    if others or (shot is not None and "spectral" in models):
        scale = headline_scale(result, objects, exclude)  # of every ΔE against the eye
    # Every other model against the spectral one (rgb, and the RGB models of fluorescence).
    each = {model: models_delta_e(result, scale, progress, model) for model in others}
    if "rgb" in each:
        de = each["rgb"]
        hit = result.object_id >= 0
        stats = DeltaEStats.of(de[hit]) if hit.any() else None
    camera_de = matrix_de = None
    if shot is not None and "spectral" in result.images:  # the camera against the eye
        eye = result.images["spectral"]
        factor = 1.0 if scale is None else scale
        camera_de = delta_e(eye * factor, shot.processed * factor, result.space)
        matrix_de = delta_e(eye * factor, shot.matrix_only * factor, result.space)
    if spectral_exr is not None:
        preview = result.images.get("spectral")
        write_spectral_exr(
            spectral_exr,
            result.spectra,
            result.scene.grid.wavelengths,
            preview if preview is not None else result.images[models[0]],
            render_attributes(result, "spectral", "reference") | budget_attribute,
            # Radiometric units only where the values are radiance (physical flavour).
            emissive_units=EMISSIVE_UNITS if result.scene.settings.shading == "physical" else None,
            half=half,
            space=result.space,
            object_id=result.object_id,
            object_names=object_names,
            progress=progress,
        )
        files.append(spectral_exr)
    if bispectral is not None:
        matrices, index, preview = bispectral
        write_bispectral_exr(
            bispectral_exr,
            matrices,
            index,
            result.scene.grid.wavelengths,
            preview,
            render_attributes(result, "spectral", "bispectral")
            | {"spectralUnits": BISPECTRAL_UNITS}
            | budget_attribute,
            half=half,
            space=result.space,
            object_id=result.object_id,
            object_names=object_names,
        )
        files.append(bispectral_exr)
    if shown is not None:
        write_preview(png, result, shown, de, display)
        files.append(png)
    if shot is not None:
        from .io.camera import write_camera_outputs

        files += write_camera_outputs(
            result, shot, camera_targets, render_attributes(result, "camera", path), shown
        )
    if view is not None:
        from .analysis.page import PageOptions, write_view_page

        inputs = view_inputs(result, targets, path, spectral_exr, half, shot, camera_targets,
                             progress=progress)  # fmt: skip
        look = shown or render_display(result, display)
        vmax = display.vmax if display and display.vmax is not None else DELTA_E_RANGE
        options = PageOptions(look.exposure_ev, look.tone, objects, exclude, vmax)
        write_view_page(view, inputs, options)
        files.append(view)
    return SavedRender(tuple(files), de, stats, shown, scale, camera_de, shot, matrix_de,
                       tuple(budget), each)  # fmt: skip


def view_inputs(
    result, targets, path, spectral_exr, half, shot=None, camera_targets=None, relight=True,
    progress=False,
):  # fmt: skip
    """What ``spectral view`` reads from the files :func:`save_render` writes, made from the
    render in memory (the files are not in place until the whole set is): each image cast
    as its EXR holds it (float32, or float16 with ``half``), the same header attributes;
    with ``relight``, a direct render's :class:`~spectral.renderer.relight.Relighting` (its
    per-pixel factors traced again, ``progress`` a bar over them), or why there is none."""
    from .analysis.compare import LoadedRender
    from .analysis.view_inputs import SpectralCube, ViewInputs, ViewRender

    stored = np.float16 if half else np.float32
    names = tuple(obj.label for obj in result.scene.objects)
    ids = result.object_id.astype(np.int32)

    def loaded(source: Path, values, model: str) -> LoadedRender:
        rgb = np.asarray(values).astype(stored).astype(np.float32).astype(np.float64)
        attributes = render_attributes(result, model, path)
        return LoadedRender(str(source), rgb, result.space, ids, names, False, attributes)

    images = {model: loaded(target, result.images[model], model) for model, target in
              targets.items()}  # fmt: skip
    if shot is not None:  # the camera's processed image is written as float32
        camera = np.asarray(shot.processed, dtype=np.float32).astype(np.float64)
        attributes = render_attributes(result, "camera", path)
        images["camera"] = LoadedRender(str(camera_targets["camera"]), camera, result.space, ids,
                                        names, False, attributes)  # fmt: skip
    cube = None
    if spectral_exr is not None:
        physical = result.scene.settings.shading == "physical"
        units = "W·sr⁻¹·m⁻²·nm⁻¹ (spectral radiance)" if physical else "unitless (classic Phong)"
        spectra = np.asarray(result.spectra).astype(stored).astype(np.float32)
        cube = SpectralCube(str(spectral_exr), spectra, np.asarray(result.scene.grid.wavelengths),
                            units)  # fmt: skip
    first = next(iter(images.values()))
    relighting = note = None
    if relight:
        from .renderer.relight import relight_problem, render_relighting

        problem = relight_problem(result.scene)
        if problem is None:
            relighting = render_relighting(result, progress)
        else:
            note = f"Relighting: not possible ({problem})."
    render = ViewRender(targets_stem(targets), images, cube, first.attributes, relighting, note)
    return ViewInputs((render,))


def targets_stem(targets: dict[str, Path]) -> str:
    """The render's name for the page: its EXRs' common stem."""
    from .analysis.view_inputs import render_stem

    return render_stem(next(iter(targets.values())))[0]
