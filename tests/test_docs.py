"""The README and docs/: the README's first two commands, its length, links that resolve,
and no development history in the pages."""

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
    assert names == ["integrator", "experiment"]


@pytest.mark.parametrize(
    "code", [c for c, _ in EXAMPLE.findall(ARCHITECTURE.read_text(encoding="utf-8"))],
    ids=[n for _, n in EXAMPLE.findall(ARCHITECTURE.read_text(encoding="utf-8"))],
)  # fmt: skip
def test_the_architecture_pages_worked_examples_run(code, tmp_path, monkeypatch, capsys):
    """Each worked example runs as written (a new integrator registered and rendering; an
    experiment's core), from another folder, on the numpy backend (no first compile)."""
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
    else:  # the drift grows as the light leaves the space's white (D65) for warmer ones
        drifts = [float(line.split()[1]) for line in printed.splitlines()]
        assert drifts[0] > drifts[1] > drifts[2] > 0
