"""Start-up cost, colour-science's warnings, progress output and memory of long work."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import warnings

from conftest import REPO


def run_python(code: str) -> subprocess.CompletedProcess:
    """``python -c CODE`` in a fresh interpreter whose environment does not silence
    colour-science (the test session's conftest does)."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("COLOUR_SCIENCE__")}
    env.pop("PYTHONWARNINGS", None)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO), env.get("PYTHONPATH")]))
    return subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120
    )


# --- start-up -----------------------------------------------------------------------------

STARTUP = """
import json, sys
from spectral.cli import main
try:
    main(["--help"])
except SystemExit:
    pass
after_help = {m: m in sys.modules for m in ("colour", "matplotlib")}
import spectral as sp
scene = sp.load_scene(sp.example_scene_path("colorchecker"))
sp.render(scene, ("spectral",), camera=scene.camera.with_resolution(8, 6), progress=False)
after_render = {m: m in sys.modules for m in ("colour", "matplotlib")}
import colour.plotting
plotting = callable(colour.plotting.plot_single_sd) and "matplotlib.pyplot" in sys.modules
print(json.dumps([after_help, after_render, plotting]))
"""


def test_help_imports_no_colour_science_and_a_render_no_matplotlib():
    """`spectral --help` needs neither; a render needs colour-science's data but not its
    plotting package, which (with matplotlib.pyplot) cost about 0.4 s of every command;
    colour.plotting still loads, fully, when someone asks for it."""
    done = run_python(STARTUP)
    assert done.returncode == 0, done.stderr
    after_help, after_render, plotting = json.loads(done.stdout.splitlines()[-1])
    assert after_help == {"colour": False, "matplotlib": False}
    assert after_render == {"colour": True, "matplotlib": False}
    assert plotting is True


# --- colour-science's warnings ------------------------------------------------------------

WARNINGS = """
import spectral as sp
from spectral._colour import colour, quiet
sp.spectrum_to_xyz(sp.resolve("colorchecker:1"))  # the package's own calls, quietly
colour.utilities.usage_warning("probe outside")
with quiet():
    colour.utilities.usage_warning("probe inside")
"""


def test_importing_spectral_leaves_colour_sciences_warnings_on_for_others():
    """Regression: importing spectral silenced colour-science's usage warnings for the whole
    process (a global filter), so a user's own colour-science calls never warned."""
    done = run_python(WARNINGS)
    assert done.returncode == 0, done.stderr
    assert "probe outside" in done.stderr
    assert "probe inside" not in done.stderr


def test_quiet_silences_only_colour_sciences_warnings_and_only_inside():
    from spectral._colour import colour, quiet

    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        with quiet():
            colour.utilities.usage_warning("usage")
            colour.utilities.runtime_warning("runtime")
            warnings.warn("someone else's", UserWarning, stacklevel=1)
        colour.utilities.usage_warning("after")
    assert [str(w.message) for w in seen] == ["someone else's", "after"]
