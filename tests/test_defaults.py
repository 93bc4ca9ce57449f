"""The Python and Rust defaults agree: ``Params()`` against the core's ``Params::default()`` and
``Params.paper()`` against ``Params::paper()`` (read through ``_core.default_params``, which only
converts the core's values)."""

from __future__ import annotations

import dataclasses

import pytest

import cablers
from cablers import _core


@pytest.mark.parametrize(
    ("python", "paper"),
    [(cablers.Params(), False), (cablers.Params.paper(), True)],
    ids=["default", "paper"],
)
def test_every_field_equals_the_cores(python: cablers.Params, paper: bool) -> None:
    rust = dict(_core.default_params(paper))
    fields = [f.name for f in dataclasses.fields(cablers.Params)]
    assert list(rust) == fields == list(_core.PARAMS_FIELDS)
    for name in fields:
        value = getattr(python, name)
        assert type(rust[name]) is type(value), name  # int fields are ints in both
        assert rust[name] == value, name


def test_the_two_cases_differ_where_documented() -> None:
    # Params(): the consistent formulation with two modes; Params.paper(): the printed
    # equations with one mode; every other default the same (docs/model §1, §10.4).
    default, paper = _core.default_params(), _core.default_params(paper=True)
    differ = {name for name in default if default[name] != paper[name]}  # type: ignore[literal-required]
    assert differ == {"formulation", "mode_count"}
    assert (default["formulation"], default["mode_count"]) == ("consistent", 2)
    assert (paper["formulation"], paper["mode_count"]) == ("paper", 1)
