"""Stubs of the private Rust extension (checked by ``python -m mypy.stubtest cablers._core``)."""

from typing import Any, NotRequired, TypeAlias, TypedDict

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
    "RICE_SWEEP_DZ",
    "RICE_VANMARCKE_EXPONENT",
    "RICE_Z_FORM_MIN_DZ",
    "STATE_LABELS",
    "__version__",
    "coefficients",
    "crossing_rows",
    "default_params",
    "deterministic_rhs",
    "diffusion",
    "drift",
    "eigenvalue",
    "eigenvalue_derivative",
    "exceedance_curves",
    "filter_alpha",
    "frequency_function",
    "instruction_set",
    "linearize",
    "modal_matrices",
    "modal_properties",
    "mode_end_values",
    "moment_rhs",
    "monte_carlo",
    "resonance_length",
    "response_rows",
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

# The raw results of the binding (private: the public API wraps them in the dataclasses of
# ``cablers.results``). The keys and types are those the functions in
# ``rust/src/python/functions.rs`` set.

class _Stats(TypedDict):
    n_rhs_evals: int
    n_accepted: int
    n_rejected: int
    #: "RK45" or "DOP853".
    method: str
    #: Set by the single solves (not by the batches).
    core_time_s: NotRequired[float]

class _ModalPropertiesRaw(TypedDict):
    length_m: _F
    eigenvalue_per_m: _F
    modal_mass_kg: _F
    omega_rad_per_s: _F
    omega_tilde_rad_per_s: _F
    modal_stiffness_n_per_m: _F
    geometric_stiffness_n_per_m: _F
    modal_damping_n_s_per_m: _F
    kappa_per_m: _F
    c_per_m: _F
    shape_integral_m: _F
    gamma_per_m: _F
    w_integral: _F
    h_integral: _F
    i1_m: _F
    i2_m2: _F
    end_value: _F
    end_slope_per_m: _F
    bending_at_car: _F
    w_per_m: _F
    b0: _F
    b1: _F
    b2: _F
    e0: _F
    e1: _F
    e2: _F
    strain_qv: _F

class _TmdTuningRaw(TypedDict):
    length_m: float
    mass_ratio: float
    target_omega_rad_per_s: float
    mass_kg: float
    stiffness_n_per_m: float
    damping_n_s_per_m: float
    damping_ratio: float

class _Failure(TypedDict):
    #: The integration's failure message, or ``None``; the time it stopped [s].
    failure: str | None
    failure_time_s: float | None

class _DeterministicRaw(_Failure):
    labels: list[str]
    units: list[str]
    t_s: _F
    state: _F
    v0: _F
    length_m: _F
    speed_m_per_s: _F
    acceleration_m_per_s2: _F
    stats: _Stats

class _MomentsRaw(_Failure):
    labels: list[str]
    units: list[str]
    length_m: _F
    speed_m_per_s: _F
    acceleration_m_per_s2: _F
    t_s: _F
    mean: _F
    cov: _F
    std: _F
    stats: _Stats

class _MonteCarloRaw(_Failure):
    #: 0 when fewer than two paths finished; the other keys are then absent.
    n_paths: int
    labels: NotRequired[list[str]]
    units: NotRequired[list[str]]
    length_m: NotRequired[_F]
    speed_m_per_s: NotRequired[_F]
    acceleration_m_per_s2: NotRequired[_F]
    t_s: NotRequired[_F]
    mean: NotRequired[_F]
    cov: NotRequired[_F]
    mean_stderr: NotRequired[_F]
    crossings: NotRequired[list[_CrossingTallyRaw]]

class _CrossingTallyRaw(TypedDict):
    counts: _F
    first_passage_s: _F
    cumulative: _F
    paths: _F | None

class _CoefficientsRaw(TypedDict):
    modal_mass_kg: list[float]
    damping_n_s_per_m: list[float]
    stiffness_n_per_m: list[float]
    strain_qv: list[float]
    #: e⁰, e¹, e² (one list of N values each).
    excitation: list[list[float]]

class _ModalMatricesRaw(TypedDict):
    modes: tuple[int, ...]
    S: _F
    kappa: _F
    W: _F
    X: _F
    H: _F
    Gamma: _F
    J: _F
    C: _F
    K: _F
    mass_matrix: _F
    string_stiffness_matrix: _F
    eigenvalue_per_m: _F
    end_value: _F
    end_slope_per_m: _F
    i1_m: _F
    i2_m2: _F
    modal_mass_kg: _F
    modal_stiffness_n_per_m: _F
    omega_rad_per_s: _F
    omega_tilde_rad_per_s: _F
    modal_damping_n_s_per_m: _F
    e0: _F
    e1: _F
    e2: _F
    strain_qv: _F
    bending_at_car: float
    w_per_m: float

class _RestSystemsRaw(TypedDict):
    labels: list[str]
    units: list[str]
    drift: _F
    diffusion: _F
    v_bar_M: _F
    tmd_stroke: _F
    v0: _F
    end_values: _F
    bending_at_car: _F

class _DefaultParamsRaw(TypedDict):
    rope_count: int
    rope_mass_per_length_kg_per_m: float
    rope_axial_stiffness_n: float
    car_mass_kg: float
    speed_m_per_s: float
    acceleration_m_per_s2: float
    gravity_m_per_s2: float
    building_height_m: float
    initial_length_m: float
    guide_stiffness_n_per_m: float
    sway_frequency_hz: float
    sway_amplitude_m: float
    cable_damping_ratio: float
    tmd_mass_kg: float
    tmd_stiffness_n_per_m: float
    tmd_damping_n_s_per_m: float
    mode: int
    mode_count: int
    duration_s: float
    filter_damping_ratio: float
    noise_intensity_m2_per_s3: float
    formulation: str
    #: ``None``: the constant-acceleration travel, the harmonic sway and the paper's filter of
    #: the scalar fields.
    travel: None
    sway: None
    sway_filter: None

__version__: str
STATE_LABELS: list[str]
PARAMS_FIELDS: list[str]
DEFAULT_MOMENT_RTOL: float
DEFAULT_MOMENT_ATOL: float
PSD_TOLERANCE: float
MC_CHUNK_PATHS: int
RICE_Z_FORM_MIN_DZ: float
RICE_SWEEP_DZ: float
RICE_VANMARCKE_EXPONENT: float
MC_MAX_COEFFICIENT_BYTES: int
MAX_MODES: int
MAX_OUTPUT_VALUES: int
MC_MAX_STEPS: int
MC_MAX_OUTPUTS: int

def validate_params(params_: Any, stochastic: bool) -> None: ...
def state_layout(params_: Any, stochastic: bool) -> tuple[list[str], list[str]]: ...
def state_labels(mode_count: int, stochastic: bool) -> list[str]: ...
def instruction_set() -> str: ...
def eigenvalue(params_: Any, length_m: float, n: int) -> float: ...
def frequency_function(params_: Any, length_m: float, lambda_per_m: float) -> float: ...
def modal_properties(params_: Any, length_m: _F) -> _ModalPropertiesRaw: ...
def tune_tmd(params_: Any, length_m: float, mass_ratio: float, frequency: str) -> _TmdTuningRaw: ...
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
    method: str = "RK45",
) -> _DeterministicRaw: ...
def filter_alpha(params_: Any) -> float: ...
def stationary_v0_variance(params_: Any, alpha: float) -> float: ...
def drift(params_: Any, t_s: float, y: _F) -> _F: ...
def diffusion(params_: Any) -> _F: ...
def linearize(params_: Any, t_s: float, mean: _F, cov: _F) -> tuple[_F, _F]: ...
def moment_rhs(params_: Any, t_s: float, mean: _F, cov: _F) -> tuple[_F, _F]: ...
def coefficients(params_: Any, length_m: float) -> _CoefficientsRaw: ...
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
    method: str = "RK45",
) -> _MomentsRaw: ...
def monte_carlo(
    params_: Any,
    n_paths: int,
    seed: int,
    t_eval_s: _F,
    step_s: float,
    threads: int | None,
    crossings: list[tuple[_F, _F, bool]] | None = None,
    store_paths: bool = False,
) -> _MonteCarloRaw: ...
def solve_deterministic_batch(
    params_list: list[Any],
    t_eval_s: _F | None,
    rtol: float,
    atol: float | _F,
    max_steps: int,
    first_step: float | None,
    max_step: float,
    threads: int | None,
    method: str = "RK45",
) -> list[_DeterministicRaw]: ...
def solve_moments_batch(
    params_list: list[Any],
    t_eval_s: _F | None,
    rtol: float,
    atol: float | _F | None,
    max_steps: int,
    first_step: float | None,
    max_step: float,
    threads: int | None,
    method: str = "RK45",
) -> list[_MomentsRaw]: ...
def modal_matrices(params_: Any, length_m: float) -> _ModalMatricesRaw: ...
def mode_end_values(params_: Any, t_s: _F) -> _F: ...
def eigenvalue_derivative(params_: Any, length_m: float, n: int) -> float: ...
def exceedance_curves(
    t_s: _F,
    mean_y: _F,
    var_y: _F,
    mean_ydot: _F,
    var_ydot: _F,
    cov_y_ydot: _F,
    levels_m: _F,
    two_sided: bool,
    bandwidth: _F | None = None,
) -> tuple[_F, _F, _F, _F, _F, _F]: ...
def response_rows(
    params_: Any, response: str, t_s: _F, depth_m: float | None = None
) -> tuple[_F, _F, list[int]]: ...
def crossing_rows(
    params_: Any, responses: list[tuple[str, float | None]], n_steps: int, step_s: float
) -> list[_F]: ...
def rest_systems(params_: Any, lengths_m: _F) -> _RestSystemsRaw: ...
def default_params(paper: bool = False) -> _DefaultParamsRaw: ...
