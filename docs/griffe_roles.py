"""A Griffe extension for the API reference: Sphinx conventions in the sources, read as Markdown.

- Module constants are documented by ``#:`` comments above them (Sphinx's convention, which
  Griffe does not read): they become the constants' docstrings.
- Docstrings use the roles that read well in ``help()`` (``:func:`solve_moments```,
  ``:class:`~cablers.Params```, ``:data:`STATE_LABELS```, …), which mkdocstrings does not
  interpret: each becomes a Markdown cross-reference ``[name][cablers.name]`` when the target is
  part of cablers, and a code span otherwise (e.g. ``matplotlib.figure.Figure``).

- Some modules still write NumPy sections as ``name : description`` (the description where the
  type belongs) and Returns as one sentence ``Type with …``. Those entries are rewritten into
  ``name`` plus an indented description, and ``Type`` plus a description, so that the reference
  shows them in the right columns. Entries whose text after `` : `` reads as a type
  (``float or array_like of float``, ``Params``, ``{"paper", "consistent"}``) are left alone.
  reST's ``text::`` before a literal block becomes ``text:``.

Loaded by ``mkdocs.yml`` (the ``extensions:`` option of the Python handler).
"""

from __future__ import annotations

import re
from typing import Any

import griffe

_ROLE = re.compile(r":(?:func|class|meth|attr|data|mod|obj|exc|const):`(~?)([\w.]+)`")

_ITEM_SECTIONS = ("Parameters", "Other Parameters", "Attributes", "Raises", "Warns")
_TYPE_WORDS = frozenset(
    {"int", "float", "str", "bool", "complex", "bytes", "None", "array_like", "ndarray"}
    | {"sequence", "list", "dict", "tuple", "mapping", "callable", "iterable", "any", "object"}
    | {"or", "of", "and", "optional", "default", "shape"}
)


def _looks_like_type(text: str) -> bool:
    """Whether the text after ``name :`` is a type (``float or array_like``) or a description."""
    text = text.strip()
    if not text or text.startswith("``") or text.endswith((".", ":")):
        return not text
    bare = re.sub(r"\{[^}]*\}|\([^)]*\)|\[[^\]]*\]|`[^`]*`|\"[^\"]*\"|'[^']*'", " ", text)
    words = re.findall(r"[A-Za-z_][\w.]*", bare)
    return all(w in _TYPE_WORDS or w[0].isupper() or "." in w for w in words)


def _is_header(lines: list[str], i: int) -> bool:
    """Whether line i is a section title (followed by a line of dashes)."""
    following = lines[i + 1].strip() if i + 1 < len(lines) else ""
    return bool(lines[i].strip()) and len(following) >= 3 and set(following) == {"-"}


def _normalise_sections(text: str) -> str:
    """Rewrite ``name : description`` items and sentence Returns into NumPy style."""
    lines = text.split("\n")
    out: list[str] = []
    section = None
    base = 0
    i = 0
    while i < len(lines):
        line = lines[i]
        stripped = line.strip()
        if _is_header(lines, i):
            section, base = stripped, len(line) - len(line.lstrip())
            out += [line, lines[i + 1]]
            i += 2
            continue
        indent = len(line) - len(line.lstrip())
        if section in _ITEM_SECTIONS and stripped and indent == base:
            name, sep, rest = stripped.partition(" : ")
            if sep and not _looks_like_type(rest):
                out += [" " * base + name, " " * (base + 4) + rest]
                i += 1
                continue
        if section == "Returns" and stripped and indent == base and " with " in stripped:
            kind, _, rest = stripped.partition(" with ")
            if _looks_like_type(kind):
                out += [" " * base + kind, " " * (base + 4) + "With " + rest]
                i += 1
                while i < len(lines) and lines[i].strip() and not _is_header(lines, i):
                    out.append(" " * (base + 4) + lines[i].strip())
                    i += 1
                continue
        out.append(line)
        i += 1
    return "\n".join(out)


def _target(obj: griffe.Object, name: str) -> str | None:
    """The full path of ``name`` as seen from ``obj``, if cablers documents it."""
    package = obj.package
    if name == package.name or name.startswith(package.name + "."):
        return name
    first = name.split(".", 1)[0]
    if first in package.members:  # exported by the package (``cablers.Params``, ...)
        return f"{package.name}.{name}"
    module = obj.module
    if first in module.members:
        member = module.members[first]
        if not member.is_alias or member.target_path.startswith(package.name + "."):
            return f"{module.path}.{name}"
    if obj.is_class and first in obj.members:  # an attribute of the class itself
        return f"{obj.path}.{name}"
    return None


def _comment_docstring(obj: griffe.Object) -> None:
    """Give an attribute without docstring the ``#:`` comment lines just above it."""
    if obj.docstring is not None or not obj.is_attribute or obj.lineno is None:
        return
    lines = obj.module.lines
    i = obj.lineno - 2
    comment: list[str] = []
    while 0 <= i < len(lines) and lines[i].strip().startswith("#:"):
        comment.insert(0, lines[i].strip()[2:].strip())
        i -= 1
    if comment:
        obj.docstring = griffe.Docstring(" ".join(comment), lineno=i + 2, parent=obj)


def _rewrite(obj: griffe.Object) -> None:
    _comment_docstring(obj)
    doc = obj.docstring
    if doc is not None:
        # reST's "text::" before an indented literal block reads "text:" in Markdown
        doc.value = re.sub(r"(\S)::\n\n", r"\1:\n\n", _normalise_sections(doc.value))
    if doc is not None and ":" in doc.value:

        def replace(match: re.Match[str]) -> str:
            tilde, name = match.groups()
            shown = name.rsplit(".", 1)[-1] if tilde else name
            path = _target(obj, name)
            return f"[`{shown}`][{path}]" if path else f"`{shown}`"

        doc.value = _ROLE.sub(replace, doc.value)
    for member in obj.members.values():
        if not member.is_alias and isinstance(member, griffe.Object):
            _rewrite(member)


class SphinxRoles(griffe.Extension):
    """Rewrite Sphinx roles into Markdown cross-references once a package is loaded."""

    def on_package(self, *, pkg: griffe.Module, **kwargs: Any) -> None:
        _rewrite(pkg)
