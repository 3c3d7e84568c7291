"""A griffe extension for the API reference: the docstrings' Sphinx roles as Markdown code.

The docstrings are numpydoc with Sphinx cross-reference roles (``:class:`Controller```,
``:func:``, ``:data:``, ``:meth:``, ``:attr:``, ``:mod:``) and reST literal-block markers
(a paragraph ending ``::``), which mkdocstrings would show as they are written. This rewrites
them when griffe loads an object: a role becomes its target in code (``Controller``, the
leading ``~`` or ``.`` dropped), ``::`` at the end of a line becomes ``:`` (the indented block
after it is a code block in Markdown already). The sources are not changed.
(``mkdocs.yml``: the python handler's ``extensions``.)
"""

from __future__ import annotations

import re
from typing import Any

from griffe import Extension

ROLE = re.compile(r":(?:py:)?(?:class|func|data|meth|attr|mod|obj|exc|const):`[~.]?([^`]+)`")
LITERAL = re.compile(r"::$", re.MULTILINE)


def markdown_roles(text: str) -> str:
    """``text`` with its Sphinx roles as code spans and its ``::`` markers as ``:``.

    Parameters
    ----------
    text : str
        A docstring.

    Returns
    -------
    str
        The docstring as Markdown reads it.
    """
    return LITERAL.sub(":", ROLE.sub(r"`\1`", text))


class SphinxRolesToMarkdown(Extension):
    """Rewrite every loaded object's docstring with :func:`markdown_roles`."""

    def on_instance(self, *, obj: Any, **kwargs: Any) -> None:
        """Rewrite ``obj``'s docstring, if it has one.

        Parameters
        ----------
        obj : griffe.Object
            A module, class, function or attribute griffe has just loaded.
        **kwargs : Any
            The event's other arguments (unused).
        """
        if obj.docstring is not None:
            obj.docstring.value = markdown_roles(obj.docstring.value)
