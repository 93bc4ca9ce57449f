"""Result objects: small frozen dataclasses holding read-only NumPy arrays (SI units)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cablers import _core

FloatArray = NDArray[np.float64]

#: Names of the stochastic state components, MODEL.md §6 order.
STATE_LABELS: tuple[str, ...] = tuple(_core.STATE_LABELS)
#: Names of the deterministic state components.
DETERMINISTIC_LABELS: tuple[str, ...] = STATE_LABELS[:6]

#: Units of the state components, same order as :data:`STATE_LABELS`.
STATE_UNITS: tuple[str, ...] = ("-", "1/s", "m", "m/s", "m", "m/s", "m", "m/s", "m/s^2")


def _freeze(obj: Any) -> None:
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if isinstance(value, np.ndarray):
            value.setflags(write=False)


@dataclass(frozen=True, slots=True)
class SolverStats:
    """Counters of one integration."""

    n_rhs_evals: int
    n_accepted: int
    n_rejected: int


@dataclass(frozen=True, slots=True)
class TmdTuning:
    """A TMD designed by the classic recipe (MODEL.md §5.4)."""

    length_m: float
    mass_ratio: float
    target_omega_rad_per_s: float
    mass_kg: float
    stiffness_n_per_m: float
    damping_n_s_per_m: float
    damping_ratio: float


@dataclass(frozen=True)
class ModalProperties:
    """Modal properties of mode ``params.mode`` at each requested length (MODEL.md §3).

    Every attribute has the shape of the requested lengths (a float for a scalar length).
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

    def __post_init__(self) -> None:
        _freeze(self)


class _Tabular:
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


@dataclass(frozen=True)
class DeterministicSolution(_Tabular):
    """Deterministic response to harmonic sway (MODEL.md §4).

    Attributes
    ----------
    t_s : (n,) output times [s].
    state : (n, 6) [q, q̇, z_d, ż_d, u_M, u̇_M] (units -, 1/s, m, m/s, m, m/s).
    v0 : (n,) sway at the top A₀ sin(Ω₀t) [m].
    length_m : (n,) cable length L(t) [m].
    stats : solver counters.
    """

    t_s: FloatArray
    state: FloatArray
    v0: FloatArray
    length_m: FloatArray
    stats: SolverStats
    labels: tuple[str, ...] = DETERMINISTIC_LABELS

    def __post_init__(self) -> None:
        _freeze(self)

    @property
    def q(self) -> FloatArray:
        """Modal coordinate q(t) [-]."""
        return self.state[:, 0]

    @property
    def z_d(self) -> FloatArray:
        """TMD displacement z_d(t) [m]."""
        return self.state[:, 2]

    @property
    def u_M(self) -> FloatArray:
        """Car's vertical displacement u_M(t) [m]."""
        return self.state[:, 4]

    def _columns(self) -> dict[str, tuple[FloatArray, str]]:
        cols = {name: (self.state[:, i], STATE_UNITS[i]) for i, name in enumerate(self.labels)}
        cols["v0"] = (self.v0, "m")
        cols["length_m"] = (self.length_m, "m")
        return cols


@dataclass(frozen=True)
class MomentSolution(_Tabular):
    """Mean and covariance of the 9-state response by equivalent linearization (MODEL.md §7).

    Attributes
    ----------
    t_s : (n,) output times [s].
    mean : (n, 9) E[Y] in :data:`STATE_LABELS` order.
    cov : (n, 9, 9) covariance of Y (exactly symmetric).
    std : (n, 9) standard deviations √diag(cov).
    labels : the state names.
    stats : solver counters.
    """

    t_s: FloatArray
    mean: FloatArray
    cov: FloatArray
    std: FloatArray
    stats: SolverStats
    labels: tuple[str, ...] = STATE_LABELS

    def __post_init__(self) -> None:
        _freeze(self)

    def variance(self, label: str) -> FloatArray:
        """Var of one component over time."""
        i = self.labels.index(label)
        return self.cov[:, i, i]

    def _columns(self) -> dict[str, tuple[FloatArray, str]]:
        cols: dict[str, tuple[FloatArray, str]] = {}
        for i, name in enumerate(self.labels):
            cols[f"mean_{name}"] = (self.mean[:, i], STATE_UNITS[i])
        for i, name in enumerate(self.labels):
            cols[f"std_{name}"] = (self.std[:, i], STATE_UNITS[i])
        return cols


@dataclass(frozen=True)
class MonteCarloResult(_Tabular):
    """Sample statistics of the nonlinear SDE (MODEL.md §8).

    Attributes
    ----------
    t_s : (n,) output times [s].
    mean : (n, 9) sample mean.
    cov : (n, 9, 9) sample covariance (divisor n_paths − 1).
    mean_stderr : (n, 9) standard error of the mean, √(diag(cov)/n_paths).
    std : (n, 9) sample standard deviations.
    n_paths : number of paths.
    """

    t_s: FloatArray
    mean: FloatArray
    cov: FloatArray
    mean_stderr: FloatArray
    std: FloatArray
    n_paths: int
    labels: tuple[str, ...] = STATE_LABELS

    def __post_init__(self) -> None:
        _freeze(self)

    def variance(self, label: str) -> FloatArray:
        """Sample variance of one component over time."""
        i = self.labels.index(label)
        return self.cov[:, i, i]

    def _columns(self) -> dict[str, tuple[FloatArray, str]]:
        cols: dict[str, tuple[FloatArray, str]] = {}
        for i, name in enumerate(self.labels):
            cols[f"mean_{name}"] = (self.mean[:, i], STATE_UNITS[i])
            cols[f"std_{name}"] = (self.std[:, i], STATE_UNITS[i])
            cols[f"mean_stderr_{name}"] = (self.mean_stderr[:, i], STATE_UNITS[i])
        return cols
