"""Result objects: small frozen dataclasses holding read-only NumPy arrays (SI units)."""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from cablers import _core
from cablers._html import HtmlRepr

if TYPE_CHECKING:
    from cablers.exceedance import CrossingCounts

FloatArray = NDArray[np.float64]

#: Names of the stochastic state components, docs/model §6 order.
STATE_LABELS: tuple[str, ...] = tuple(_core.STATE_LABELS)
#: Names of the deterministic state components.
DETERMINISTIC_LABELS: tuple[str, ...] = STATE_LABELS[:6]

#: Units of the state components, same order as :data:`STATE_LABELS`.
STATE_UNITS: tuple[str, ...] = ("-", "1/s", "m", "m/s", "m", "m/s", "m", "m/s", "m/s^2")


class ReadOnlyMapping(Mapping[str, Any]):
    """A read-only mapping (unlike ``types.MappingProxyType`` it pickles and deep-copies)."""

    __slots__ = ("_data",)

    def __init__(self, data: Mapping[str, Any]) -> None:
        self._data = dict(data)

    def __getitem__(self, key: str) -> Any:
        return self._data[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._data)

    def __len__(self) -> int:
        return len(self._data)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self._data!r})"


def state_labels(mode_count: int = 1, stochastic: bool = True) -> tuple[str, ...]:
    """Names of the state components for N = ``mode_count`` modes (docs/model §9.6 order).

    N = 1 gives :data:`STATE_LABELS` (deterministic: its first six); N > 1 numbers the modal
    coordinates: q1..qN, q1_dot..qN_dot, then z_d, z_d_dot, u_M, u_M_dot[, v0, v0_dot, X]. The
    layout is named once, in the Rust core.
    """
    return tuple(_core.state_labels(mode_count, stochastic))


def state_units(labels: tuple[str, ...]) -> tuple[str, ...]:
    """Units of the named state components."""
    base = dict(zip(STATE_LABELS, STATE_UNITS, strict=True))
    return tuple(base.get(name, "1/s" if name.endswith("_dot") else "-") for name in labels)


def _end_values(params: Any, t_s: FloatArray) -> FloatArray:
    if params is None:
        raise ValueError("this result was built without its params; U_n(L) is unknown")
    out = np.asarray(_core.mode_end_values(params, np.ascontiguousarray(t_s, dtype=np.float64)))
    out.setflags(write=False)
    return out


def _freeze_value(value: Any) -> None:
    if isinstance(value, np.ndarray):
        value.setflags(write=False)
    elif isinstance(value, dict):
        for v in value.values():
            _freeze_value(v)
    elif isinstance(value, list | tuple):
        for v in value:
            _freeze_value(v)


def _freeze(obj: Any) -> None:
    """Make every array held by ``obj`` (in its fields, in dicts and sequences among them, and
    in cached properties) read-only."""
    values = vars(obj).values() if hasattr(obj, "__dict__") else ()
    for value in values:
        _freeze_value(value)
    for f in dataclasses.fields(obj):
        _freeze_value(getattr(obj, f.name))


def _frozen(arr: Any) -> FloatArray:
    out = np.asarray(arr, dtype=np.float64)
    out.setflags(write=False)
    return out


class ReadOnlyArrays(HtmlRepr):
    """Base of the result types: their arrays are read-only when built, and again after
    ``pickle`` and ``copy.deepcopy`` (which rebuild the arrays as writeable ones)."""

    def __post_init__(self) -> None:
        _freeze(self)

    def __setstate__(self, state: Any) -> None:
        slots: dict[str, Any] = {}
        if isinstance(state, tuple):  # (dict, slots) of the default protocol
            state, slots = state[0] or {}, state[1] or {}
        for key, value in {**(state or {}), **slots}.items():
            object.__setattr__(self, key, value)
        _freeze(self)


#: Other names of state components: "q" is the first modal coordinate whatever the number of
#: modes (labelled q1 for N > 1), and the other way round.
COMPONENT_ALIASES: dict[str, str] = {"q": "q1", "q_dot": "q1_dot", "q1": "q", "q1_dot": "q_dot"}


def component_index(labels: tuple[str, ...] | list[str], component: str) -> int | None:
    """The position of ``component`` (or of its alias, see :data:`COMPONENT_ALIASES`) in
    ``labels``, or ``None``."""
    labels = list(labels)
    if component in labels:
        return labels.index(component)
    alias = COMPONENT_ALIASES.get(component)
    if alias is not None and alias in labels:
        return labels.index(alias)
    return None


@dataclass(frozen=True, slots=True)
class SolverStats(HtmlRepr):
    """Counters of one integration, and the wall time the Rust core spent on it.

    ``core_time_s`` [s] is the integration alone (with the GIL released), without parameter
    checks and the conversion of the result to NumPy; NaN where not measured (batch solves).
    It is not part of equality. ``method`` is the Runge–Kutta pair that ran.
    """

    n_rhs_evals: int
    n_accepted: int
    n_rejected: int
    core_time_s: float = field(default=math.nan, compare=False)
    method: str = "RK45"
    """The Runge–Kutta pair that ran: ``"RK45"`` or ``"DOP853"``."""


@dataclass(frozen=True, slots=True)
class TmdTuning(HtmlRepr):
    """A TMD designed by the classic recipe (docs/model §5.4)."""

    length_m: float
    mass_ratio: float
    target_omega_rad_per_s: float
    mass_kg: float
    stiffness_n_per_m: float
    damping_n_s_per_m: float
    damping_ratio: float


@dataclass(frozen=True)
class ModalProperties(ReadOnlyArrays):
    """Modal properties of mode ``params.mode`` at each requested length (docs/model §3).

    Every attribute has the shape of the requested lengths (a float for a scalar length), with a
    last axis over the modes for ``mode_count`` N > 1.
    """

    length_m: Any
    eigenvalue_per_m: Any
    """λ_r [1/m]."""
    modal_mass_kg: Any
    """m_r = m S + M U(L)² [kg]."""
    omega_rad_per_s: Any
    """ω_r = λ_r √(T_Md/m) [rad/s]."""
    omega_tilde_rad_per_s: Any
    """ω̃_r = √((k_r + K_rr)/m_r) [rad/s]."""
    modal_stiffness_n_per_m: Any
    """k_r = m_r ω_r² [N/m]."""
    geometric_stiffness_n_per_m: Any
    """K_rr [N/m]."""
    modal_damping_n_s_per_m: Any
    """c̃_r = 2 m_r ζ_r ω̃_r [N s/m]."""
    kappa_per_m: Any
    """κ_rr = ∫U′² dx [1/m]."""
    c_per_m: Any
    """C_rr = Γ_rr − U′(L)U(L) = −κ_rr [1/m]."""
    shape_integral_m: Any
    """S_rr = ∫U² dx [m]."""
    gamma_per_m: Any
    """Γ_rr = ∫U″U dx [1/m]."""
    w_integral: Any
    """W_rr = ∫U′U dx [-]."""
    h_integral: Any
    """H_rr = ∫x U″U dx [-]."""
    i1_m: Any
    """I₁ = ∫U dx [m]."""
    i2_m2: Any
    """I₂ = ∫x U dx [m²]."""
    end_value: Any
    """U_r(L) [-]."""
    end_slope_per_m: Any
    """U_r′(L) [1/m]."""
    bending_at_car: Any
    """W_L [-]."""
    w_per_m: Any
    """w = (W_L − 1)/L [1/m]."""
    b0: Any
    """Printed excitation coefficient b⁰_r (eq. 10)."""
    b1: Any
    """Printed excitation coefficient b¹_r (eq. 10)."""
    b2: Any
    """Printed excitation coefficient b²_r (eq. 10)."""
    e0: Any
    """Excitation coefficient of v₀ in the chosen formulation."""
    e1: Any
    """Excitation coefficient of v̇₀ in the chosen formulation."""
    e2: Any
    """Excitation coefficient of v̈₀ in the chosen formulation."""
    strain_qv: Any
    """Strain coefficient s_qv of the chosen formulation."""


class _Tabular(ReadOnlyArrays):
    """Export helpers shared by the time-series results."""

    t_s: FloatArray

    def _columns(self) -> dict[str, tuple[FloatArray, str]]:
        raise NotImplementedError

    def to_dataframe(self) -> Any:
        """A pandas DataFrame indexed by ``t_s``; units in ``df.attrs["units"]``."""
        import pandas as pd

        cols = self._columns()
        df = pd.DataFrame(
            {k: v for k, (v, _) in cols.items()}, index=pd.Index(self.t_s, name="t_s")
        )
        df.attrs["units"] = {k: u for k, (_, u) in cols.items()} | {"t_s": "s"}
        return df

    def to_xarray(self) -> Any:
        """An xarray Dataset over ``t_s``; units in each variable's ``attrs["units"]``."""
        import xarray as xr

        cols = self._columns()
        return xr.Dataset(
            {k: ("t_s", v, {"units": u}) for k, (v, u) in cols.items()},
            coords={"t_s": ("t_s", self.t_s, {"units": "s"})},
        )


class _Modal(_Tabular):
    """The mode shapes at the car along a time series (for v̄_M = Σ U_n(L) q_n)."""

    params: Any
    labels: tuple[str, ...]
    units: tuple[str, ...]
    length_m: FloatArray
    speed_m_per_s: FloatArray
    acceleration_m_per_s2: FloatArray

    @property
    def mode_count(self) -> int:
        """Number of modes N (from the layout: z_d follows the 2N modal coordinates)."""
        return self.labels.index("z_d") // 2

    def _units(self) -> tuple[str, ...]:
        """The state units (from the core; derived from the labels for old results)."""
        return self.units if len(self.units) == len(self.labels) else state_units(self.labels)

    def _kinematic_columns(self) -> dict[str, tuple[FloatArray, str]]:
        return {
            "length_m": (self.length_m, "m"),
            "speed_m_per_s": (self.speed_m_per_s, "m/s"),
            "acceleration_m_per_s2": (self.acceleration_m_per_s2, "m/s^2"),
        }

    @functools.cached_property
    def end_values(self) -> FloatArray:
        """U_n(L(t)) of the kept modes at the output times, (n, N) [-]."""
        return _end_values(self.params, self.t_s)


class _Gaussian(_Modal):
    """Shared by the moment solution and the Monte Carlo statistics: means and covariances."""

    mean: FloatArray
    cov: FloatArray
    labels: tuple[str, ...]

    def variance(self, label: str) -> FloatArray:
        """Variance of one component over time; ``label`` is one of :attr:`labels` (``"q"`` and
        ``"q1"`` both name the first modal coordinate, as in :func:`cablers.sweep`)."""
        i = component_index(self.labels, label) if isinstance(label, str) else None
        if i is None:
            raise ValueError(
                f"invalid `label` = {label!r}: must be one of {', '.join(self.labels)}"
            )
        return self.cov[:, i, i]

    @property
    def v_bar_M_mean(self) -> FloatArray:
        """E[v̄_M] = Σ U_n(L) E[q_n] [m]."""
        n = self.mode_count
        return _frozen(np.einsum("kn,kn->k", self.end_values, self.mean[:, :n]))

    @property
    def v_bar_M_variance(self) -> FloatArray:
        """Var[v̄_M] = Uᵀ Σ_qq U [m²]."""
        n = self.mode_count
        u = self.end_values
        return _frozen(np.einsum("ki,kij,kj->k", u, self.cov[:, :n, :n], u))


@dataclass(frozen=True)
class DeterministicSolution(_Modal):
    """Deterministic response to harmonic sway (docs/model §4).

    Attributes
    ----------
    t_s : (k,) output times [s].
    state : (k, 2N + 4) [q, q̇, z_d, ż_d, u_M, u̇_M] for one mode (units -, 1/s, m, m/s, m, m/s);
        for N modes [q1..qN, q1_dot..qN_dot, z_d, ...] as named by ``labels``.
    v0 : (k,) sway at the top v₀(t) [m] (the model's: A₀ sin Ω₀t by default).
    length_m : (k,) cable length L(t) [m].
    speed_m_per_s : (k,) V(t) = dL/dt [m/s] (> 0: down).
    acceleration_m_per_s2 : (k,) a(t) = d²L/dt² [m/s²].
    stats : solver counters.
    labels, units : the state names and units.

    The kinematics are evaluated in the Rust core from the one travel representation the
    solver used (docs/model §11).
    """

    t_s: FloatArray
    state: FloatArray
    v0: FloatArray
    length_m: FloatArray
    stats: SolverStats
    labels: tuple[str, ...] = DETERMINISTIC_LABELS
    params: Any = dataclasses.field(default=None, repr=False, compare=False)
    """The parameters solved for (used for the mode shapes at the car)."""
    speed_m_per_s: FloatArray = dataclasses.field(kw_only=True)
    acceleration_m_per_s2: FloatArray = dataclasses.field(kw_only=True)
    units: tuple[str, ...] = dataclasses.field(default=(), kw_only=True)

    @property
    def q(self) -> FloatArray:
        """First modal coordinate q₁(t) [-]."""
        return self.state[:, 0]

    @property
    def q_modes(self) -> FloatArray:
        """All modal coordinates (n, N) [-]."""
        return self.state[:, : self.mode_count]

    @property
    def z_d(self) -> FloatArray:
        """TMD displacement z_d(t) [m]."""
        return self.state[:, 2 * self.mode_count]

    @property
    def u_M(self) -> FloatArray:
        """Car's vertical displacement u_M(t) [m]."""
        return self.state[:, 2 * self.mode_count + 2]

    @property
    def v_bar_M(self) -> FloatArray:
        """Car's lateral displacement relative to the building, v̄_M = Σ U_n(L) q_n [m]."""
        return _frozen(np.einsum("kn,kn->k", self.end_values, self.q_modes))

    def _columns(self) -> dict[str, tuple[FloatArray, str]]:
        units = self._units()
        cols = {name: (self.state[:, i], units[i]) for i, name in enumerate(self.labels)}
        cols["v0"] = (self.v0, "m")
        cols.update(self._kinematic_columns())
        if self.params is not None:
            cols["v_bar_M"] = (self.v_bar_M, "m")
        return cols


@dataclass(frozen=True)
class MomentSolution(_Gaussian):
    """Mean and covariance of the response by equivalent linearization (docs/model §7); its
    n = 2N + 4 + F states (F the sway filter's, 9 for one mode and the paper's filter) are named
    by ``labels``.

    Attributes
    ----------
    t_s : (k,) output times [s] (a repeated time is reported twice).
    mean : (k, n) E[Y] in ``labels`` order (:data:`STATE_LABELS` for one mode).
    cov : (k, n, n) covariance of Y (exactly symmetric).
    std : (k, n) standard deviations √diag(cov).
    labels, units : the state names and units (the sway filter's own last).
    length_m, speed_m_per_s, acceleration_m_per_s2 : (k,) L [m], V [m/s], a [m/s²] on the
        output grid (from the Rust core's travel).
    stats : solver counters.
    """

    t_s: FloatArray
    mean: FloatArray
    cov: FloatArray
    std: FloatArray
    stats: SolverStats
    labels: tuple[str, ...] = STATE_LABELS
    params: Any = dataclasses.field(default=None, repr=False, compare=False)
    """The parameters solved for (used for the mode shapes at the car)."""
    length_m: FloatArray = dataclasses.field(kw_only=True)
    speed_m_per_s: FloatArray = dataclasses.field(kw_only=True)
    acceleration_m_per_s2: FloatArray = dataclasses.field(kw_only=True)
    units: tuple[str, ...] = dataclasses.field(default=(), kw_only=True)

    def _columns(self) -> dict[str, tuple[FloatArray, str]]:
        units = self._units()
        cols: dict[str, tuple[FloatArray, str]] = {}
        for i, name in enumerate(self.labels):
            cols[f"mean_{name}"] = (self.mean[:, i], units[i])
        for i, name in enumerate(self.labels):
            cols[f"std_{name}"] = (self.std[:, i], units[i])
        cols.update(self._kinematic_columns())
        return cols


@dataclass(frozen=True)
class MonteCarloResult(_Gaussian):
    """Sample statistics of the nonlinear SDE (docs/model §8).

    Attributes
    ----------
    t_s : (k,) output times [s] (a repeated time is reported twice).
    mean : (k, n) sample mean, n = 2N + 4 + F states named by ``labels``.
    cov : (k, n, n) sample covariance (divisor n_paths − 1).
    mean_stderr : (k, n) standard error of the mean, √(diag(cov)/n_paths).
    std : (k, n) sample standard deviations.
    n_paths : number of paths.
    labels, units : the state names and units (the sway filter's own last).
    length_m, speed_m_per_s, acceleration_m_per_s2 : (k,) L [m], V [m/s], a [m/s²] on the
        output grid (from the Rust core's travel).
    """

    t_s: FloatArray
    mean: FloatArray
    cov: FloatArray
    mean_stderr: FloatArray
    std: FloatArray
    n_paths: int
    labels: tuple[str, ...] = STATE_LABELS
    params: Any = dataclasses.field(default=None, repr=False, compare=False)
    """The parameters solved for (used for the mode shapes at the car)."""
    length_m: FloatArray = dataclasses.field(kw_only=True)
    speed_m_per_s: FloatArray = dataclasses.field(kw_only=True)
    acceleration_m_per_s2: FloatArray = dataclasses.field(kw_only=True)
    units: tuple[str, ...] = dataclasses.field(default=(), kw_only=True)
    crossings: Mapping[str, CrossingCounts] = dataclasses.field(
        default_factory=lambda: ReadOnlyMapping({}), kw_only=True, compare=False
    )
    """The crossing counts of the responses in ``monte_carlo(..., crossings=...)``, by key
    (:class:`cablers.CrossingCounts`, docs/model §13); empty if none were counted."""

    def _columns(self) -> dict[str, tuple[FloatArray, str]]:
        units = self._units()
        cols: dict[str, tuple[FloatArray, str]] = {}
        for i, name in enumerate(self.labels):
            cols[f"mean_{name}"] = (self.mean[:, i], units[i])
            cols[f"std_{name}"] = (self.std[:, i], units[i])
            cols[f"mean_stderr_{name}"] = (self.mean_stderr[:, i], units[i])
        cols.update(self._kinematic_columns())
        return cols


@dataclass(frozen=True)
class ModalMatrices(ReadOnlyArrays):
    """The N-mode Galerkin matrices at one length (docs/model §9.3); row r = test function,
    column n = trial function. Units: S [m], κ, Γ, C [1/m], W, H, J [-], X [m²], K and the
    string-stiffness matrix [N/m], the mass matrix m S + M U Uᵀ [kg] (diagonal, §9.2)."""

    length_m: float
    modes: tuple[int, ...]
    S: FloatArray
    kappa: FloatArray
    W: FloatArray
    X: FloatArray
    H: FloatArray
    Gamma: FloatArray
    J: FloatArray
    C: FloatArray
    K: FloatArray
    mass_matrix: FloatArray
    string_stiffness_matrix: FloatArray
    eigenvalue_per_m: FloatArray
    end_value: FloatArray
    end_slope_per_m: FloatArray
    i1_m: FloatArray
    i2_m2: FloatArray
    modal_mass_kg: FloatArray
    modal_stiffness_n_per_m: FloatArray
    omega_rad_per_s: FloatArray
    omega_tilde_rad_per_s: FloatArray
    modal_damping_n_s_per_m: FloatArray
    e0: FloatArray
    e1: FloatArray
    e2: FloatArray
    strain_qv: FloatArray
    bending_at_car: float
    w_per_m: float
