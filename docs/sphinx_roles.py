"""A griffe extension for the API reference: the docstrings' Sphinx roles as links.

The docstrings use Sphinx's cross-reference roles (``:class:`~flexchain.FlexModel```,
``:meth:`simulate```), which Markdown shows as they are. This turns each into a link to the
object's entry in the reference when there is one, and into inline code otherwise. A short name
is looked up from the documented object outwards (its members, its parent's, its module's).
"""

from __future__ import annotations

import re
from typing import Any

import griffe

_ROLE = re.compile(r":(?:py:)?(?:func|class|meth|mod|attr|data|exc|obj|const):`(~?)([^`]+)`")


def _scopes(obj: griffe.Object) -> list[griffe.Object]:
    scopes, current = [], obj
    while current is not None:
        scopes.append(current)
        current = current.parent
    return scopes


def _top_level() -> dict[str, str]:
    """flexchain's top-level name -> the module that defines it (they are imported lazily, so
    griffe does not see them as members of the package)."""
    try:
        from flexchain import _NAMES
    except ImportError:
        return {}
    return dict(_NAMES)


_TOP = _top_level()


def _identifier(name: str, obj: griffe.Object) -> str:
    short = name.removeprefix("flexchain.")
    if short in _TOP:
        return f"{_TOP[short]}.{short}"
    if name.startswith("flexchain."):
        return name
    head = name.split(".")[0]
    for scope in _scopes(obj):
        try:
            if head in scope.members:
                return f"{scope.path}.{name}"
        except (griffe.AliasResolutionError, griffe.CyclicAliasError):
            continue
    return name


def _convert(obj: griffe.Object) -> None:
    if obj.docstring is not None:
        def link(match: re.Match[str]) -> str:
            tilde, name = match.groups()
            name = name.strip().removesuffix("()")
            title = name.rsplit(".", 1)[-1] if tilde else name
            return (f'<autoref identifier="{_identifier(name, obj)}" optional>'
                    f"<code>{title}</code></autoref>")

        obj.docstring.value = _ROLE.sub(link, obj.docstring.value)
    for member in obj.members.values():
        if not member.is_alias:
            _convert(member)  # type: ignore[arg-type]


class SphinxRoles(griffe.Extension):
    """Rewrite Sphinx roles once the whole package is loaded (so short names resolve)."""

    def on_package(self, *, pkg: griffe.Module, **kwargs: Any) -> None:
        _convert(pkg)
