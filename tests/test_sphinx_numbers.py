"""The book's typesetting of the numbers of its text (`wlppm.study.sphinx_numbers`) on a small Sphinx project made
here: prose, a caption and a value pasted after reading (as glue pastes) are written as the tables write them;
code, math, raw HTML and a URL are left as they were."""

import re
from html import unescape

import pytest
from sphinx_project import build

PAGE = """Page
====

The correlation is -0.80, the rate 41% and the coefficient 6.85e-05 in kg m^2 (NCHRP 1-37A, 2015-03-16).

.. role:: paste
   :class: paste

Pasted: :paste:`x`.

.. figure:: https://example.org/a.png

   A caption at -0.5 and 1e-8.

Code ``-1 1e-3 a^2 5%`` and math :math:`x^{-2}-1`, a link https://example.org/-2015-/a%20b.

.. code-block:: text

   rtol = 1e-8 - -2

.. raw:: html

   <p id="raw">-3 and 2e-5</p>
"""


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    # the :paste: role's text is replaced after the page is read by a value formatted as Python formats it
    out = build(tmp_path_factory, {"index": PAGE}, "wlppm.study.sphinx_numbers", "inline",
                'nodes.inline("", format(-1.11e-07, ".3g"))')
    return (out / "index.html").read_text()


def _text(html: str) -> str:
    return re.sub(r"[ \t\n]+", " ", unescape(re.sub(r"<[^>]+>", "", html)))


def test_prose_captions_and_pasted_values_are_typeset(page):
    text = _text(page)
    assert ("The correlation is −0.80, the rate 41\u202f% and the coefficient 6.85\u00a0×\u00a010⁻⁵ in kg m² "
            "(NCHRP 1-37A, 2015-03-16).") in text
    assert "Pasted: −1.11\u00a0×\u00a010⁻⁷." in text
    assert "A caption at −0.5 and 10⁻⁸." in text


def test_code_math_raw_html_and_urls_are_verbatim(page):
    text = _text(page)
    assert "-1 1e-3 a^2 5%" in text and "x^{-2}-1" in text
    assert "https://example.org/-2015-/a%20b" in text
    assert "rtol = 1e-8 - -2" in text and '<p id="raw">-3 and 2e-5</p>' in page
