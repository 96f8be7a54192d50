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
