"""Stubs of the private Rust extension (checked by ``python -m mypy.stubtest cablers._core``)."""

from typing import Any, TypeAlias

import numpy as np
from numpy.typing import NDArray

_F: TypeAlias = NDArray[np.float64]

__all__ = [
    "DEFAULT_MOMENT_ATOL",
    "DEFAULT_MOMENT_RTOL",
    "MAX_MODES",
    "MAX_OUTPUT_VALUES",
    "MC_CHUNK_PATHS",
    "MC_MAX_COEFFICIENT_BYTES",
    "MC_MAX_OUTPUTS",
    "MC_MAX_STEPS",
    "PARAMS_FIELDS",
    "PSD_TOLERANCE",
    "STATE_LABELS",
    "__version__",
    "coefficients",
    "deterministic_rhs",
    "diffusion",
    "drift",
    "eigenvalue",
    "filter_alpha",
    "frequency_function",
    "linearize",
    "modal_matrices",
    "modal_properties",
    "mode_end_values",
    "moment_rhs",
    "monte_carlo",
    "resonance_length",
    "rest_systems",
    "solve_deterministic",
    "solve_deterministic_batch",
    "solve_moments",
    "solve_moments_batch",
    "state_labels",
    "state_layout",
    "stationary_v0_variance",
    "tune_tmd",
    "validate_params",
]

__version__: str
STATE_LABELS: list[str]
PARAMS_FIELDS: list[str]
DEFAULT_MOMENT_RTOL: float
DEFAULT_MOMENT_ATOL: float
PSD_TOLERANCE: float
MC_CHUNK_PATHS: int
MC_MAX_COEFFICIENT_BYTES: int
MAX_MODES: int
MAX_OUTPUT_VALUES: int
MC_MAX_STEPS: int
MC_MAX_OUTPUTS: int

def validate_params(params_: Any, stochastic: bool) -> None: ...
def state_layout(params_: Any, stochastic: bool) -> tuple[list[str], list[str]]: ...
def state_labels(mode_count: int, stochastic: bool) -> list[str]: ...
def eigenvalue(params_: Any, length_m: float, n: int) -> float: ...
def frequency_function(params_: Any, length_m: float, lambda_per_m: float) -> float: ...
def modal_properties(params_: Any, length_m: _F) -> dict[str, _F]: ...
def tune_tmd(
    params_: Any, length_m: float, mass_ratio: float, frequency: str
) -> dict[str, float]: ...
def resonance_length(params_: Any, frequency: str) -> float: ...
def deterministic_rhs(params_: Any, t_s: float, y: _F) -> _F: ...
def solve_deterministic(
    params_: Any,
    t_eval_s: _F | None,
    rtol: float,
    atol: float | _F,
    max_steps: int,
    first_step: float | None,
    max_step: float,
) -> dict[str, Any]: ...
def filter_alpha(params_: Any) -> float: ...
def stationary_v0_variance(params_: Any, alpha: float) -> float: ...
def drift(params_: Any, t_s: float, y: _F) -> _F: ...
def diffusion(params_: Any) -> _F: ...
def linearize(params_: Any, t_s: float, mean: _F, cov: _F) -> tuple[_F, _F]: ...
def moment_rhs(params_: Any, t_s: float, mean: _F, cov: _F) -> tuple[_F, _F]: ...
def coefficients(params_: Any, length_m: float) -> dict[str, Any]: ...
def solve_moments(
    params_: Any,
    t_eval_s: _F | None,
    rtol: float,
    atol: float | _F | None,
    mean0: _F | None,
    cov0: _F | None,
    max_steps: int,
    first_step: float | None,
    max_step: float,
) -> dict[str, Any]: ...
def monte_carlo(
    params_: Any,
    n_paths: int,
    seed: int,
    t_eval_s: _F,
    step_s: float,
    threads: int | None,
    crossings: list[tuple[_F, _F, bool]] | None = None,
    store_paths: bool = False,
) -> dict[str, Any]: ...
def solve_deterministic_batch(
    params_list: list[Any],
    t_eval_s: _F | None,
    rtol: float,
    atol: float | _F,
    max_steps: int,
    first_step: float | None,
    max_step: float,
    threads: int | None,
) -> list[dict[str, Any]]: ...
def solve_moments_batch(
    params_list: list[Any],
    t_eval_s: _F | None,
    rtol: float,
    atol: float | _F | None,
    max_steps: int,
    first_step: float | None,
    max_step: float,
    threads: int | None,
) -> list[dict[str, Any]]: ...
def modal_matrices(params_: Any, length_m: float) -> dict[str, Any]: ...
def mode_end_values(params_: Any, t_s: _F) -> _F: ...
def rest_systems(params_: Any, lengths_m: _F) -> dict[str, Any]: ...
