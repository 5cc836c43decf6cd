"""A small Sphinx project built here, for the tests of the book's Sphinx extensions."""

from pathlib import Path

from sphinx.application import Sphinx
from sphinx.util.docutils import docutils_namespace

#: a conf.py whose post-transform (priority 5, as myst-nb's glue) replaces each `nodes.<NODE>` of class "paste"
#: by ``PASTED``, as glue pastes an output from another page after the pages are read
CONF = """
from docutils import nodes
from sphinx.transforms.post_transforms import SphinxPostTransform

extensions = [{extension!r}]
numfig = True


class Paste(SphinxPostTransform):
    default_priority = 5

    def run(self, **kwargs):
        for node in list(self.document.findall(nodes.{node})):
            if "paste" in node["classes"]:
                node.replace_self({pasted})


def setup(app):
    app.add_post_transform(Paste)
"""


def build(tmp_path_factory, pages: dict, extension: str, node: str, pasted: str) -> Path:
    """Build `pages` ({name: reStructuredText}) with `extension` and the pasting transform of `CONF` (`pasted`:
    the Python expression of the pasted node); warnings are errors. Returns the html folder."""
    src = tmp_path_factory.mktemp("src")
    (src / "conf.py").write_text(CONF.format(extension=extension, node=node, pasted=pasted))
    for name, text in pages.items():
        (src / f"{name}.rst").write_text(text)
    out = tmp_path_factory.mktemp("out")
    with docutils_namespace():  # the nodes and roles Sphinx registers are undone, for the next Sphinx of the run
        app = Sphinx(str(src), str(src), str(out), str(out / ".doctrees"), "html", status=None, warning=None,
                     warningiserror=True, freshenv=True)
        app.build()
    return out
