"""The ``spectral`` command line."""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

from ..errors import SpectralError
from ..io.files import OutputSet, ReplacesInput, Terminated, json_text, signals_raise
from ..progress import default as progress_default

EXIT_BAD_INPUT = 2


def _resolution(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
        if w < 1 or h < 1:
            raise ValueError
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected WIDTHxHEIGHT, e.g. 640x480") from None
    return w, h


def _whole_number(text: str) -> int | str:
    """``text`` as an int when it is one ("16", "1e3" is not), else unchanged, for a check
    that names the option."""
    try:
        return int(text.strip())
    except ValueError:
        return text


def _grid(text: str, colour: bool = True):
    """``--grid START:STOP:STEP``; with ``colour``, checked against the observers' data (both
    observers span the same range) so that the message names the option."""
    from ..colorimetry.observer import check_grid
    from ..spectra.spectrum import WavelengthGrid

    try:
        grid = WavelengthGrid.parse(text)
    except SpectralError as exc:
        raise SpectralError(f"--grid {text}: {exc}") from None
    if colour:
        check_grid(grid, where=f"--grid {text}")
    return grid


def _object_names(text: str) -> list[str]:
    names = [n.strip() for n in text.split(",")]
    if not all(names):
        raise argparse.ArgumentTypeError(f"{text!r}: expected comma-separated object names")
    return names


def _object_options(parser: argparse.ArgumentParser) -> None:
    """--objects and --exclude: which objects' pixels the ΔE statistics cover."""
    parser.add_argument(
        "--objects",
        type=_object_names,
        action="extend",
        metavar="NAME,...",
        help="ΔE statistics over these objects only (a label such as 'sphere 2 (dark skin)', "
        "its material 'dark skin', or 'sphere 2'; 'all' for every object); default every "
        "object but infinite planes (kind plane, e.g. a floor: they count as background, "
        "listed as rows marked '(left out)'); never the background",
    )
    parser.add_argument(
        "--exclude",
        type=_object_names,
        action="extend",
        metavar="NAME",
        help="leave these objects out of the ΔE statistics (repeatable, or comma-separated)",
    )


def _extrapolate_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--extrapolate",
        choices=("error", "hold", "zero"),
        default="error",
        help="where the grid leaves the spectrum's data: error (default), hold the end "
        "values, or zero",
    )


def _display_options(parser: argparse.ArgumentParser) -> None:
    """--exposure, --auto-exposure, --tone, --adapt-to, --cat and --vmax (PNGs only)."""
    group = parser.add_argument_group(
        "display", "how PNG previews and figures show the linear values (EXRs stay exact)"
    )
    exposure = group.add_mutually_exclusive_group()
    exposure.add_argument(
        "--exposure",
        type=float,
        metavar="EV",
        help="scale by 2**EV before display (default: the scene's [camera] exposure, or 0)",
    )
    # A flag, not an optional value: `--auto-exposure SCENE` must not read SCENE as P.
    exposure.add_argument(
        "--auto-exposure",
        action="store_true",
        help="choose the exposure so the --percentile P of luminance Y over object pixels "
        "(all pixels without object ids) shows at 1; prints the EV",
    )
    group.add_argument(
        "--percentile",
        type=float,
        metavar="P",
        help="with --auto-exposure: the percentile of Y shown at 1 (default 99)",
    )
    group.add_argument(
        "--tone",
        default="clip",
        metavar="CURVE",
        help="clip (default: values in [0, 1] as they are, a brighter colour divided by its "
        "largest channel) or reinhard (each colour scaled by 1/(1 + Y)); both keep the hue "
        "and show out-of-gamut colours mixed with grey of their luminance",
    )
    group.add_argument(
        "--adapt-to",
        default="none",
        metavar="WHITE",
        help="show what a viewer adapted to WHITE sees: none (default), scene (the scene's "
        "lights; render and demo) or a light's spectrum name, e.g. cie:A",
    )
    group.add_argument(
        "--cat",
        default="bradford",
        metavar="TRANSFORM",
        help="chromatic adaptation transform for --adapt-to: von-kries, bradford (default) "
        "or cat16 (colour-science, complete adaptation)",
    )
    group.add_argument(
        "--vmax",
        type=float,
        metavar="DE",
        help="top of the difference map's colour bar (default: 10 for ΔE, the map's "
        "maximum for RMSE)",
    )


def _display(args):
    """The DisplayOptions of --exposure, --auto-exposure, --tone, --adapt-to, --cat, --vmax."""
    from ..io.png import DisplayOptions
    from ..scene.camera import check_exposure

    if args.exposure is not None:
        check_exposure(args.exposure, "--exposure")
    if args.percentile is not None and not args.auto_exposure:
        raise SpectralError(f"--percentile {args.percentile:g}: goes with --auto-exposure")
    auto = (99.0 if args.percentile is None else args.percentile) if args.auto_exposure else None
    return DisplayOptions(args.exposure, auto, args.tone, args.adapt_to, args.cat, args.vmax)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="spectral",
        description="Spectral-to-RGB light simulator: per-wavelength Phong shading against "
        "the three-primary RGB model.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    demo = sub.add_parser(
        "demo",
        help="render the ColorChecker scene under D65 and F11 with both models and compare",
    )
    demo.add_argument(
        "--out",
        type=Path,
        default=Path("spectral-demo"),
        help="output folder (default: ./spectral-demo)",
    )
    demo.add_argument("--resolution", type=_resolution, help="WIDTHxHEIGHT (default 640x480)")
    demo.add_argument(
        "--vertices",
        type=int,
        metavar="N",
        help="run the vertex demo instead: N shaded vertices per patch",
    )
    demo.add_argument("--quiet", action="store_true", help="no progress bar")
    _object_options(demo)
    _display_options(demo)
    demo.set_defaults(func=cmd_demo)

    render = sub.add_parser("render", help="ray-cast a TOML scene with one or both models")
    render.add_argument(
        "scene",
        type=Path,
        help="TOML scene file (with [camera], [[objects]]), or the name of an example scene: "
        "colorchecker, metal_plastic, two_lights",
    )
    render.add_argument(
        "--out",
        type=Path,
        required=True,
        help="NAME.exr; with --model both, NAME.spectral-model.exr and NAME.rgb-model.exr",
    )
    render.add_argument(
        "--model",
        choices=("spectral", "rgb", "both"),
        default="spectral",
        help="per-wavelength (spectral, the default) or three-primary (rgb) Phong, or both "
        "and their ΔE 2000",
    )
    render.add_argument("--space", help="output space (default: the scene's, srgb-linear)")
    render.add_argument("--grid", type=str, help="override the scene grid, START:STOP:STEP")
    render.add_argument("--resolution", type=_resolution, help="override, WIDTHxHEIGHT")
    render.add_argument(
        "--samples",
        metavar="N",
        help="override [camera] samples: camera rays per pixel, 1 (the pixel centre, the "
        "default) to 1024, stratified and averaged (box filter); both models see the same",
    )
    render.add_argument(
        "--spectral-exr",
        type=Path,
        help="also write the image with one channel per wavelength (Fichet et al. 2021 "
        "layout), e.g. NAME.spectrum.exr",
    )
    render.add_argument(
        "--png", type=Path, help="PNG preview (with --model both: spectral | RGB | ΔE 2000 figure)"
    )
    render.add_argument("--half", action="store_true", help="half-float EXRs")
    render.add_argument(
        "--reference",
        action="store_true",
        help="spectral model per wavelength instead of the exact fast path",
    )
    render.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    _object_options(render)
    _display_options(render)
    render.set_defaults(func=cmd_render)

    compare = sub.add_parser("compare", help="colour difference of two renders (EXR)")
    compare.add_argument("a", type=Path, help="first render: RGB EXR or spectral EXR")
    compare.add_argument("b", type=Path, help="second render: RGB EXR or spectral EXR")
    compare.add_argument(
        "--out", type=Path, help="folder for difference.png, side_by_side.png and stats.json"
    )
    compare.add_argument(
        "--space",
        help="colour space of the comparison (default: the "
        "renders'); spectral EXRs are projected into it",
    )
    compare.add_argument(
        "--metric",
        choices=("de2000", "de76", "rmse"),
        default="de2000",
        help="ΔE 2000 (default) or ΔE 1976 in CIELAB under the space's white, or the RMSE "
        "of the linear values",
    )
    compare.add_argument(
        "--mask",
        type=Path,
        help="mask image (PNG/EXR): 0 is left out, each other value is a region with its own row",
    )
    compare.add_argument("--json", action="store_true", help="print the report as JSON")
    _object_options(compare)
    _display_options(compare)
    compare.set_defaults(func=cmd_compare)

    spectra = sub.add_parser("spectra", help="list, show and plot spectra")
    spectra_sub = spectra.add_subparsers(
        dest="spectra_command", required=True, metavar="SUBCOMMAND"
    )
    lst = spectra_sub.add_parser("list", help="list the available spectrum names")
    lst.set_defaults(func=cmd_spectra_list)
    show = spectra_sub.add_parser("show", help="print a spectrum's samples and colour")
    show.add_argument("name", help="a spectrum name, e.g. cie:D65, colorchecker:5, gold")
    show.add_argument("--grid", type=str, default="400:700:5", help="START:STOP:STEP in nm")
    show.add_argument(
        "--observer",
        default="cie1931",
        choices=("cie1931", "cie1964"),
        help="CIE 1931 2° (default) or CIE 1964 10° standard observer",
    )
    show.add_argument("--plot", type=Path, help="write a plot of the spectrum (PNG/SVG)")
    _extrapolate_option(show)
    show.set_defaults(func=cmd_spectra_show)

    light = sub.add_parser("light", help="radiant, photon and luminous flux of a light")
    light.add_argument("name", help="the light's spectrum, e.g. cie:A, led:450, mono:555")
    power = light.add_mutually_exclusive_group(required=True)
    power.add_argument(
        "--power",
        type=float,
        help="radiant power within the grid's range, W (what the table counts)",
    )
    power.add_argument(
        "--total-power",
        type=float,
        metavar="W",
        help="radiant power over the light's whole spectrum (its data's range; all "
        "wavelengths for a blackbody), W; the grid holds its share of it",
    )
    light.add_argument("--grid", type=str, default="400:700:5", help="START:STOP:STEP in nm")
    light.add_argument("--json", action="store_true", help="print one JSON object")
    _extrapolate_option(light)
    light.set_defaults(func=cmd_light)

    shade = sub.add_parser("shade", help="shade a vertex list with the Phong model")
    shade.add_argument(
        "vertices",
        type=Path,
        help="'x y z nx ny nz' text file, PLY or OBJ (normals from the faces when missing)",
    )
    shade.add_argument(
        "--out", type=Path, required=True, help="output .txt, .xyz, .csv ('x y z r g b') or .ply"
    )
    shade.add_argument(
        "--scene",
        type=Path,
        help="TOML scene (lights, materials, settings) or an example scene's name; default: "
        "a built-in one (a D65 directional light, a ColorChecker red plastic)",
    )
    shade.add_argument(
        "--material",
        help="material name in the scene (default: its first), or a spectrum name for a "
        "plastic of that diffuse colour",
    )
    shade.add_argument(
        "--model",
        choices=("spectral", "rgb"),
        default="spectral",
        help="per-wavelength (spectral, the default) or three-primary (rgb) Phong",
    )
    shade.add_argument(
        "--space", help="srgb-linear (default), srgb, xyz or a colour-science RGB colourspace name"
    )
    shade.add_argument(
        "--format",
        choices=("float", "8bit"),
        help="float (default for text) or 8bit 0–255 (default for .ply; "
        "implies --space srgb unless given)",
    )
    shade.add_argument("--grid", type=str, help="override the scene grid, START:STOP:STEP")
    shade.add_argument(
        "--reference",
        action="store_true",
        help="spectral model per wavelength instead of the exact fast path",
    )
    shade.add_argument(
        "--compare",
        action="store_true",
        help="shade with both models and add a per-vertex ΔE 2000 column",
    )
    shade.add_argument("--quiet", action="store_true", help="no progress bar")
    shade.set_defaults(func=cmd_shade)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        # SIGTERM and SIGHUP raise like SIGINT, so temporary outputs are removed.
        # Progress lines of work deep inside other calls (mesh loading): on a terminal.
        with signals_raise(), progress_default(False if getattr(args, "quiet", False) else None):
            return int(args.func(args) or 0)
    except SpectralError as exc:
        print(f"spectral: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BrokenPipeError:  # output piped into head & co.
        sys.stderr.close()
        return 0
    except OSError as exc:  # the file system refused (permissions, disk full, ...)
        print(f"spectral: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Terminated as exc:
        # A signal held back during the final renames arrives after them: the outputs are
        # then all there; before, none is.
        print(f"spectral: stopped by {exc}; no partial output left", file=sys.stderr)
        return 128 + exc.signum
    except KeyboardInterrupt:
        print("spectral: interrupted; no partial output left", file=sys.stderr)
        return 130


# --- spectra ------------------------------------------------------------------------------


def cmd_spectra_list(args) -> int:
    from ..spectra.library import available, shipped_dir

    for family, names in available().items():
        notes = {
            "shipped": f"  (metals: normal-incidence reflectance from {shipped_dir() / 'metals'})",
            "cie": "  (cie:F2 is colour-science's FL2)",
        }
        where = notes.get(family, "")
        print(f"{family}:{where}")
        for name in names:
            print(f"  {name}")
    print("a path to a CSV file: a header line, then wavelength_nm,value rows")
    return 0


def cmd_spectra_show(args) -> int:
    import numpy as np

    from ..colorimetry.projection import spectrum_to_xyz
    from ..colorimetry.spaces import colour_space, xyz_to_space
    from ..io.png import display_hex, far_outside_gamut
    from ..spectra.library import resolve
    from ..spectra.spectrum import Quantity

    grid = _grid(args.grid, colour=False)  # samples print on any grid; colour says why not
    outputs = OutputSet()
    if args.plot:
        outputs.file(args.plot, "--plot")
    with outputs:  # a spectrum file read here is an input: never the --plot it would replace
        spectrum = resolve(args.name, grid, extrapolate=args.extrapolate)
    if args.plot:
        from ..analysis.plots import check_figure_path, check_plottable

        check_figure_path(args.plot)
        check_plottable([spectrum])
    print(f"# {spectrum.name}: {spectrum.quantity.value}, {grid}")
    print("wavelength_nm,value")
    for w, v in zip(grid.wavelengths, spectrum.values, strict=True):
        print(f"{w:g},{v:.6g}")
    try:
        xyz = spectrum_to_xyz(spectrum, observer=args.observer)
    except SpectralError as exc:  # e.g. a relative emission with no luminance: no colour
        print(f"# no colour: {exc}")
        xyz = None
    if xyz is None or not xyz.sum() > 0:
        if xyz is not None:
            print(f"# XYZ ({args.observer}): {xyz[0]:.6g} {xyz[1]:.6g} {xyz[2]:.6g} (black)")
        if args.plot:
            from ..analysis.plots import plot_spectra

            plot_spectra([spectrum], args.plot)
            print(f"# plot written to {args.plot}")
        return 0
    absolute = spectrum.quantity in (Quantity.ENERGY, Quantity.PHOTON)
    relative = xyz / xyz[1] if absolute and xyz[1] > 0 else xyz
    srgb = xyz_to_space(relative, "srgb")
    xy = xyz[:2] / xyz.sum()
    basis = {
        Quantity.REFLECTANCE: "under CIE D65, perfect white Y = 1",
        Quantity.ENERGY: "absolute, K_m = 683 lm/W",
        Quantity.RELATIVE: "relative, Y = 1",
        Quantity.PHOTON: "absolute, K_m = 683 lm/W",
    }[spectrum.quantity]
    print(f"# XYZ ({args.observer}, {basis}): {xyz[0]:.6g} {xyz[1]:.6g} {xyz[2]:.6g}")
    print(f"# xy: {xy[0]:.5f} {xy[1]:.5f}")
    # The swatch is the colour as previews show it: hue kept when out of gamut or range.
    linear_srgb = colour_space("srgb-linear")
    linear = xyz_to_space(relative, linear_srgb)
    hex_colour = display_hex(linear, linear_srgb)
    print(f"# sRGB (encoded, Y = 1 scale): {srgb[0]:.4f} {srgb[1]:.4f} {srgb[2]:.4f} {hex_colour}")
    if far_outside_gamut(linear, linear_srgb):
        lowest = int(np.argmin(linear))
        share = linear[lowest] / max(float(relative[1]), 1e-300)
        print(
            f"# far outside the sRGB gamut: linear {'RGB'[lowest]} = {linear[lowest]:.4g} "
            f"({share:.0%} of the luminance); the swatch mixes in grey of the same "
            "luminance and scales by its largest channel (hue kept)"
        )
    if args.plot:
        from ..analysis.plots import plot_spectra

        swatch = [int(hex_colour[i : i + 2], 16) / 255.0 for i in (1, 3, 5)]
        plot_spectra([spectrum], args.plot, colours=[swatch], swatch_label=hex_colour)
        print(f"# plot written to {args.plot}")
    return 0


# --- light --------------------------------------------------------------------------------


def cmd_light(args) -> int:
    from ..analysis.photometry import full_range, light_budget, light_quality
    from ..spectra.library import resolve, source_data

    grid = _grid(args.grid, colour=False)  # V(λ) is 0 where the observer has no data
    spectrum = resolve(args.name, grid, role="emission", extrapolate=args.extrapolate)
    source = source_data(args.name)
    beyond = full_range(spectrum, source) if source is not None else None
    if args.total_power is not None:
        if not (math.isfinite(args.total_power) and args.total_power >= 0):
            raise SpectralError(
                f"--total-power {args.total_power!r}: expected a finite number of watts >= 0"
            )
        share = beyond.share_in_grid if beyond is not None else 1.0
        power = args.total_power * share
    else:
        power = args.power
    budget = light_budget(spectrum, power)
    if source is not None:
        quality = light_quality(source.spectrum, source.origin)
    else:
        quality = light_quality(spectrum, "the grid (no data beyond it)")
    if args.json:
        data = {
            "name": budget.name,
            "radiant_flux_w": budget.radiant_flux_w,
            "photon_flux_per_s": budget.photon_flux_per_s,
            "luminous_flux_lm": budget.luminous_flux_lm,
            "luminous_efficacy_lm_per_w": budget.luminous_efficacy_lm_per_w,
            "mean_photon_energy_j": budget.mean_photon_energy_j,
            "mean_photon_energy_ev": budget.mean_photon_energy_ev,
            "range_nm": list(budget.range_nm),
            "full_range": beyond.as_dict(power) if beyond is not None else None,
            "light_quality": quality.as_dict(),
            "bands": [b.__dict__ for b in budget.bands],
        }
        print(json_text(data, f"light {args.name}"))
        return 0
    lo, hi = budget.range_nm
    print(
        f"{budget.name}: {power:g} W within {lo:g}–{hi:g} nm (grid {grid}; sums Σ·Δλ "
        "over the grid samples, as CIE 15)"
    )
    print(f"  radiant flux        {budget.radiant_flux_w:.6g} W")
    print(f"  photon flux         {budget.photon_flux_per_s:.6e} photons/s")
    print(f"  luminous flux       {budget.luminous_flux_lm:.6g} lm")
    print(f"  luminous efficacy   {budget.luminous_efficacy_lm_per_w:.6g} lm/W")
    print(
        f"  mean photon energy  {budget.mean_photon_energy_j:.6e} J "
        f"({budget.mean_photon_energy_ev:.4f} eV)"
    )
    if beyond is not None:
        print(
            f"  full range          {beyond.radiant_flux_w(power):.6g} W over "
            f"{beyond.description}; {beyond.share_in_grid:.2%} of it within the grid"
        )
    else:
        print("  full range          the grid holds all of it (no data beyond the grid)")
    _print_light_quality(quality)
    print("  band (nm)      W            photons/s      lm")
    for b in budget.bands:
        print(
            f"  {b.start_nm:4g}–{b.stop_nm:<4g}  {b.radiant_flux_w:11.5g}  "
            f"{b.photon_flux_per_s:13.5e}  {b.luminous_flux_lm:10.5g}"
        )
    return 0


def _print_light_quality(quality) -> None:
    print(
        f"  light quality (colour-science) from {quality.source}; CCT, Duv, Ra, R9 on "
        "360–830 nm (end values held), TM-30 on 380–780 nm (zeros beyond the data)"
    )
    rows = (
        ("CCT (Ohno 2013)", "cct_k", 0, " K"),
        ("Duv", "duv", 4, ""),
        ("CIE 13.3 Ra", "cri_ra", 1, ""),
        ("CIE 13.3 R9", "cri_r9", 1, ""),
        ("TM-30-18 Rf", "tm30_rf", 1, ""),
        ("TM-30-18 Rg", "tm30_rg", 1, ""),
    )
    missing: dict[str, list[str]] = {}
    for label, key, decimals, unit in rows:
        value = getattr(quality, key)
        if value is None:
            missing.setdefault(quality.notes[key], []).append(label)
        else:
            value = round(value, decimals) or 0.0  # no "-0.0000"
            print(f"    {label:<17} {value:.{decimals}f}{unit}")
    for reason, labels in missing.items():
        print(f"    {', '.join(labels)}: undefined ({reason})")


# --- shade --------------------------------------------------------------------------------


def _scene_for(args):
    from ..scene.loader import default_scene, load_scene
    from ..spectra.spectrum import DEFAULT_GRID

    grid = _grid(args.grid) if args.grid else None
    if args.scene:
        return load_scene(args.scene, grid=grid)
    return default_scene(grid or DEFAULT_GRID)


def _pick_material(scene, name: str | None) -> int:
    """Index of the material to use for every vertex (adds one for a spectrum name)."""
    if name is None:
        if not scene.materials:
            raise SpectralError(f"{scene.source}: the scene has no [[materials]]")
        if len(scene.materials) > 1:  # say which, rather than silently take the first
            names = ", ".join(repr(m.name) for m in scene.materials)
            print(
                f"material {scene.materials[0].name!r}: the first of {len(scene.materials)} "
                f"in {scene.source} ({names}; --material NAME picks another)"
            )
        return 0
    return scene.material_index(name)


def cmd_shade(args) -> int:
    import numpy as np

    from ..analysis.compare import DeltaEStats
    from ..colorimetry.difference import delta_e
    from ..io.vertices import check_vertex_output, read_vertex_data, write_vertices
    from ..memory import VERTEX_BYTES, require_memory
    from ..progress import Stages
    from ..renderer.phong import SurfacePoints, geometric_factors, shade

    outputs = OutputSet([(args.vertices, "vertex file"), (args.scene, "--scene")])
    outputs.file(check_vertex_output(args.out), "--out")
    eight_bit = args.format == "8bit" or (args.format is None and args.out.suffix.lower() == ".ply")

    progress = False if args.quiet else None
    names = ["reading", "shading", *(["ΔE 2000"] if args.compare else []), "writing"]
    # Within the set, every file read (scene, spectrum CSVs, meshes) is one of its inputs,
    # refused if it is the output.
    with outputs, Stages(names, progress, "shade") as stages:
        scene = _material_scene(_scene_for(args), args.material)
        projection = scene.projection(args.space or ("srgb" if eight_bit else None))
        vertices = read_vertex_data(args.vertices)
        positions, normals = vertices.positions, vertices.normals
        require_memory(
            len(normals) * VERTEX_BYTES,
            f"{args.vertices}: shading {len(normals)} vertices",
            "shade fewer vertices at a time (split the file)",
        )
        stages.next()
        material = np.full(len(normals), _pick_material(scene, args.material), dtype=np.intp)
        points = SurfacePoints(positions, normals, material)
        factors = geometric_factors(points, scene)
        path = "reference" if args.reference else "fast"
        linear = shade(points, scene, args.model, path, projection, factors)
        extra = {}
        stats = None
        if args.compare:
            other_model = "rgb" if args.model == "spectral" else "spectral"
            other = shade(points, scene, other_model, path, projection, factors)
            stages.next()
            de = delta_e(linear, other, projection.space, progress=progress)
            extra["delta_e2000"] = de
            stats = DeltaEStats.of(de)
        stages.next()
        colours = projection.space.encode(linear)
        # A PLY output keeps a mesh input's faces and normals: it opens as a coloured mesh.
        write_vertices(
            args.out, positions, colours, extra, eight_bit, normals, vertices.faces, progress
        )
    if vertices.ignored:  # a mesh exporter often leaves them; OBJ and PLY alike
        n = vertices.ignored
        print(
            f"note: {args.vertices}: {n} {'vertex' if n == 1 else 'vertices'} in no face ignored",
            file=sys.stderr,
        )
    if not args.scene and not args.quiet:
        from ..scene.loader import default_scene_text

        print(f"built-in scene (no --scene): {default_scene_text(scene.grid)}")
    if stats is not None:
        print(f"ΔE 2000 spectral vs RGB over {stats.count} vertices: {stats.line()}")
    count = f"{len(normals)} {'vertex' if len(normals) == 1 else 'vertices'}"
    print(
        f"wrote {count} ({args.model} model, {projection.space.name}, "
        f"{'8-bit' if eight_bit else 'float'}) to {args.out}"
    )
    return 0


def _material_scene(scene, name: str | None):
    """The scene, with a plastic material added when ``name`` is a spectrum, not a material."""
    if name is None or any(m.name == name for m in scene.materials):
        return scene
    from ..scene.loader import spectrum_material
    from ..spectra.library import resolve

    try:
        resolve(name, scene.grid, role="reflectance")
    except ReplacesInput:
        raise
    except SpectralError as exc:
        from ..errors import suggest

        names = ", ".join(repr(m.name) for m in scene.materials) or "none"
        close = suggest(name, [m.name for m in scene.materials])
        raise SpectralError(
            f"--material {name!r}{close}: not a material of {scene.source} ({names}) and not a "
            f"reflectance spectrum: {exc}"
        ) from None
    return scene.with_materials((*scene.materials, spectrum_material(scene, name)))


# --- compare ------------------------------------------------------------------------------


def cmd_compare(args) -> int:
    from ..analysis.compare import METRIC_LABELS, REPORT_FILES, compare_renders, object_table

    display = _display(args)
    outputs = OutputSet(
        [(args.a, "first render"), (args.b, "second render"), (args.mask, "--mask")]
    )
    if args.out:
        outputs.folder(args.out, "--out")
        for name in REPORT_FILES:
            outputs.file(args.out / name, "--out")
    with outputs:
        report = compare_renders(
            args.a,
            args.b,
            args.out,
            args.space,
            args.metric,
            args.mask,
            objects=args.objects,
            exclude=args.exclude,
            display=display,
        )
    if args.json:
        print(json_text(report, f"compare {args.a} {args.b}"))
        return 0
    s = report["stats"]
    w, h = report["size"]
    label = METRIC_LABELS[args.metric]
    print(
        f"{label} of {args.b} against {args.a}: {w}x{h}, {report['space']}, "
        f"over {report['statistics_over']}"
    )
    print(
        f"  mean {s['mean']:.3f}  median {s['median']:.3f}  p95 {s['p95']:.3f}  max {s['max']:.3f}"
    )
    print(
        f"  share above 1: {s['share_above_1']:.1%}  above 2: {s['share_above_2']:.1%}  "
        f"above 5: {s['share_above_5']:.1%}"
    )
    if report["delta_e_scale_rule"]:  # both renders are physical-flavour radiance
        print(f"  {report['delta_e_scale_rule']}")
    if report["regions"]:
        where = "stats.json" if args.out else "--json"
        what = "region" if args.mask else "object"
        for line in object_table({"": report["regions"]}, more=f"all rows: {where}", what=what):
            print(line)
    outside = report["far_outside_gamut"]
    if any(outside.values()):
        print(
            f"note: pixels far outside the {report['space']} gamut (a channel below −5 % of the "
            f"luminance): {outside['a']:.1%} of {args.a}, {outside['b']:.1%} of {args.b}; "
            "the figures mix them with grey of their luminance"
        )
    if args.out:
        print(f"figures: {report['display']}")
        print(f"wrote {args.out}/{', '.join(REPORT_FILES)}")
    return 0


# --- demo ---------------------------------------------------------------------------------


def cmd_demo(args) -> int:
    from ..demo import image_demo, vertex_demo

    started = time.perf_counter()
    if args.vertices is not None and args.vertices < 1:
        raise SpectralError(f"--vertices {args.vertices}: expected at least 1 vertex per patch")
    if args.vertices is not None and (args.objects or args.exclude):
        raise SpectralError("--objects/--exclude choose objects of the image demo, not --vertices")
    # One output set: every file appears at the end, or none (and no empty folder).
    with OutputSet() as outputs:
        outputs.folder(args.out, "--out")
        if args.vertices is not None:
            vertex_demo(out_dir=args.out, vertices_per_patch=args.vertices)
        else:
            image_demo(
                args.out,
                args.resolution,
                progress=False if args.quiet else None,
                objects=args.objects,
                exclude=args.exclude,
                display=_display(args),
            )
    print(f"demo finished in {time.perf_counter() - started:.1f} s")
    return 0


# --- render -------------------------------------------------------------------------------


def _check_render_memory(args, camera, bands: int, models: tuple[str, ...]) -> None:
    """Say what a large render needs before it starts; refuse one that cannot fit, naming
    the options that make it smaller."""
    from ..memory import NOTE_BYTES, format_bytes, render_memory, require_memory

    w, h = camera.width_px, camera.height_px
    keep = args.spectral_exr is not None
    need = render_memory(
        w,
        h,
        bands,
        models,
        keep,
        args.reference,
        args.half,
        args.png is not None,
        camera.samples,
    )
    what = f"--resolution {w}x{h} with --model {args.model}"
    if keep:
        what += f" and --spectral-exr ({bands} bands)"
    hints = ["a smaller --resolution"]
    if keep:
        hints += ["a coarser --grid step", "no --spectral-exr"]
    if len(models) > 1:
        hints.append("--model spectral or rgb")
    elif args.png is not None:
        hints.append("no --png")
    hint = ", ".join(hints[:-1]) + " or " + hints[-1] if len(hints) > 1 else hints[0]
    require_memory(need.peak, what, f"use {hint}")
    if need.peak > NOTE_BYTES and not args.quiet:
        print(f"note: {what} needs about {format_bytes(need.peak)} of memory", file=sys.stderr)


def cmd_render(args) -> int:
    from ..colorimetry.adaptation import light_white
    from ..colorimetry.spaces import colour_space
    from ..io.image import declare_render_outputs, preview_notes, save_render
    from ..renderer.direct import render
    from ..scene.loader import load_scene

    display = _display(args)
    models = ("spectral", "rgb") if args.model == "both" else (args.model,)
    if (args.objects or args.exclude) and args.model != "both":
        raise SpectralError("--objects/--exclude choose the ΔE statistics of --model both")
    outputs = OutputSet([(args.scene, "scene")])
    declare_render_outputs(outputs, args.out, models, args.spectral_exr, args.png)
    # Within the set, every file read (scene, spectrum CSVs, meshes) is one of its inputs,
    # refused if it is an output.
    with outputs:
        scene = load_scene(args.scene, grid=_grid(args.grid) if args.grid else None)
        if scene.camera is None:
            raise SpectralError(f"{args.scene}: a render needs a [camera] table")
        for note in scene.notes:  # warnings found at load: the render goes ahead
            print(f"note: {note}", file=sys.stderr)
        if args.objects or args.exclude:  # unknown names fail now, not after the render
            from ..analysis.compare import select_objects

            select_objects([obj.label for obj in scene.objects], args.objects, args.exclude)
        if display.adapt_to not in ("none", "scene"):  # a bad name fails before the render
            light_white(display.adapt_to, scene.grid, scene.settings.observer)
        camera = scene.camera.with_resolution(*args.resolution) if args.resolution else scene.camera
        if args.samples is not None:
            camera = camera.with_samples(_whole_number(args.samples), "--samples")
        space = args.space or scene.settings.space
        if colour_space(space).encoded:
            # EXRs hold linear values: an encoded space's EXR gets its linear form (the scene's
            # space = "srgb" too, which is right for shade's 8-bit outputs).
            print(f"note: EXRs are linear; writing {space} as srgb-linear", file=sys.stderr)
            space = "srgb-linear"
        path = "reference" if args.reference else "fast"
        progress = False if args.quiet else None
        _check_render_memory(args, camera, scene.grid.count, models)
        result = render(
            scene,
            models,
            path,
            space,
            keep_spectra=bool(args.spectral_exr),
            camera=camera,
            progress=progress,
        )
        saved = save_render(
            result,
            args.out,
            path,
            args.spectral_exr,
            args.png,
            args.half,
            display,
            progress,
            args.objects,
            args.exclude,
        )
    if not args.quiet:
        # The path is the spectral model's (the RGB model has only one); the whitted
        # integrator has its own (per band where paths meet mirrors or glass).
        how = f", {path} path" if "spectral" in models else ""
        if scene.settings.integrator == "whitted":
            how = f", whitted integrator, max_depth {scene.settings.max_depth}"
        print(
            f"rendered {camera.width_px}x{camera.height_px} ({', '.join(models)}"
            f"{how}, {scene.grid}) in {result.seconds:.2f} s"
        )
        if saved.delta_e is not None:
            _print_model_difference(
                saved.delta_e, result, args.objects, args.exclude, saved.delta_e_scale
            )
        for line in preview_notes(result, saved.display):
            print(line)
        if saved.display is not None:
            print(f"preview: {saved.display.describe()}")
            if saved.display.auto:
                print(saved.display.auto_line())
        for f in saved.files:
            print(f"wrote {f}")
    return 0


def _print_model_difference(de, result, objects, exclude, scale=None) -> None:
    """The ΔE 2000 summary of a two-model render: over the object pixels, worst objects;
    for a physical-flavour render, the scale it was computed on."""
    from ..analysis.compare import delta_e_scale_note, object_statistics, object_table

    if scale is not None:
        print(f"{delta_e_scale_note(scale)}; physical flavour: absolute radiance")

    names = [obj.label for obj in result.scene.objects]
    try:
        found = object_statistics(de, result.object_id, names, objects, exclude)
    except SpectralError as exc:  # nothing selected in view: the files are still good
        print(f"ΔE 2000 spectral vs RGB: none ({exc}; the background never counts)")
        return
    print(f"ΔE 2000 spectral vs RGB over {found.describe()}: {found.stats.line()}")
    for line in object_table({"": found.rows}, more="spectral compare of the two EXRs lists all"):
        print(line)


if __name__ == "__main__":
    sys.exit(main())
