"""``spectral view``: the comparison page of renders (one self-contained HTML file)."""

from __future__ import annotations

import sys
from pathlib import Path

from ..errors import SpectralError
from ..files import OutputSet, atomic_output
from .options import add_object_options


def add_parser(sub) -> None:
    """Add the ``view`` command to the subcommands ``sub``."""
    view = sub.add_parser(
        "view",
        help="comparison page of renders: A/B wipe, spectrum probe, ΔE 2000 map (one HTML file)",
        description="Write (or with --serve, serve on this machine) one self-contained HTML "
        "page (no network access) that shows the "
        "renders: an A/B wipe and flip between the spectral model, the RGB model, the camera "
        "and the ΔE 2000 map, zoom and pan, a probe of each pixel's values and spectrum, and "
        "the ΔE statistics of spectral compare.",
    )
    view.add_argument(
        "renders",
        nargs="+",
        metavar="RENDER",
        help="a render's stem (NAME as given to render --out: its NAME.spectral-model.exr, "
        "NAME.rgb-model.exr, NAME.camera.exr and NAME.spectrum.exr are found), or its files, "
        "or a stats.json of spectral compare (or its --out folder)",
    )
    view.add_argument("--out", type=Path, help="the page, NAME.html (required without --serve)")
    view.add_argument(
        "--serve",
        action="store_true",
        help="serve the page at http://127.0.0.1:PORT/ (this machine only) until Ctrl-C, "
        "instead of (or besides, with --out) writing it",
    )
    view.add_argument(
        "--port",
        type=parse_port,
        metavar="N",
        help=f"the port --serve listens on (default {DEFAULT_PORT}; 0: a free one, printed)",
    )
    view.add_argument(
        "--exposure",
        type=float,
        metavar="EV",
        help="the exposure the page opens with, 2**EV (default 0, or auto exposure for "
        "physical-flavour renders)",
    )
    view.add_argument(
        "--tone", choices=("clip", "reinhard"), default="clip", help="the tone curve it opens with"
    )
    view.add_argument(
        "--vmax", type=float, metavar="DE", help="top of the ΔE maps' colour bar (default 10)"
    )
    view.add_argument("--quiet", action="store_true", help="print nothing on success")
    add_object_options(view)
    view.set_defaults(func=cmd_view)


DEFAULT_PORT = 8765
"""The port ``spectral view --serve`` listens on unless ``--port`` says otherwise."""

HOST = "127.0.0.1"
"""``--serve`` listens on the loopback interface only: the page is for this machine."""


def parse_port(text: str) -> int:
    """A TCP port 0–65535 (0: the system picks a free one), for ``--port``."""
    import argparse

    try:
        port = int(text, 10)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a port number 0-65535") from None
    if not 0 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"{port}: expected a port number 0-65535")
    return port


def page_server(port: int):
    """An HTTP server bound to 127.0.0.1:``port`` (not yet serving) that answers ``GET /``
    (and ``/index.html``) with its ``page`` (bytes, set before it serves), every other path
    with 404; a SpectralError naming ``--port`` when the port is taken or may not be used."""
    import errno
    from http import HTTPStatus
    from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

    class PageHandler(BaseHTTPRequestHandler):
        server_version = "spectral-view"

        def do_GET(self) -> None:
            self._answer(True)

        def do_HEAD(self) -> None:
            self._answer(False)

        def _answer(self, body: bool) -> None:
            if self.path.split("?", 1)[0] not in ("/", "/index.html"):
                self.send_error(HTTPStatus.NOT_FOUND, "the page is at /")
                return
            page = self.server.page
            self.send_response(HTTPStatus.OK)
            self.send_header("Content-Type", "text/html; charset=utf-8")
            self.send_header("Content-Length", str(len(page)))
            self.send_header("Cache-Control", "no-store")
            self.end_headers()
            if body:
                self.wfile.write(page)

        def log_message(self, format: str, *args) -> None:
            pass  # quiet: the command said where the page is

    try:
        server = ThreadingHTTPServer((HOST, port), PageHandler)
    except OSError as exc:
        if exc.errno == errno.EADDRINUSE:
            raise SpectralError(
                f"--port {port}: {HOST}:{port} is in use by another program; choose another "
                "--port (0 picks a free one)"
            ) from None
        raise SpectralError(
            f"--port {port}: cannot listen on {HOST}:{port} ({exc.strerror or exc}); choose "
            "another --port (0 picks a free one)"
        ) from None
    server.daemon_threads = True
    server.page = b""
    return server


def serve(server, quiet: bool = False) -> int:
    """Serve ``server``'s page until Ctrl-C (then exit status 130; SIGTERM raises
    :class:`~spectral.files.Terminated` on). Nothing is written; the caller closes it."""
    address = f"http://{HOST}:{server.server_address[1]}/"
    try:
        print(f"serving the page at {address} (this machine only; Ctrl-C stops)", flush=True)
        server.serve_forever(poll_interval=0.2)
    except KeyboardInterrupt:
        if not quiet:
            print(f"spectral view: stopped serving {address}", file=sys.stderr)
        return 130
    return 0


def cmd_view(args) -> int:
    from ..analysis.page import PageOptions
    from ..io.png import DELTA_E_RANGE
    from ..scene.camera import check_exposure

    if args.exposure is not None:
        check_exposure(args.exposure, "--exposure")
    options = PageOptions(
        args.exposure,
        args.tone,
        args.objects,
        args.exclude,
        DELTA_E_RANGE if args.vmax is None else args.vmax,
    )
    if args.out is None and not args.serve:
        raise SpectralError("view: give --out NAME.html (the page to write), or --serve")
    if args.port is not None and not args.serve:
        raise SpectralError(f"--port {args.port}: applies to --serve (add --serve)")
    port = DEFAULT_PORT if args.port is None else args.port
    server = page_server(port) if args.serve else None  # a taken port fails first
    try:
        page = _make_page(args, options)
        if server is None:
            return 0
        server.page = page
        return serve(server, args.quiet)
    finally:
        if server is not None:
            server.server_close()


def _make_page(args, options) -> bytes:
    """The page of ``args.renders``, written to ``--out`` when given (atomically, never over
    an input); what it says printed unless ``--quiet``."""
    from ..analysis.page import page_summary, view_page
    from ..analysis.view_inputs import load_view

    outputs = OutputSet([(r, "render") for r in args.renders])
    if args.out is not None:
        outputs.file(args.out, "--out", (".html", ".htm"))
    with outputs:
        inputs = load_view(args.renders)
        for render in inputs.renders:  # every file read is an input, never replaced
            for image in render.images.values():
                outputs.input(image.source, "render")
            if render.cube is not None:
                outputs.input(render.cube.source, "spectral EXR")
        page, data = view_page(inputs, options)
        if args.out is not None:
            with atomic_output(args.out) as tmp:
                tmp.write_bytes(page)
    summary = page_summary(args.out or Path("page.html"), page, data)
    if not args.quiet:
        for note in summary.notes:
            print(f"note: {note}")
        if args.out is not None:
            print(f"wrote {summary.path} ({summary.bytes / 1e6:.1f} MB)")
        else:
            print(f"made the page ({summary.bytes / 1e6:.1f} MB)")
    return page
