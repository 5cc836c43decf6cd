"""`wlppm.study.report`: numbers and table cells as a page shows them, and the same page from two builds."""

import pandas as pd
import pytest

from wlppm.study.report import number, table, typeset


def test_numbers_as_a_page_writes_them():
    # a number is one line: no-break spaces around the ×, a narrow no-break space between thousands
    assert [number(v, 2) for v in (3.3e-4, -5e-12, 1.234e9, 0.000999)] == [
        "3.3\u00a0×\u00a010⁻⁴", "−5.0\u00a0×\u00a010⁻¹²", "1.2\u00a0×\u00a010⁹", "0.0010"]
    # rounding that carries into the next power of ten keeps the number of figures
    assert [number(v) for v in (9.996, 9.9996e-5, 12345.6, -0.5, 7, 10**8, float("inf"), None, True)] == [
        "10.0", "1.00\u00a0×\u00a010⁻⁴", "12\u202f346", "−0.500", "7", "1.00\u00a0×\u00a010⁸", "∞", "–",
        "yes"]


def test_text_formatted_elsewhere_is_typeset_as_number_writes_it():
    # what Python's format specs write, typeset, is what `number` writes for the same value and figures
    for value, spec, digits in ((-0.8, ".3f", 3), (6.85e-05, ".2e", 3), (-1.11e-07, ".2e", 3), (3.3e-4, ".1e", 2),
                                (1.234e9, ".1e", 2), (-2.5, ".1f", 2), (1e-8, ".0e", 1)):
        assert typeset(format(value, spec)) == number(value, digits)
    assert typeset("r = -0.80 / -0.79 (-1.02), +6.85e-05, 8.47e+04 ESAL, rtol 1e-8, 1e0") == \
        "r = −0.80 / −0.79 (−1.02), +6.85\u00a0×\u00a010⁻⁵, 8.47\u00a0×\u00a010⁴ ESAL, rtol 10⁻⁸, 1"
    assert typeset("kg m^2, n^-2, (F/F_static)^4, 41% to 81 %, 1.157 × 10⁻⁷") == \
        "kg m², n⁻², (F/F_static)⁴, 41\u202f% to 81\u202f%, 1.157\u00a0×\u00a010⁻⁷"
    # not a number's sign or power: a code, a date, an option, a name, a decimal power (no superscript for it)
    for kept in ("NCHRP 1-37A", "2015-03-16", "--seeds 0", "x1e5", "v2.1e3", "S^0.36", "x^(1/3)", "a-1"):
        assert typeset(kept) == kept


def _cells(styler):
    return [[c["display_value"] for c in row if c["type"] == "td"] for row in styler._translate(False, False)["body"]]


def test_cells_break_inside_identifiers_only():
    df = pd.DataFrame({"name": ["wheel_path=inner*hinge(initial_slope_mm_per_m)", "wlppm.environment.MixStiffness",
                                "1.5 (1.2–1.8)", "<code>ab_cd</code>", "e.g. 0.103",
                                "S_mix, σ_s (kN/m) log(x)", "Fisher 95 % interval"],
                       "value": [0.1034, 12345.6, 2, -0.5, float("nan"), 1, 2]})
    shown = table(df, {"name": "name", "value": "within 95 % of it"})
    assert list(shown.data.columns) == ["name", "within 95\u202f% of it"]
    assert _cells(shown) == [
        ["wheel_<wbr>path=<wbr>inner*<wbr>hinge<wbr>(initial_<wbr>slope_<wbr>mm_<wbr>per_<wbr>m)", "0.103"],
        ["wlppm.<wbr>environment.<wbr>MixStiffness", "12\u202f346"],
        ["1.5 (1.2–1.8)", "2.00"],  # a number in text, or a decimal point, is never a break
        ["<code>ab_<wbr>cd</code>", "−0.500"],  # markup is left as it is
        ["e.<wbr>g. 0.103", "–"],
        ["S_mix, σ_s (kN/m) log(x)", "1.00"],  # a symbol's subscript, a unit, a short name: one piece each
        ["Fisher 95\u202f% interval", "2.00"]]


def test_the_same_table_gives_the_same_page():
    df = pd.DataFrame({"a": [1.0, 2.0]})
    first, again = table(df, caption="A").to_html(), table(df, caption="A").to_html()
    assert first == again
    assert table(df, caption="B").to_html() != first  # another table of the page gets other element ids
    assert table(pd.DataFrame({"a": [1.0, 3.0]}), caption="A").to_html() != first


def test_a_caption_is_text_not_markup():
    """A caption's "<" and "&" reach the page as the characters (an HTML parser reads them back), so "p<0.01"
    is not taken for a tag and lost."""
    from html.parser import HTMLParser

    class Caption(HTMLParser):
        inside, text = False, ""

        def handle_starttag(self, tag, attrs):
            self.inside |= tag == "caption"

        def handle_endtag(self, tag):
            self.inside &= tag != "caption"

        def handle_data(self, data):
            self.text += data if self.inside else ""

    parser = Caption(convert_charrefs=True)
    parser.feed(table(pd.DataFrame({"a": [1.0]}), caption="Named at p<0.01 & <b>not</b> bold").to_html())
    assert parser.text == "Named at p<0.01 & <b>not</b> bold"
