"""The one backend decision: SPECTRAL_BACKEND forces numpy or compiled; otherwise a render
of fewer than FIRST_COMPILE_SAMPLES camera samples runs on numpy while the kernels it needs
are neither compiled nor cached, and every other render runs compiled. One check of
numba's cache (compiled_or_cached), one threshold, decided once per render and carried in
its request; nothing is configured at import."""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import spectral as sp
from spectral import backend
from spectral.backend import FIRST_COMPILE_SAMPLES, compiled_or_cached, decide_backend
from spectral.rays import NumpyEngine, RayEngine, ray_engine
from spectral.rays.selection import choose_engine, ray_kernels

numba = pytest.importorskip("numba")

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SMALL, BIG = FIRST_COMPILE_SAMPLES - 1, FIRST_COMPILE_SAMPLES


@pytest.fixture
def empty_cache(monkeypatch):
    """As on a fresh machine: no kernel compiled here nor cached."""
    monkeypatch.delenv("SPECTRAL_BACKEND", raising=False)
    monkeypatch.setattr(backend, "compiled_or_cached", lambda *dispatchers: False)


def test_the_rule_picks_numpy_for_a_small_render_on_an_empty_cache(empty_cache):
    kernels = ray_kernels()
    assert decide_backend(1, kernels) == "numpy"
    assert decide_backend(SMALL, kernels) == "numpy"
    assert decide_backend(BIG, kernels) == "compiled"  # worth the compile
    assert decide_backend(None, kernels) == "compiled"  # no size to weigh


def test_cached_kernels_or_the_variable_win(empty_cache, monkeypatch):
    monkeypatch.setenv("SPECTRAL_BACKEND", "compiled")
    assert decide_backend(1) == "compiled"
    monkeypatch.setenv("SPECTRAL_BACKEND", " NumPy ")
    assert decide_backend(BIG) == "numpy"
    assert decide_backend(None) == "numpy"
    monkeypatch.setenv("SPECTRAL_BACKEND", "auto")
    assert decide_backend(1) == "numpy"  # the rule
    monkeypatch.setattr(backend, "compiled_or_cached", lambda *dispatchers: True)
    assert decide_backend(1) == "compiled"  # cached: nothing to wait for
    monkeypatch.setenv("SPECTRAL_BACKEND", "gpu")
    with pytest.raises(sp.SpectralError, match="SPECTRAL_BACKEND='gpu': expected one of auto"):
        decide_backend(1)


class _Dispatcher:
    """A numba dispatcher as the rule sees it: its signatures (dispatched in this process)."""

    def __init__(self, dispatched: bool):
        self.signatures = [("int64",)] if dispatched else []


def test_a_render_smaller_than_numbas_set_up_runs_on_numpy_until_numba_has_run(monkeypatch):
    monkeypatch.delenv("SPECTRAL_BACKEND", raising=False)
    monkeypatch.setattr(backend, "compiled_or_cached", lambda *dispatchers: True)  # warm cache
    fresh, dispatched = [_Dispatcher(False)], [_Dispatcher(True)]
    assert decide_backend(999, fresh, numpy_sooner=1000) == "numpy"  # set-up > whole render
    assert decide_backend(1000, fresh, numpy_sooner=1000) == "compiled"
    assert decide_backend(999, dispatched, numpy_sooner=1000) == "compiled"  # numba is up
    # numba is up when any of the kernels ran (the path kernel never dispatches the ray
    # engine's traversals: "all of them" would keep its small renders on numpy for good)
    assert decide_backend(999, [*fresh, *dispatched], numpy_sooner=1000) == "compiled"
    assert decide_backend(999, lambda: dispatched, numpy_sooner=1000) == "compiled"
    assert decide_backend(999, fresh) == "compiled"  # no threshold given: the cache decides
    monkeypatch.setenv("SPECTRAL_BACKEND", "compiled")
    assert decide_backend(1, fresh, numpy_sooner=1000) == "compiled"  # the variable wins
    from spectral.renderer.render import INTEGRATORS

    # Each integrator's threshold lies below the first-compile one (a warm cache's rule).
    assert all(0 < i.numpy_sooner < FIRST_COMPILE_SAMPLES for i in INTEGRATORS.values())


def test_one_threshold_one_cache_check_and_no_stage_variables():
    """The threshold and numba's cache files are handled in one module; the per-stage
    variables of old (ray engine, tile kernel, path kernel) are read nowhere."""
    assert FIRST_COMPILE_SAMPLES == 1 << 20
    defined = []
    for root, _, files in os.walk(os.path.join(REPO, "spectral")):
        for name in files:
            if name.endswith(".py"):
                with open(os.path.join(root, name), encoding="utf-8") as f:
                    text = f.read()
                if re.search(r"^FIRST_COMPILE_SAMPLES\s*=", text, re.M):
                    defined.append(name)
                if "_index_path" in text or "_load_index" in text:  # numba's cache files
                    defined.append(f"cache check in {name}")
                for old in ("SPECTRAL_RAY_ENGINE", "SPECTRAL_TILE_KERNEL", "SPECTRAL_PATH_KERNEL"):
                    assert old not in text, f"{name} reads {old}"
    assert defined == ["backend.py", "cache check in backend.py"]


def _scene(integrator: str = "direct"):
    data = {
        "settings": {"grid": "400:700:20", "integrator": integrator, "shading": "physical"},
        "camera": {"position": [0, 1, 4], "look_at": [0, 0, 0], "fov": 40,
                   "resolution": [12, 9], "samples": 2, "seed": 3},
        "lights": [{"kind": "directional", "direction": [0.3, 1, 0.5], "spectrum": "cie:D65",
                    "irradiance": 1.0}],
        "materials": [
            {"name": "red", "diffuse": "colorchecker:red"},
            {"name": "grey", "diffuse": 0.5},
            {"name": "mirror", "kind": "mirror", "mirror": 0.9},
        ],
        "objects": [
            {"kind": "sphere", "center": [0, 0, 0], "radius": 0.7, "material": "red"},
            {"kind": "sphere", "center": [1.2, 0, -0.5], "radius": 0.4, "material": "mirror"},
            {"kind": "plane", "point": [0, -0.7, 0], "normal": [0, 1, 0], "material": "grey"},
        ],
    }  # fmt: skip
    return sp.scene_from_dict(data, f"{integrator}.toml")


@pytest.mark.parametrize("integrator", ["direct", "whitted", "path"])
def test_a_small_render_on_an_empty_cache_runs_on_numpy_and_agrees(
    integrator, empty_cache, monkeypatch
):
    """Each integrator's render decides its backend at its start: numpy for this small
    render on an "empty cache"; the image equals the compiled backend's to the engines'
    agreement."""
    scene = _scene(integrator)
    small = sp.render(scene, ("spectral", "rgb"), progress=False)
    assert isinstance(ray_engine(scene), NumpyEngine)
    monkeypatch.setenv("SPECTRAL_BACKEND", "compiled")
    compiled = sp.render(scene, ("spectral", "rgb"), progress=False)
    assert isinstance(ray_engine(scene), RayEngine)
    np.testing.assert_array_equal(small.object_id, compiled.object_id)
    assert (compiled.object_id >= 0).mean() > 0.3
    for model in ("spectral", "rgb"):
        a, b = small.images[model], compiled.images[model]
        assert b.max() > 0
        np.testing.assert_allclose(a, b, rtol=1e-6, atol=1e-7 * b.max())


@pytest.mark.parametrize("integrator", ["direct", "whitted", "path"])
def test_the_render_carries_one_decision_to_every_stage(integrator, empty_cache, monkeypatch):
    """The integrator's transport is made from the request's backend: a big render on an
    empty cache runs compiled (the compiled engine; the tile or path kernel), a small one
    numpy, whatever the stage."""
    from spectral.renderer import render as skeleton

    seen = []
    real = skeleton.RenderRequest

    def spy(*args, **kwargs):
        request = real(*args, **kwargs)
        seen.append(request.backend)
        return request

    monkeypatch.setattr(skeleton, "RenderRequest", spy)
    scene = _scene(integrator)
    sp.render(scene, ("rgb",), progress=False)
    assert seen == ["numpy"]
    assert skeleton.render_backend(integrator, BIG) == "compiled"
    from spectral.renderer.path import path_setup

    if integrator == "path":
        big = scene.camera.with_resolution(1024, 512).with_samples(2)  # 2^20 (not rendered)
        setup = path_setup(scene, ("spectral",), None, False, big)
        assert setup.backend == "compiled" and isinstance(ray_engine(scene), RayEngine)
        setup = path_setup(scene, ("spectral",), None, False, scene.camera)
        assert setup.backend == "numpy" and isinstance(ray_engine(scene), NumpyEngine)


def test_each_integrator_names_the_kernels_it_needs():
    from spectral.renderer.direct_kernel import hit_kernel, sum_kernel
    from spectral.renderer.path_kernel import path_kernel
    from spectral.renderer.render import INTEGRATORS
    from spectral.scene.camera_kernel import camera_rays

    rays = (*ray_kernels(), camera_rays)
    assert INTEGRATORS["whitted"].compiled_kernels() == rays
    assert INTEGRATORS["direct"].compiled_kernels() == (*rays, hit_kernel, sum_kernel)
    assert ray_kernels(False) == ()  # the path kernel traverses the BVH itself
    assert INTEGRATORS["path"].compiled_kernels() == (camera_rays, path_kernel)


DISPATCHED = """
import sys
from dataclasses import replace
import spectral as sp
from spectral.renderer.render import INTEGRATORS
integrator, name = sys.argv[1:3]
scene = sp.load_scene(name)
scene = replace(scene, settings=replace(scene.settings, integrator=integrator))
sp.render(scene, ("spectral", "rgb"), camera=scene.camera.with_resolution(8, 8), progress=False)
kernels = [getattr(k, "dispatcher", k) for k in INTEGRATORS[integrator].compiled_kernels(scene)]
print(" ".join(d.py_func.__name__ for d in kernels if not d.signatures) or "none")
"""


@pytest.mark.parametrize(
    "integrator, name",
    [("direct", "colorchecker"), ("whitted", "colorchecker"), ("path", "cornell_box")],
)
def test_an_integrator_lists_only_the_kernels_its_render_dispatches(integrator, name):
    """A listed kernel that a render never dispatches is never compiled by it, so its cache
    stays empty and every later render announced a first compile that did not come (the
    path integrator listed the ray engine's traversals, which its kernel does itself). A
    scene with shadowed lights: direct and whitted cast their shadow rays through the
    engine's occlusion kernel (a scene lit by area lights alone does not)."""
    env = dict(os.environ, SPECTRAL_BACKEND="compiled")
    done = subprocess.run(
        [sys.executable, "-c", DISPATCHED, integrator, name], env=env, capture_output=True,
        text=True, timeout=600,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert done.stdout.split()[-1] == "none", done.stdout


def test_ray_engine_keeps_the_chosen_engine_and_follows_the_variable(empty_cache, monkeypatch):
    scene = _scene()
    chosen = choose_engine(scene, "numpy")
    assert isinstance(chosen, NumpyEngine)
    assert ray_engine(scene) is chosen  # every tile's call gets the render's engine
    monkeypatch.setenv("SPECTRAL_BACKEND", "compiled")
    assert isinstance(ray_engine(scene), RayEngine)
    monkeypatch.delenv("SPECTRAL_BACKEND")
    other = _scene()
    assert isinstance(ray_engine(other), NumpyEngine)  # chosen by no render, empty cache
    monkeypatch.setattr(backend, "compiled_or_cached", lambda *dispatchers: True)
    assert isinstance(ray_engine(_scene()), RayEngine)  # kernels at hand: compiled


def test_a_single_ray_never_waits_for_a_compile(empty_cache):
    """sp.trace_ray on a fresh machine runs on the numpy engine (nothing compiles)."""
    scene = sp.load_scene(sp.example_scene_path("prism"))
    path = sp.trace_ray(scene, [-3, 0.3, 0], [1, 0, 0], 550.0)
    assert len(path.events) >= 1
    assert isinstance(ray_engine(scene), NumpyEngine)


def test_an_unknown_backend_is_a_named_error_on_the_command_line(tmp_path, monkeypatch):
    from conftest import run_cli

    monkeypatch.setenv("SPECTRAL_BACKEND", "cuda")
    scene = os.path.join(REPO, "spectral", "scenes", "two_lights.toml")
    done = run_cli("render", scene, "--resolution", "8x6", "--out", tmp_path / "x.exr")
    assert done.returncode == 2
    assert "SPECTRAL_BACKEND='cuda': expected one of auto, numpy, compiled" in done.stderr
    assert not (tmp_path / "x.exr").exists()


def test_importing_the_package_configures_nothing_in_numba(tmp_path):
    """No module sets numba's threading layer (or anything else) at import: the fork-safe
    layer is chosen at the first parallel launch, and only where the user set none."""
    code = (
        "import numba; from numba import config; before = config.THREADING_LAYER\n"
        "import spectral, spectral.sensor.noise, spectral.sensor.process_kernel\n"
        "import spectral.renderer.path_kernel, spectral.rays.kernels\n"
        "assert config.THREADING_LAYER == before, config.THREADING_LAYER\n"
        "from spectral.backend import parallel_launch\n"
        "with parallel_launch(): pass\n"
        "print(config.THREADING_LAYER)\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_THREADING_LAYER"}
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=tmp_path
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "forksafe"


# --- compiled_or_cached against numba's real cache ---------------------------------------

KERNEL_SOURCE = """
from numba import njit


@njit(cache=True)
def twice(x):
    return 2.0 * x
"""


def _load(path, name):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def test_compiled_or_cached_reads_numbas_cache(tmp_path, monkeypatch):
    """False before the first call; True after it in this process, and for a fresh
    dispatcher of the same source (numba's cache index written); False again once the
    source changes (numba would recompile: the index is stale)."""
    file = tmp_path / "tiny_kernel.py"
    file.write_text(KERNEL_SOURCE, encoding="utf-8")
    monkeypatch.syspath_prepend(str(tmp_path))
    first = _load(file, "tiny_kernel_a")
    assert not compiled_or_cached(first.twice)
    assert first.twice(1.5) == 3.0
    assert compiled_or_cached(first.twice)
    again = _load(file, "tiny_kernel_b")  # a new process's view: nothing compiled, cached
    assert not again.twice.signatures
    assert compiled_or_cached(again.twice)
    assert not compiled_or_cached(again.twice, numba.njit(lambda x: x))  # every one counts
    assert compiled_or_cached()
    file.write_text(KERNEL_SOURCE + "\n# edited\n", encoding="utf-8")
    os.utime(file, (1e9, 1e9))  # another modification time: numba's source stamp changes
    edited = _load(file, "tiny_kernel_c")
    assert not compiled_or_cached(edited.twice)


def test_a_kernels_form_is_at_hand_only_where_that_form_is_compiled_or_cached():
    """A KernelForm asks for the signatures of one specialisation: the path kernel compiled
    for a Phong-only scene (non_phong None) is not at hand for a scene with a metal, in this
    process or in the cache's index."""
    from numba.core import types

    from spectral.backend import KernelForm

    def kernel(o, films, non_phong):  # the arguments' names are what a form names
        pass

    phong = (types.float64[:, :], types.none, types.none)

    class Index:
        def __init__(self, keys):
            self.keys = keys

        def _load_index(self):
            return {key: "file" for key in self.keys}

    class Dispatcher:
        def __init__(self, signatures=(), cached=()):
            self.py_func, self.signatures = kernel, list(signatures)
            self._cache = type("Cache", (), {"_cache_file": Index(cached)})()

    plain_form = (("films", True), ("non_phong", True))
    general_form = (("films", True), ("non_phong", False))
    for compiled in (Dispatcher(signatures=[phong]), Dispatcher(cached=[(phong, "magic", ())])):
        assert compiled_or_cached(compiled)  # some form: at hand
        assert compiled_or_cached(KernelForm(compiled, plain_form))
        assert not compiled_or_cached(KernelForm(compiled, general_form))
    general = (types.float64[:, :], types.none, types.boolean)
    assert compiled_or_cached(KernelForm(Dispatcher(signatures=[general]), general_form))


def test_a_path_render_asks_for_its_scenes_form_of_the_kernel(tmp_path):
    from spectral.renderer.path_compiled import kernels
    from spectral.renderer.path_kernel import path_kernel
    from spectral.renderer.wave_kernel import wave_kernel

    (diffuse,) = kernels(sp.load_scene("cornell_box"))  # the wave form (wave_fits)
    (plain,) = kernels(sp.load_scene("two_lights"))  # Phong's, with point lights
    (general,) = kernels(sp.load_scene("rough_metals"))
    (films,) = kernels(sp.load_scene("soap_bubble"))
    # sobol numbers, its 31 primitives in lanes
    assert diffuse.none == (("independent", True), ("walk", True))
    assert diffuse.dispatcher is wave_kernel
    assert plain.none == (("films", True), ("non_phong", True))
    assert general.none == (("films", True), ("non_phong", False))
    assert films.none == (("films", False), ("non_phong", False))
    assert plain.dispatcher is general.dispatcher is films.dispatcher is path_kernel


def test_a_larger_diffuse_scene_asks_for_the_wave_form_that_walks_the_bvh(monkeypatch):
    from spectral.rays import kernels as K
    from spectral.renderer.path_compiled import kernels

    monkeypatch.setattr(K, "LANE_PRIMS", 30)  # the Cornell box's 31 primitives: too many
    (diffuse,) = kernels(sp.load_scene("cornell_box"))
    assert diffuse.none == (("independent", True), ("walk", False))


def test_the_first_compiles_notice_estimates_the_scenes_form():
    from spectral.renderer.render import INTEGRATORS

    path = INTEGRATORS["path"]
    assert path.compile_seconds(sp.load_scene("cornell_box")) == 15.0  # the diffuse fast path
    assert path.compile_seconds(sp.load_scene("two_lights")) == 8.0  # Phong alone
    assert path.compile_seconds(sp.load_scene("rough_metals")) == 23.0
    assert path.compile_seconds() == 23.0  # no scene: the larger
    assert INTEGRATORS["direct"].compile_seconds(sp.load_scene("cornell_box")) == 8.0


def test_the_ray_kernels_check_sees_a_compiled_engine():
    objects = [sp.scene_from_dict({
        "materials": [{"name": "w", "diffuse": 0.5}],
        "objects": [{"kind": "sphere", "radius": 1, "material": "w"}],
    }).objects[0]]  # fmt: skip
    rays = RayEngine(objects)
    o = np.array([[0.0, 0.0, 5.0]])
    d = np.array([[0.0, 0.0, -1.0]])
    assert rays.intersect(o, d)[1][0] == pytest.approx(4.0)
    assert rays.occluded(o, d)[0]
    assert compiled_or_cached(*ray_kernels())


# --- the first compile is announced -------------------------------------------------------


@pytest.mark.parametrize("integrator", ["direct", "path"])
def test_a_first_compile_says_what_compiles_once(integrator, monkeypatch, capsys):
    """On an "empty cache" a compiled render prints one line before it compiles: what, about
    how long, once per installation; a render whose kernels are at hand prints nothing."""
    monkeypatch.setenv("SPECTRAL_BACKEND", "compiled")
    monkeypatch.setattr(backend, "compiled_or_cached", lambda *dispatchers: False)
    scene = _scene(integrator)
    sp.render(scene, ("rgb",), progress=False)
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith(f"spectral: compiling the {integrator} integrator's kernels")
    assert "CPU s; once per installation" in lines[0] and "spectral compile" in lines[0]
    monkeypatch.undo()
    monkeypatch.setenv("SPECTRAL_BACKEND", "compiled")
    sp.render(scene, ("rgb",), progress=False)  # compiled now: nothing to say
    assert capsys.readouterr().err == ""


def test_a_large_scenes_bvh_build_announces_its_compile_unless_a_render_has(monkeypatch, capsys):
    """A BVH of 256 primitives or more compiles its builders on an "empty cache": alone, it
    says so in one line; within a render's first compile, the render's line is the only one."""
    from dataclasses import replace

    from spectral.rays.engine import PYTHON_BUILD_MAX
    from spectral.scene.shapes import Sphere

    monkeypatch.setenv("SPECTRAL_BACKEND", "compiled")
    monkeypatch.setattr(backend, "compiled_or_cached", lambda *dispatchers: False)
    scene = _scene("path")
    ball = scene.objects[0]
    assert isinstance(ball, Sphere)
    many = tuple(
        replace(ball, radius=0.01, center=np.array([0.02 * i - 3, 0.5, -1.0]))
        for i in range(PYTHON_BUILD_MAX)
    )
    RayEngine(many)
    lines = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("spectral: compiling the BVH builder")
    sp.render(replace(scene, objects=scene.objects + many), ("rgb",), progress=False)
    lines = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(lines) == 1, lines
    assert lines[0].startswith("spectral: compiling the path integrator's kernels")


def test_quiet_keeps_a_first_compile_to_its_one_line(tmp_path, monkeypatch):
    from conftest import run_cli

    monkeypatch.setenv("SPECTRAL_BACKEND", "compiled")
    monkeypatch.setattr(backend, "compiled_or_cached", lambda *dispatchers: False)
    scene = os.path.join(REPO, "spectral", "scenes", "two_lights.toml")
    out = tmp_path / "x.exr"
    done = run_cli("render", scene, "--resolution", "8x5", "--out", out, "--quiet")
    assert done.returncode == 0, done.stderr
    assert done.stderr.count("\n") == 1 and "compiling the direct integrator" in done.stderr
    assert out.exists()


def test_spectral_compile_compiles_every_group_ahead_of_time(tmp_path):
    """``spectral compile`` renders each group's tiny scene on the compiled backend and
    writes nothing; afterwards every integrator's kernels are at hand."""
    from conftest import run_cli

    from spectral.cli.compile import BUILDERS, GROUPS
    from spectral.rays.engine import bvh_builders
    from spectral.renderer.render import INTEGRATORS

    done = run_cli("compile", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    for name in (BUILDERS, *(group[0] for group in GROUPS)):
        assert re.search(rf"^{re.escape(name)}: [\d.]+ CPU s$", done.stdout, re.M), done.stdout
    assert "kernels cached in" in done.stdout
    assert list(tmp_path.iterdir()) == []  # nothing written
    for integrator in INTEGRATORS.values():
        assert compiled_or_cached(*integrator.compiled_kernels())
    assert compiled_or_cached(*bvh_builders())


# --- kernel tables packed by name ---------------------------------------------------------


def test_kernel_records_are_made_by_name_and_checked_field_by_field():
    from collections import namedtuple

    from spectral.backend import kernel_record

    Pair = namedtuple("Pair", "weights ids")
    schema = {"weights": "f8 2", "ids": "i8 1"}
    weights, ids = np.zeros((2, 3)), np.arange(3, dtype=np.int64)
    made = kernel_record(Pair, schema, ids=ids, weights=weights)  # any order: by name
    assert made.weights is weights and made.ids is ids
    with pytest.raises(TypeError, match=r"Pair: missing \['ids'\], unknown \['idz'\]"):
        kernel_record(Pair, schema, weights=weights, idz=ids)
    with pytest.raises(TypeError, match=r"Pair.ids: expected i8 1 \(C-contiguous\), found float64"):
        kernel_record(Pair, schema, weights=weights, ids=ids.astype(float))
    with pytest.raises(TypeError, match=r"Pair\.weights: expected f8 2"):
        kernel_record(Pair, schema, weights=np.zeros((3, 2)).T, ids=ids)  # not contiguous


def test_the_kernels_tables_declare_every_field():
    from spectral.renderer import path_compiled as pc
    from spectral.renderer import tables

    for record, schema in (
        (pc.Bvh, pc.BVH), (pc.Geometry, pc.GEOMETRY), (pc.Surfaces, pc.SURFACES),
        (tables.DirectLights, tables.DIRECT_LIGHTS), (pc.Emitters, pc.EMITTERS),
        (pc.Params, pc.PARAMS),
    ):  # fmt: skip
        assert set(schema) == set(record._fields), record.__name__


def test_spectral_compile_does_not_announce_itself(tmp_path, monkeypatch):
    """On an "empty cache" a render announces its first compile; ``spectral compile``, the
    compile that line points to, does not."""
    from conftest import run_cli

    monkeypatch.setattr(backend, "compiled_or_cached", lambda *dispatchers: False)
    done = run_cli("compile", "--quiet", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "compiling the" not in done.stderr and done.stdout == ""


# --- numba's cache, corrupt or out of reach ------------------------------------------------

GUARDED_KERNEL = """
import sys
from spectral.backend import JIT, compiled_or_cached, njit


@njit(**JIT)
def twice(x):
    return 2.0 * x


print(compiled_or_cached(twice), twice(1.5))
"""


def _run_python(code_or_args, env_changes, cwd):
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_CACHE")}
    env.update(env_changes)
    env["PYTHONPATH"] = os.pathsep.join([REPO, str(cwd)])
    args = code_or_args if isinstance(code_or_args, list) else ["-c", code_or_args]
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, env=env,
                          cwd=cwd, timeout=300)  # fmt: skip


def _spoil(path, how: str) -> None:
    data = path.read_bytes()
    path.write_bytes({"garbage": os.urandom(len(data)), "truncated": data[: len(data) // 2],
                      "empty": b""}[how])  # fmt: skip


@pytest.mark.parametrize("files", ["index", "data", "both"])
@pytest.mark.parametrize("how", ["garbage", "truncated", "empty"])
def test_an_unreadable_kernel_cache_is_compiled_over_with_one_line(tmp_path, how, files):
    """Garbage, truncated or empty index (.nbi) or data (.nbc) files: the kernel compiles
    again (the one note says where), its cache is written anew, and the next process
    loads it with nothing to say."""
    (tmp_path / "guarded.py").write_text(GUARDED_KERNEL, encoding="utf-8")
    env = {"NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    first = _run_python(["guarded.py"], env, tmp_path)
    assert first.returncode == 0 and first.stdout.split() == ["False", "3.0"], first.stderr
    written = sorted((tmp_path / "cache").rglob("guarded.twice-*"))
    assert [p.suffix for p in written] == [".nbc", ".nbi"]
    for path in written:
        if files == "both" or (path.suffix == ".nbi") == (files == "index"):
            _spoil(path, how)
    again = _run_python(["guarded.py"], env, tmp_path)
    assert again.returncode == 0, again.stderr
    # A spoilt index is not at hand (a small render would run on numpy); a spoilt data
    # file behind a good index is found when loading it.
    assert again.stdout.split() == [str(files == "data"), "3.0"]
    notes = again.stderr.strip().splitlines()
    assert len(notes) == 1 and notes[0].startswith("spectral: note: numba's kernel cache in")
    assert "guarded.twice-" in notes[0] and "compiling the kernels again" in notes[0]
    third = _run_python(["guarded.py"], env, tmp_path)
    assert third.returncode == 0 and third.stdout.split() == ["True", "3.0"], third.stderr
    assert third.stderr == ""


def test_a_small_render_ignores_a_cache_of_garbage(tmp_path):
    """Every kernel a render needs has a garbage index and data file in NUMBA_CACHE_DIR:
    the small render needs no compiled kernel, so it runs on numpy and succeeds."""
    spoil = (
        "import os\n"
        "from spectral.renderer.render import INTEGRATORS\n"
        "for d in INTEGRATORS['direct'].compiled_kernels():\n"
        "    index = d._cache._cache_file._index_path\n"
        "    os.makedirs(os.path.dirname(index), exist_ok=True)\n"
        "    for path in (index, index[:-4] + '.1.nbc'):\n"
        "        open(path, 'wb').write(os.urandom(64))\n"
    )
    env = {"NUMBA_CACHE_DIR": str(tmp_path / "cache"), "SPECTRAL_BACKEND": "auto"}
    assert _run_python(spoil, env, tmp_path).returncode == 0
    assert len(list((tmp_path / "cache").rglob("*.nbi"))) >= 3
    done = _run_python(["-m", "spectral", "render", "colorchecker", "--out", "c.exr",
                        "--resolution", "16x12", "--quiet"], env, tmp_path)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr and (tmp_path / "c.exr").exists()


def test_no_writable_cache_location_compiles_in_the_process_with_one_line(tmp_path):
    """numba finds no writable cache location (NUMBA_CACHE_DIR under a regular file, and
    only the user-provided and user-wide locators, as for a read-only install with an
    unwritable home): kernels compile and run, one note says so, renders succeed."""
    (tmp_path / "file").write_text("not a folder", encoding="utf-8")
    (tmp_path / "guarded.py").write_text(GUARDED_KERNEL, encoding="utf-8")
    env = {
        "NUMBA_CACHE_DIR": str(tmp_path / "file" / "numba"),
        "XDG_CACHE_HOME": str(tmp_path / "file" / "xdg"),
        "HOME": str(tmp_path / "file"),
        "NUMBA_CACHE_LOCATOR_CLASSES": "UserProvidedCacheLocator,UserWideCacheLocator",
    }
    done = _run_python(["guarded.py"], env, tmp_path)
    assert done.returncode == 0 and done.stdout.split() == ["False", "3.0"], done.stderr
    notes = done.stderr.strip().splitlines()
    assert len(notes) == 1 and "numba has no writable cache location" in notes[0], notes
    assert "set NUMBA_CACHE_DIR to a writable folder" in notes[0]
    render = _run_python(["-m", "spectral", "render", "colorchecker", "--out", "c.exr",
                          "--resolution", "16x12", "--quiet"], env, tmp_path)  # fmt: skip
    assert render.returncode == 0, render.stderr
    # At most once; a render this small runs on numpy without importing numba at all
    # (test_a_render_below_numpy_sooner_in_a_fresh_process_imports_no_numba): no note.
    assert render.stderr.count("numba has no writable cache location") == 0
    assert (tmp_path / "c.exr").exists()


def test_sigterm_during_the_first_compile_stops_at_once(tmp_path):
    """The first compile runs on a helper thread: SIGTERM two seconds into the path
    kernels' compile (tens of CPU seconds, long calls into LLVM) ends the command at once,
    with its usual exit status and message, nothing written and no wait for the compile."""
    import signal
    import time

    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_CACHE")}
    env.update(PYTHONPATH=REPO, SPECTRAL_BACKEND="compiled",
               NUMBA_CACHE_DIR=str(tmp_path / "cache"))  # fmt: skip
    out = str(tmp_path / "x.exr")
    command = [sys.executable, "-m", "spectral", "render", "cornell_box", "--out", out,
               "--resolution", "16x16", "--samples", "1", "--quiet"]  # fmt: skip
    child = subprocess.Popen(command, stderr=subprocess.PIPE, text=True, env=env)
    try:
        first = child.stderr.readline()
        assert "spectral: compiling the path integrator's kernels" in first, first
        time.sleep(2.0)
        sent = time.monotonic()
        child.send_signal(signal.SIGTERM)
        code = child.wait(timeout=120)
        took = time.monotonic() - sent
        rest = child.stderr.read()
    finally:
        child.kill()
        child.wait()
    assert code == 128 + signal.SIGTERM, rest
    assert "spectral: stopped by SIGTERM; no partial output left" in rest
    assert took < 1.0, took
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cache"]


NUMBA_UNTOUCHED = """
import sys
import spectral as sp
scene = sp.load_scene(sp.example_scene_path("colorchecker"))
result = sp.render(scene, ("rgb",), camera=scene.camera.with_resolution(16, 12), progress=False)
print("numba" in sys.modules)
"""


def test_a_render_below_numpy_sooner_in_a_fresh_process_imports_no_numba():
    """Deciding that a small render runs on numpy looked its kernels up first, importing
    numba and the kernel modules (about 0.45 s of the 0.5 s the rule is there to save)."""
    env = {k: v for k, v in os.environ.items() if k != "SPECTRAL_BACKEND"}
    done = subprocess.run(
        [sys.executable, "-c", NUMBA_UNTOUCHED], env=env, capture_output=True, text=True,
        timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert done.stdout.split()[-1] == "False"


@pytest.mark.parametrize("integrator", ["direct", "path"])
def test_after_a_compiled_render_a_small_one_runs_compiled(integrator, monkeypatch):
    """Once numba has run in the process a small render runs compiled; with the rule
    "every kernel has run" the path integrator never got there (its kernel runs the ray
    engine's traversals inlined, so their dispatchers keep no signature)."""
    from spectral.renderer.render import INTEGRATORS, render_backend

    scene = _scene(integrator)
    monkeypatch.setenv("SPECTRAL_BACKEND", "compiled")
    sp.render(scene, ("rgb",), progress=False)
    monkeypatch.delenv("SPECTRAL_BACKEND")
    assert render_backend(integrator, 4) == "compiled"
    assert 4 < INTEGRATORS[integrator].numpy_sooner


# --- the kernels' sources in every cache key ----------------------------------------------


def test_the_kernels_sources_are_every_kernel_module_and_what_it_imports_from(tmp_path):
    """A kernel module's edit, or one of a package module it imports names from (device
    functions, constants), changes the digest; another module's does not."""
    from spectral.backend import kernel_source_files, sources_digest

    root = tmp_path / "pkg"
    (root / "sub").mkdir(parents=True)
    files = {
        "__init__.py": "",
        "top.py": "X = 1\n",
        "unrelated.py": "Y = 2\n",
        "sub/__init__.py": "",
        "sub/consts.py": "K = 3\n",
        "sub/film.py": "F = 4\n",
        "sub/a_kernel.py": (
            "from .consts import K\nfrom ..top import (\n    X,\n)\nfrom . import film\n"
        ),
    }
    for name, text in files.items():
        (root / name).write_text(text, encoding="utf-8")
    listed = {f.relative_to(root).as_posix() for f in kernel_source_files(root)}
    assert listed == {
        "sub/a_kernel.py",
        "sub/consts.py",
        "top.py",
        "sub/__init__.py",
        "sub/film.py",
    }
    before = sources_digest(root)
    (root / "unrelated.py").write_text("Y = 5\n", encoding="utf-8")
    assert sources_digest(root) == before
    for name in ("sub/consts.py", "top.py", "sub/film.py", "sub/a_kernel.py"):
        (root / name).write_text(files[name] + "# edited\n", encoding="utf-8")
        assert sources_digest(root) != before, name
        before = sources_digest(root)
    package = Path(backend.__file__).parent
    ours = {f.relative_to(package).as_posix() for f in kernel_source_files(package)}
    assert {"renderer/bsdf_kernel.py", "renderer/direct_kernel.py", "rng.py", "backend.py"} <= ours


GUARDED_KERNEL_SOURCE = """
from spectral.backend import JIT, njit


@njit(**JIT)
def thrice(x):
    return 3.0 * x
"""


def test_a_cached_kernel_made_from_other_kernel_sources_is_compiled_again(tmp_path, monkeypatch):
    """numba's cache checks a kernel's own file alone; the project's key also holds the
    digest of every kernel source, so a kernel cached before another kernel module changed
    is neither taken as at hand nor loaded: it compiles again."""
    file = tmp_path / "tiny_guarded_kernel.py"
    file.write_text(GUARDED_KERNEL_SOURCE, encoding="utf-8")
    monkeypatch.syspath_prepend(str(tmp_path))
    first = _load(file, "tiny_guarded_a")
    assert first.thrice(2.0) == 6.0
    again = _load(file, "tiny_guarded_b")
    assert compiled_or_cached(again.thrice)
    assert again.thrice(2.0) == 6.0 and again.thrice.stats.cache_hits  # loaded
    monkeypatch.setattr(backend, "kernel_sources_digest", lambda: "another tree")
    edited = _load(file, "tiny_guarded_c")
    assert not compiled_or_cached(edited.thrice)
    assert edited.thrice(2.0) == 6.0
    assert not edited.thrice.stats.cache_hits and edited.thrice.stats.cache_misses


RUNTIME_KERNEL = """
import numpy as np
from numba.core.runtime import nrtdynmod
from spectral.backend import JIT, njit

if {forbid_compile}:  # the runtime must come from its file
    def refuse(ctx):
        raise AssertionError("numba's runtime compiled")
    nrtdynmod.create_nrt_module = refuse


@njit(**JIT)
def ramp(n):  # allocates: numba's runtime at work
    return np.arange(n) * 0.5


@njit  # not cached: compiled here, linked against the runtime
def total(a):
    return np.cumsum(a)[-1]


a = ramp(5)
print(a.sum(), total(a))
"""


def test_numbas_runtime_is_read_from_its_cached_object_code(tmp_path):
    """The first process compiles numba's runtime and leaves its object code beside the
    kernel cache; the next reads it (compiling it would fail there) and both cached and
    freshly compiled kernels that allocate run; a damaged file is compiled over."""
    env = {"NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    (tmp_path / "first.py").write_text(RUNTIME_KERNEL.format(forbid_compile=False), "utf-8")
    (tmp_path / "again.py").write_text(RUNTIME_KERNEL.format(forbid_compile=True), "utf-8")
    first = _run_python(["first.py"], env, tmp_path)
    assert first.returncode == 0 and first.stdout.split() == ["5.0", "5.0"], first.stderr
    (runtime,) = (tmp_path / "cache").rglob("numba-runtime-*.bin")
    again = _run_python(["again.py"], env, tmp_path)
    assert again.returncode == 0 and again.stdout.split() == ["5.0", "5.0"], again.stderr
    assert again.stderr == ""
    _spoil(runtime, "truncated")
    spoilt = _run_python(["again.py"], env, tmp_path)
    assert spoilt.returncode != 0 and "numba's runtime compiled" in spoilt.stderr
    mended = _run_python(["first.py"], env, tmp_path)
    assert mended.returncode == 0 and mended.stdout.split() == ["5.0", "5.0"], mended.stderr
    assert _run_python(["again.py"], env, tmp_path).returncode == 0


LAZY_KERNEL = """
import llvmlite.binding as ll
import numpy as np
from spectral.backend import JIT, elf_defined_symbols, njit

parsed = []
parse = ll.parse_bitcode
ll.parse_bitcode = lambda data: parsed.append(len(data)) or parse(data)


@njit(**JIT)
def ramp(n):
    return np.arange(n) * 0.5


a = ramp(5)
loaded = len(parsed)
library = ramp.overloads[ramp.signatures[0]].library
if library._compiled_object is None:  # read from the cache (numba lets go of it)
    print("loaded", "-", loaded)
else:  # compiled here
    name, kind, (code, bitcode) = library.serialize_using_object_code()
    module = parse(bitcode)
    defined = {g.name for g in [*module.functions, *module.global_variables]
               if not g.is_declaration and g.linkage.name not in ("private", "internal")}
    print(kind, elf_defined_symbols(code) == defined, loaded)


from numba import njit as plain


@plain
def total(n):  # links ramp's library into its own: its bitcode is read now
    return ramp(n).sum()


print(a.sum(), total(5), len(parsed) > loaded)
"""


def test_a_cached_kernel_loads_from_its_object_code_and_links_on_demand(tmp_path):
    """The names a compiled kernel's object code defines, read from its ELF symbol table,
    are its bitcode's; read from the cache, it is rebuilt from its object code with no
    bitcode parsed, and a kernel compiled later that calls it parses its bitcode then and
    runs."""
    if sys.platform != "linux":
        pytest.skip("the object code is ELF on Linux only (elsewhere numba's own load)")
    (tmp_path / "lazy.py").write_text(LAZY_KERNEL, encoding="utf-8")
    env = {"NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    first = _run_python(["lazy.py"], env, tmp_path)
    assert first.returncode == 0, first.stderr
    assert first.stdout.split()[:2] == ["object", "True"]
    again = _run_python(["lazy.py"], env, tmp_path)
    assert again.returncode == 0, again.stderr
    assert again.stdout.split() == ["loaded", "-", "0", "5.0", "5.0", "True"]

    assert backend.elf_defined_symbols(b"\xcf\xfa\xed\xfe" + bytes(60)) is None  # Mach-O


NUMBA_IMPORT = """
import sys
from spectral.backend import leave_out_blas_probe
leave_out_blas_probe()  # as the command does
import spectral.rng_kernel  # its decorator imports numba
from numba.core import config
print("yaml" in sys.modules, config.DEBUG_CACHE)
import yaml  # importable again
"""


def test_the_commands_numba_reads_its_settings_file_only_where_there_is_one(tmp_path):
    """The command imports numba without PyYAML unless the working folder holds numba's
    settings file, which numba then reads."""
    done = _run_python(NUMBA_IMPORT, {}, tmp_path)
    assert done.returncode == 0 and done.stdout.split() == ["False", "0"], done.stderr
    (tmp_path / ".numba_config.yaml").write_text("debug_cache: 1\n", encoding="utf-8")
    done = _run_python(NUMBA_IMPORT, {}, tmp_path)
    assert done.returncode == 0 and done.stdout.split() == ["True", "1"], done.stderr


def test_a_small_render_of_plain_meshes_runs_compiled_from_the_cache(monkeypatch):
    """Below the path integrator's numpy_sooner numpy is the sooner backend, unless the
    numpy ray engine would first import trimesh for the scene's meshes (plain OBJ meshes
    are read without it): then the cached kernels run (an empty cache still means numpy)."""
    from spectral.renderer import render as skeleton

    monkeypatch.delenv("SPECTRAL_BACKEND", raising=False)
    monkeypatch.setattr(backend, "_numba_has_run", lambda kernels: False)  # a fresh process
    box, spheres = sp.load_scene("cornell_box"), sp.load_scene("glass_spheres")
    monkeypatch.setitem(sys.modules, "trimesh", None)  # not imported yet
    del sys.modules["trimesh"]
    assert skeleton.numpy_engine_imports_trimesh(box)
    assert not skeleton.numpy_engine_imports_trimesh(spheres)
    monkeypatch.setattr(backend, "compiled_or_cached", lambda *dispatchers: True)
    assert skeleton.render_backend("path", 4, box) == "compiled"
    assert skeleton.render_backend("path", 4, spheres) == "numpy"
    assert skeleton.render_backend("path", 4) == "numpy"
    monkeypatch.setattr(backend, "compiled_or_cached", lambda *dispatchers: False)
    assert skeleton.render_backend("path", 4, box) == "numpy"  # no first compile for it
