"""OpenEXR output and input: linear RGB images and spectral images.

RGB EXRs hold linear values of a colour space (no exposure, no transfer curve), with the
space's ``chromaticities`` in the header and a ``colourSpace`` string attribute.

Spectral EXRs follow the layout of Fichet, Pacanowski & Wilkie, "An OpenEXR Layout for
Spectral Images", JCGT 10(3), 2021: one channel per band named ``S0.<λ>nm`` with a comma as
the decimal separator (``S0.550,000000nm``, as the reference implementation writes it),
header ``spectralLayoutVersion = "1.0"`` and ``emissiveUnits = "W.m^-2.sr^-1"`` (where the
values are radiance), plus an RGB preview in the R, G, B channels so that ordinary viewers
show the image. Band values are emissive spectral radiance in W·sr⁻¹·m⁻²·nm⁻¹, or unitless
for classic-flavour renders (which leave ``emissiveUnits`` out).

Bispectral EXRs (:func:`write_bispectral_exr`) are the layout's reflective kind: per pixel a
reradiation matrix, its diagonal in ``T.<λ>nm`` channels and its fluorescence (λin < λout)
in ``T.<λin>nm.<λout>nm`` channels, dimensionless, with the RGB preview.

Object ids (an integer per pixel, −1 for the background) and the objects' names go in a
second part of the file, named ``objectId``, with one float32 channel ``objectId`` and an
``objectNames`` attribute (a JSON list, index order); the image is the first part (named
``image``), so readers that take a file's first part see the image's channels only.
:func:`read_exr` also reads files that keep the ``objectId`` channel beside R, G, B.

Writes go through :func:`spectral.files.atomic_output`: a failed write leaves neither a
partial file nor a temporary file, and never replaces an existing file.

Traps of the ``OpenEXR`` bindings handled here (see the project's dependency notes): array
strides are ignored (every channel is passed through ``np.ascontiguousarray``), float64 is
refused (cast to float32 or float16), the constructor replaces the values of the channel
dict it is given (a fresh dict is built per write), and header values must be Python
``str``/``int``/``float`` (numpy scalars are refused).
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from decimal import Decimal
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..colorimetry.spaces import ColourSpace
from ..display_hooks import call_hook
from ..errors import SpectralError, suggest
from ..files import atomic_output

SPECTRAL_LAYOUT_VERSION = "1.0"
OBJECT_ID_CHANNEL = "objectId"
"""The object ids' channel: the one channel of the :data:`OBJECT_ID_PART` part (in files
written before the ids had a part of their own, a channel of the image's part)."""
OBJECT_ID_PART = "objectId"
"""The second part of a two-part EXR, holding the object ids: generic readers (e.g.
colour-science's ``read_image``, OpenImageIO's first subimage) see only the image's part,
so they never take the ids for a fourth channel (alpha)."""
IMAGE_PART = "image"
"""The first part's name when a file has the object ids' part too."""
OBJECT_NAMES_ATTRIBUTE = "objectNames"
EMISSIVE_UNITS = "W.m^-2.sr^-1"
HALF_MAX = 65504.0
FLOAT32_MAX = float(np.finfo(np.float32).max)
"""The largest finite magnitude of an EXR's float channels, 3.40282e+38."""

# Lossless compressions offered. ZSTD is lossless too but recent (OpenEXR 3.4): older
# readers cannot open such files, so it is not offered.
LOSSLESS_COMPRESSIONS = {
    "none": "NO_COMPRESSION",
    "no": "NO_COMPRESSION",
    "rle": "RLE_COMPRESSION",
    "zips": "ZIPS_COMPRESSION",
    "zip": "ZIP_COMPRESSION",
    "piz": "PIZ_COMPRESSION",
}
LOSSY_COMPRESSIONS = ("pxr24", "b44", "b44a", "dwaa", "dwab")

# Header names this module sets itself; user attributes may not replace them.
RESERVED_ATTRIBUTES = frozenset(
    {
        "channels",
        "compression",
        "dataWindow",
        "displayWindow",
        "lineOrder",
        "pixelAspectRatio",
        "screenWindowCenter",
        "screenWindowWidth",
        "type",
        "tiles",
        "chromaticities",
        "colourSpace",
        "spectralLayoutVersion",
        "emissiveUnits",
        OBJECT_NAMES_ATTRIBUTE,
        "name",  # a part's name and chunk count: set by the multi-part writer
        "chunkCount",
    }
)
# Header entries of a part's structure, left out of the attributes read back.
_STRUCTURE = frozenset({"channels", "name", "chunkCount"})

# Band channel names: component, number (comma or point as decimal separator, optional
# exponent), SI prefix and unit, as in the layout's specification.
_BAND = re.compile(
    r"^(?P<component>S0|T)\.(?P<number>\d+(?:[,.]\d*)?(?:[eE][-+]?\d+)?)"
    r"(?P<prefix>[kMGTPmunpf]?)(?P<unit>m|Hz)$"
)
# Powers of ten of the SI prefixes allowed in band names.
_PREFIX = {
    "": 0,
    "k": 3,
    "M": 6,
    "G": 9,
    "T": 12,
    "P": 15,
    "m": -3,
    "u": -6,
    "n": -9,
    "p": -12,
    "f": -15,
}
_LIGHT_SPEED = 299792458.0


@dataclass(frozen=True, eq=False)
class ExrImage:
    """
    An EXR read back by :func:`read_exr`.

    - ``rgb``: (H, W, 3) float32 from the R, G, B channels, or None;
    - ``spectra``: (H, W, Nλ) float32 band values (W·sr⁻¹·m⁻²·nm⁻¹ where the header has
      ``emissiveUnits``), ordered by wavelength, or None;
    - ``wavelengths_nm``: (Nλ,) float64 band wavelengths in nm, increasing, or None;
    - ``attributes``: the header attributes as Python values (``channels`` left out;
      compression as its short name, e.g. ``"zip"``);
    - ``chromaticities``: (rx, ry, gx, gy, bx, by, wx, wy) or None;
    - ``object_id``: (H, W) int32 object index per pixel (−1: background) from the
      ``objectId`` part (or an ``objectId`` channel of the image), or None;
      ``object_names``: the objects' labels, index order.

    Parameters
    ----------
    rgb : numpy.ndarray or None
        (H, W, 3) float32 from the R, G, B channels.
    spectra : numpy.ndarray or None
        (H, W, Nλ) float32 band values, ordered by wavelength.
    wavelengths_nm : numpy.ndarray or None
        (Nλ,) float64 band wavelengths, nm, increasing.
    attributes : dict, optional
        The header attributes as Python values.
    chromaticities : tuple of float, optional
        (rx, ry, gx, gy, bx, by, wx, wy).
    object_id : numpy.ndarray, optional
        (H, W) int32 object index per pixel, −1 background.
    object_names : tuple of str, optional
        The objects' labels, in index order.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> import numpy as np
    >>> import spectral as sp
    >>> space = sp.colour_space("srgb-linear")
    >>> image = np.full((6, 8, 3), 0.18, dtype=np.float32)  # grey, a brick on the right
    >>> image[:, 4:] = (0.5, 0.2, 0.1)
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     sp.write_rgb_exr(Path(folder) / "brick.exr", image, space)
    ...     exr = sp.read_exr(Path(folder) / "brick.exr")
    >>> exr.rgb.shape, exr.spectra is None, exr.attributes["compression"]
    ((6, 8, 3), True, 'zip')
    >>> np.round(exr.chromaticities, 4).tolist()  # sRGB primaries, D65 white
    [0.64, 0.33, 0.3, 0.6, 0.15, 0.06, 0.3127, 0.329]
    """

    rgb: NDArray[np.float32] | None
    spectra: NDArray[np.float32] | None
    wavelengths_nm: NDArray[np.float64] | None
    attributes: dict[str, Any] = field(default_factory=dict)
    chromaticities: tuple[float, ...] | None = None
    object_id: NDArray[np.int32] | None = None
    object_names: tuple[str, ...] = ()

    def _repr_png_(self) -> bytes | None:
        """Jupyter's picture of the EXR: its RGB channels as a preview at 0 EV (None
        without RGB channels)."""
        return call_hook("exr_png", self)  # spectral.notebook (a higher layer)


# --- writing ------------------------------------------------------------------------------


def write_rgb_exr(
    path: str | Path,
    rgb: ArrayLike,
    space: ColourSpace,
    attributes: Mapping[str, str] | None = None,
    half: bool = False,
    compression: str = "zip",
    object_id: ArrayLike | None = None,
    object_names: Sequence[str] = (),
) -> None:
    """
    Write linear ``rgb`` (H, W, 3) in ``space`` to the EXR ``path``, atomically.

    Channels R, G, B as float32 (float16 with ``half``); header ``chromaticities`` of the
    space, a ``colourSpace`` string and the string ``attributes`` (e.g. model, observer,
    grid, scene). ``compression``: one of none, rle, zips, zip, piz (lossless only).
    ``object_id`` (H, W) integer object indices (−1: background) go in a float32
    ``objectId`` channel (exact below 2²⁴) of a second part named ``objectId``,
    ``object_names`` in its ``objectNames`` attribute (JSON list), so comparisons can
    report per object while readers of the first part see R, G, B only.

    Parameters
    ----------
    path : str or pathlib.Path
        The EXR file to write.
    rgb : array_like
        Linear values, (H, W, 3).
    space : ColourSpace
        Their colour space.
    attributes : mapping of str to str, optional
        Extra string header attributes.
    half : bool, optional
        Write float16 channels; default False (float32).
    compression : {"none", "rle", "zips", "zip", "piz"}, optional
        Lossless compression; default ``"zip"``.
    object_id : array_like, optional
        (H, W) integer object indices, −1 background.
    object_names : sequence of str, optional
        The objects' labels, in index order.

    Raises
    ------
    SpectralError
        If the arrays have the wrong shape or non-finite values, the compression is
        unknown, or the file cannot be written.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> import numpy as np
    >>> import spectral as sp
    >>> space = sp.colour_space("srgb-linear")
    >>> image = np.full((6, 8, 3), 0.18, dtype=np.float32)  # grey, a brick on the right
    >>> image[:, 4:] = (0.5, 0.2, 0.1)
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     path = Path(folder) / "brick.exr"
    ...     sp.write_rgb_exr(path, image, space, attributes={"note": "a brick"}, half=True)
    ...     exr = sp.read_exr(path)
    >>> exr.attributes["note"], exr.attributes["colourSpace"], exr.rgb.shape
    ('a brick', 'srgb-linear', (6, 8, 3))
    """
    import OpenEXR

    target = _check_target(path)
    what = f"{target}: RGB image"
    rgb = check_image(rgb, what, channels=3)
    check_values(rgb, what, half)
    header = _header(target, space, attributes, compression)
    dtype = np.float16 if half else np.float32
    # One (H, W, 3) array under "RGB": the bindings write it as the channels R, G, B (the
    # same bytes as three planes), without three contiguous copies of the image.
    channels = {"RGB": _channel(rgb, dtype)}
    ids = _object_id_part(target, header, rgb.shape[:2], object_id, object_names)
    _write(target, OpenEXR, header, channels, ids=ids)


@dataclass(frozen=True)
class _IdPart:
    """The object ids' part: its header and its one channel."""

    header: dict[str, Any]
    channels: dict[str, NDArray]


def _object_id_part(target, header, shape, object_id, object_names) -> _IdPart | None:
    """The ``objectId`` part (its channel and ``objectNames`` attribute, compressed as the
    image's ``header``), when ids are given."""
    if object_id is None:
        return None
    ids = np.asarray(object_id)
    if ids.shape != tuple(shape) or not np.issubdtype(ids.dtype, np.integer):
        raise SpectralError(f"{target}: object_id must be an integer array of shape {shape}")
    part_header = {
        "compression": header["compression"],
        "type": header["type"],
        OBJECT_NAMES_ATTRIBUTE: json.dumps(list(object_names)),
    }
    return _IdPart(part_header, {OBJECT_ID_CHANNEL: _channel(ids, np.float32)})


def write_spectral_exr(
    path: str | Path,
    spectra: ArrayLike,
    wavelengths_nm: ArrayLike,
    rgb_preview: ArrayLike,
    attributes: Mapping[str, str] | None = None,
    half: bool = False,
    compression: str = "zip",
    space: ColourSpace | None = None,
    object_id: ArrayLike | None = None,
    object_names: Sequence[str] = (),
    emissive_units: str | None = EMISSIVE_UNITS,
    progress: bool | None = False,
) -> None:
    """
    Write an emissive spectral image in the Fichet et al. (2021) layout, atomically.

    ``spectra`` (H, W, Nλ) is spectral radiance in W·sr⁻¹·m⁻²·nm⁻¹ at ``wavelengths_nm``
    (Nλ,) (positive, strictly increasing, distinct at 6 decimals); ``rgb_preview``
    (H, W, 3) is the linear RGB preview written to R, G, B. Bands are float32 (float16 with
    ``half``; the preview too). ``space`` is the preview's colour space (its chromaticities
    and name go in the header); default linear sRGB. ``object_id``/``object_names`` as for
    :func:`write_rgb_exr`. ``emissive_units`` is the header's ``emissiveUnits`` (the
    layout's radiance unit by default); None leaves it out, for values that are not
    radiance (e.g. unitless classic Phong; say what they are in another attribute).
    ``progress`` shows the bytes written on a bar (None: on a terminal): a 1080p cube at
    1 nm is ~300 MB and its compression takes tens of seconds.

    Parameters
    ----------
    path : str or pathlib.Path
        The EXR file to write.
    spectra : array_like
        (H, W, Nλ) spectral values (radiance in W·sr⁻¹·m⁻²·nm⁻¹ by default).
    wavelengths_nm : array_like
        (Nλ,) band wavelengths, nm: positive, strictly increasing, distinct at 6 decimals.
    rgb_preview : array_like
        (H, W, 3) linear RGB preview, written to R, G, B.
    attributes : mapping of str to str, optional
        Extra string header attributes.
    half : bool, optional
        Write float16 bands and preview; default False (float32).
    compression : {"none", "rle", "zips", "zip", "piz"}, optional
        Lossless compression; default ``"zip"``.
    space : ColourSpace, optional
        The preview's colour space; default None (linear sRGB).
    object_id : array_like, optional
        (H, W) integer object indices, −1 background.
    object_names : sequence of str, optional
        The objects' labels, in index order.
    emissive_units : str or None, optional
        The header's ``emissiveUnits``; default ``"W.m^-2.sr^-1"``; None leaves it out.
    progress : bool or None, optional
        A bar over the bytes written; None: on a terminal. Default False.

    Raises
    ------
    SpectralError
        If the shapes disagree, a value is not finite, the wavelengths are not positive,
        increasing and distinct, or the file cannot be written.

    Examples
    --------
    Three bands; :func:`read_exr` gives them back in wavelength order:

    >>> import tempfile
    >>> from pathlib import Path
    >>> import numpy as np
    >>> import spectral as sp
    >>> space = sp.colour_space("srgb-linear")
    >>> image = np.full((6, 8, 3), 0.18, dtype=np.float32)  # grey, a brick on the right
    >>> image[:, 4:] = (0.5, 0.2, 0.1)
    >>> bands = np.ones((6, 8, 3), dtype=np.float32) * np.float32([0.1, 0.2, 0.3])
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     path = Path(folder) / "cube.exr"
    ...     sp.write_spectral_exr(path, bands, [450.0, 550.0, 650.0], image)
    ...     exr = sp.read_exr(path)
    >>> exr.spectra.shape, exr.wavelengths_nm.tolist()
    ((6, 8, 3), [450.0, 550.0, 650.0])
    >>> exr.spectra[0, 0].astype(float).round(3).tolist(), exr.attributes["emissiveUnits"]
    ([0.1, 0.2, 0.3], 'W.m^-2.sr^-1')
    """
    import OpenEXR

    from ..colorimetry.spaces import colour_space

    target = _check_target(path)
    cube = check_image(spectra, f"{target}: spectral image", channels=None)
    wavelengths = np.asarray(wavelengths_nm, dtype=np.float64)
    names = band_names(wavelengths, where=f"{target}: wavelengths_nm")
    if wavelengths.shape[0] != cube.shape[-1]:
        raise SpectralError(
            f"{target}: spectral image has {cube.shape[-1]} bands but wavelengths_nm has "
            f"{wavelengths.shape[0]} values; expected one wavelength per band"
        )
    preview = check_image(rgb_preview, f"{target}: RGB preview", channels=3)
    if preview.shape[:2] != cube.shape[:2]:
        raise SpectralError(
            f"{target}: RGB preview is {preview.shape[0]}×{preview.shape[1]} but the spectral "
            f"image is {cube.shape[0]}×{cube.shape[1]}; expected the same size"
        )
    check_values(cube, f"{target}: spectral image", half)
    check_values(preview, f"{target}: RGB preview", half)
    space = space if space is not None else colour_space("srgb-linear")
    header = _header(target, space, attributes, compression)
    header["spectralLayoutVersion"] = SPECTRAL_LAYOUT_VERSION
    if emissive_units is not None:
        header["emissiveUnits"] = str(emissive_units)
    dtype = np.float16 if half else np.float32
    channels = {name: _channel(preview[..., i], dtype) for i, name in enumerate("RGB")}
    for i, name in enumerate(names):
        channels[name] = _channel(cube[..., i], dtype)
    ids = _object_id_part(target, header, cube.shape[:2], object_id, object_names)
    _write(target, OpenEXR, header, channels, progress, ids)


def bispectral_channel_count(bands: int) -> int:
    """Channels of a bispectral EXR on ``bands`` wavelengths: R, G, B, one ``T.<λ>nm`` per
    band and one ``T.<λin>nm.<λout>nm`` per pair λin < λout (41 bands: 3 + 41 + 820 = 864)."""
    return 3 + bands + bands * (bands - 1) // 2


def bispectral_exr_bytes(height: int, width: int, bands: int, half: bool = False) -> int:
    """Bytes of a bispectral EXR's planes as the writer holds them at once: height·width
    samples of 4 bytes (2 with ``half``) per channel (:func:`bispectral_channel_count`);
    e.g. 640×480 on 41 bands, float32: 1.06 GB."""
    return spectral_exr_bytes(height, width, bispectral_channel_count(int(bands)), half)


def bispectral_band_name(excitation_nm: float, emission_nm: float) -> str:
    """Channel name of one reradiation entry, as the reference implementation writes it:
    ``bispectral_band_name(380, 390) == "T.380,000000nm.390,000000nm"``."""
    return f"{band_name(excitation_nm, 'T')}.{band_name(emission_nm, 'T')[2:]}"


def write_bispectral_exr(
    path: str | Path,
    matrices: ArrayLike,
    matrix_index: ArrayLike,
    wavelengths_nm: ArrayLike,
    rgb_preview: ArrayLike,
    attributes: Mapping[str, str] | None = None,
    half: bool = False,
    compression: str = "zip",
    space: ColourSpace | None = None,
    object_id: ArrayLike | None = None,
    object_names: Sequence[str] = (),
) -> None:
    """
    Write a reflective bispectral image in the Fichet et al. (2021) layout, atomically.

    Each pixel holds a reradiation matrix D[out, in] (dimensionless, per excitation band:
    the reflected plus reradiated light is D @ E for an incident E on the grid, no Δλ;
    :mod:`spectral.spectra.bispectral`): its diagonal D[i, i] in the channel ``T.<λi>nm``
    and each entry below it, D[o, i] with λi < λo (the fluorescence), in
    ``T.<λi>nm.<λo>nm`` — on Nλ bands, 3 + Nλ + Nλ(Nλ − 1)/2 channels with the R, G, B
    preview (41 bands: 864, as the layout's reference ``BiSpectral.exr``). Entries above
    the diagonal (anti-Stokes) are not part of the layout and are not written. The header
    has ``spectralLayoutVersion = "1.0"`` and no ``emissiveUnits`` (the values are not
    radiance). The pixels' matrices are given by index into ``matrices``, so a render's
    file is built from one matrix per material, not one per pixel.

    Parameters
    ----------
    path : str or pathlib.Path
        The EXR file to write.
    matrices : array_like
        (K, Nλ, Nλ) the matrices D[out, in] the pixels take, dimensionless.
    matrix_index : array_like
        (H, W) integer index into ``matrices`` per pixel; −1: zeros (nothing there, e.g.
        the background).
    wavelengths_nm : array_like
        (Nλ,) band wavelengths, nm: positive, strictly increasing, distinct at 6 decimals.
    rgb_preview : array_like
        (H, W, 3) linear RGB preview, written to R, G, B.
    attributes : mapping of str to str, optional
        Extra string header attributes.
    half : bool, optional
        Write float16 channels; default False (float32).
    compression : {"none", "rle", "zips", "zip", "piz"}, optional
        Lossless compression; default ``"zip"``.
    space : ColourSpace, optional
        The preview's colour space; default None (linear sRGB).
    object_id : array_like, optional
        (H, W) integer object indices, −1 background (the ``objectId`` part).
    object_names : sequence of str, optional
        The objects' labels, in index order.

    Raises
    ------
    SpectralError
        If the shapes disagree, an index is outside [−1, K), a value is not finite (or
        beyond the half range with ``half``), the wavelengths are not positive, increasing
        and distinct, or the file cannot be written; nothing is written then.

    Examples
    --------
    Two bands; the pixels on the right reradiate a fifth of the light at 400 nm into
    500 nm:

    >>> import tempfile
    >>> from pathlib import Path
    >>> import numpy as np
    >>> import spectral as sp
    >>> from spectral.io.exr import read_exr_channels
    >>> grey = np.diag([0.5, 0.5])
    >>> fluorescent = np.array([[0.3, 0.0], [0.2, 0.6]])  # D[out, in]
    >>> index = np.array([[-1, 0, 1, 1]])  # background, grey, fluorescent, fluorescent
    >>> preview = np.zeros((1, 4, 3))
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     path = Path(folder) / "bispectral.exr"
    ...     sp.write_bispectral_exr(path, [grey, fluorescent], index, [400, 500], preview)
    ...     channels, header = read_exr_channels(path)
    >>> sorted(channels)
    ['B', 'G', 'R', 'T.400,000000nm', 'T.400,000000nm.500,000000nm', 'T.500,000000nm']
    >>> channels["T.400,000000nm.500,000000nm"].astype(float).round(3).tolist()
    [[0.0, 0.0, 0.2, 0.2]]
    >>> channels["T.500,000000nm"].astype(float).round(3).tolist(), header["spectralLayoutVersion"]
    ([[0.0, 0.5, 0.6, 0.6]], '1.0')
    """
    import OpenEXR

    from ..colorimetry.spaces import colour_space

    target = _check_target(path)
    wavelengths = np.asarray(wavelengths_nm, dtype=np.float64)
    band_names(wavelengths, where=f"{target}: wavelengths_nm")  # checked: 1-D, increasing
    n = wavelengths.shape[0]
    table = np.asarray(matrices, dtype=np.float64)
    if table.ndim != 3 or table.shape[1:] != (n, n):
        raise SpectralError(
            f"{target}: matrices have shape {table.shape}; expected (K, {n}, {n}), one "
            f"matrix D[out, in] per kind of pixel on the {n} wavelengths"
        )
    index = np.asarray(matrix_index)
    if index.ndim != 2 or 0 in index.shape or not np.issubdtype(index.dtype, np.integer):
        raise SpectralError(
            f"{target}: matrix_index has shape {index.shape} and dtype {index.dtype}; "
            "expected an (height, width) integer array"
        )
    if index.size and (index.min() < -1 or index.max() >= table.shape[0]):
        raise SpectralError(
            f"{target}: matrix_index holds {int(index.min())}..{int(index.max())}; expected "
            f"-1 (nothing) or an index below {table.shape[0]} (the matrices given)"
        )
    preview = check_image(rgb_preview, f"{target}: RGB preview", channels=3)
    if preview.shape[:2] != index.shape:
        raise SpectralError(
            f"{target}: RGB preview is {preview.shape[0]}×{preview.shape[1]} but matrix_index "
            f"is {index.shape[0]}×{index.shape[1]}; expected the same size"
        )
    check_values(table, f"{target}: matrices", half)
    check_values(preview, f"{target}: RGB preview", half)
    space = space if space is not None else colour_space("srgb-linear")
    header = _header(target, space, attributes, compression)
    header["spectralLayoutVersion"] = SPECTRAL_LAYOUT_VERSION
    dtype = np.float16 if half else np.float32
    channels = {name: _channel(preview[..., i], dtype) for i, name in enumerate("RGB")}
    # One row per matrix and a zero row for index −1: each plane is a gather by pixel.
    padded = np.concatenate([table, np.zeros((1, n, n))]).astype(dtype)
    pick = np.where(index < 0, table.shape[0], index)
    for i in range(n):
        channels[band_name(float(wavelengths[i]), "T")] = np.ascontiguousarray(padded[pick, i, i])
        for o in range(i + 1, n):
            name = bispectral_band_name(float(wavelengths[i]), float(wavelengths[o]))
            channels[name] = np.ascontiguousarray(padded[pick, o, i])
    ids = _object_id_part(target, header, index.shape, object_id, object_names)
    _write(target, OpenEXR, header, channels, ids=ids)


def write_channels_exr(
    path: str | Path,
    planes: Mapping[str, ArrayLike],
    attributes: Mapping[str, str | int | float] | None = None,
    compression: str = "zip",
    object_id: ArrayLike | None = None,
    object_names: Sequence[str] = (),
) -> None:
    """Write named float32 channels (each (H, W), e.g. a raw mosaic in digital numbers) to
    the EXR ``path``, atomically. No ``chromaticities``: the values are not colours of a
    space (say what they are in ``attributes``). ``object_id``/``object_names`` as for
    :func:`write_rgb_exr`."""
    import OpenEXR

    target = _check_target(path)
    if not planes:
        raise SpectralError(f"{target}: no channels to write")
    shape = None
    channels = {}
    for name, values in planes.items():
        plane = np.asarray(values)
        what = f"{target}: channel {name!r}"
        if plane.ndim != 2 or 0 in plane.shape:
            raise SpectralError(f"{what}: shape {plane.shape}; expected (height, width)")
        if shape is not None and plane.shape != shape:
            raise SpectralError(f"{what}: shape {plane.shape}; expected {shape} as the others")
        shape = plane.shape
        check_image(plane[..., None], what, channels=1)
        check_values(plane, what, False)
        channels[name] = _channel(plane, np.float32)
    header = _header(target, None, attributes, compression)
    ids = _object_id_part(target, header, shape, object_id, object_names)
    _write(target, OpenEXR, header, channels, ids=ids)


def read_exr_channels(path: str | Path) -> tuple[dict[str, NDArray[np.float32]], dict[str, Any]]:
    """Every channel of an EXR by name, (H, W) float32 each, and its header attributes as
    Python values (``channels`` left out): for files that are not images of a colour
    space, e.g. :func:`write_channels_exr`'s."""
    channels, attributes = _open_exr(Path(path))
    return {name: _float32(pixels) for name, pixels in channels.items()}, attributes


def read_exr_attributes(path: str | Path) -> dict[str, Any]:
    """An EXR's header attributes as Python values (``channels`` left out), without
    reading its pixels."""
    return _open_exr(Path(path), header_only=True)[1]


def _open_exr(source: Path, header_only: bool = False) -> tuple[dict[str, Any], dict[str, Any]]:
    """An EXR's channels' pixels by name (as stored; none with ``header_only``), over its
    parts (a later part's channel that shares a name with the first part's is named
    ``PART.NAME``), and its first part's header attributes as Python values (with the
    ``objectId`` part's ``objectNames``), checked: the file exists and is an OpenEXR file,
    its declared size fits (read first: a corrupt or hostile file may declare a huge
    image), and its attributes decode. Every failure is a SpectralError naming the file."""
    import OpenEXR

    if not source.exists():
        raise SpectralError(f"{source}: no such file")
    if not source.is_file():
        raise SpectralError(f"{source}: not a file")
    if not OpenEXR.isOpenExrFile(str(source)):
        raise SpectralError(f"{source}: not an OpenEXR file")
    try:
        parts = OpenEXR.File(str(source), header_only=True).parts
        if not parts:
            raise SpectralError(f"{source}: cannot read EXR (it has no parts)")
        _check_declared_size(source, [part.header for part in parts])
        if not header_only:
            parts = OpenEXR.File(str(source), separate_channels=True).parts
            if not parts:
                raise SpectralError(f"{source}: cannot read EXR (it has no parts)")
        channels = {}
        for i, part in enumerate([] if header_only else parts):
            for name, channel in part.channels.items():
                # A later part's channel keeps its name unless the image has one by it.
                key = name if i == 0 or name not in channels else f"{part.name()}.{name}"
                channels[key] = channel.pixels
        # Attribute values are decoded here too: a corrupt string raises UnicodeDecodeError.
        attributes = {
            k: _python_value(k, v) for k, v in parts[0].header.items() if k not in _STRUCTURE
        }
        for part in parts[1:]:
            if part.name() == OBJECT_ID_PART and OBJECT_NAMES_ATTRIBUTE in part.header:
                names = part.header[OBJECT_NAMES_ATTRIBUTE]
                attributes[OBJECT_NAMES_ATTRIBUTE] = _python_value(OBJECT_NAMES_ATTRIBUTE, names)
    except SpectralError:  # named already
        raise
    except (RuntimeError, TypeError, ValueError) as exc:
        raise SpectralError(f"{source}: cannot read EXR ({exc})") from exc
    return channels, attributes


def spectral_exr_bytes(height: int, width: int, bands: int, half: bool = False) -> int:
    """Bytes of the spectral cube as written: height·width·bands samples of 4 bytes
    (2 with ``half``). The writer holds this much in contiguous per-band copies besides
    the caller's own cube (which may be float64, twice the float32 figure); the RGB
    preview adds height·width·3 samples."""
    for name, value in (("height", height), ("width", width), ("bands", bands)):
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 0:
            raise SpectralError(f"spectral EXR size: {name} {value!r}; expected an integer ≥ 0")
    return int(height) * int(width) * int(bands) * (2 if half else 4)


def band_name(wavelength_nm: float, component: str = "S0") -> str:
    """Channel name of one band, as the reference implementation writes it:
    ``band_name(550) == "S0.550,000000nm"``."""
    number = f"{wavelength_nm:.6f}".replace(".", ",")
    return f"{component}.{number}nm"


def band_names(wavelengths_nm: ArrayLike, where: str = "wavelengths_nm") -> list[str]:
    """Channel names for the bands at ``wavelengths_nm`` (validated: 1-D, finite, positive,
    strictly increasing, distinct once written with 6 decimals)."""
    wl = np.asarray(wavelengths_nm, dtype=np.float64)
    if wl.ndim != 1 or wl.size == 0:
        raise SpectralError(f"{where}: shape {wl.shape}; expected a non-empty 1-D array")
    if not np.all(np.isfinite(wl)) or np.any(wl <= 0):
        raise SpectralError(f"{where}: expected finite wavelengths > 0 nm")
    if np.any(np.diff(wl) <= 0):
        raise SpectralError(f"{where}: expected strictly increasing wavelengths")
    names = [band_name(float(v)) for v in wl]
    if len(set(names)) != len(names):
        raise SpectralError(f"{where}: wavelengths closer than 1e-6 nm; expected distinct bands")
    return names


def _check_target(path: str | Path) -> Path:
    target = Path(path)
    if target.suffix.lower() != ".exr":
        raise SpectralError(f"{target}: expected a file name ending in .exr")
    return target


def check_image(values: ArrayLike, what: str, channels: int | None) -> NDArray:
    array = np.asarray(values)
    if not np.issubdtype(array.dtype, np.number) or np.issubdtype(array.dtype, np.complexfloating):
        raise SpectralError(f"{what}: dtype {array.dtype}; expected real numbers")
    if array.ndim != 3 or array.shape[0] == 0 or array.shape[1] == 0 or array.shape[2] == 0:
        raise SpectralError(f"{what}: shape {array.shape}; expected (height, width, channels)")
    if channels is not None and array.shape[2] != channels:
        raise SpectralError(f"{what}: shape {array.shape}; expected (height, width, {channels})")
    return array


# Values are checked in blocks of about this many bytes, so the check needs no full-size
# temporaries (a 3840×2160, 1 nm cube is 10 GB; its boolean mask alone would be 2.5 GB).
CHECK_BLOCK_BYTES = 1 << 25


def check_values(array: NDArray, what: str, half: bool) -> None:
    """Raise unless ``array`` is finite and within the range of the EXR's floats: float16
    with ``half`` (±:data:`HALF_MAX`), float32 otherwise (±:data:`FLOAT32_MAX`).

    The message gives the count of bad values and the first bad pixel (row, column) of an
    image. Checked block by block along the first axis (no full-size temporaries)."""
    array = np.asarray(array)
    if array.ndim == 0:
        array = array.reshape(1)
    row_bytes = max(1, array[:1].nbytes)
    rows = max(1, CHECK_BLOCK_BYTES // row_bytes)
    limit = HALF_MAX if half else FLOAT32_MAX
    # Only types wider than the EXR's float can exceed its range.
    wide = np.issubdtype(array.dtype, np.floating) and np.finfo(array.dtype).max > limit
    ranged = half or wide
    bad = beyond = 0
    first = None
    peak = 0.0
    for r0 in range(0, array.shape[0], rows):
        block = array[r0 : r0 + rows]
        finite = np.isfinite(block)
        if not finite.all():
            bad += int(finite.size - np.count_nonzero(finite))
            if first is None:
                first = np.unravel_index(int(np.argmin(finite)), finite.shape)
                first = (first[0] + r0, *first[1:])
        elif ranged and block.size:
            top = max(float(block.max()), -float(block.min()))
            if top > limit:
                beyond += int(np.count_nonzero(np.abs(block) > limit))
                peak = max(peak, top)
    if bad:
        where = f" (first at row {first[0]}, column {first[1]})" if array.ndim >= 3 else ""
        raise SpectralError(f"{what}: {bad} NaN or infinite values{where}; expected finite values")
    if beyond and half:
        raise SpectralError(
            f"{what}: {beyond} values, up to {peak:g}, exceed the half-float range "
            f"(±{HALF_MAX:g}); expected smaller values, or write float32 (half=False)"
        )
    if beyond:
        raise SpectralError(
            f"{what}: {beyond} values, up to {peak:g}, exceed the float32 range "
            f"(±{FLOAT32_MAX:.6g}, the largest finite magnitude an EXR's float holds); "
            "expected smaller values"
        )


def _channel(values: NDArray, dtype) -> NDArray:
    # The bindings ignore strides: every channel must be a C-contiguous array of its own.
    # Values beyond the type's range become infinite here, and _write refuses them.
    with np.errstate(over="ignore"):
        return np.ascontiguousarray(values, dtype=dtype)


def check_cast(target: Path, channels: Mapping[str, NDArray]) -> None:
    """Raise unless every value of the cast ``channels`` (name → float32 or float16 plane;
    an (H, W, k) array under a name of k letters is the k channels named by its letters,
    as the bindings write it) is finite: the one check every EXR written passes, after the
    cast, before anything is written."""
    planes = {}
    for name, plane in channels.items():
        if plane.ndim == 3 and plane.shape[2] == len(name) > 1:
            planes.update((letter, plane[..., i]) for i, letter in enumerate(name))
        else:
            planes[name] = plane
    for name, plane in planes.items():
        finite = np.isfinite(plane)
        if finite.all():
            continue
        bad = int(plane.size - np.count_nonzero(finite))
        kind = np.dtype(plane.dtype).name
        raise SpectralError(
            f"{target}: channel {name!r}: {bad} of its {plane.size} values are not finite "
            f"as {kind} (beyond ±{float(np.finfo(plane.dtype).max):.6g}, the largest "
            f"finite magnitude {kind} holds); expected smaller values, nothing written"
        )


def _compression(target: Path, compression: str):
    import OpenEXR

    key = str(compression).lower()
    if key.endswith("_compression"):
        key = key[: -len("_compression")]
    if key in LOSSY_COMPRESSIONS:
        raise SpectralError(
            f"{target}: compression {compression!r} is lossy; expected a lossless one "
            f"({', '.join(sorted(set(LOSSLESS_COMPRESSIONS) - {'no'}))})"
        )
    if key not in LOSSLESS_COMPRESSIONS:
        raise SpectralError(
            f"{target}: unknown compression {compression!r}"
            f"{suggest(key, LOSSLESS_COMPRESSIONS)}; expected one of "
            f"{', '.join(sorted(set(LOSSLESS_COMPRESSIONS) - {'no'}))}"
        )
    return getattr(OpenEXR, LOSSLESS_COMPRESSIONS[key])


def _chromaticities(space: ColourSpace) -> tuple[float, ...]:
    """Header chromaticities: they must describe how the stored values map to XYZ.

    For RGB spaces that is the space's primaries and white. XYZ has no primaries; OpenEXR's
    convention for XYZ data is X, Y, Z at (1, 0), (0, 1), (0, 0) with white (1/3, 1/3),
    which makes the implied RGB→XYZ matrix the identity (a D65 white would scale X and Z).
    """
    if space.primaries_xy is None:
        to_xyz = np.asarray(space.matrix_to_xyz, dtype=np.float64)
        xy = []
        for column in (*to_xyz.T, to_xyz @ np.ones(3)):
            total = float(column.sum())
            xy += [float(column[0] / total), float(column[1] / total)]
        return tuple(xy)
    return tuple(float(v) for v in space.chromaticities)


def _header(
    target: Path,
    space: ColourSpace | None,
    attributes: Mapping[str, str] | None,
    compression: str,
) -> dict[str, Any]:
    """The header of ``target``: compression, ``attributes`` and, for values of a colour
    ``space``, its chromaticities and name (None: values of no space, e.g. a raw)."""
    import OpenEXR

    if space is not None and not isinstance(space, ColourSpace):
        raise SpectralError(f"{target}: colour space {space!r}; expected a ColourSpace")
    if space is not None and space.encoded:
        raise SpectralError(
            f"{target}: colour space {space.name!r} is display-encoded; EXRs hold linear "
            "values, expected a linear space such as 'srgb-linear'"
        )
    header: dict[str, Any] = {
        "compression": _compression(target, compression),
        "type": OpenEXR.scanlineimage,
    }
    for name, value in (attributes or {}).items():
        if not isinstance(name, str) or not name:
            raise SpectralError(f"{target}: attribute name {name!r}; expected a non-empty str")
        if name in RESERVED_ATTRIBUTES:
            raise SpectralError(
                f"{target}: attribute {name!r} is set by the writer; expected another name"
            )
        if isinstance(value, np.generic):
            value = value.item()
        if isinstance(value, bool) or not isinstance(value, str | int | float):
            raise SpectralError(
                f"{target}: attribute {name!r} = {value!r}; expected a str (or int, float)"
            )
        if isinstance(value, float) and not math.isfinite(value):
            raise SpectralError(f"{target}: attribute {name!r} = {value}; expected a finite number")
        header[name] = value
    if space is not None:
        header["chromaticities"] = _chromaticities(space)
        header["colourSpace"] = str(space.name)
    return header


@cache
def _compress_on_every_core(OpenEXR) -> None:
    """OpenEXR compresses blocks of scanlines on its thread pool, which is empty unless
    set (0: the calling thread does everything). One thread per usable core writes a 1 nm
    spectral cube ~1.4× faster on two loaded cores; a pool the caller sized is kept."""
    if OpenEXR.global_thread_count() == 0:
        from ..backend import usable_cores

        OpenEXR.set_global_thread_count(usable_cores())


def _write(
    target: Path,
    OpenEXR,
    header: dict[str, Any],
    channels: dict[str, NDArray],
    progress: bool | None = False,
    ids: _IdPart | None = None,
) -> None:
    """Write the image's ``header`` and ``channels`` to ``target``, atomically; with
    ``ids``, as a two-part file (the image's part first, then the ids')."""
    from ..progress import ByteCounter

    check_cast(target, channels)
    _compress_on_every_core(OpenEXR)
    with atomic_output(target) as tmp:
        try:
            # The constructor replaces the dict's values with Channel objects: give it a copy.
            if ids is None:
                exr = OpenEXR.File(dict(header), dict(channels))
            else:
                exr = OpenEXR.File(
                    [
                        OpenEXR.Part(dict(header), dict(channels), IMAGE_PART),
                        OpenEXR.Part(dict(ids.header), dict(ids.channels), OBJECT_ID_PART),
                    ]
                )
            if progress is False:
                exr.write(str(tmp))
            else:  # through a stream that counts the bytes on a bar (same file, same speed)
                with open(tmp, "wb") as stream:
                    counter = ByteCounter(stream, progress, f"writing {target.name}")
                    try:
                        exr.write(counter)
                    finally:
                        counter.close()
        except (RuntimeError, TypeError, ValueError) as exc:
            # OpenEXR names the file it was given: the temporary, which the user never sees.
            reason = str(exc).replace(str(tmp), str(target)).replace(tmp.name, target.name)
            raise SpectralError(f"{target}: cannot write EXR ({reason})") from exc


# --- reading ------------------------------------------------------------------------------


def parse_band_name(name: str) -> tuple[str, float] | None:
    """(component, wavelength in nm) of a spectral channel name, or None.

    Accepts any number of decimals (``S0.550,000000nm``, ``S0.550,0nm``, ``S0.550nm``), a
    point instead of the comma, SI prefixes (``S0.0,55um``) and frequencies (``…THz``),
    for the emissive ``S0`` and reflective ``T`` components.
    """
    match = _BAND.match(name)
    if match is None:
        return None
    # Decimal arithmetic so that "0,55um" and "550nm" give exactly the same float.
    value = Decimal(match["number"].replace(",", "."))
    if match["unit"] == "m":
        nm = float(value.scaleb(_PREFIX[match["prefix"]] + 9))
    else:
        hertz = float(value.scaleb(_PREFIX[match["prefix"]]))
        if hertz == 0:
            return None
        nm = _LIGHT_SPEED / hertz * 1e9
    if not math.isfinite(nm) or nm <= 0:
        return None
    return match["component"], nm


def read_exr(path: str | Path) -> ExrImage:
    """
    Read an RGB or spectral EXR written by this module or another tool.

    Bands are ordered by parsed wavelength (EXR stores channels sorted by name, so
    ``S0.1000,0nm`` comes before ``S0.400,0nm``). Emissive ``S0`` bands are read; a file
    with only reflective ``T`` bands gives those. Polarised components S1–S3 are ignored.

    Parameters
    ----------
    path : str or pathlib.Path
        The EXR file.

    Returns
    -------
    ExrImage
        The RGB channels, spectral bands and their wavelengths, header attributes,
        chromaticities and object ids, each None where the file has none.

    Raises
    ------
    SpectralError
        If the file is missing or not a readable EXR, or its channels or attributes are
        malformed.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> import numpy as np
    >>> import spectral as sp
    >>> space = sp.colour_space("srgb-linear")
    >>> image = np.full((6, 8, 3), 0.18, dtype=np.float32)  # grey, a brick on the right
    >>> image[:, 4:] = (0.5, 0.2, 0.1)
    >>> ids = np.full((6, 8), -1, dtype=np.int32)
    >>> ids[:, 4:] = 0
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     path = Path(folder) / "brick.exr"
    ...     sp.write_rgb_exr(path, image, space, object_id=ids, object_names=["brick"])
    ...     exr = sp.read_exr(path)
    >>> exr.rgb[0, 5].astype(float).round(3).tolist(), exr.rgb.dtype
    ([0.5, 0.2, 0.1], dtype('float32'))
    >>> exr.object_id[0].tolist(), exr.object_names
    ([-1, -1, -1, -1, 0, 0, 0, 0], ('brick',))
    """
    source = Path(path)
    channels, attributes = _open_exr(source)
    rgb = None
    if all(c in channels for c in "RGB"):
        rgb = np.stack([_float32(channels[c]) for c in "RGB"], axis=-1)

    bands: dict[str, list[tuple[float, str]]] = {"S0": [], "T": []}
    for name in channels:
        parsed = parse_band_name(name)
        if parsed is not None:
            bands[parsed[0]].append((parsed[1], name))
    found = sorted(bands["S0"] or bands["T"])
    spectra = wavelengths = None
    if found:
        wl = np.array([w for w, _ in found], dtype=np.float64)
        if np.any(np.diff(wl) <= 0):
            raise SpectralError(f"{source}: two spectral channels have the same wavelength")
        wavelengths = wl
        spectra = np.empty((*channels[found[0][1]].shape, len(found)), dtype=np.float32)
        for i, (_, name) in enumerate(found):
            spectra[..., i] = channels[name]

    if rgb is None and spectra is None:
        raise SpectralError(
            f"{source}: channels {', '.join(sorted(channels)) or '(none)'}; expected R, G, B "
            "or spectral channels named like S0.550,000000nm"
        )
    chroma = attributes.get("chromaticities")
    chromaticities = None
    if chroma is not None:
        numbers = isinstance(chroma, tuple) and len(chroma) == 8
        if not numbers or not all(isinstance(v, int | float) for v in chroma):
            raise SpectralError(
                f"{source}: attribute 'chromaticities' = {str(chroma)[:60]!r}; expected 8 "
                "numbers (rx, ry, gx, gy, bx, by, wx, wy)"
            )
        chromaticities = tuple(float(v) for v in chroma)
    object_id = None
    if OBJECT_ID_CHANNEL in channels:
        ids = channels[OBJECT_ID_CHANNEL]
        shape = (rgb if rgb is not None else spectra).shape[:2]
        if ids.shape != shape:  # the ids' own part may declare another data window
            raise SpectralError(
                f"{source}: object ids are {ids.shape[1]}x{ids.shape[0]} but the image is "
                f"{shape[1]}x{shape[0]}; expected the same size"
            )
        object_id = np.rint(ids).astype(np.int32)
    try:
        object_names = tuple(json.loads(attributes.get(OBJECT_NAMES_ATTRIBUTE, "[]")))
    except (TypeError, ValueError):
        object_names = ()
    return ExrImage(rgb, spectra, wavelengths, attributes, chromaticities, object_id, object_names)


def _check_declared_size(source: Path, headers: Sequence[dict[str, Any]]) -> None:
    """Refuse, before any pixel is read, an EXR whose declared size (over its parts'
    ``headers``) cannot fit in memory (its pixels as float32 plus the float32 copies
    :func:`read_exr` makes)."""
    from ..memory import require_memory

    sizes = []
    for header in headers:
        try:
            corners = header["dataWindow"]
            (x0, y0), (x1, y1) = (tuple(int(v) for v in corner) for corner in corners)
            count = len(header["channels"])
        except (KeyError, TypeError, ValueError) as exc:
            raise SpectralError(
                f"{source}: cannot read EXR (no usable dataWindow: {exc})"
            ) from None
        width, height = x1 - x0 + 1, y1 - y0 + 1
        if width < 1 or height < 1:
            raise SpectralError(f"{source}: EXR data window {width}x{height}; expected pixels")
        sizes.append((width, height, count))
    need = sum(2 * width * height * max(count, 1) * 4 for width, height, count in sizes)
    width, height, _ = sizes[0]
    count = sum(c for _, _, c in sizes)
    require_memory(
        need, f"{source}: reading a {width}x{height} EXR of {count} channels", "is it corrupt?"
    )


def _float32(pixels: NDArray) -> NDArray[np.float32]:
    return np.asarray(pixels, dtype=np.float32)


def _python_value(name: str, value: Any) -> Any:
    if isinstance(value, str | bool | int | float) or value is None:
        return value
    if isinstance(value, np.ndarray):
        return tuple(_python_value(name, v) for v in value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, list | tuple):
        return tuple(_python_value(name, v) for v in value)
    enum_name = getattr(value, "name", None)
    if isinstance(enum_name, str) and hasattr(value, "value"):
        if name == "compression" and enum_name.endswith("_COMPRESSION"):
            short = enum_name[: -len("_COMPRESSION")].lower()
            return "none" if short == "no" else short
        return enum_name
    return str(value)


__all__ = [
    "EMISSIVE_UNITS",
    "SPECTRAL_LAYOUT_VERSION",
    "ExrImage",
    "band_name",
    "band_names",
    "bispectral_band_name",
    "bispectral_channel_count",
    "bispectral_exr_bytes",
    "parse_band_name",
    "read_exr",
    "read_exr_channels",
    "spectral_exr_bytes",
    "write_bispectral_exr",
    "write_channels_exr",
    "write_rgb_exr",
    "write_spectral_exr",
]
