"""A tiny HTML builder that escapes by construction.

``el(tag, *children, **attrs)`` escapes every child and attribute value that is not already
``Html``; only the builder itself makes ``Html``. So a string from a protocol or a log can only
reach the page as text, whatever it holds.
"""

from __future__ import annotations

import html
import re
from collections.abc import Iterable

#: Control characters HTML does not allow in text (a log may hold anything).
_CONTROL = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\x7f-\x9f]")
_VOID = frozenset({"meta", "link", "img", "br", "hr", "col"})


class Html(str):
    """A fragment of markup that is safe to insert as is."""

    __slots__ = ()


def esc(value: object) -> Html:
    """Text escaped for HTML content and attribute values (``&``, ``<``, ``>``, quotes), with
    control characters replaced by U+FFFD."""
    if isinstance(value, Html):
        return value
    return Html(html.escape(_CONTROL.sub("\ufffd", str(value)), quote=True))


def _flatten(children: Iterable[object]) -> Iterable[Html]:
    for child in children:
        if child is None:
            continue
        if isinstance(child, str | int | float):
            yield esc(child)
        elif isinstance(child, Iterable):
            yield from _flatten(child)
        else:
            yield esc(child)


def el(tag: str, *children: object, **attrs: object) -> Html:
    """``<tag attrs>children</tag>``; attribute names drop a trailing ``_`` (``class_``) and
    turn ``_`` into ``-`` (``aria_label``); None and False attributes are left out."""
    parts = [tag]
    for name, value in attrs.items():
        if value is None or value is False:
            continue
        key = name.rstrip("_").replace("_", "-")
        parts.append(key if value is True else f'{key}="{esc(value)}"')
    opening = "<" + " ".join(parts) + ">"
    if tag in _VOID:
        return Html(opening)
    return Html(opening + "".join(_flatten(children)) + f"</{tag}>")


def join(*children: object) -> Html:
    """Several fragments (escaped where not ``Html``) as one."""
    return Html("".join(_flatten(children)))
