"""Figures: spectra with their colour swatch, reradiation matrices (matplotlib, headless)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

import numpy as np
from numpy.typing import NDArray

from ..colorimetry.projection import spectrum_to_xyz
from ..colorimetry.spaces import colour_space, xyz_to_space
from ..errors import SpectralError
from ..files import atomic_output
from ..io.png import display_hex
from ..spectra.spectrum import Quantity, Spectrum


def pyplot():
    """matplotlib.pyplot on the headless Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def check_figure_path(path: str | Path) -> str:
    """The matplotlib format of ``path`` from its suffix (e.g. ``"png"``); a SpectralError
    naming the file when matplotlib cannot write that format."""
    suffix = Path(path).suffix.lstrip(".").lower() or "png"
    from matplotlib.backend_bases import FigureCanvasBase

    supported = FigureCanvasBase.get_supported_filetypes()
    if suffix not in supported:
        raise SpectralError(
            f"{path}: cannot write a figure as {suffix!r}; expected one of "
            f"{', '.join(sorted(supported))}"
        )
    return suffix


PLOT_LIMIT = 1e300
"""Largest magnitude plotted: matplotlib's axis margins overflow near the float64 limit."""


def check_plottable(spectra: Sequence[Spectrum]) -> None:
    """A SpectralError naming the spectrum when its values are too large to plot."""
    for s in spectra:
        peak = float(np.max(np.abs(s.values), initial=0.0))
        if peak > PLOT_LIMIT:
            raise SpectralError(
                f"spectrum {s.name!r}: values up to {peak:g} are too large to plot "
                f"(expected at most {PLOT_LIMIT:g}); scale it, e.g. '1e-300*{s.name}'"
            )


@dataclass(frozen=True)
class Swatch:
    """The colour of a spectrum as ``spectral spectra show`` states it: ``relative`` XYZ
    (an absolute emission scaled to Y = 1; a reflectance under CIE D65, the sRGB white;
    else as given), its ``linear`` sRGB values and the ``hex`` code previews show it as
    (hue kept when out of gamut or range, :func:`~spectral.io.png.display_hex`)."""

    relative: NDArray[np.float64]
    linear: NDArray[np.float64]
    hex: str

    @property
    def srgb(self) -> list[float]:
        """The swatch's encoded sRGB values, 0–1 (as the plot draws it)."""
        return [int(self.hex[i : i + 2], 16) / 255.0 for i in (1, 3, 5)]


def swatch_of(xyz: NDArray[np.float64], quantity: Quantity) -> Swatch:
    """The swatch of a spectrum of ``quantity`` whose XYZ (:func:`spectrum_to_xyz`) is
    ``xyz``."""
    absolute = quantity in (Quantity.ENERGY, Quantity.PHOTON)
    relative = xyz / xyz[1] if absolute and xyz[1] > 0 else xyz
    linear_srgb = colour_space("srgb-linear")
    linear = xyz_to_space(relative, linear_srgb)
    return Swatch(relative, linear, display_hex(linear, linear_srgb))


def spectrum_swatch(spectrum: Spectrum, observer: str = "cie1931") -> Swatch | None:
    """The swatch of ``spectrum`` (see :class:`Swatch`), or None when it has no colour (it
    is black, or a relative emission without luminance)."""
    try:
        xyz = spectrum_to_xyz(spectrum, observer=observer)
    except SpectralError:
        return None
    return swatch_of(xyz, spectrum.quantity) if xyz.sum() > 0 else None


def plot_spectra(
    spectra: Sequence[Spectrum],
    path: str | Path | BinaryIO,
    colours: Sequence[Sequence[float]] | None = None,
    title: str = "",
    ylabel: str | None = None,
    swatch_label: str = "",
) -> None:
    """Line plot of ``spectra`` against wavelength, each drawn in its display colour
    (``colours``: sRGB-encoded, 0–1), written atomically to ``path`` (PNG, SVG, PDF). A
    single spectrum with a colour also gets a swatch of it, beside the plot (never over
    the data), captioned ``swatch_label`` (e.g. its hex code). ``path`` may be a binary
    stream (e.g. ``io.BytesIO``): the plot is written to it as a PNG."""
    stream = hasattr(path, "write")
    fmt = "png" if stream else check_figure_path(path)
    check_plottable(spectra)
    plt = pyplot()
    swatch = colours is not None and len(spectra) == 1
    if swatch:
        fig, (ax, swatch_ax) = plt.subplots(
            1, 2, figsize=(7.6, 4), dpi=120, gridspec_kw={"width_ratios": [12, 1]}
        )
    else:
        fig, ax = plt.subplots(figsize=(7, 4), dpi=120)
    try:
        _draw_spectra(ax, spectra, colours, title, ylabel)
        if swatch:
            swatch_ax.imshow(np.clip(np.asarray(colours[0], dtype=float), 0, 1).reshape(1, 1, 3))
            swatch_ax.set_xticks([])
            swatch_ax.set_yticks([])
            swatch_ax.set_title(swatch_label or "colour", fontsize="small")
        fig.tight_layout()
        if stream:
            fig.savefig(path, format=fmt)
        else:
            with atomic_output(path) as tmp:
                fig.savefig(tmp, format=fmt)
    finally:
        plt.close(fig)


def _draw_spectra(ax, spectra, colours, title, ylabel) -> None:
    for i, s in enumerate(spectra):
        colour = None
        if colours is not None:
            colour = tuple(np.clip(colours[i], 0, 1))
        ax.plot(s.grid.wavelengths, s.values, color=colour, lw=2, label=s.name)
    ax.set_xlabel("wavelength (nm)")
    ax.set_ylabel(ylabel or spectra[0].quantity.value)
    ax.set_title(title or ", ".join(s.name for s in spectra))
    ax.grid(alpha=0.3)
    if len(spectra) > 1:
        ax.legend(fontsize="small")


def plot_reradiation(
    matrix: NDArray[np.float64],
    wavelengths_nm: NDArray[np.float64],
    spectra: Sequence[Spectrum],
    path: str | Path,
    title: str = "",
) -> None:
    """A reradiation matrix D[out, in] (Nλ, Nλ) as a heat map (excitation across, emission
    up; its diagonal, the plain reflectance, left out so the fluorescence shows) beside
    line plots of ``spectra`` (e.g. the light it returns under D65 with and without its
    fluorescence), written atomically to ``path`` (PNG, SVG, PDF)."""
    fmt = check_figure_path(path)
    check_plottable(spectra)
    plt = pyplot()
    wl = np.asarray(wavelengths_nm, dtype=np.float64)
    off = np.array(matrix, dtype=np.float64)
    np.fill_diagonal(off, np.nan)  # the diagonal's reflectance would swamp the colour scale
    fig, (heat, lines) = plt.subplots(1, 2, figsize=(11, 4.4), dpi=120)
    try:
        step = wl[1] - wl[0] if wl.size > 1 else 1.0
        extent = (wl[0] - step / 2, wl[-1] + step / 2, wl[0] - step / 2, wl[-1] + step / 2)
        shown = heat.imshow(off, origin="lower", extent=extent, cmap="magma", aspect="auto")
        heat.plot(wl, wl, color="white", lw=0.6, alpha=0.6)
        fig.colorbar(shown, ax=heat, label="D(λin → λout), per excitation band")
        heat.set_xlabel("excitation λin (nm)")
        heat.set_ylabel("emission λout (nm)")
        heat.set_title("reradiation (diagonal left out)")
        _draw_spectra(lines, spectra, None, title, None)
        fig.tight_layout()
        with atomic_output(path) as tmp:
            fig.savefig(tmp, format=fmt)
    finally:
        plt.close(fig)
