"""The one TOML reader of run files and study files: parsing with one-line errors, the line of
every key, and unknown-key hints.

Internal: :mod:`cablers.config` (run files) and :mod:`cablers.design` (study files) read through
it; users see :class:`ConfigError` (also as ``cablers.config.ConfigError``).
"""

from __future__ import annotations

import difflib
import re
import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from cablers.files.input import read_input_file
from cablers.limits import short

__all__ = [
    "MAX_TOML_DEPTH",
    "ConfigError",
    "TomlFile",
    "describe",
    "is_int",
    "is_real",
    "parse_toml",
    "read_text",
]

#: Deepest nesting of arrays and tables a run or study file may have.
MAX_TOML_DEPTH: int = 100


class ConfigError(ValueError):
    """A run file could not be used. ``str(err)`` is one line: ``file:line: message``.

    Attributes
    ----------
    path : the file name (``"<string>"`` for text).
    line : 1-based line number, or ``None`` if the problem has no line (e.g. unreadable file).
    key : the offending key as ``table.key`` (``None`` if none).
    """

    def __init__(self, message: str, *, path: str, line: int | None, key: str | None) -> None:
        message = " ".join(message.split())  # always one line
        where = f"{path}:{line}" if line is not None else path
        super().__init__(f"{where}: {message}")
        self.path = path
        self.line = line
        self.key = key
        self.message = message


# --------------------------------------------------------------------------------------------
# line numbers
# --------------------------------------------------------------------------------------------

_HEADER = re.compile(r"^\s*\[\s*([^\[\]]+?)\s*\]\s*(#.*)?$")
_ARRAY_HEADER = re.compile(r"^\s*\[\[\s*([^\[\]]+?)\s*\]\]\s*(#.*)?$")
_KEY = re.compile(
    r"^\s*((?:[A-Za-z0-9_\-]+|\"[^\"]*\"|'[^']*')(?:\s*\.\s*(?:[A-Za-z0-9_\-]+|\"[^\"]*\"|'[^']*'))*)\s*="
)


def _split_key(text: str) -> list[str]:
    parts = re.findall(r"\"[^\"]*\"|'[^']*'|[A-Za-z0-9_\-]+", text)
    return [p[1:-1] if p[:1] in "\"'" else p for p in parts]


def _line_index(text: str) -> dict[tuple[str, ...], int]:
    """Line number of each table header and key, keyed by its dotted path (first occurrence).

    A light scan, good enough for error messages: it does not follow multi-line strings.
    """
    index: dict[tuple[str, ...], int] = {}
    table: tuple[str, ...] = ()
    for n, line in enumerate(text.splitlines(), start=1):
        m = _ARRAY_HEADER.match(line)  # [[table]]: its first occurrence
        if m:
            table = tuple(_split_key(m.group(1)))
            index.setdefault(table, n)
            continue
        m = _HEADER.match(line)
        if m:
            table = tuple(_split_key(m.group(1)))
            index.setdefault(table, n)
            continue
        m = _KEY.match(line)
        if m:
            index.setdefault((*table, *_split_key(m.group(1))), n)
    return index


def describe(value: Any) -> str:
    """A parsed TOML value with its TOML type, for messages: ``integer 3``, ``string 'x'``."""
    kind = {
        bool: "boolean",
        int: "integer",
        float: "float",
        str: "string",
        list: "array",
        dict: "table",
    }.get(type(value), type(value).__name__)
    return f"{kind} {short(value)}"


def is_int(v: Any) -> bool:
    """Whether a parsed value is a TOML integer (not a boolean)."""
    return isinstance(v, int) and not isinstance(v, bool)


def is_real(v: Any) -> bool:
    """Whether a parsed value is a TOML integer or float (not a boolean)."""
    return isinstance(v, int | float) and not isinstance(v, bool)


class TomlFile:
    """The text of one file (``path`` names it in messages) and the line of each of its keys:
    errors at the line of a key."""

    def __init__(self, text: str, path: str) -> None:
        self.path = path
        self.lines = _line_index(text)

    def line(self, *key: str) -> int | None:
        """The line of ``key`` (a dotted path), else of its table, else ``None``."""
        path = tuple(k for k in key if k)
        for k in (path, path[:1]):
            if k and k in self.lines:
                return self.lines[k]
        return None

    def nearest_line(self, *key: str) -> int | None:
        """The line of the longest prefix of ``key`` found in the file."""
        for n in range(len(key), 0, -1):
            if key[:n] in self.lines:
                return self.lines[key[:n]]
        return None

    def error(self, table: str, key: str | None, message: str) -> ConfigError:
        """A :class:`ConfigError` at the line of ``table.key`` (or of the table)."""
        line = self.line(table, key or "")
        name = ".".join(k for k in (table, key) if k)
        return ConfigError(message, path=self.path, line=line, key=name or None)

    def unknown(self, table: str, key: str, known: Sequence[str]) -> ConfigError:
        """The error of an unknown key, with the closest known one as a hint."""
        hint = difflib.get_close_matches(key, list(known), n=1)
        where = f"in [{table}]" if table else "at the top level"
        return self.error(
            table,
            key,
            f"unknown key `{key}` {where}" + (f" (did you mean `{hint[0]}`?)" if hint else ""),
        )

    def check_keys(self, table: str, data: Mapping[str, Any], known: Sequence[str]) -> None:
        """Raise :meth:`unknown` for the first key of ``data`` not in ``known``."""
        for key in data:
            if key not in known:
                raise self.unknown(table, key, known)


# --------------------------------------------------------------------------------------------
# parsing
# --------------------------------------------------------------------------------------------


def _depth_ok(value: Any) -> bool:
    """Whether ``value`` (parsed TOML) nests at most :data:`MAX_TOML_DEPTH` deep."""
    stack = [(value, 0)]
    while stack:
        v, d = stack.pop()
        if d > MAX_TOML_DEPTH:
            return False
        if isinstance(v, dict):
            stack.extend((x, d + 1) for x in v.values())
        elif isinstance(v, list):
            stack.extend((x, d + 1) for x in v)
    return True


def parse_toml(text: str, path: str) -> dict[str, Any]:
    """``tomllib.loads(text)`` with every failure as a one-line :class:`ConfigError` (a syntax
    error with its line; numbers beyond Python's limits; nesting deeper than
    :data:`MAX_TOML_DEPTH`)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        msg = str(exc)
        m = re.search(r"\(at line (\d+), column \d+\)", msg)
        line = int(m.group(1)) if m else None
        if m:
            msg = msg[: m.start()].rstrip()
        elif "end of document" in msg:
            line = text.count("\n") + 1
            msg = msg.replace("(at end of document)", "").rstrip()
        raise ConfigError(f"malformed TOML: {msg}", path=path, line=line, key=None) from None
    except RecursionError:
        raise ConfigError(
            f"malformed TOML: arrays or tables nested too deeply (at most {MAX_TOML_DEPTH})",
            path=path,
            line=None,
            key=None,
        ) from None
    except (ValueError, MemoryError) as exc:  # e.g. an integer of more than 4300 digits
        msg = str(exc).split(";")[0] if isinstance(exc, ValueError) else "out of memory"
        raise ConfigError(f"malformed TOML: {msg}", path=path, line=None, key=None) from None
    if not _depth_ok(data):
        raise ConfigError(
            f"malformed TOML: arrays or tables nested too deeply (at most {MAX_TOML_DEPTH})",
            path=path,
            line=None,
            key=None,
        )
    return data


def read_text(path: str | Path, what: str = "run file") -> str:
    """The text of a run or study file: a regular UTF-8 file of at most
    :data:`cablers.limits.MAX_RUN_FILE_BYTES` bytes (a FIFO or a device is refused without
    blocking). Raises :class:`ConfigError`."""
    try:
        return read_input_file(path, what)
    except ValueError as exc:
        raise ConfigError(str(exc), path=str(path), line=None, key=None) from None
