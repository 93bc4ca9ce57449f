"""The peak response measures of design studies (docs/model §7: the moments; §4: the
deterministic solution): which quantity of which state component, its units and text."""

from __future__ import annotations

import dataclasses
import difflib
import math
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from cablers.config import PARAM_DOCS
from cablers.limits import short
from cablers.params import Params
from cablers.results import (
    STATE_LABELS,
    STATE_UNITS,
    DeterministicSolution,
    FloatArray,
    MomentSolution,
    component_index,
    state_labels,
)

Model = Literal["moments", "deterministic"]
OnFailure = Literal["raise", "nan"]
Method = Literal["Nelder-Mead", "Powell", "L-BFGS-B"]

#: Measures of the moment solution: the peak over the run of σ[x], of |E[x]| and of E[x²].
MOMENT_QUANTITIES: tuple[str, ...] = ("peak_std", "peak_abs_mean", "peak_mean_square")
#: Measures of the deterministic solution: the peak of |x| (``"peak_abs_mean"`` is the same, as
#: E[x] = x) and of x².
DETERMINISTIC_QUANTITIES: tuple[str, ...] = ("peak_abs", "peak_abs_mean", "peak_mean_square")
#: Output step [s] of the uniform time grid on which the peaks are taken (``t_eval_s=None``).
DEFAULT_OUTPUT_STEP_S: float = 0.05

_DEFAULT_QUANTITY: dict[str, str] = {"moments": "peak_std", "deterministic": "peak_abs"}
FIELDS: dict[str, dataclasses.Field[Any]] = {f.name: f for f in dataclasses.fields(Params)}
TMD_FIELDS: tuple[str, str, str] = (
    "tmd_stiffness_n_per_m",
    "tmd_damping_n_s_per_m",
    "tmd_mass_kg",
)
TMD_ALIASES: dict[str, str] = {
    "k_d": "tmd_stiffness_n_per_m",
    "c_d": "tmd_damping_n_s_per_m",
    "m_d": "tmd_mass_kg",
}
_SQUARED_UNITS: dict[str, str] = {
    "-": "-",
    "1/s": "1/s^2",
    "m": "m^2",
    "m/s": "m^2/s^2",
    "m/s^2": "m^2/s^4",
}
QUANTITY_TEXT: dict[str, str] = {
    "peak_std": "max σ[{c}]",
    "peak_abs_mean": "max |E[{c}]|",
    "peak_mean_square": "max E[{c}²]",
    "peak_abs": "max |{c}|",
}


def field_unit(name: str) -> str:
    """The unit of a Params field, from its one-line description in :data:`PARAM_DOCS`."""
    m = re.search(r"\[([^\]]+)\]", PARAM_DOCS.get(name, ""))
    return m.group(1) if m else ""


def field_label(name: str) -> str:
    unit = field_unit(name)
    return f"{name} [{unit}]" if unit else name


def unknown_field(name: str, what: str) -> ValueError:
    hint = difflib.get_close_matches(name, list(FIELDS), n=1)
    return ValueError(
        f"unknown Params field `{name}` in {what}"
        + (f" (did you mean `{hint[0]}`?)" if hint else "")
    )


@dataclass(frozen=True, slots=True)
class Measure:
    model: str
    quantity: str
    component: str

    @property
    def units(self) -> str:
        base = dict(zip(STATE_LABELS, STATE_UNITS, strict=True))
        c = self.component
        unit = base.get(c, "1/s" if c.endswith("_dot") else "-")
        return _SQUARED_UNITS.get(unit, unit) if self.quantity == "peak_mean_square" else unit

    @property
    def name(self) -> str:
        return f"{self.quantity}_{self.component}"

    @property
    def text(self) -> str:
        return QUANTITY_TEXT[self.quantity].format(c=self.component)


def measure_labels(model: str, mode_count: int) -> tuple[str, ...]:
    labels = state_labels(mode_count, stochastic=model == "moments")
    return labels if model == "moments" else (*labels, "v0")


def _component_index(labels: Sequence[str], component: str) -> int | None:
    return component_index(list(labels), component)


def make_measure(
    model: Any, quantity: Any, component: Any, mode_counts: Iterable[int] = (1,)
) -> Measure:
    if model not in _DEFAULT_QUANTITY:
        raise ValueError(f"invalid `model` = {short(model)}: must be 'moments' or 'deterministic'")
    if quantity is None:
        quantity = _DEFAULT_QUANTITY[model]
    allowed = MOMENT_QUANTITIES if model == "moments" else DETERMINISTIC_QUANTITIES
    if quantity not in allowed:
        extra = (
            " (the deterministic model has no standard deviation)" if quantity == "peak_std" else ""
        )
        raise ValueError(
            f"invalid `quantity` = {short(quantity)} for model {short(model)}: must be one of "
            f"{', '.join(allowed)}{extra}"
        )
    for n in sorted(set(mode_counts)):
        labels = measure_labels(model, n)
        if not isinstance(component, str) or _component_index(labels, component) is None:
            modes = f", mode_count = {n}" if n != 1 else ""
            raise ValueError(
                f"invalid `component` = {short(component)} for model {short(model)}{modes}: must be one "
                f"of {', '.join(labels)}"
            )
    return Measure(model=model, quantity=quantity, component=component)


def reduce_solution(sol: MomentSolution | DeterministicSolution, m: Measure) -> float:
    """The measure ``m`` of one solution: a peak over its output times."""
    labels = tuple(sol.labels) if isinstance(sol, MomentSolution) else (*sol.labels, "v0")
    i = _component_index(labels, m.component)
    if i is None:
        raise ValueError(f"the solution has no component {m.component!r} (it has {labels})")
    if isinstance(sol, MomentSolution):
        if m.quantity == "peak_std":
            x = sol.std[:, i]
        elif m.quantity == "peak_abs_mean":
            x = np.abs(sol.mean[:, i])
        else:
            x = sol.mean[:, i] ** 2 + sol.cov[:, i, i]
    else:
        y = sol.v0 if m.component == "v0" else sol.state[:, i]
        x = y**2 if m.quantity == "peak_mean_square" else np.abs(y)
    return float(np.max(x)) if x.size else math.nan


def uniform_times(duration_s: float, step_s: float) -> FloatArray:
    n = max(1, round(duration_s / step_s))
    return np.linspace(0.0, duration_s, n + 1)
