"""Jupyter display of renders, spectra and EXRs, and the probe of a render's pixel.

``RenderResult._repr_png_``, ``Spectrum._repr_png_``, ``ExrImage._repr_png_`` and
``RenderResult.probe`` call the functions here through :mod:`spectral.display_hooks` (this
module sits above theirs; it registers them when :mod:`spectral` is imported; matplotlib is
imported only when a picture is drawn). Each picture is the bytes of a PNG made in memory,
the one the command line writes: a render's preview as
:func:`~spectral.outputs.save_render` writes it with the scene's ``[display]``, a
spectrum's plot as ``spectral spectra show --plot`` draws it, an EXR's RGB channels as its
preview.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import TYPE_CHECKING

from .analysis.page import PageOptions
from .analysis.plots import plot_spectra, spectrum_swatch
from .analysis.probe import Probe, probe_view
from .display_hooks import register_hook
from .io.naming import model_outputs
from .io.png import DisplayOptions, write_png
from .outputs import headline_scale, models_delta_e, render_display, view_inputs, write_preview

if TYPE_CHECKING:
    from .io.exr import ExrImage
    from .renderer.render import RenderResult
    from .spectra.spectrum import Spectrum


def render_png(result: RenderResult, display: DisplayOptions | None = None) -> bytes:
    """The PNG preview of ``result`` (bytes): one model's image, or with the spectral and
    RGB models the comparison figure spectral | RGB | ΔE 2000, as :func:`save_render`
    writes it (``display`` over the scene's ``[display]``)."""
    shown = render_display(result, display)
    de = None
    if "spectral" in result.images and "rgb" in result.images:
        de = models_delta_e(result, headline_scale(result, None, None))
    buffer = io.BytesIO()
    write_preview(buffer, result, shown, de, display)
    return buffer.getvalue()


def spectrum_png(spectrum: Spectrum, observer: str = "cie1931") -> bytes:
    """The plot of ``spectrum`` (bytes of a PNG) as ``spectral spectra show --plot`` draws
    it: the curve over its grid and, when it has a colour, a swatch of it (a reflectance
    under CIE D65, the sRGB white; an emission as itself) captioned with its hex code."""
    swatch = spectrum_swatch(spectrum, observer)
    buffer = io.BytesIO()
    if swatch is None:
        plot_spectra([spectrum], buffer)
    else:
        plot_spectra([spectrum], buffer, colours=[swatch.srgb], swatch_label=swatch.hex)
    return buffer.getvalue()


def exr_png(image: ExrImage) -> bytes | None:
    """The RGB channels of ``image`` as a PNG (bytes) at 0 EV, in the colour space its
    header declares (sRGB-linear when it declares none); None when it has no RGB."""
    from .analysis.compare import declared_space
    from .colorimetry.spaces import colour_space

    if image.rgb is None:
        return None
    space = declared_space(image) or colour_space("srgb-linear")
    buffer = io.BytesIO()
    write_png(buffer, image.rgb, space)
    return buffer.getvalue()


def render_probe(result: RenderResult, x: int, y: int, options: PageOptions | None = None) -> Probe:
    """The probe of pixel (x, y) of ``result``: the numbers the comparison page of its
    files (``spectral render … --view``) shows there (:func:`probe_view`); a camera's
    image is made when the render is saved, so its values are not among them."""
    targets = model_outputs(Path("render.exr"), tuple(result.images))
    cube = Path("render.spectrum.exr") if result.spectra is not None else None
    return probe_view(view_inputs(result, targets, "fast", cube, False), x, y, options)


def register() -> None:
    """Hook these functions to the objects they draw (:mod:`spectral.display_hooks`)."""
    register_hook("render_png", render_png)
    register_hook("render_probe", render_probe)
    register_hook("spectrum_png", spectrum_png)
    register_hook("exr_png", exr_png)
