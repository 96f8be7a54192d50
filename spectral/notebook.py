"""Jupyter display of renders, spectra and EXRs, and the probe of a render's pixel.

``RenderResult._repr_png_``, ``RenderResult._repr_html_``, ``Spectrum._repr_png_``,
``ExrImage._repr_png_`` and ``RenderResult.probe`` call the functions here through
:mod:`spectral.display_hooks` (this module sits above theirs; it registers them when
:mod:`spectral` is imported; matplotlib is imported only when a picture is drawn). Each
picture is the bytes of a PNG made in memory, the one the command line writes: a render's
preview as :func:`~spectral.outputs.save_render` writes it with the scene's ``[display]``,
a spectrum's plot as ``spectral spectra show --plot`` draws it, an EXR's RGB channels as its
preview. A render's HTML is the comparison page ``spectral render … --view`` writes, in an
iframe (``srcdoc``), while it stays below :data:`HTML_MAX_BYTES`.
"""

from __future__ import annotations

import html
import io
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

from .analysis.page import PageOptions, view_page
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
    inputs = view_inputs(result, targets, "fast", cube, False, relight=False)
    return probe_view(inputs, x, y, options)


HTML_MAX_BYTES = 4_000_000
"""The largest comparison page (bytes) a render shows in a notebook: a notebook keeps its
outputs, so a larger page (its images, spectra and relighting factors) would make it
huge. Above it the page leaves out the relighting, then the spectra; still above it the
render shows as its PNG."""

IFRAME_HEIGHT_PX = 960


def render_html(result: RenderResult, max_bytes: int | None = None) -> str | None:
    """The comparison page of ``result`` (``spectral render … --view``'s, opening with the
    scene's ``[display]``) in an iframe whose ``srcdoc`` holds it, sandboxed to run its
    script only; with its relighting and spectra while the page stays below ``max_bytes``
    (default :data:`HTML_MAX_BYTES`), left out in that order when it would not (the page
    says so), and None when even the images pass it (Jupyter then shows the PNG)."""
    from .renderer.relight import relight_problem

    limit = HTML_MAX_BYTES if max_bytes is None else max_bytes
    targets = model_outputs(Path("render.exr"), tuple(result.images))
    look = render_display(result)
    options = PageOptions(look.exposure_ev, look.tone, max_bytes=limit)
    cube = Path("render.spectrum.exr") if result.spectra is not None else None
    tries = [(True, cube), (False, cube)] + ([(False, None)] if cube is not None else [])
    for relight, spectra in tries:
        inputs = view_inputs(result, targets, "fast", spectra, False, relight=relight)
        render = inputs.renders[0]
        if not relight and relight_problem(result.scene) is None:
            note = (
                "Relighting: left out of this page, which would pass the notebook's "
                f"{limit / 1e6:g} MB (spectral.notebook.HTML_MAX_BYTES) with the render's "
                "factors; spectral render … --view writes the page whole."
            )
            inputs = replace(inputs, renders=(replace(render, relight_note=note),))
        page, _ = view_page(inputs, options)
        if len(page) <= limit:
            title = html.escape(f"spectral view of {result.scene.source}", quote=True)
            return (
                f'<iframe srcdoc="{html.escape(page.decode("utf-8"), quote=True)}" '
                f'sandbox="allow-scripts" title="{title}" '
                f'style="width: 100%; height: {IFRAME_HEIGHT_PX}px; border: 1px solid #ccc">'
                "</iframe>"
            )
    return None


def register() -> None:
    """Hook these functions to the objects they draw (:mod:`spectral.display_hooks`)."""
    register_hook("render_png", render_png)
    register_hook("render_html", render_html)
    register_hook("render_probe", render_probe)
    register_hook("spectrum_png", spectrum_png)
    register_hook("exr_png", exr_png)
