"""Every name in ``spectral.__all__`` has a numpydoc Examples section, and its examples run.

Each name's docstring is collected with :class:`doctest.DocTestFinder` (not recursing into
methods) and run as its own test. The constants (plain numbers and a grid instance carry
no docstring of their own) keep their examples in the docstring of the module that defines
them; those examples must show the constant by name.
"""

from __future__ import annotations

import doctest
import importlib
import inspect
import itertools
import os

import pytest

os.environ.setdefault("COLOUR_SCIENCE__FILTER_USAGE_WARNINGS", "1")

import spectral

CONSTANTS = {
    "DEFAULT_GRID": "spectral.spectra.spectrum",
    "K_M_LM_PER_W": "spectral.units",
    "PLANCK_J_S": "spectral.units",
    "SPEED_OF_LIGHT_M_S": "spectral.units",
}
"""The constants in ``__all__`` and the module whose docstring holds their examples."""

FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE


def _documented(name: str):
    """The object whose docstring documents ``name``, and that docstring."""
    if name in CONSTANTS:
        module = importlib.import_module(CONSTANTS[name])
        return module, inspect.getdoc(module) or ""
    obj = getattr(spectral, name)
    return obj, obj.__doc__ or ""


def _examples(name: str) -> doctest.DocTest | None:
    obj, _ = _documented(name)
    finder = doctest.DocTestFinder(recurse=False)
    found = [test for test in finder.find(obj, name=f"spectral.{name}", globs={}) if test.examples]
    return found[0] if found else None


def test_the_constants_are_in_all():
    assert set(CONSTANTS) <= set(spectral.__all__)


@pytest.mark.parametrize("name", spectral.__all__)
def test_the_docstring_has_numpydoc_examples(name):
    _, doc = _documented(name)
    lines = [line.strip() for line in inspect.cleandoc(doc).splitlines()]
    assert any(
        line == "Examples" and following.startswith("---")
        for line, following in itertools.pairwise(lines)
    ), f"spectral.{name}: no Examples section"
    test = _examples(name)
    assert test is not None, f"spectral.{name}: no doctest in its docstring"
    if name in CONSTANTS:
        assert any(name in example.source for example in test.examples), (
            f"spectral.{name}: the module docstring's examples do not show it"
        )


@pytest.fixture
def example_environment(monkeypatch):
    """colour-science quiet, and the numpy engine for the render examples (the compiled
    engine's first compile takes tens of seconds)."""
    monkeypatch.setenv("COLOUR_SCIENCE__FILTER_USAGE_WARNINGS", "1")
    monkeypatch.setenv("SPECTRAL_BACKEND", "numpy")


@pytest.mark.parametrize("name", spectral.__all__)
def test_the_examples_run(name, example_environment):
    test = _examples(name)
    if test is None:
        pytest.fail(f"spectral.{name}: no doctest in its docstring")
    runner = doctest.DocTestRunner(optionflags=FLAGS)
    messages: list[str] = []
    runner.run(test, out=messages.append)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, "".join(messages)
