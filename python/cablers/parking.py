"""The parking map (docs/model §11): where to park the car during high wind.

With the car standing still (V = a = 0) at a cable length L, and EA = 0, the lateral system under
the stationary sway filter is linear, dx = A(L) x dt + b(L) dW, and has a stationary covariance
P(L), the solution of the Lyapunov equation

    A P + P Aᵀ + b bᵀ = 0.

A(L) and b(L) come from the Rust core (:func:`cablers._core.rest_systems`: the exact Jacobian
of the drift of the chosen formulation at rest, with the parameters' modes, TMD and sway filter);
the Lyapunov equation is solved here by SciPy's Bartels–Stewart solver (the Kronecker form
without SciPy). The car's vertical motion u_M, u̇_M is excluded: at EA = 0 it decouples from the
lateral motion and is undamped (ü_M = 0), so it has no stationary distribution. The kept state is

    x = [q₁..q_N, q̇₁..q̇_N, z_d, ż_d, x_f]   (x_f: the sway filter's states)

and the responses reported are

- v̄_M = Σ U_n(L) q_n: the car's lateral deflection *relative to the building* at the car's height
  (the guide-spring deflection);
- z_d: the TMD's displacement, *absolute* (as in the model, docs/model §10.1);
- the TMD stroke z_d − v_M, with v_M = v̄_M + W_L v₀ the car's *absolute* lateral displacement
  (W_L the building's shape at the car, v₀ the sway at the top): the damper's travel relative to
  the car, what its end stops must allow.
"""

from __future__ import annotations

import dataclasses
import io
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from cablers import _core
from cablers.excitation.stochastic import lyapunov
from cablers.params import Params
from cablers.results import FloatArray, ReadOnlyArrays

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["ParkingMap", "parking_map"]

#: The responses :meth:`ParkingMap.best_length_m` can rank by.
Criterion = Literal["v_bar_M", "tmd_stroke", "z_d"]

#: State units as column-name suffixes.
_UNIT_NAMES: dict[str, str] = {
    "-": "",
    "1/s": "per_s",
    "m": "m",
    "m/s": "m_per_s",
    "m/s^2": "m_per_s2",
}

_CRITERIA: dict[str, str] = {
    "v_bar_M": "v_bar_M_std_m",
    "tmd_stroke": "tmd_stroke_std_m",
    "z_d": "z_d_std_m",
}


def _frozen(a: Any) -> FloatArray:
    out = np.ascontiguousarray(a, dtype=np.float64)
    out.setflags(write=False)
    return out


@dataclass(frozen=True)
class ParkingMap(ReadOnlyArrays):
    """The stationary response of the car parked at each length (docs/model §11).

    Attributes
    ----------
    length_m : (n,) float array
        Cable lengths L [m].
    labels, units : tuple of str
        Names and units of the d = 2N + 2 + F states of ``cov``: q₁..q_N, q̇₁..q̇_N, z_d, ż_d
        and the sway filter's states (u_M, u̇_M excluded: undamped at EA = 0).
    cov : (n, d, d) float array
        The stationary covariance P(L) of those states (exactly symmetric).
    v_bar_M_std_m : (n,) float array
        σ of the car's deflection relative to the building at its height, v̄_M = Σ U_n(L) q_n [m].
    z_d_std_m : (n,) float array
        σ of the TMD's absolute displacement z_d [m].
    tmd_stroke_std_m : (n,) float array
        σ of the TMD stroke z_d − v_M, v_M = v̄_M + W_L v₀ the car's absolute displacement [m].
    q_std : (n, N) float array
        σ of each modal coordinate q_n [-].
    v0_std_m : float
        The stationary σ of the sway v₀ at the top [m] (the same at every length).
    params : Params
        The parameters (their EA and travel are not used).

    The best and worst lengths rank by σ[v̄_M], the car's deflection relative to the building,
    which is what the clearances in the shaft limit (:attr:`best_length_m`,
    :attr:`worst_length_m`); :meth:`best` and :meth:`worst` rank by any of ``"v_bar_M"``,
    ``"tmd_stroke"`` or ``"z_d"``. All arrays are read-only (also after ``pickle`` and
    ``copy.deepcopy``).
    """

    length_m: FloatArray
    labels: tuple[str, ...]
    units: tuple[str, ...]
    cov: FloatArray
    v_bar_M_std_m: FloatArray
    z_d_std_m: FloatArray
    tmd_stroke_std_m: FloatArray
    q_std: FloatArray
    v0_std_m: float
    params: Params = dataclasses.field(repr=False, compare=False)

    @property
    def mode_count(self) -> int:
        """Number of modes N."""
        return int(self.q_std.shape[1])

    def std(self, label: str) -> FloatArray:
        """σ of one state (by label) at each length."""
        i = self.labels.index(label)
        return _frozen(np.sqrt(np.clip(self.cov[:, i, i], 0.0, None)))

    def _ranked(self, by: str) -> FloatArray:
        if by not in _CRITERIA:
            raise ValueError(f"invalid `by` = {by!r}: must be one of {', '.join(_CRITERIA)}")
        values: FloatArray = getattr(self, _CRITERIA[by])
        return values

    def best(self, by: Criterion = "v_bar_M") -> float:
        """The length [m] with the smallest σ of ``by`` (``"v_bar_M"``, ``"tmd_stroke"``,
        ``"z_d"``) among the computed ones."""
        return float(self.length_m[int(np.argmin(self._ranked(by)))])

    def worst(self, by: Criterion = "v_bar_M") -> float:
        """The length [m] with the largest σ of ``by``."""
        return float(self.length_m[int(np.argmax(self._ranked(by)))])

    @property
    def best_length_m(self) -> float:
        """The length (in m) with the smallest σ of v̄_M: the safest place to park."""
        return self.best("v_bar_M")

    @property
    def worst_length_m(self) -> float:
        """The length (in m) with the largest σ of v̄_M (near the resonance ω̃₁ = Ω₀ unless the
        TMD suppresses it)."""
        return self.worst("v_bar_M")

    def _columns(self) -> dict[str, tuple[FloatArray, str]]:
        cols: dict[str, tuple[FloatArray, str]] = {
            "v_bar_M_std_m": (self.v_bar_M_std_m, "m"),
            "z_d_std_m": (self.z_d_std_m, "m"),
            "tmd_stroke_std_m": (self.tmd_stroke_std_m, "m"),
        }
        for label, unit in zip(self.labels, self.units, strict=True):
            cols[f"std_{label}"] = (self.std(label), unit)
        return cols

    def to_csv(self) -> str:
        """The map as CSV text, one row per length: ``length_m``, the three σ and the σ of every
        state, with the unit in each column's name (as the other CSV files of cablers)."""
        names = ["length_m", "v_bar_M_std_m", "z_d_std_m", "tmd_stroke_std_m"]
        columns = [self.length_m, self.v_bar_M_std_m, self.z_d_std_m, self.tmd_stroke_std_m]
        for label, unit in zip(self.labels, self.units, strict=True):
            suffix = _UNIT_NAMES.get(unit, unit.replace("/", "_per_").replace("^", ""))
            names.append(f"std_{label}" + (f"_{suffix}" if suffix else ""))
            columns.append(self.std(label))
        out = io.StringIO()
        out.write(",".join(names) + "\n")
        for row in np.column_stack(columns):
            out.write(",".join(repr(float(x)) for x in row) + "\n")
        return out.getvalue()

    def to_xarray(self) -> Any:
        """An xarray Dataset over ``length_m``: the σ (variables with ``units``) and ``cov``
        over (``length_m``, ``state``, ``state_2``), the states labelled."""
        import xarray as xr

        cols = self._columns()
        data: dict[str, Any] = {
            k: ("length_m", v, {"units": u})
            for k, (v, u) in cols.items()
            if not k.startswith("std_")
        }
        data["cov"] = (
            ("length_m", "state", "state_2"),
            self.cov,
            {"description": "stationary covariance at rest (EA = 0, u_M excluded)"},
        )
        data["q_std"] = (("length_m", "mode"), self.q_std, {"units": "-"})
        return xr.Dataset(
            data,
            coords={
                "length_m": ("length_m", self.length_m, {"units": "m"}),
                "state": ("state", list(self.labels)),
                "state_2": ("state_2", list(self.labels)),
                "state_units": ("state", list(self.units)),
                "mode": ("mode", np.arange(self.params.mode, self.params.mode + self.mode_count)),
            },
            attrs={
                "best_length_m": self.best_length_m,
                "worst_length_m": self.worst_length_m,
                "v0_std_m": self.v0_std_m,
            },
        )

    def plot(self, ax: Axes | None = None) -> Figure:
        """σ[v̄_M], σ[z_d] and σ[z_d − v_M] against L, the best and worst lengths marked.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Draw on it; otherwise a new Figure (no ``pyplot``, no global state).

        Returns
        -------
        matplotlib.figure.Figure
        """
        from cablers.figures.parking import parking_figure

        return parking_figure(self, ax)


def parking_map(params: Params, lengths_m: ArrayLike) -> ParkingMap:
    """The stationary response of the car parked at each length (docs/model §11).

    At each L the lateral system at rest (V = a = 0, EA = 0) of ``params`` — its formulation,
    modes, TMD and stochastic sway (``params.sway_filter``, default the paper's filter) — is
    linear; its stationary covariance solves A P + P Aᵀ + b bᵀ = 0 directly (no time
    integration). A long moment solve with the car parked converges to it (without the u_M
    entries).

    Parameters
    ----------
    params : Params
        The model parameters (their ``travel``, ``rope_axial_stiffness_n`` and deterministic
        sway are not used); must pass the stochastic checks.
    lengths_m : array_like of float
        Cable lengths L [m], each in (0, ``building_height_m``); at least one.

    Returns
    -------
    ParkingMap

    Raises
    ------
    TypeError
        ``params`` is not a :class:`~cablers.Params` or a length is not real.
    ValueError
        A length outside (0, Z₀), or the system at rest is not asymptotically stable at some
        length (an undamped mode, e.g. ``cable_damping_ratio = 0`` with a mode the TMD does not
        reach): the message gives the length and the eigenvalue.
    """
    if not isinstance(params, Params):
        raise TypeError(f"params must be a cablers.Params, got {type(params).__name__}")
    try:
        raw_lengths = np.asarray(lengths_m)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"lengths_m must be an array of real numbers: {exc}") from None
    if raw_lengths.dtype.kind not in "iuf":
        raise TypeError(
            f"lengths_m must be an array of real numbers, got dtype {raw_lengths.dtype}"
        )
    lengths = np.ascontiguousarray(raw_lengths, dtype=np.float64).reshape(-1)
    if lengths.size == 0:
        raise ValueError("invalid `lengths_m`: needs at least one length")
    raw = _core.rest_systems(params, lengths)
    drift, diffusion = raw["drift"], raw["diffusion"]
    n, d = diffusion.shape
    cov = np.empty((n, d, d))
    for k in range(n):
        a = drift[k]
        eig = np.linalg.eigvals(a)
        worst = eig[int(np.argmax(eig.real))]
        if not worst.real < -1e-12 * max(1.0, float(np.abs(eig).max())):
            raise ValueError(
                f"invalid `lengths_m` entry {lengths[k]}: the system at rest is not "
                f"asymptotically stable there (eigenvalue {worst.real:.3g} {worst.imag:+.3g}i; "
                "an undamped mode, e.g. cable_damping_ratio = 0), so it has no stationary "
                "covariance"
            )
        cov[k] = lyapunov(a, np.outer(diffusion[k], diffusion[k]))

    def output_std(rows: FloatArray) -> FloatArray:
        var = np.einsum("ki,kij,kj->k", rows, cov, rows)
        return _frozen(np.sqrt(np.clip(var, 0.0, None)))

    labels = tuple(raw["labels"])
    n_modes = params.mode_count
    q_var = np.stack([cov[:, i, i] for i in range(n_modes)], axis=1)
    v0_var = float(raw["v0"][0] @ cov[0] @ raw["v0"][0])
    return ParkingMap(
        length_m=_frozen(lengths),
        labels=labels,
        units=tuple(raw["units"]),
        cov=_frozen(cov),
        v_bar_M_std_m=output_std(raw["v_bar_M"]),
        z_d_std_m=_frozen(np.sqrt(np.clip(cov[:, 2 * n_modes, 2 * n_modes], 0.0, None))),
        tmd_stroke_std_m=output_std(raw["tmd_stroke"]),
        q_std=_frozen(np.sqrt(np.clip(q_var, 0.0, None))),
        v0_std_m=math.sqrt(max(v0_var, 0.0)),
        params=params,
    )
