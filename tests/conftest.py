"""Shared fixtures and hypothesis profiles.

The independent references (the package ``tests/reference``) are importable because pyproject
puts ``tests`` on pytest's ``pythonpath``.
"""

from __future__ import annotations

import os

import pytest

try:
    from hypothesis import settings

    settings.register_profile("ci", max_examples=200, deadline=None)
    settings.register_profile("long", max_examples=3000, deadline=None)
    settings.register_profile("dev", max_examples=50, deadline=None)
    settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
except ImportError:  # pragma: no cover
    pass


@pytest.fixture(scope="session")
def defaults():  # type: ignore[no-untyped-def]
    import cablers

    return cablers.Params.paper()
