"""Sphinx extension of the book: the captioned tables that cells show are numbered like the figures.

A table made by `wlppm.study.report.table` reaches the page as raw HTML (a pandas Styler), which Sphinx does not
number. This extension wraps each captioned table of a cell's raw HTML output in a node that Sphinx numbers as a
``table`` (``numfig``), so its caption starts "Table 3" as a figure's starts "Fig. 3" and a reader can cite it.

A table pasted from another page by glue (the results at a glance on the intro and the glance page) is pasted
after Sphinx has numbered the book; its caption then starts with its number on the page it comes from, linked to
it.
"""

from __future__ import annotations

import html
import re

from docutils import nodes
from sphinx.transforms import SphinxTransform
from sphinx.transforms.post_transforms import SphinxPostTransform
from sphinx.util.nodes import make_id

#: one table (Styler tables are not nested), with the markup before it (a Styler's <style>)
_TABLE = re.compile(r".*?<table\b.*?</table>", re.S | re.I)
_CAPTION = re.compile(r"(<table\b[^>]*>\s*<caption\b[^>]*>)(.*?)(</caption>)", re.S | re.I)


class output_table(nodes.General, nodes.Element):
    """A captioned table of a cell's raw HTML output; ``caption``: its text."""


def _caption(text: str) -> str | None:
    """The text of the caption of the first table in `text` (None: no caption, or an empty one)."""
    found = _CAPTION.search(text)
    if found is None:
        return None
    return html.unescape(re.sub(r"<[^>]+>", "", found.group(2))).strip() or None


def _pieces(text: str) -> list[str]:
    """Raw HTML `text` cut after each table: the tables, each with the markup before it, then the rest."""
    tables = _TABLE.findall(text)
    return [*tables, text[sum(map(len, tables)):]]


def _numbered(text: str, number: tuple, config, markup: str) -> str:
    """`text` (a table's HTML) with its number (Sphinx's ``numfig_format``) put at the start of its caption, in
    `markup` (a format string of the escaped "Table 3")."""
    prefix = markup.format(html.escape(config.numfig_format["table"] % ".".join(map(str, number))))
    return _CAPTION.sub(lambda m: f"{m.group(1)}{prefix}{m.group(2)}{m.group(3)}", text, count=1)


def _html_outputs(document):
    """The raw HTML nodes of `document` not yet wrapped in an `output_table`."""
    return [raw for raw in document.findall(nodes.raw)
            if "html" in raw.get("format", "").split() and not isinstance(raw.parent, output_table)]


class NumberOutputTables(SphinxTransform):
    """Wrap every captioned table of a raw HTML output in an `output_table` with an id made from the caption, so
    that Sphinx numbers it."""

    default_priority = 400

    def apply(self, **kwargs):
        for raw in _html_outputs(self.document):
            pieces = _pieces(raw.astext())
            if not any(_caption(p) for p in pieces):
                continue
            replacement = []
            for piece in pieces:
                part = nodes.raw("", piece, format="html", classes=raw["classes"])
                caption = _caption(piece)
                if caption is None:
                    replacement.append(part)
                    continue
                wrapper = output_table(caption=caption)
                ident = make_id(self.env, self.document, "table", caption[:40])
                self.document.ids[ident] = wrapper  # so that a caption that starts alike gets another id
                wrapper["ids"].append(ident)
                wrapper += part
                replacement.append(wrapper)
            raw.replace_self(replacement)


def _tables(env) -> dict:
    """{docname: [(caption, id) of each numbered table of the page]}, kept in the build environment."""
    if not hasattr(env, "wlppm_tables"):
        env.wlppm_tables = {}
    return env.wlppm_tables


def _collect(app, doctree):
    _tables(app.env)[app.env.docname] = [(n["caption"], n["ids"][0]) for n in doctree.findall(output_table)]


def _purge(app, env, docname):
    _tables(env).pop(docname, None)


def _merge(app, env, docnames, other):
    _tables(env).update({doc: found for doc, found in _tables(other).items() if doc in docnames})


class NumberPastedTables(SphinxPostTransform):
    """A captioned table pasted by glue after numbering (priority after myst-nb's glue, 5) gets the number of the
    table with the same caption on the page it was glued from, linked to that table."""

    default_priority = 6
    formats = ("html",)

    def run(self, **kwargs):
        where = {caption: (doc, ident) for doc, found in _tables(self.env).items() for caption, ident in found}
        for raw in _html_outputs(self.document):
            text = raw.astext()
            out = []
            for piece in _pieces(text):
                doc, ident = where.get(_caption(piece), (None, None))
                number = self.env.toc_fignumbers.get(doc, {}).get("table", {}).get(ident)
                if number is not None:
                    uri = html.escape(self.app.builder.get_relative_uri(self.env.docname, doc) + "#" + ident)
                    piece = _numbered(piece, number, self.config, f'<a class="caption-number" href="{uri}">{{}}</a> ')
                out.append(piece)
            if "".join(out) != text:
                raw.replace_self(nodes.raw("", "".join(out), format="html", classes=raw["classes"]))


def _visit_html(self, node):
    self.body.append(f'<div class="wlppm-table" id="{node["ids"][0]}">')
    number = self.builder.fignumbers.get("table", {}).get(node["ids"][0])
    if number is not None:
        text = _numbered(node.children[0].astext(), number, self.config, '<span class="caption-number">{} </span>')
        node.children[0] = nodes.raw("", text, format="html")


def _depart_html(self, node):
    self.body.append("</div>")


def setup(app):
    app.add_enumerable_node(output_table, "table", lambda node: node["caption"], html=(_visit_html, _depart_html))
    app.add_transform(NumberOutputTables)
    app.add_post_transform(NumberPastedTables)
    app.connect("doctree-read", _collect)
    app.connect("env-purge-doc", _purge)
    app.connect("env-merge-info", _merge)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
