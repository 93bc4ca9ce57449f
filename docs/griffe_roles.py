"""A Griffe extension for the API reference: Sphinx conventions in the sources, read as Markdown.

- Module constants are documented by ``#:`` comments above them (Sphinx's convention, which
  Griffe does not read): they become the constants' docstrings.
- Docstrings use the roles that read well in ``help()`` (``:func:`solve_moments```,
  ``:class:`~cablers.Params```, ``:data:`STATE_LABELS```, …), which mkdocstrings does not
  interpret: each becomes a Markdown cross-reference ``[name][cablers.name]`` when the target is
  part of cablers, and a code span otherwise (e.g. ``matplotlib.figure.Figure``).

Loaded by ``mkdocs.yml`` (the ``extensions:`` option of the Python handler).
"""

from __future__ import annotations

import re
from typing import Any

import griffe

_ROLE = re.compile(r":(?:func|class|meth|attr|data|mod|obj|exc|const):`(~?)([\w.]+)`")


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
