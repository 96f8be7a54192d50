"""The README and docs/: the README's first two commands, its length, links that resolve,
and no development history in the pages or the sources; the exposure cap as documented and
docs/api.md's example run from another folder."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
README = REPO / "README.md"
PAGES = [README, *sorted((REPO / "docs").glob("*.md"))]

FIRST_COMMANDS = (
    "python3 -m venv .venv && .venv/bin/pip install -q . && .venv/bin/spectral demo\n"
    "python3 -m venv .venv && .venv/bin/pip install -q '.[test]' && .venv/bin/python -m pytest -q\n"
)
# [text](target) and ![alt](target); a target ends at whitespace or the closing bracket.
LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
HISTORY = [
    re.compile(r"\bissue \d+\b", re.IGNORECASE),
    re.compile(r"\blast session\b", re.IGNORECASE),
    re.compile(r"\bthis session\b", re.IGNORECASE),
]


def test_the_readme_begins_with_the_two_commands_in_a_fenced_block():
    text = README.read_text(encoding="utf-8")
    lines = text.splitlines(keepends=True)
    if lines and lines[0].startswith("# "):  # the title may come first
        lines = lines[1:]
    body = "".join(lines).lstrip("\n")
    assert body.startswith("```\n" + FIRST_COMMANDS + "```\n")


def test_the_readme_is_short():
    assert len(README.read_text(encoding="utf-8").splitlines()) <= 220


def test_the_docs_folder_has_its_pages():
    names = {page.name for page in PAGES}
    for name in (
        "scene-format.md",
        "cli.md",
        "sensor.md",
        "physics.md",
        "api.md",
        "experiments.md",
        "benchmarks.md",
        "architecture.md",
    ):
        assert name in names


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_every_relative_link_resolves(page):
    text = page.read_text(encoding="utf-8")
    links = LINK.findall(text)
    assert links or page.name != "README.md"
    for target in links:
        if re.match(r"^[a-z][a-z0-9+.-]*:", target, re.IGNORECASE) or target.startswith("#"):
            continue  # a URL, a mailto: or a link within the page
        path = target.split("#", 1)[0]
        assert (page.parent / path).exists(), f"{page.name}: {target} does not exist"


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_no_page_tells_development_history(page):
    text = page.read_text(encoding="utf-8")
    for pattern in HISTORY:
        found = pattern.search(text)
        assert found is None, f"{page.name}: {found.group(0)!r}"


ARCHITECTURE = REPO / "docs" / "architecture.md"
EXAMPLE = re.compile(r"```python\n(# example: (\w+)\n.*?)```", re.S)


def test_the_architecture_page_has_its_worked_examples():
    names = [name for _, name in EXAMPLE.findall(ARCHITECTURE.read_text(encoding="utf-8"))]
    assert names == ["integrator", "material", "light", "experiment"]


@pytest.mark.parametrize(
    "code", [c for c, _ in EXAMPLE.findall(ARCHITECTURE.read_text(encoding="utf-8"))],
    ids=[n for _, n in EXAMPLE.findall(ARCHITECTURE.read_text(encoding="utf-8"))],
)  # fmt: skip
def test_the_architecture_pages_worked_examples_run(code, tmp_path, monkeypatch, capsys):
    """Each worked example runs as written (a new integrator registered and rendering; a
    glass slab's absorption by hand; a spot light's radiance under and beyond its cone; an
    experiment's core), from another
    folder, on the numpy backend (no first compile)."""
    from spectral.renderer import render as skeleton
    from spectral.scene import settings

    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("SPECTRAL_BACKEND", "numpy")
    monkeypatch.setattr(skeleton, "INTEGRATORS", dict(skeleton.INTEGRATORS))
    monkeypatch.setattr(settings, "INTEGRATORS", list(settings.INTEGRATORS))
    monkeypatch.setattr(settings, "DEFAULT_MAX_DEPTH", dict(settings.DEFAULT_MAX_DEPTH))
    import sys
    import types

    module = types.ModuleType("architecture_example")  # dataclasses look their module up
    monkeypatch.setitem(sys.modules, module.__name__, module)
    exec(compile(code, str(ARCHITECTURE), "exec"), module.__dict__)
    printed = capsys.readouterr().out
    if "register_integrator" in code:
        assert printed.strip() == "(48, 64, 3)"
        assert "albedo" in skeleton.INTEGRATORS
    elif '"transmittance": t' in code:  # the slab's R + T with Beer–Lambert inside
        assert printed.split() == ["1.0"]
    elif '"kind": "spot"' in code:  # under the spot kd/π · I/r²; beyond its cone nothing
        assert printed.split() == ["1.0", "0.0"]
    else:  # the drift grows as the light leaves the space's white (D65) for warmer ones
        drifts = [float(line.split()[1]) for line in printed.splitlines()]
        assert drifts[0] > drifts[1] > drifts[2] > 0


def test_docs_give_the_exposure_cap():
    from pathlib import Path

    from spectral.scene.camera import MAX_EXPOSURE_EV

    repo = Path(__file__).parents[1]
    pages = [repo / "README.md", *sorted((repo / "docs").glob("*.md"))]
    docs = "\n".join(page.read_text(encoding="utf-8") for page in pages)
    assert "any finite EV" not in docs
    cli = (repo / "docs" / "cli.md").read_text(encoding="utf-8")
    assert f"EV from −{MAX_EXPOSURE_EV:g} to {MAX_EXPOSURE_EV:g}" in cli


def test_no_script_or_module_names_an_internal_issue_number():
    """The experiment and benchmark scripts take their --help text from their docstrings;
    neither those nor the package's texts point at the project's issue tracker."""
    from conftest import REPO

    sources = [*(REPO / "scripts").glob("*.py"), *(REPO / "spectral").rglob("*.py")]
    assert len(sources) > 20
    for path in sources:
        text = path.read_text(encoding="utf-8")
        assert not re.search(r"\bissues? \d", text, re.IGNORECASE), path.name


def test_the_api_docs_python_example_runs_from_another_folder(tmp_path, monkeypatch, capsys):
    from conftest import REPO

    text = (REPO / "docs" / "api.md").read_text(encoding="utf-8")
    block = text.split("## Example", 1)[1].split("```python\n", 1)[1].split("```", 1)[0]
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    exec(compile(block, "docs/api.md", "exec"), namespace)
    assert namespace["de"].shape == (48, 64)
    # The example's comments quote what it prints: the light budget, then the prism's events.
    budget_line = capsys.readouterr().out.splitlines()[0]
    photons, lumens = (float(v) for v in budget_line.split())
    assert photons == pytest.approx(2.79e18, rel=2e-3) and lumens == pytest.approx(683, rel=1e-3)
    assert [e.event for e in namespace["path"].events] == ["refract", "refract", "miss"]
