"""One pixel of the comparison page, as its probe shows it: each image's linear values and
chromaticity, the ΔE 2000 maps' values, the object and the spectrum.

The numbers come from what the page embeds (:func:`~spectral.analysis.page.page_images`,
:func:`~spectral.analysis.page.view_differences`: the ΔE maps of ``spectral compare``), and
the chromaticity is the page script's ``chromaticity`` (XYZ by the space's matrix, x and y
of their sum; none for black).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..colorimetry.spaces import ColourSpace
from ..errors import SpectralError
from .page import PageOptions, page_images, view_differences
from .view_inputs import ViewInputs


@dataclass(frozen=True, eq=False)
class Probe:
    """
    One pixel (``x`` across, ``y`` down, from the top left) of a render, as the page's
    probe shows it.

    ``rgb`` per model (``"spectral"``, ``"rgb"``, ``"camera"``): its linear values of the
    colour space ``space`` (unitless in the classic flavour; physical: W·sr⁻¹·m⁻²·nm⁻¹,
    ȳ-weighted), as float32 like the page's; ``xy`` its CIE xy chromaticity (None for
    black); ``delta_e`` per model set against the spectral model (``"rgb"``,
    ``"camera"``): the ΔE 2000 at the pixel of the page's map (as ``spectral compare``
    computes it, float32 like the page's); ``object`` the object under the pixel (``"background (no
    object)"`` where none); ``spectrum`` (Nλ,) the pixel's per-band values at
    ``wavelengths_nm`` (nm) when the spectra are kept, else None.
    """

    x: int
    y: int
    space: str
    object: str
    rgb: dict[str, tuple[float, float, float]]
    xy: dict[str, tuple[float, float] | None]
    delta_e: dict[str, float]
    wavelengths_nm: NDArray[np.float64] | None = None
    spectrum: NDArray[np.float32] | None = None

    def __str__(self) -> str:
        lines = [f"pixel x {self.x}, y {self.y} · object: {self.object}"]
        for model, rgb in self.rgb.items():
            xy = self.xy[model]
            where = f"xy {xy[0]:.4f}, {xy[1]:.4f}" if xy else "black"
            values = " ".join(f"{v:.6g}" for v in rgb)
            lines.append(f"{model}: linear {self.space} {values} · {where}")
        lines += [f"ΔE 2000 {m} vs spectral: {v:.4f}" for m, v in self.delta_e.items()]
        if self.spectrum is not None and self.wavelengths_nm is not None:
            lines.append(
                f"spectrum: {len(self.spectrum)} bands, {self.wavelengths_nm[0]:g}–"
                f"{self.wavelengths_nm[-1]:g} nm, peak {float(np.max(self.spectrum)):.6g}"
            )
        return "\n".join(lines)


def chromaticity(rgb: NDArray[np.float64], space: ColourSpace) -> tuple[float, float] | None:
    """CIE xy of one linear colour of ``space`` (the page's ``chromaticity``), None when
    X + Y + Z is not above 0 (black) or a value is not finite."""
    values = np.asarray(rgb, dtype=np.float64)
    if not np.all(np.isfinite(values)):
        return None
    xyz = space.matrix_to_xyz @ values
    total = float(xyz.sum())
    return (float(xyz[0] / total), float(xyz[1] / total)) if total > 0 else None


def object_label(ids: NDArray | None, names: tuple[str, ...], x: int, y: int) -> str:
    """The page's name for the object under pixel (x, y)."""
    if ids is None:
        return "no object ids"
    index = int(ids[y, x])
    if index < 0:
        return "background (no object)"
    return names[index] if index < len(names) else f"object {index}"


def probe_view(inputs: ViewInputs, x: int, y: int, options: PageOptions | None = None) -> Probe:
    """The probe of pixel (x, y) of the first render of ``inputs``, with the numbers the
    page of ``inputs`` and ``options`` shows there.

    Raises
    ------
    SpectralError
        If (x, y) is outside the image.
    """
    images = [entry for entry in page_images(inputs.renders) if entry[2] == 0]
    first = images[0][4]
    height, width = first.rgb.shape[:2]
    if not (0 <= x < width and 0 <= y < height) or int(x) != x or int(y) != y:
        raise SpectralError(
            f"probe ({x}, {y}): outside the {width}x{height} image; expected 0 <= x < "
            f"{width} and 0 <= y < {height}"
        )
    x, y = int(x), int(y)
    model_of = {key: model for key, _, _, model, _ in images}
    rgb, xy = {}, {}
    for _, _, _, model, image in images:
        values = image.rgb[y, x].astype(np.float32).astype(np.float64)  # as the page holds it
        rgb[model] = (float(values[0]), float(values[1]), float(values[2]))
        xy[model] = chromaticity(values, image.space)
    differences = view_differences(inputs, options or PageOptions())
    delta_e = {
        model_of[d.b]: float(np.float32(d.values[y, x]))
        for d in differences
        if d.a in model_of and d.b in model_of
    }
    render = inputs.renders[0]
    ids = next((i.object_id for i in render.images.values() if i.object_id is not None), None)
    spectrum = wavelengths = None
    if render.cube is not None:
        spectrum = np.asarray(render.cube.spectra[y, x], dtype=np.float32).copy()
        wavelengths = np.asarray(render.cube.wavelengths_nm, dtype=np.float64)
    return Probe(x, y, first.space.name, object_label(ids, first.object_names, x, y), rgb, xy,
                 delta_e, wavelengths, spectrum)  # fmt: skip
