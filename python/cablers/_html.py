"""Compact HTML tables of ``Params`` and the result objects, for Jupyter (``_repr_html_``).

Each row is one field: its name, its value (a number, a string, or an array's dtype, shape and
range) and its unit. The unit is read from the name's SI suffix (the naming convention of
CONTRIBUTING.md: ``length_m``, ``speed_m_per_s``, ``tmd_damping_n_s_per_m``); the state arrays
(``state``, ``mean``, ``cov``, ...) are in the units of their components, listed in a last row
from ``labels`` and ``units``. Every text is HTML-escaped.
"""

from __future__ import annotations

import dataclasses
import html
import math
from typing import Any

import numpy as np

#: Unit of a name's suffix, longest suffixes first (so ``_n_s_per_m`` wins over ``_per_m``).
_SUFFIX_UNITS: tuple[tuple[str, str], ...] = (
    ("_m2_per_s3", "m²/s³"),
    ("_n_s_per_m", "N s/m"),
    ("_m_per_s3", "m/s³"),
    ("_kg_per_m", "kg/m"),
    ("_rad_per_s", "rad/s"),
    ("_m_per_s2", "m/s²"),
    ("_n_per_m", "N/m"),
    ("_m_per_s", "m/s"),
    ("_per_s", "1/s"),
    ("_per_m", "1/m"),
    ("_m2", "m²"),
    ("_hz", "Hz"),
    ("_kg", "kg"),
    ("_rad", "rad"),
    ("_m", "m"),
    ("_n", "N"),
    ("_s", "s"),
)

#: Fields holding state components (their units are the components', see ``labels``).
_STATE_FIELDS = frozenset({"state", "mean", "cov", "std", "mean_stderr"})

#: Longest value text before it is shortened with an ellipsis.
_MAX_TEXT = 80


def unit_of(name: str) -> str:
    """The SI unit a field name carries as its suffix (``""`` if none).

    >>> unit_of("tmd_damping_n_s_per_m"), unit_of("t_s"), unit_of("mode_count")
    ('N s/m', 's', '')
    """
    for suffix, unit in _SUFFIX_UNITS:
        if name.endswith(suffix) and len(name) > len(suffix):
            return unit
    return ""


def _short(text: str) -> str:
    return text if len(text) <= _MAX_TEXT else text[: _MAX_TEXT - 1] + "…"


def _number(value: float) -> str:
    return f"{value:.6g}" if math.isfinite(value) else str(value)


def _value_text(value: Any) -> str:
    """A one-line description of a field's value (not escaped)."""
    if value is None or isinstance(value, bool | str):
        return str(value)
    if isinstance(value, int | np.integer):
        return str(int(value))
    if isinstance(value, float | np.floating):
        return _number(float(value))
    if isinstance(value, np.ndarray):
        shape = "×".join(str(n) for n in value.shape) or "scalar"
        text = f"{value.dtype} ({shape})"
        if value.size and value.dtype.kind in "iuf":
            finite = value[np.isfinite(value)]
            if finite.size:
                text += f", {_number(float(finite.min()))} … {_number(float(finite.max()))}"
        return text
    if isinstance(value, tuple | list) and all(isinstance(v, str) for v in value):
        return _short(", ".join(value))
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        inner = ", ".join(
            f"{f.name}={_value_text(getattr(value, f.name))}"
            for f in dataclasses.fields(value)
            if f.repr and not f.name.startswith("_")
        )
        return _short(f"{type(value).__name__}({inner})")
    return _short(repr(value))


def _unit(obj: Any, name: str, value: Any) -> str:
    if name in _STATE_FIELDS:
        return "per component"
    own = getattr(obj, "unit", None)  # ExceedanceResult: levels and y in its own unit
    if isinstance(own, str) and name in {"levels_m", "mean_y", "std_y"}:
        return own
    if isinstance(own, str) and name in {"mean_ydot", "std_ydot"}:
        return f"{own}/s"
    unit = unit_of(name)
    if not unit and isinstance(value, int | float) and not isinstance(value, bool):
        return "-"
    return unit


def html_table(obj: Any) -> str:
    """The HTML table of a dataclass instance: one row per public field shown by its ``repr``,
    and the state components (``labels`` with ``units``) if it has them."""
    rows = []
    for f in dataclasses.fields(obj):
        if not f.repr or f.name.startswith("_"):
            continue
        value = getattr(obj, f.name)
        rows.append((f.name, _value_text(value), _unit(obj, f.name, value)))
    labels = getattr(obj, "labels", None)
    units = getattr(obj, "units", None)
    if isinstance(labels, tuple) and isinstance(units, tuple) and len(units) == len(labels):
        components = ", ".join(f"{a} [{u}]" for a, u in zip(labels, units, strict=True))
        rows.append(("state components", components, ""))
    body = "".join(
        f"<tr><td><code>{html.escape(name)}</code></td><td>{html.escape(text)}</td>"
        f"<td>{html.escape(unit)}</td></tr>"
        for name, text, unit in rows
    )
    title = html.escape(type(obj).__name__)
    return (
        f'<table class="cablers-repr"><caption>{title}</caption>'
        "<thead><tr><th>field</th><th>value</th><th>unit</th></tr></thead>"
        f"<tbody>{body}</tbody></table>"
    )


class HtmlRepr:
    """Mixin: a compact HTML table of the dataclass's fields with their units, so the object
    reads well in Jupyter."""

    __slots__ = ()

    def _repr_html_(self) -> str:
        return html_table(self)
