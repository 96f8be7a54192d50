"""Another aspect ratio keeps what the scene frames: ``Camera.with_resolution(...,
keep_frame=True)`` widens the view across the axis that gains room (the fov arithmetic by
hand), the same aspect ratio gives the same camera, and ``render --resolution`` shows every
metal sphere of the 640×240 metals scene at 160×120 and says how the view was widened."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import run_cli

import spectral as sp
from spectral.scene.shapes import Sphere


def metals():
    return sp.load_scene(sp.example_scene_path("metals"))


def object_ids(scene, camera):
    camera = camera.with_samples(1)
    return sp.render(scene, ("rgb",), camera=camera, progress=False).object_id


def test_the_metals_scene_at_160x120_shows_every_sphere():
    scene = metals()
    assert scene.camera.resolution == (640, 240)
    spheres = {k for k, obj in enumerate(scene.objects) if isinstance(obj, Sphere)}
    assert len(spheres) == 5
    fitted = object_ids(scene, scene.camera.with_resolution(160, 120, keep_frame=True))
    assert fitted.shape == (120, 160)
    assert spheres <= set(np.unique(fitted).tolist())
    # cut to the vertical fov instead, gold and brass (the outer two) fall outside
    cropped = object_ids(scene, scene.camera.with_resolution(160, 120))
    assert spheres - set(np.unique(cropped).tolist()) == {0, 4}
    # the middle 60 rows are the scene's own frame at 160×60, pixel for pixel: above it the
    # background, below it the floor that the widening adds
    framed = object_ids(scene, scene.camera.with_resolution(160, 60))
    np.testing.assert_array_equal(fitted[30:90], framed)
    assert set(np.unique(fitted[:30]).tolist()) == {-1}
    assert set(np.unique(fitted[90:]).tolist()) == {5}  # the floor


@pytest.mark.parametrize("kind", ["perspective", "orthographic"])
@pytest.mark.parametrize("size", [(320, 120), (64, 24), (640, 240)])
def test_the_same_aspect_ratio_gives_the_same_camera(kind, size):
    camera = sp.Camera(kind=kind, fov_deg=26.0, width=3.0, resolution=(640, 240), samples=4)
    plain, kept = camera.with_resolution(*size), camera.with_resolution(*size, keep_frame=True)
    assert (kept.fov_deg, kept.width, kept.resolution) == (camera.fov_deg, 3.0, size)
    assert camera.widened_axis(*size) is None and camera.frame_note(*size) is None
    for a, b in zip(plain.sample_rays(0, 64), kept.sample_rays(0, 64), strict=True):
        np.testing.assert_array_equal(a, b)


def test_the_fov_arithmetic_by_hand():
    camera = sp.Camera(fov_deg=26.0, resolution=(640, 240))
    # 4:3 is narrower than 8:3: the half-height grows by (8/3) / (4/3) = 2, so the
    # half-width tan(fov'/2) · 4/3 is the scene's tan(13°) · 8/3
    narrow = camera.with_resolution(160, 120, keep_frame=True)
    assert narrow.fov_deg == pytest.approx(
        math.degrees(2 * math.atan(2 * math.tan(math.radians(13))))
    )
    assert narrow.fov_deg == pytest.approx(49.569, abs=1e-3)
    assert math.tan(math.radians(narrow.fov_deg / 2)) * 4 / 3 == pytest.approx(
        math.tan(math.radians(13)) * 8 / 3, rel=1e-14
    )
    assert camera.widened_axis(160, 120) == "vertically"
    # a wider image keeps the vertical fov: the sides gain room
    wide = camera.with_resolution(640, 120, keep_frame=True)
    assert wide.fov_deg == 26.0 and camera.widened_axis(640, 120) == "horizontally"
    # orthographic: the width is horizontal; a wider image widens it by (16/3) / (8/3) = 2,
    # a narrower one keeps it (its height, width / aspect, grows)
    ortho = sp.Camera(kind="orthographic", width=3.0, resolution=(640, 240))
    assert ortho.with_resolution(640, 120, keep_frame=True).width == pytest.approx(6.0)
    assert ortho.with_resolution(160, 120, keep_frame=True).width == 3.0


def test_the_frame_note_says_how_the_view_was_widened():
    camera = sp.Camera(fov_deg=26.0, resolution=(640, 240))
    assert camera.frame_note(160, 120) == (
        "the scene frames 640×240; at 160×120 the view is widened vertically to keep it "
        "(vertical fov 26° → 49.57°)"
    )
    # wider: the vertical fov frames it already, the view is plain with_resolution's
    assert camera.frame_note(640, 120) is None
    ortho = sp.Camera(kind="orthographic", width=3.0, resolution=(640, 240))
    assert ortho.frame_note(640, 120) == (
        "the scene frames 640×240; at 640×120 the view is widened horizontally to keep it "
        "(width 3 → 6)"
    )
    assert ortho.frame_note(160, 120) is None  # narrower: its height grows by itself


def test_render_resolution_keeps_the_frame_and_notes_it(tmp_path):
    out = tmp_path / "metals.exr"
    args = ("--out", out, "--model", "rgb", "--samples", "1", "--quiet")
    done = run_cli("render", "metals", "--resolution", "16x12", *args)
    assert done.returncode == 0, done.stderr
    assert (
        "note: the scene frames 640×240; at 16×12 the view is widened vertically to keep it "
        "(vertical fov 26° → 49.57°)"
    ) in done.stderr
    for size in ("32x12", "48x12"):  # the scene's 8:3, and wider (the fov frames it)
        plain = run_cli("render", "metals", "--resolution", size, *args)
        assert plain.returncode == 0 and "widened" not in plain.stderr
