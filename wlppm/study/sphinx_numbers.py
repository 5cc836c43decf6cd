"""Sphinx extension of the book: the numbers of its text are written as its tables write them.

A number glued into the prose with a format spec (``{glue:text}`rho:.2f```), written by `report.say` or typed in
a caption reaches the page as Python formats it: -0.80, 6.85e-05, 41%. This post-transform runs every text node of
a page through `wlppm.study.report.typeset` (−0.80, 6.85 × 10⁻⁵, 41 %), as Sphinx's smart quotes run over its
quotation marks. Code, math, raw HTML (the tables, typeset when they are made) and links that show a URL are left
as they are; no value changes.
"""

from __future__ import annotations

from docutils import nodes
from sphinx.transforms.post_transforms import SphinxPostTransform

from wlppm.study.report import typeset

#: nodes whose text is verbatim
_VERBATIM = (nodes.FixedTextElement, nodes.literal, nodes.math, nodes.raw, nodes.comment, nodes.target)


def _verbatim(node: nodes.Node) -> bool:
    node = node.parent
    while node is not None:
        if isinstance(node, _VERBATIM) or (isinstance(node, nodes.reference) and "://" in node.astext()):
            return True
        node = node.parent
    return False


class TypesetNumbers(SphinxPostTransform):
    """`typeset` every text node of a page that is not verbatim (after myst-nb pastes the glued values, 5, and
    `wlppm.study.sphinx_tables` numbers the pasted tables, 6)."""

    default_priority = 7
    formats = ("html",)

    def run(self, **kwargs):
        for text in list(self.document.findall(nodes.Text)):
            new = typeset(text.astext())
            if new != text.astext() and not _verbatim(text):
                text.parent.replace(text, nodes.Text(new))


def setup(app):
    app.add_post_transform(TypesetNumbers)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
