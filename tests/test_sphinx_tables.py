"""The book's table numbering (`wlppm.study.sphinx_tables`) on a small Sphinx project made here: the captioned
tables of raw HTML outputs are numbered with the book's other tables in reading order, across pages, as Sphinx
numbers a native table, one page's pasted copy points to the original; uncaptioned tables and other raw HTML
are left as they were."""

import re

import pytest
from sphinx_project import build

STYLER = ('<style type="text/css"></style>\n<table id="T_{k}"{attrs}>\n  <caption>{caption}</caption>\n'
          '  <thead><tr><th>x</th></tr></thead><tbody><tr><td>{k}</td></tr></tbody>\n</table>\n')


#: the start of two captions, longer than the part of a caption that its table's id is made from
LONG = "A caption that runs on for more than forty characters, "


def _raw(*tables):
    body = "".join(STYLER.format(k=k, caption=c, attrs=a) if c is not None else
                   f'<table id="T_{k}"><tr><td>{k}</td></tr></table>\n' for k, c, a in tables)
    return ".. raw:: html\n\n" + "".join(f"   {line}\n" for line in body.splitlines()) + "\n"


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    # page B pastes a copy of page A's table "Second" after Sphinx has numbered the tables
    pasted = f'nodes.raw("", {STYLER.format(k="pasted", caption="Second", attrs="")!r}, format="html")'
    return build(tmp_path_factory, {
        "index": "Index\n=====\n\n.. toctree::\n\n   a\n   b\n",
        "a": "Page A\n======\n\n" + _raw(("a1", "First &amp; one", ""))
             + ".. list-table:: A native table\n\n   * - 1\n\n"
             + _raw(("a2", "Second", ""), ("a3", None, ""), ("a4", "Third", ""), ("a5", LONG + "one", ""),
                    ("a6", LONG + "two", ""))
             + ".. raw:: html\n\n   <p>not a table</p>\n\n",
        "b": "Page B\n======\n\n" + _raw(("b1", "Fourth", "")) + ".. container:: paste\n\n   x\n"},
        "wlppm.study.sphinx_tables", "container", pasted)


def _captions(page):
    return [re.sub(r"<[^>]+>", "", c).replace("&amp;", "&").rstrip("¶").strip()
            for c in re.findall(r"<caption[^>]*>(.*?)</caption>", page.read_text(), re.S)]


def test_tables_are_numbered_in_reading_order_with_the_native_ones(built):
    # the native list-table is the second table of the book, so the raw ones around it are 1, 3, 4, ... and then 7;
    # two captions that start alike are two tables
    assert _captions(built / "a.html") == ["Table 1 First & one", "Table 2 A native table", "Table 3 Second",
                                           "Table 4 Third", f"Table 5 {LONG}one", f"Table 6 {LONG}two"]


def test_a_pasted_copy_takes_the_number_of_its_original_and_links_to_it(built):
    assert _captions(built / "b.html") == ["Table 7 Fourth", "Table 3 Second"]
    link = re.search(r'<a class="caption-number" href="a.html#([^"]+)">Table 3</a>', (built / "b.html").read_text())
    original = re.search(rf'<div class="wlppm-table" id="{link.group(1)}">.*?</div>', (built / "a.html").read_text(),
                         re.S)
    assert "<caption><span class=\"caption-number\">Table 3 </span>Second</caption>" in original.group(0)


def test_other_raw_html_is_left_as_it_was(built):
    a = (built / "a.html").read_text()
    assert '<table id="T_a3"><tr><td>a3</td></tr></table>' in a and "<p>not a table</p>" in a
    assert a.count('class="wlppm-table"') == 5
