"""Saving renders: RGB EXRs per model, the spectral EXR, PNG previews, ΔE between models."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ._version import __version__
from .compare import DeltaEStats
from .errors import SpectralError
from .exr import EMISSIVE_UNITS, check_values, write_rgb_exr, write_spectral_exr
from .fileio import OutputSet, output_set
from .observer import delta_e
from .preview import write_comparison_png, write_png
from .renderer import RenderResult

# What the values of a render are, per shading flavour (the ``spectralUnits`` attribute).
VALUE_UNITS = {
    "classic": "unitless (classic Phong: a light of intensity 1 has luminance Y = 1)",
    "physical": "W.m^-2.sr^-1.nm^-1 (spectral radiance; RGB and XYZ weighted by ybar/sum ybar)",
}


def render_attributes(result: RenderResult, model: str, path: str) -> dict[str, str]:
    """String attributes saying what produced an image (stored in every EXR header): the
    model, path, flavour, observer, grid, the scene as it was named (``spectralScene``),
    its lights (``spectralLights``: kind and spectrum of each) and the values' unit."""
    scene = result.scene
    return {
        "spectralModel": model,
        "spectralPath": path if model == "spectral" else "rgb",
        "spectralShading": scene.settings.shading,
        "spectralObserver": scene.settings.observer,
        "spectralGrid": scene.grid.label,
        "spectralScene": scene.source,
        "spectralLights": ", ".join(f"{li.kind} {li.spectrum.name}" for li in scene.lights),
        "spectralUnits": VALUE_UNITS[scene.settings.shading],
        "software": f"spectral {__version__}",
    }


def model_outputs(out: Path, models: tuple[str, ...]) -> dict[str, Path]:
    """EXR path per model: ``out`` itself for one model, ``NAME.<model>-model.exr`` for
    both (``NAME.spectral-model.exr``, ``NAME.rgb-model.exr``: RGB images of each model,
    not to be mixed up with the wavelength image ``NAME.spectrum.exr``)."""
    if out.suffix.lower() != ".exr":
        raise SpectralError(f"{out}: expected an .exr output path")
    if len(models) == 1:
        return {models[0]: out}
    return {m: out.with_name(f"{out.stem}.{m}-model{out.suffix}") for m in models}


def spectrum_output(out: Path) -> Path:
    """Where the spectral (wavelength-channel) EXR of the render ``NAME.exr`` goes by
    default: ``NAME.spectrum.exr``."""
    return out.with_name(f"{out.stem}.spectrum{out.suffix}")


# Output names of earlier versions, read still: --model both wrote NAME.<model>.exr, the
# demo its wavelength image as NAME.spectra.exr.
EARLIER_NAMES = {
    ".spectral-model.exr": ".spectral.exr",
    ".rgb-model.exr": ".rgb.exr",
    ".spectrum.exr": ".spectra.exr",
}


def other_naming(path: Path) -> Path | None:
    """The same output under the other naming scheme (current ↔ earlier), or None when
    ``path`` is named by neither."""
    name = path.name
    for current, earlier in EARLIER_NAMES.items():
        for this, that in ((current, earlier), (earlier, current)):
            if name.lower().endswith(this) and len(name) > len(this):
                return path.with_name(name[: -len(this)] + that)
    return None


def declare_render_outputs(
    outputs: OutputSet,
    out: Path,
    models: tuple[str, ...],
    spectral_exr: Path | None = None,
    png: Path | None = None,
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
    return targets


@dataclass(frozen=True)
class SavedRender:
    """What :func:`save_render` wrote, and the models' ΔE 2000 when both were rendered:
    ``delta_e`` per pixel (H, W), ``stats`` over the object pixels (the background never
    counts; None when no object is seen)."""

    files: tuple[Path, ...]
    delta_e: NDArray[np.float64] | None
    stats: DeltaEStats | None


def save_render(
    result: RenderResult,
    out: Path,
    path: str = "fast",
    spectral_exr: Path | None = None,
    png: Path | None = None,
    half: bool = False,
) -> SavedRender:
    """Write the render's EXRs (and optional spectral EXR and PNG preview).

    With both models, the PNG is the comparison figure (spectral | RGB | ΔE 2000 map).
    The files appear together, or (on an error) none of them; within an active
    :class:`~spectral.fileio.OutputSet` they join it.
    """
    with output_set() as outputs:
        targets = declare_render_outputs(outputs, out, tuple(result.images), spectral_exr, png)
        return _save_render(result, targets, path, spectral_exr, png, half)


def _save_render(result, targets, path, spectral_exr, png, half) -> SavedRender:
    models = tuple(result.images)
    object_names = [obj.label for obj in result.scene.objects]
    # Check everything before writing anything, so that a bad value (NaN, beyond half
    # float) in one output never leaves the others behind.
    for model, target in targets.items():
        check_values(result.images[model], f"{target}: RGB image", half)
    if spectral_exr is not None:
        if result.spectra is None:
            raise SpectralError("a spectral EXR needs the render's spectra (keep_spectra=True)")
        check_values(result.spectra, f"{spectral_exr}: spectral image", half)
    files = []
    for model, target in targets.items():
        write_rgb_exr(
            target,
            result.images[model],
            result.space,
            render_attributes(result, model, path),
            half=half,
            object_id=result.object_id,
            object_names=object_names,
        )
        files.append(target)
    de = stats = None
    if "spectral" in result.images and "rgb" in result.images:
        de = delta_e(result.images["spectral"], result.images["rgb"], result.space)
        hit = result.object_id >= 0
        stats = DeltaEStats.of(de[hit]) if hit.any() else None
    if spectral_exr is not None:
        preview = result.images.get("spectral")
        write_spectral_exr(
            spectral_exr,
            result.spectra,
            result.scene.grid.wavelengths,
            preview if preview is not None else result.images[models[0]],
            render_attributes(result, "spectral", "reference"),
            # Radiometric units only where the values are radiance (physical flavour).
            emissive_units=EMISSIVE_UNITS if result.scene.settings.shading == "physical" else None,
            half=half,
            space=result.space,
            object_id=result.object_id,
            object_names=object_names,
        )
        files.append(spectral_exr)
    if png is not None:
        exposure = result.camera.exposure_ev
        if de is not None:
            write_comparison_png(
                png,
                [result.images["spectral"], result.images["rgb"]],
                de,
                result.space,
                exposure,
                titles=["spectral model", "RGB model", "ΔE 2000"],
            )
        else:
            write_png(png, result.images[models[0]], result.space, exposure)
        files.append(png)
    return SavedRender(tuple(files), de, stats)
