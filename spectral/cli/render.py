"""``spectral render``: a TOML scene ray-cast with one or both models."""

from __future__ import annotations

import argparse
import contextlib
import sys
from collections.abc import Iterator
from pathlib import Path

from ..errors import SpectralError
from ..files import OutputSet
from ..shipped_data import example_scene_stems
from .options import (
    add_display_options,
    add_object_options,
    display_options,
    parse_grid,
    parse_resolution,
    parse_whole_number,
)


def add_parser(sub) -> None:
    """Add the ``render`` command to the subcommands ``sub``."""
    render = sub.add_parser("render", help="ray-cast a TOML scene with one or both models")
    render.add_argument(
        "scene",
        type=Path,
        help="TOML scene file (with [camera], [[objects]]), or the name of an example scene: "
        + ", ".join(example_scene_stems()),
    )
    render.add_argument(
        "--out",
        type=Path,
        required=True,
        help="NAME.exr; with several models (--model both, or a list), NAME.<model>-model.exr "
        "each (NAME.spectral-model.exr, NAME.rgb-model.exr, ...)",
    )
    render.add_argument(
        "--model",
        type=parse_models,
        default=("spectral",),
        metavar="MODEL[,MODEL...]",
        help="per-wavelength (spectral, the default) or three-primary Phong: rgb (a "
        "fluorescent surface by its diagonal), rgb-d65 (by its appearance under D65), "
        "rgb-reduced (by its reduced 3x3 matrix), prefiltered (path integrator); a comma "
        "list renders several on the same paths; both is spectral,rgb and their ΔE 2000",
    )
    render.add_argument(
        "--light",
        metavar="SPECTRUM",
        help="replace every [[lights]] spectrum by this one (a spectrum name or CSV, e.g. "
        "cie:A, led:365); the lights keep their kind, place and amount, area lights their "
        "emission",
    )
    render.add_argument("--space", help="output space (default: the scene's, srgb-linear)")
    render.add_argument("--grid", type=str, help="override the scene grid, START:STOP:STEP")
    render.add_argument("--resolution", type=parse_resolution, help="override, WIDTHxHEIGHT")
    render.add_argument(
        "--samples",
        metavar="N",
        help="override [camera] samples: camera rays per pixel, 1 (the pixel centre, the "
        "default) to 1024, stratified and averaged (box filter); both models see the same "
        "(the path integrator: paths per pixel)",
    )
    render.add_argument(
        "--seed",
        metavar="S",
        help="override [camera] seed: the random numbers of sub-pixel samples and paths "
        "(0 to 2**63 - 1)",
    )
    render.add_argument(
        "--sampler",
        metavar="NAME",
        help='override [settings] sampler (integrator = "path"): the paths\' random numbers, '
        "sobol (the default: padded Owen-scrambled Sobol points, stratified per pixel) or "
        "independent (plain Monte Carlo)",
    )
    render.add_argument(
        "--roulette-depth",
        metavar="N",
        help='override [settings] roulette_depth (integrator = "path"): the surface hit from '
        "which Russian roulette may end a path (1 to 1000; default 4)",
    )
    passes = render.add_argument_group(
        'progressive passes (integrator = "path")',
        "Any of these renders in passes (every pixel K more samples per pass); --samples is "
        "then the most samples per pixel (default 1024 with --time or --target-noise). The "
        "samples are jittered over the whole pixel, not stratified, so the image does not "
        "depend on how they are split into passes or where the passes run. The first Ctrl-C "
        "finishes the current pass, writes it and exits with status 130; a second aborts.",
    )
    passes.add_argument(
        "--time",
        metavar="SECONDS",
        help="stop after the pass that crosses this wall time (s)",
    )
    passes.add_argument(
        "--target-noise",
        metavar="FRACTION",
        help="stop after the pass whose noise estimate (relative standard error of each "
        "pixel's Y, 90th percentile over object pixels) is at most this, e.g. 0.02",
    )
    passes.add_argument(
        "--pass-samples",
        metavar="K",
        help="samples per pixel per pass (default: enough for a pass of about 1.5 s)",
    )
    passes.add_argument(
        "--write-passes",
        action="store_true",
        help="rewrite every output after each pass (each write complete, atomic): an "
        "interrupted or killed render leaves the last completed pass's files",
    )
    passes.add_argument(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        help="run the passes on this Dask distributed cluster (one pass per worker at once), "
        "merged by sample count: the same image as one process",
    )
    render.add_argument(
        "--spectral-exr",
        type=Path,
        help="also write the image with one channel per wavelength (Fichet et al. 2021 "
        "layout), e.g. NAME.spectrum.exr",
    )
    render.add_argument(
        "--bispectral-exr",
        type=Path,
        metavar="F.exr",
        help="also write each pixel's first hit's reradiation matrix (Fichet et al. 2021 "
        "reflective bispectral layout: the diagonal in T.<nm> channels, the fluorescence in "
        "T.<in nm>.<out nm> channels; 864 channels on 41 bands)",
    )
    render.add_argument(
        "--png", type=Path, help="PNG preview (with --model both: spectral | RGB | ΔE 2000 figure)"
    )
    render.add_argument(
        "--view",
        type=Path,
        metavar="PAGE.html",
        help="also write the comparison page of spectral view (one HTML file: A/B wipe, "
        "spectrum probe with --spectral-exr, ΔE 2000 map)",
    )
    render.add_argument("--half", action="store_true", help="half-float EXRs")
    render.add_argument(
        "--reference",
        action="store_true",
        help="spectral model per wavelength instead of the exact fast path",
    )
    camera = render.add_argument_group(
        "camera sensor",
        "With a [sensor] table or --sensor, the render also writes NAME.raw.exr (the raw in "
        "digital numbers), NAME.photons.exr (expected photo-electrons per channel and "
        "incident photons per pixel) and NAME.camera.exr (the camera pipeline's image, "
        "which spectral compare sets against the observer render); the noise's random "
        "numbers come from --noise-seed (default: --seed, [camera] seed).",
    )
    camera.add_argument(
        "--sensor",
        metavar="NAME",
        help="render through this camera's sensitivities (the cameras section of spectral "
        "spectra list names them): the scene's [sensor] with its curves replaced, or the "
        "camera with default parameters",
    )
    camera.add_argument(
        "--noise",
        choices=("on", "off"),
        help="shot, dark and read noise in the raw (on, the default), or the noise-free "
        "expectation (off; still clipped and quantised)",
    )
    camera.add_argument(
        "--noise-seed",
        metavar="S",
        help="seed of the raw's noise (default: the render's seed, --seed or [camera] seed), "
        "so one render can be developed with other noise",
    )
    camera.add_argument(
        "--radiance-scale",
        metavar="W",
        help="classic flavour: W·sr⁻¹·m⁻²·nm⁻¹ per unit of the scene's unitless radiance "
        "(overrides [sensor] radiance_scale; e.g. 0.01, as colorchecker_camera)",
    )
    camera.add_argument("--f-number", metavar="N", help="override [camera] f_number")
    camera.add_argument(
        "--exposure-time", metavar="SECONDS", help="override [camera] exposure_s (s)"
    )
    render.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    add_object_options(render)
    add_display_options(render)
    render.set_defaults(func=cmd_render)


def _check_render_memory(
    args, camera, bands: int, models: tuple[str, ...], sensor: bool = False
) -> None:
    """Say what a large render needs before it starts; refuse one that cannot fit, naming
    the options that make it smaller."""
    from ..memory import NOTE_BYTES, format_bytes, require_memory
    from ..renderer.render import render_memory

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
        sensor=sensor,
        bispectral=args.bispectral_exr is not None,
    )
    named = "both" if args.model == ("spectral", "rgb") else ",".join(args.model)
    what = f"--resolution {w}x{h} with --model {named}"
    if keep:
        what += f" and --spectral-exr ({bands} bands)"
    if args.bispectral_exr is not None:
        from ..io.exr import bispectral_channel_count

        what += f" and --bispectral-exr ({bispectral_channel_count(bands)} channels)"
    hints = ["a smaller --resolution"]
    if keep or args.bispectral_exr is not None:
        hints.append("a coarser --grid step")
    if keep:
        hints.append("no --spectral-exr")
    if args.bispectral_exr is not None:
        hints.append("no --bispectral-exr")
    if len(models) > 1:
        hints.append("--model spectral or rgb")
    elif args.png is not None:
        hints.append("no --png")
    hint = ", ".join(hints[:-1]) + " or " + hints[-1] if len(hints) > 1 else hints[0]
    require_memory(need.peak, what, f"use {hint}")
    if need.peak > NOTE_BYTES and not args.quiet:
        print(f"note: {what} needs about {format_bytes(need.peak)} of memory", file=sys.stderr)


def cmd_render(args) -> int:
    from ..colorimetry.spaces import colour_space
    from ..outputs import check_adapt_to, declare_render_outputs, preview_notes, save_render
    from ..renderer.render import integrator_name, render
    from ..scene.camera import MAX_SAMPLES
    from ..scene.loader import load_scene

    display = display_options(args)
    models = args.model
    if (args.objects or args.exclude) and not {"spectral", "rgb"} <= set(models):
        raise SpectralError("--objects/--exclude choose the ΔE statistics of --model both")
    outputs = OutputSet([(args.scene, "scene")])
    declare_render_outputs(
        outputs, args.out, models, args.spectral_exr, args.png, args.bispectral_exr, args.view
    )
    kept: dict = {}  # with --write-passes: the last pass whose files are in place
    # Within the set, every file read (scene, spectrum CSVs, meshes) is one of its inputs,
    # refused if it is an output.
    with _say_what_is_kept(kept), outputs:
        from ..spectra.spectrum import COMMAND_LINE_HOLD_HINT

        grid = parse_grid(args.grid) if args.grid else None
        try:
            scene = load_scene(args.scene, grid=grid)
        except SpectralError as exc:  # render has no --extrapolate: the scene's setting
            raise SpectralError(str(exc).replace(COMMAND_LINE_HOLD_HINT, "")) from None
        if args.light is not None:
            scene = _with_light(scene, args.light, args.scene, grid)
        if scene.camera is None:
            raise SpectralError(f"{args.scene}: a render needs a [camera] table")
        if args.reference and scene.settings.integrator != "direct":
            raise SpectralError(
                f"{args.scene}: --reference applies to the direct integrator; whitted/path "
                f"scenes carry every band already (this scene's integrator is "
                f'"{scene.settings.integrator}")'
            )
        for note in scene.notes:  # warnings found at load: the render goes ahead
            print(f"note: {note}", file=sys.stderr)
        if args.objects or args.exclude:  # unknown names fail now, not after the render
            from ..analysis.compare import select_objects

            select_objects([obj.label for obj in scene.objects], args.objects, args.exclude)
        check_adapt_to(display, scene)  # a bad name fails before the render
        camera = scene.camera
        if args.resolution:  # another aspect ratio widens the view: what the scene frames stays
            camera = camera.with_resolution(*args.resolution, keep_frame=True)
            framed = scene.camera.frame_note(*args.resolution)
            if framed:
                print(f"note: {framed}", file=sys.stderr)
        if args.samples is not None:
            camera = camera.with_samples(parse_whole_number(args.samples), "--samples")
        if args.seed is not None:
            camera = camera.with_seed(parse_whole_number(args.seed), "--seed")
        if args.sampler is not None:
            scene = _with_sampler(scene, args.sampler, args.scene)
        if args.roulette_depth is not None:
            scene = _with_roulette_depth(scene, args.roulette_depth, args.scene)
        scene, camera = _sensor_options(args, scene, camera)
        noise_seed = None
        if args.noise_seed is not None:  # checked as --seed is
            noise_seed = camera.with_seed(parse_whole_number(args.noise_seed), "--noise-seed").seed
        space = args.space or scene.settings.space
        if colour_space(space).encoded:
            # EXRs hold linear values: an encoded space's EXR gets its linear form (the scene's
            # space = "srgb" too, which is right for shade's 8-bit outputs).
            print(f"note: EXRs are linear; writing {space} as srgb-linear", file=sys.stderr)
            space = "srgb-linear"
        path = "reference" if args.reference else "fast"
        progress = False if args.quiet else None
        passes = _pass_options(args, scene)
        if (
            passes is not None
            and args.samples is None
            and passes.keys() & {"seconds", "target_noise"}
        ):
            camera = camera.with_samples(MAX_SAMPLES)  # the time or the noise stops it
        _check_render_memory(args, camera, scene.grid.count, models, scene.sensor is not None)

        def save(result):
            return save_render(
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
                noise=args.noise != "off",
                sensor_seed=noise_seed,
                bispectral_exr=args.bispectral_exr,
                view=args.view,
            )

        state = None
        if passes is not None:
            state = _render_in_passes(args, scene, models, space, camera, progress, passes,
                                      save, outputs, kept)  # fmt: skip
            result = state.result
        else:
            result = render(
                scene,
                models,
                path,
                space,
                keep_spectra=bool(args.spectral_exr),
                camera=camera,
                progress=progress,
            )
        saved = save(result)
    if not args.quiet:
        # The path is the spectral model's (the RGB model has only one); the whitted
        # integrator has its own (per band where paths meet mirrors or glass).
        how = f", {path} path" if "spectral" in models else ""
        if scene.settings.integrator == "whitted":
            how = f", whitted integrator, max_depth {scene.settings.max_depth}"
            if integrator_name(scene) == "direct":
                how = ", whitted integrator (no specular materials: direct)"
        if scene.settings.integrator == "path":
            spp = camera.samples if state is None else state.sums.samples
            split = "" if state is None else f" in {state.passes} passes"
            how = (
                f", path integrator, {spp} samples per pixel{split}, seed {camera.seed}, "
                f"{scene.settings.sampler} sampler, max_depth {scene.settings.max_depth}, "
                f"roulette from hit {scene.settings.roulette_depth}"
            )
        print(
            f"rendered {camera.width_px}x{camera.height_px} ({', '.join(models)}"
            f"{how}, {scene.grid}) in {result.seconds:.2f} s"
        )
        if saved.models_delta_e:
            _print_models_difference(
                saved.models_delta_e, result, args.objects, args.exclude, saved.delta_e_scale
            )
        if saved.delta_e is not None:
            if scene.settings.integrator == "path":
                _print_noise_floor(result, saved.delta_e_scale, args.objects, args.exclude)
        if saved.camera_delta_e is not None:
            _print_model_difference(saved.camera_delta_e, result, args.objects, args.exclude,
                                    title="camera vs eye (spectral model)")  # fmt: skip
            # The matrix's own share: the expected electrons, no mosaic and no noise.
            _print_model_difference(saved.camera_matrix_delta_e, result, args.objects,
                                    args.exclude, title="camera vs eye, matrix alone (no "
                                    "mosaic, no noise)", rows=False)  # fmt: skip
        for budget in saved.photon_budget:  # fluorescent materials in view
            print(f"photon budget (first hits), {budget.line()}")
        for line in preview_notes(result, saved.display):
            print(line)
        if saved.display is not None:
            print(f"preview: {saved.display.describe()}")
            if saved.display.auto:
                print(saved.display.auto_line())
        if state is not None:
            print(_noise_line(state))
        for f in saved.files:
            print(f"wrote {f}")
    if saved.capture is not None and saved.capture.saturated_share > 0:
        print(f"note: {saturation_note(saved.capture, result.scene.sensor)}", file=sys.stderr)
    if state is not None and state.stopped == "interrupted":
        print(
            f"spectral: interrupted; wrote the estimate of pass {state.passes} "
            f"({state.sums.samples} samples per pixel)",
            file=sys.stderr,
        )
        return 130
    return 0


def saturation_note(capture, sensor) -> str:
    """What a saturated capture's ΔE means, and the exposure that avoids it."""
    what = "pixels" if sensor.cfa == "none" else "raw samples"
    line = (
        f"camera: {capture.saturated_share:.1%} of the {what} are saturated (at "
        f"{sensor.saturation_e:.6g} e⁻ above black: the full well or the top code "
        f"{sensor.white_level_dn:.0f} DN); their colours are clipped, and the camera-vs-eye "
        "ΔE counts them"
    )
    if capture.suggested_exposure_s is not None:
        line += (
            f"; --exposure-time {capture.suggested_exposure_s:.2g} puts the "
            "99.9th percentile at saturation"
        )
    return line


def _print_noise_floor(result, scale, objects, exclude) -> None:
    """The noise floor beside a path-traced model difference (see
    :func:`spectral.analysis.compare.noise_floor`)."""
    from ..analysis.compare import noise_floor

    try:
        seed, found = noise_floor(result, scale, objects, exclude)
    except SpectralError:  # nothing selected in view: said with the model difference
        return
    camera = result.camera
    for model, title in (("spectral", "spectral"), ("rgb", "RGB")):
        print(
            f"noise floor: ΔE 2000 {title} seed {camera.seed} vs seed {seed} "
            f"({camera.samples} samples per pixel): {found[model].stats.line()}"
        )


def _pass_options(args, scene) -> dict | None:
    """The progressive options given (checked, located errors), or None for a render in one
    go."""
    from ..scene.camera import MAX_SAMPLES
    from .options import parse_positive_number

    given = {}
    if args.time is not None:
        given["seconds"] = parse_positive_number(args.time, "--time", "a wall time in seconds")
    if args.target_noise is not None:
        given["target_noise"] = parse_positive_number(
            args.target_noise, "--target-noise", "a relative standard error such as 0.02", 1.0
        )
    if args.pass_samples is not None:
        k = parse_whole_number(args.pass_samples)
        if not isinstance(k, int) or not 1 <= k <= MAX_SAMPLES:
            raise SpectralError(
                f"--pass-samples {args.pass_samples}: expected a whole number of samples per "
                f"pixel per pass from 1 to {MAX_SAMPLES}"
            )
        given["pass_samples"] = k
    if args.scheduler is not None:
        given["scheduler"] = args.scheduler
    if not given and not args.write_passes:
        return None
    if scene.settings.integrator != "path":
        named = "--time, --target-noise, --pass-samples, --write-passes and --scheduler"
        raise SpectralError(
            f"{args.scene}: {named} render in passes of the path integrator; the scene's "
            f'integrator is "{scene.settings.integrator}" (set integrator = "path" in '
            "[settings])"
        )
    return given


def parse_models(text: str) -> tuple[str, ...]:
    """``--model``'s value: one model, ``both`` (spectral and rgb) or a comma list of
    distinct models, checked against every model an integrator renders (whether the
    scene's integrator renders each is checked with the scene)."""
    from ..renderer.render import INTEGRATORS

    known = list(dict.fromkeys(m for i in INTEGRATORS.values() for m in i.models))
    if text == "both":
        return ("spectral", "rgb")
    models = tuple(part.strip() for part in text.split(","))
    for model in models:
        if model not in known:
            raise argparse.ArgumentTypeError(
                f"unknown model {model!r}: expected both or a comma list of {', '.join(known)}"
            )
    if len(set(models)) != len(models):
        raise argparse.ArgumentTypeError(f"{text}: a model is named twice")
    return models


def _with_light(scene, spectrum: str, source, grid):
    """``source`` loaded again with every ``[[lights]]`` spectrum replaced by ``spectrum``
    (``--light``; checked first on the scene's grid: a located error naming the option)."""
    from ..demo import scene_under
    from ..spectra.library import resolve
    from ..spectra.spectrum import COMMAND_LINE_HOLD_HINT

    if not scene.lights:
        raise SpectralError(f"--light {spectrum}: {source} has no [[lights]] to give it to")
    if Path(spectrum).is_file():  # a CSV named on the command line: from here, not the scene
        spectrum = str(Path(spectrum).resolve())
    try:
        resolve(spectrum, scene.grid, "emission", extrapolate=scene.settings.extrapolate)
    except SpectralError as exc:
        raise SpectralError(
            f"--light {spectrum}: {str(exc).replace(COMMAND_LINE_HOLD_HINT, '')}"
        ) from None
    return scene_under(source, spectrum, grid)


def _with_sampler(scene, name: str, source):
    """``scene`` with ``--sampler name`` (checked: a known name, the path integrator)."""
    from dataclasses import replace

    from ..errors import suggest
    from ..scene.settings import SAMPLERS

    if name not in SAMPLERS:
        raise SpectralError(
            f"--sampler {name!r}: expected one of {', '.join(SAMPLERS)}{suggest(name, SAMPLERS)}"
        )
    if scene.settings.integrator != "path":
        raise SpectralError(
            f"{source}: --sampler chooses the path integrator's random numbers; the scene's "
            f'integrator is "{scene.settings.integrator}" (set integrator = "path" in [settings])'
        )
    return replace(scene, settings=replace(scene.settings, sampler=name))


def _with_roulette_depth(scene, text: str, source):
    """``scene`` with ``--roulette-depth N`` (checked: a whole number from 1 to the most
    ``max_depth`` a scene may give, the path integrator)."""
    from dataclasses import replace

    from ..scene.loader import check_hit_number

    depth = check_hit_number(parse_whole_number(text), f"--roulette-depth {text!r}")
    if scene.settings.integrator != "path":
        raise SpectralError(
            f"{source}: --roulette-depth sets where the path integrator's Russian roulette "
            f'starts; the scene\'s integrator is "{scene.settings.integrator}" (set integrator '
            '= "path" in [settings])'
        )
    return replace(scene, settings=replace(scene.settings, roulette_depth=depth))


@contextlib.contextmanager
def _say_what_is_kept(kept: dict) -> Iterator[None]:
    """An error or a signal after --write-passes put a pass's files in place leaves them
    there: say so on its way up (a note the command line prints), naming the pass."""
    try:
        yield
    except BaseException as exc:
        if kept:
            exc.add_note(
                f"the files of pass {kept['pass']} ({kept['samples']} samples per pixel) are "
                f"kept, complete: {', '.join(kept['files'])}"
            )
        raise


def _render_in_passes(args, scene, models, space, camera, progress, passes, save, outputs,
                      kept):  # fmt: skip
    """A progressive render (:func:`spectral.renderer.progressive.render_progressive`); with
    --write-passes every pass but the last is written and committed as it ends (``kept``
    then names the pass whose files are in place)."""
    from ..memory import NOTE_BYTES, format_bytes, require_memory
    from ..renderer.progressive import film_bytes, render_progressive
    from ..sweep import ClusterError

    keep = bool(args.spectral_exr)
    w, h = camera.resolution
    need = film_bytes(w * h, models, scene.grid.count if keep else None)
    what = f"the progressive film of {w}x{h} pixels (its sums and a pass's)"
    if keep:
        what += f" with every pixel's spectrum ({scene.grid.count} bands, float64)"
    if (keep or need > NOTE_BYTES) and not args.quiet:  # the film's memory stated first
        print(f"note: {what} needs {format_bytes(need)} of memory", file=sys.stderr)
    require_memory(need, what, "use a smaller --resolution, a coarser --grid or no --spectral-exr")

    def on_pass(state, last: bool) -> None:
        if args.write_passes and not last:
            saved = save(state.result)
            outputs.commit()  # the set's files now hold this pass; the next replaces them
            files = [str(f) for f in saved.files]
            kept.update({"pass": state.passes, "samples": state.sums.samples, "files": files})

    try:
        return render_progressive(
            scene, models, space, keep, camera, progress, on_pass=on_pass, **passes
        )
    except ClusterError as exc:  # what is on disk now: the last pass written, or nothing
        if kept:
            files, n = ", ".join(kept["files"]), kept["pass"]
            said = f"kept {files}: pass {n}'s estimate (--write-passes)"
            kept.clear()  # said here, not again by _say_what_is_kept
        elif exc.passes and not args.write_passes:
            said = "nothing was written (--write-passes keeps every complete pass)"
        else:
            said = "nothing was written"
        raise ClusterError(f"{exc}; {said}") from None


def _noise_line(state) -> str:
    from ..renderer.progressive import NOISE_PERCENTILE, noise_model

    model = noise_model(tuple(state.result.images))
    why = {"samples": "the sample count", "time": "--time", "noise": "--target-noise",
           "interrupted": "Ctrl-C"}[state.stopped]  # fmt: skip
    return (
        f"noise: {state.noise:.3%} (relative standard error of the {model} model's Y per "
        f"pixel, {NOISE_PERCENTILE:.0f}th percentile over object pixels); stopped by {why}"
    )


def _sensor_options(args, scene, camera):
    """The scene and camera with --sensor, --f-number and --exposure-time applied
    (checked: located errors); --noise and the optics options need a sensor."""
    from dataclasses import replace

    from .options import parse_positive_number

    if args.sensor is not None:
        from ..sensor.parameters import sensor_by_name
        from ..sensor.sensitivities import load_sensitivities
        from ..spectra.spectrum import COMMAND_LINE_HOLD_HINT

        extrapolate = scene.settings.extrapolate  # as the scene's own spectra
        try:
            if scene.sensor is None:
                sensor = sensor_by_name(args.sensor, scene.grid, extrapolate)
            else:  # the scene's sensor, with this camera's curves
                curves = load_sensitivities(args.sensor, scene.grid, "--sensor",
                                            extrapolate=extrapolate)  # fmt: skip
                sensor = replace(scene.sensor, sensitivities=curves)
        except SpectralError as exc:  # render has no --extrapolate: the scene's setting
            raise SpectralError(
                f"{args.scene}: {str(exc).replace(COMMAND_LINE_HOLD_HINT, '')}"
            ) from None
        scene = replace(scene, sensor=sensor)
    if args.radiance_scale is not None and scene.sensor is not None:
        if scene.settings.shading != "classic":
            raise SpectralError(
                f"{args.scene}: --radiance-scale is for the classic flavour; this scene's "
                "radiance is physical, already in W·sr⁻¹·m⁻²·nm⁻¹"
            )
        scale = parse_positive_number(
            args.radiance_scale, "--radiance-scale", "W·sr⁻¹·m⁻²·nm⁻¹ per scene unit"
        )
        scene = replace(scene, sensor=replace(scene.sensor, radiance_scale=scale))
    if scene.settings.shading == "classic" and args.sensor is not None:
        if scene.sensor.radiance_scale is None:
            raise SpectralError(
                f"{args.scene}: --sensor on a classic-flavour scene: its unitless values need "
                "an absolute scale; give --radiance-scale (W·sr⁻¹·m⁻²·nm⁻¹ per scene unit, "
                'e.g. 0.01), add [sensor] radiance_scale, or set shading = "physical" in '
                "[settings]"
            )
    given = [o for o, v in (("--noise", args.noise), ("--noise-seed", args.noise_seed),
                            ("--f-number", args.f_number), ("--exposure-time", args.exposure_time),
                            ("--radiance-scale", args.radiance_scale))
             if v is not None]  # fmt: skip
    if given and scene.sensor is None:
        verb = "applies" if len(given) == 1 else "apply"
        raise SpectralError(
            f"{args.scene}: {', '.join(given)} {verb} to a camera sensor; the scene has no "
            "[sensor] table (add one, or give --sensor NAME)"
        )
    changes = {}
    if args.f_number is not None:
        from ..sensor.optics import optics_problem

        changes["f_number"] = parse_positive_number(args.f_number, "--f-number", "an f-number")
        problem = optics_problem("f_number", changes["f_number"])
        if problem:
            raise SpectralError(f"--f-number {args.f_number}: {problem}")
    if args.exposure_time is not None:
        changes["exposure_s"] = parse_positive_number(
            args.exposure_time, "--exposure-time", "an exposure time in seconds"
        )
    if changes:
        from ..sensor.optics import CameraOptics

        camera = replace(camera, optics=replace(camera.optics or CameraOptics(), **changes))
    return scene, camera


def _print_models_difference(each: dict, result, objects, exclude, scale=None) -> None:
    """The ΔE 2000 summary of each model in ``each`` (model: ΔE per pixel (H, W)) against
    the spectral model: one model as :func:`_print_model_difference` prints it; several (the
    RGB models of a fluorescent scene, ``--model spectral,rgb,rgb-d65,rgb-reduced``) one
    line each, then one per-object table of each model's mean."""
    from ..analysis.compare import delta_e_scale_note, object_table
    from ..outputs import MODEL_TITLES

    titles = {model: f"spectral vs {MODEL_TITLES.get(model, model)}" for model in each}
    if len(each) == 1:
        [(model, de)] = each.items()
        _print_model_difference(de, result, objects, exclude, scale, titles[model])
        return
    if scale is not None:
        print(f"{delta_e_scale_note(scale)}; physical flavour: absolute radiance")
    columns = {}
    for model, de in each.items():
        rows = _print_model_difference(de, result, objects, exclude, None, titles[model], False)
        if rows is None:  # nothing selected in view
            return
        columns[model] = rows
    more = "spectral compare of two EXRs lists all"
    for line in object_table(columns, more=more, keys=("mean",)):
        print(line)


def _print_model_difference(
    de, result, objects, exclude, scale=None, title="spectral vs RGB", rows=True
) -> None:
    """The ΔE 2000 summary of a two-model render (or of ``title``'s pair): over the object
    pixels, worst objects (``rows``); for a physical-flavour render, the scale it was
    computed on. Returns the per-object rows, None when no object pixel was selected."""
    from ..analysis.compare import delta_e_scale_note, object_statistics, object_table

    if scale is not None:
        print(f"{delta_e_scale_note(scale)}; physical flavour: absolute radiance")
    names = [obj.label for obj in result.scene.objects]
    try:
        found = object_statistics(de, result.object_id, names, objects, exclude)
    except SpectralError as exc:  # nothing selected in view: the files are still good
        print(f"ΔE 2000 {title}: none ({exc}; the background never counts)")
        return None
    print(f"ΔE 2000 {title} over {found.describe()}: {found.stats.line()}")
    if rows:
        more = "spectral compare of the two EXRs lists all"
        for line in object_table({"": found.rows}, more=more):
            print(line)
    return found.rows
