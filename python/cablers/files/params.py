"""The tables every run and study file shares: ``[params]`` and the model tables ``[travel]``,
``[sway]``, ``[sway_filter]``, read into a :class:`~cablers.Params` with errors at the line of
the key (internal; see :mod:`cablers.config` for the file format)."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path
from typing import Any

from cablers.excitation import DeterministicSway, Recorded, StochasticSway, sway_from_dict
from cablers.files.toml import ConfigError, TomlFile, describe, is_int, is_real
from cablers.params import MODEL_FIELDS, Params
from cablers.travel import travel_from_dict

__all__ = ["MODEL_TABLES", "load_model", "load_models", "load_params", "model_error"]


#: The model tables: table name → what it holds.
MODEL_TABLES: dict[str, str] = {
    "travel": "a travel profile (kind = constant_speed, constant_acceleration, parked, trip, "
    "journey or tabulated)",
    "sway": "a deterministic sway (kind = harmonic, harmonics or recorded)",
    "sway_filter": "a stochastic sway (kind = paper, kanai_tajimi, clough_penzien, wind or "
    "linear_filter)",
}


def model_error(ctx: TomlFile, table: str, data: dict[str, Any], msg: str) -> ConfigError:
    """A model table's error, at the line of the first of its keys the message names."""
    for key in data:
        if re.search(rf"\b{re.escape(key)}\b", msg):
            return ctx.error(table, key, f"[{table}]: {msg}")
    return ctx.error(table, None, f"[{table}]: {msg}")


def load_model(ctx: TomlFile, table: str, data: Any) -> Any:
    """The model of a [travel], [sway] or [sway_filter] table."""
    if not isinstance(data, dict):
        raise ctx.error(table, None, f"`{table}` must be a table [{table}], got {describe(data)}")
    if "kind" not in data:
        raise ctx.error(table, None, f"[{table}] needs a `kind`: {MODEL_TABLES[table]}")
    try:
        if table == "travel":
            return travel_from_dict(data)
        if data.get("kind") == "recorded" and "csv" in data:
            extra = sorted(set(data) - {"kind", "csv", "time_column", "sway_column"})
            if extra:
                raise ValueError(
                    f"unknown key(s) {', '.join(extra)} for a recorded sway read from a CSV "
                    "(allowed: csv, time_column, sway_column)"
                )
            csv = data["csv"]
            if not isinstance(csv, str):
                raise TypeError(f"`csv` must be a string (a file name), got {describe(csv)}")
            base = Path(ctx.path).parent if ctx.path != "<string>" else Path.cwd()
            return Recorded.from_csv(
                base / csv,
                time_column=data.get("time_column", 0),
                sway_column=data.get("sway_column", 1),
            )
        model = sway_from_dict(data)
    except (ValueError, TypeError) as exc:
        raise model_error(ctx, table, data, str(exc)) from None
    wanted = DeterministicSway if table == "sway" else StochasticSway
    if not isinstance(model, wanted):
        raise ctx.error(
            table, "kind", f"[{table}] kind = {data['kind']!r} does not fit: {MODEL_TABLES[table]}"
        )
    return model


def load_models(ctx: TomlFile, data: dict[str, Any]) -> dict[str, Any]:
    """The models of the run file's [travel], [sway] and [sway_filter] tables (if any)."""
    return {name: load_model(ctx, name, data[name]) for name in MODEL_FIELDS if name in data}


def load_params(
    ctx: TomlFile, table: dict[str, Any], models: dict[str, Any] | None = None
) -> Params:
    fields = {f.name: str(f.type) for f in dataclasses.fields(Params) if f.name not in MODEL_FIELDS}
    kwargs: dict[str, Any] = {}
    for key, value in table.items():
        if key in MODEL_FIELDS:
            raise ctx.error(
                "params", key, f"`{key}` is a table of its own: write it as [{key}] with a `kind`"
            )
        if key not in fields:
            raise ctx.unknown("params", key, list(fields))
        kind = fields[key]
        if kind == "int" and not is_int(value):
            raise ctx.error("params", key, f"`{key}` must be an integer, got {describe(value)}")
        if kind == "float" and not is_real(value):
            raise ctx.error("params", key, f"`{key}` must be a number, got {describe(value)}")
        if kind not in ("int", "float") and not isinstance(value, str):
            raise ctx.error("params", key, f"`{key}` must be a string, got {describe(value)}")
        kwargs[key] = value
    models = models or {}
    try:
        return Params(**kwargs, **models)
    except (ValueError, TypeError) as exc:
        msg = str(exc)
        m = re.search(r"`(\w+)", msg) or re.search(r"Params\.(\w+)", msg)
        if m and m.group(1) in models:
            # the model's own rule over the run (e.g. L(t) leaving (0, Z0) on a trip)
            raise ctx.error(m.group(1), None, f"[{m.group(1)}]: {msg}") from None
        bad: str | None = m.group(1) if m and m.group(1) in fields else None
        if bad is not None and bad not in table:
            # a rule between fields (e.g. L(t) < Z0): point at a related field of the file
            related = [k for k in table if k in fields and re.search(rf"\b{k}\b", msg)]
            msg += f" (`{bad}` has its default value" + (
                f"; see `{related[0]}`)" if related else ")"
            )
            bad = related[0] if related else bad
        raise ctx.error("params", bad, msg) from None
