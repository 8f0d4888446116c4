"""Griffe extension for the API pages (mkdocstrings): tcpa's docstrings head their doctests
`Example:`, which Google style reads as a generic admonition, rendering `>>>` lines as Markdown
(nested block quotes, and `x["a"]["b"]` as a broken reference link under --strict). This reads
such a heading as Google's `Examples:` section, whose doctests are rendered as Python console
code. Only the documentation's view changes; the source is not touched."""

from __future__ import annotations

import re

import griffe

_EXAMPLE = re.compile(r"^(\s*)Example:[ \t]*$", re.M)


class ExampleSections(griffe.Extension):
    def on_instance(self, *, obj: griffe.Object, **kwargs) -> None:
        doc = obj.docstring
        if doc is not None and "Example:" in doc.value:
            doc.value = _EXAMPLE.sub(r"\1Examples:", doc.value)
