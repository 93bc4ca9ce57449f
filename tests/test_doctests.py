"""The examples in the docstrings of the core functions run and print what they say.

They are run on the installed package (the sources in ``python/`` have no compiled core after a
release install), so ``pytest --doctest-modules`` cannot collect them; ``doctest.testmod`` on
the imported modules does. Each example checks its values against a computation written in
the example itself (the frequency equation, ω = λ√(T/m), the trip time) or a number of
docs/model, or is structural.
"""

from __future__ import annotations

import doctest
import importlib
import types

import pytest

import cablers
import cablers.api

#: The modules whose docstring examples are run, and the least number of examples each holds
#: (so an example that is deleted or no longer collected is noticed). By name: the package
#: exports a function `cablers.exceedance` that hides the module of that name.
MODULES: list[tuple[str, int]] = [
    ("cablers.api", 3),
    ("cablers.params", 2),
    ("cablers.exceedance.responses", 1),
    ("cablers._html", 1),
]


@pytest.mark.parametrize(("name", "at_least"), MODULES, ids=[m for m, _ in MODULES])
def test_docstring_examples(name: str, at_least: int) -> None:
    module: types.ModuleType = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS, report=True, verbose=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples failed"
    finder = doctest.DocTestFinder()
    with_examples = [t for t in finder.find(module) if t.examples]
    assert len(with_examples) >= at_least, [t.name for t in with_examples]


def test_examples_are_on_the_public_names() -> None:
    # The documented examples are those of the public functions, which the API reference shows.
    names = {t.name for t in doctest.DocTestFinder().find(cablers.api) if t.examples}
    assert {
        "cablers.api.eigenvalue",
        "cablers.api.modal_properties",
        "cablers.api.resonance_length",
    } <= names
    assert cablers.eigenvalue is cablers.api.eigenvalue
