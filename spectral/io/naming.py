"""The names of a render's output files: one EXR per model, the wavelength image, and the
names earlier versions wrote (still read)."""

from __future__ import annotations

from pathlib import Path

from ..errors import SpectralError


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
