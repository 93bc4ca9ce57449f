"""Sway models: the motion v₀(t) of the top of the cable (docs/model §6, §12).

The sway enters the cable's equations only through v₀, v̇₀ and v̈₀ at the top.

Deterministic models (``v0(t)``, ``v0_dot(t)``, ``v0_ddot(t)``, vectorised over t):

- :class:`Harmonic` — v₀ = A₀ sin(2π f₀ t), the paper's sway;
- :class:`Harmonics` — v₀ = Σ_k A_k sin(2π f_k t + φ_k);
- :class:`Recorded` — a C² not-a-knot cubic spline through samples (tᵢ, v₀ᵢ) (from arrays or
  :meth:`~cablers.excitation.Recorded.from_csv`), given as the same piecewise cubic as a travel profile
  (:meth:`~cablers.excitation.Recorded.pieces`); the run must lie inside the record.

Stochastic models, each one linear filter (:class:`LinearFilter`)

    ẋ = A x + B ξ(t),  E[ξ(t) ξ(s)] = δ(t − s) (unit white noise),  v₀ = c₀ᵀx,

whose v̇₀ = c₁ᵀx and v̈₀ = c₂ᵀx must be states too (c₀ᵀB = 0, c₀ᵀAB = 0, c₁ = Aᵀc₀,
c₂ = Aᵀc₁), since v̈₀ drives the cable:

- :class:`PaperFilter` — eq. 13–14 of the paper, matched to the harmonic's mean square A₀²/2;
- :class:`KanaiTajimiBuilding`, :class:`CloughPenzienBuilding` — a building mode on seismic
  ground motion;
- :class:`WindBuilding` — a building mode driven by first-order filtered wind noise;
- :class:`LinearFilter` — any filter, given by its matrices.

Each has :meth:`~cablers.excitation.StochasticSway.to_linear_filter`, :meth:`~cablers.excitation.StochasticSway.psd` (the two-sided
spectrum S(ω) = |c₀ᵀ(iω − A)⁻¹B|²/(2π) [m² s], so that Var[v₀] = ∫ S dω over −∞…∞),
:meth:`~cablers.excitation.StochasticSway.stationary_covariance` (the Lyapunov solution),
:attr:`~cablers.excitation.StochasticSway.stationary_variance_m2` and
:meth:`~cablers.excitation.StochasticSway.scaled_to_mean_square`. :func:`psd_figure` draws the spectra.

Noise convention (the paper's): a white noise w "of intensity S" is w = √(2πS) ξ, i.e.
E[w(t) w(t + τ)] = 2πS δ(τ), so its two-sided spectrum is S.

All constructors check their fields: ``TypeError`` for a wrong type, ``ValueError`` naming the
field, its value and the rule.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from cablers.excitation.buildings import CloughPenzienBuilding, KanaiTajimiBuilding, WindBuilding
from cablers.excitation.deterministic import DeterministicSway, Harmonic, Harmonics, Recorded
from cablers.excitation.stochastic import LinearFilter, PaperFilter, StochasticSway
from cablers.figures.sway import psd_figure

__all__ = [
    "CloughPenzienBuilding",
    "DeterministicSway",
    "Harmonic",
    "Harmonics",
    "KanaiTajimiBuilding",
    "LinearFilter",
    "PaperFilter",
    "Recorded",
    "StochasticSway",
    "WindBuilding",
    "psd_figure",
    "sway_from_dict",
]


_STOCHASTIC_KINDS: dict[str, type[Any]] = {
    cls.kind: cls
    for cls in (PaperFilter, KanaiTajimiBuilding, CloughPenzienBuilding, WindBuilding, LinearFilter)
}
_DETERMINISTIC_KINDS: dict[str, type[Any]] = {
    cls.kind: cls for cls in (Harmonic, Harmonics, Recorded)
}


def sway_from_dict(data: Mapping[str, Any]) -> DeterministicSway | StochasticSway:
    """A sway model from its ``to_dict`` form (a ``[sway]`` or ``[sway_filter]`` table).

    ``kind``: ``harmonic``, ``harmonics``, ``recorded`` (deterministic) or ``paper``,
    ``kanai_tajimi``, ``clough_penzien``, ``wind``, ``linear_filter`` (stochastic); the other
    keys are the class's fields. ``ValueError`` for an unknown kind or key.
    """
    if not isinstance(data, Mapping):
        raise TypeError(f"sway must be a table (mapping), got {type(data).__name__}")
    rest = dict(data)
    kind = rest.pop("kind", None)
    kinds = {**_DETERMINISTIC_KINDS, **_STOCHASTIC_KINDS}
    if kind not in kinds:
        raise ValueError(
            f"invalid `sway.kind` = {kind!r}: must be one of {', '.join(sorted(kinds))}"
        )
    cls = kinds[kind]
    allowed = {f.name for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(rest) - allowed)
    if unknown:
        raise ValueError(
            f"invalid `sway`: unknown key(s) {', '.join(unknown)} for kind {kind!r} "
            f"(allowed: {', '.join(sorted(allowed))})"
        )
    model: DeterministicSway | StochasticSway = cls(**rest)
    return model
