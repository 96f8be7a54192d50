"""Small renders of every example scene, every integrator and both models, kept as stored
values so that a restructuring of the renderer is held to the images it made before.

``python tests/golden_renders.py`` (re)writes ``tests/data/golden_renders.npz``; only do that
for a change that is meant to change images, and say so in the commit.
``python tests/golden_renders.py CASE ...`` (re)writes only those cases (by
:attr:`Case.name`), keeping every other case's stored arrays as they are: the way to add
a case. The test (:mod:`tests.test_golden_renders`) renders the same cases and compares.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

STORE = Path(__file__).resolve().parent / "data" / "golden_renders.npz"

BACKENDS = ("numpy", "compiled")


@dataclass(frozen=True)
class Case:
    """One render: an example scene at ``size`` pixels, ``samples`` per pixel, with
    ``models``; ``path`` the spectral model's path; ``passes`` samples per progressive pass
    (None: one-shot render)."""

    scene: str
    size: tuple[int, int]
    samples: int
    models: tuple[str, ...] = ("spectral", "rgb")
    path: str = "fast"
    passes: int | None = None

    @property
    def name(self) -> str:
        w, h = self.size
        extra = f"-{self.path}" if self.path != "fast" else ""
        extra += f"-passes{self.passes}" if self.passes else ""
        return f"{self.scene}-{w}x{h}-{self.samples}spp-{'+'.join(self.models)}{extra}"


CASES = (
    Case("colorchecker", (20, 15), 1),
    Case("colorchecker", (20, 15), 1, path="reference"),
    Case("colorchecker", (16, 12), 2),
    Case("colorchecker_camera", (20, 15), 1),
    Case("two_lights", (20, 12), 1),
    Case("two_lights", (20, 12), 1, path="reference"),
    Case("spot_lights", (20, 12), 1),
    Case("metal_plastic", (20, 12), 1),
    Case("metals", (20, 8), 2),
    Case("glass_spheres", (20, 12), 2),
    Case("prism", (20, 15), 2),
    Case("cornell_box", (12, 12), 4),
    Case("cornell_box", (12, 12), 2, models=("spectral", "rgb", "prefiltered")),
    Case("cornell_box", (12, 12), 4, passes=2),
    Case("fluorescent", (20, 12), 1),
    Case("soap_bubble", (20, 12), 1),
    Case("coated_lens", (20, 12), 1),
    Case("rough_metals", (20, 12), 2),
    Case("rough_glass", (20, 12), 2),
)


@contextlib.contextmanager
def backend(name: str) -> Iterator[None]:
    """Every stage of a render on numpy (``"numpy"``) or on the compiled kernels
    (``"compiled"``), whatever the render's size."""
    old = os.environ.get("SPECTRAL_BACKEND")
    os.environ["SPECTRAL_BACKEND"] = name
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("SPECTRAL_BACKEND", None)
        else:
            os.environ["SPECTRAL_BACKEND"] = old


def render_case(case: Case) -> dict[str, np.ndarray]:
    """The arrays of one case's render: each model's image, the spectra, the object ids
    and, with a sensor, the photons."""
    import spectral as sp
    from spectral.renderer.progressive import render_progressive

    scene = sp.load_scene(sp.example_scene_path(case.scene))
    camera = scene.camera.with_resolution(*case.size).with_samples(case.samples)
    if case.passes:
        state = render_progressive(
            scene, case.models, None, True, camera, progress=False, pass_samples=case.passes
        )
        result = state.result
    else:
        result = sp.render(
            scene, case.models, case.path, keep_spectra=True, camera=camera, progress=False
        )
    out = {f"image.{m}": np.asarray(result.images[m]) for m in case.models}
    out["spectra"] = np.ascontiguousarray(result.spectra)
    out["object_id"] = np.asarray(result.object_id)
    if result.photons is not None:
        out["photons"] = np.asarray(result.photons)
    return out


def main(names: list[str]) -> int:
    """Render every case (or only the cases called ``names``, keeping the others' stored
    arrays) on both backends and write the store."""
    unknown = sorted(set(names) - {case.name for case in CASES})
    if unknown:
        print(f"no such case: {', '.join(unknown)}", file=sys.stderr)
        return 2
    cases = [case for case in CASES if case.name in names] if names else list(CASES)
    arrays = {}
    if names:
        with np.load(STORE) as data:
            arrays = {key: data[key] for key in data.files}
    for name in BACKENDS:
        with backend(name):
            for case in cases:
                prefix = f"{name}/{case.name}/"
                for key in [k for k in arrays if k.startswith(prefix)]:
                    del arrays[key]
                for key, value in render_case(case).items():
                    arrays[prefix + key] = value
                print(f"{name}: {case.name}", file=sys.stderr)
    STORE.parent.mkdir(exist_ok=True)
    np.savez_compressed(STORE, **arrays)
    print(f"wrote {STORE} ({STORE.stat().st_size} bytes, {len(arrays)} arrays)")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    raise SystemExit(main(sys.argv[1:]))
