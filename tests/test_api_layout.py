"""``cablers.api`` keeps its public names after the split into ``cablers._api`` (issue 17)."""

from __future__ import annotations

import inspect

import cablers
import cablers.api

#: The public functions and constants of cablers.api before the split, by name.
NAMES = {
    "DEFAULT_DETERMINISTIC_ATOL",
    "DEFAULT_DETERMINISTIC_RTOL",
    "DEFAULT_MOMENT_ATOL",
    "DEFAULT_MOMENT_RTOL",
    "PSD_TOLERANCE",
    "deterministic_rhs",
    "diffusion",
    "drift",
    "eigenvalue",
    "filter_alpha",
    "linearize",
    "modal_matrices",
    "modal_properties",
    "moment_rhs",
    "monte_carlo",
    "resonance_length",
    "solve_deterministic",
    "solve_deterministic_batch",
    "solve_moments",
    "solve_moments_batch",
    "stationary_v0_variance",
    "tune_tmd",
    "instruction_set",
}


def test_every_name_is_in_api_and_the_package() -> None:
    assert NAMES | {"Frequency"} == set(cablers.api.__all__)
    for name in NAMES:
        assert getattr(cablers.api, name) is getattr(cablers, name), name
        assert name in cablers.__all__


def test_the_functions_keep_their_names_and_documentation() -> None:
    for name in NAMES:
        obj = getattr(cablers.api, name)
        if callable(obj):
            assert obj.__name__ == name
            doc = inspect.getdoc(obj) or ""
            if inspect.signature(obj).parameters:
                assert "Parameters\n----------" in doc and "Raises\n------" in doc, name
            else:
                # (A function of no arguments, `instruction_set`, that raises nothing.)
                assert "Returns\n-------" in doc, name
