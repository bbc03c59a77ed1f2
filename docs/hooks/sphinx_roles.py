"""Griffe extension: Sphinx roles in bas_acc's docstrings shown as inline code.

bas_acc's numpy-style docstrings cross-reference with Sphinx roles
(``:class:`~bas_acc.config.RunConfig```), which mkdocstrings does not read: each
becomes inline code (the last component where the target starts with ``~``, as Sphinx
shows it). ``mkdocs.yml`` loads this file under the python handler's ``extensions``.
"""

from __future__ import annotations

import re
from typing import Any

import griffe

_ROLE = re.compile(r":(?:py:)?[a-z]+:`(~?)([^`]+)`")


def plain(text: str) -> str:
    """``text`` with every ``:role:`target``` as ```target``` (``~a.b.c``: ```c```)."""
    return _ROLE.sub(
        lambda m: f"`{m.group(2).rsplit('.', 1)[-1] if m.group(1) else m.group(2)}`", text
    )


class SphinxRoles(griffe.Extension):
    """Rewrite the roles of every docstring griffe loads."""

    def on_object(self, *, obj: griffe.Object, **kwargs: Any) -> None:
        """Rewrite ``obj``'s docstring in place (mkdocs builds read it afterwards)."""
        if obj.docstring is not None:
            obj.docstring.value = plain(obj.docstring.value)
