"""The built book as a reader sees it: every page loads in headless Chromium, shows its figures, renders its
math (no raw TeX) and shows no error output; and the page rules of issue 13, measured in the DOM at a desktop
window: no table, code block or figure wider than the text column, every figure numbered and captioned, every
table a cell shows captioned, every captioned table numbered and no two alike, no word of a table cell split
across lines, the numbers of the text written as the tables write them (`wlppm.study.report.typeset`), no input
cell visible unless tagged ``hide-input``.

Builds the whole book (warnings are errors) into a temporary folder. In a full test run the notebooks are not
executed a second time: the build reads the outputs nbval recorded into a temporary jupyter-cache
(`tests/nbcache.py`) and executes only a notebook that nbval did not run to the end."""

import json
import os
import re
import shutil
import subprocess
import sys
from html import unescape
from pathlib import Path

import nbcache
import pytest
import yaml

from wlppm.study import registry

REPO = Path(__file__).resolve().parent.parent
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
WINDOW = "--window-size=1280,900"
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run", "--virtual-time-budget=15000"]


def _pages():
    toc = yaml.safe_load((REPO / "_toc.yml").read_text())
    return [toc["root"]] + [c["file"] for c in toc["chapters"]]


#: pages not yet converted to the page rules of issue 13 (expected to fail them; the test says when one passes)
NOT_CONVERTED: set[str] = set()


def build_book(out: Path, cache: Path | None = None, timeout: int = 1800):
    """Build the book as ``./run.sh book`` does (every page, warnings are errors) into `out`; with `cache`, a
    jupyter-cache folder, notebooks whose code is in the cache are not executed. Returns the html folder and the
    build's log."""
    args = []
    if cache is not None:
        config = yaml.safe_load((REPO / "_config.yml").read_text())
        config["execute"] = {**config.get("execute", {}), "execute_notebooks": "cache", "cache": str(cache)}
        (out / "_config.yml").write_text(yaml.safe_dump(config, sort_keys=False))
        args = ["--config", str(out / "_config.yml")]
    jb = Path(sys.executable).with_name("jupyter-book")
    run = subprocess.run([str(jb), "build", "--all", "-W", "-n", "--keep-going", str(REPO), "--path-output",
                          str(out), *args], capture_output=True, text=True, timeout=timeout)
    assert run.returncode == 0, run.stdout[-4000:] + run.stderr[-4000:]
    return out / "_build" / "html", run.stdout + run.stderr


@pytest.fixture(scope="module")
def built(tmp_path_factory, request):
    """The book built once for this module: (html folder, build log, notebooks nbval recorded before)."""
    if CHROMIUM is None:
        if os.environ.get("WLPPM_REQUIRE_BROWSER") or os.environ.get("CI"):
            pytest.fail("Chromium is required for the browser check (apt-get install chromium)")
        pytest.skip("Chromium is not installed (apt-get install chromium); CI requires it")
    plugin = nbcache.cache_of(request.config)
    html, log = build_book(tmp_path_factory.mktemp("book"), plugin.path if plugin is not None else None)
    return html, log, list(plugin.recorded) if plugin is not None else []


@pytest.fixture(scope="module")
def html(built):
    return built[0]


def test_build_reuses_the_notebooks_nbval_executed(built):
    """Each notebook nbval ran to the end in this session is rendered from its outputs, not executed again."""
    _, log, recorded = built
    again = [nb for nb in recorded if not re.search(rf"{re.escape(nb)}: Using cached notebook", log)]
    assert not again, f"executed again by the build: {again}"


def _dom(page: Path, profile: Path) -> str:
    run = subprocess.run([CHROMIUM, *FLAGS, f"--user-data-dir={profile}", "--dump-dom", page.as_uri()],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr[-2000:]
    return run.stdout


@pytest.mark.parametrize("page", _pages())
def test_page_renders(html, page, tmp_path):
    path = html / f"{page}.html"
    assert path.exists(), f"{page} was not built"
    raw = path.read_text()
    dom = _dom(path, tmp_path / "profile")
    assert "<h1" in dom and "<main" in dom.lower(), f"{page}: no page body"
    # math: every math element typeset by MathJax, none left as TeX, no MathJax error
    n_math = len(re.findall(r'class="math[ "]', raw))
    if n_math:
        assert dom.count("<mjx-container") >= n_math, f"{page}: {n_math} math elements, " \
            f"{dom.count('<mjx-container')} typeset"
        assert "data-mjx-error" not in dom and "<mjx-merror" not in dom, f"{page}: MathJax error"
    text = re.sub(r"<script.*?</script>|<style.*?</style>|<[^>]+>", " ", dom, flags=re.S)
    assert not re.search(r"\\\(|\\\[|\$\$", text), f"{page}: raw TeX left on the page"
    # figures: every image exists and is not empty; a chapter notebook shows at least one
    images = re.findall(r'<img[^>]+src="([^"]+)"', dom)
    for src in images:
        if not src.startswith("data:"):
            f = (path.parent / src).resolve()
            assert f.exists() and f.stat().st_size > 500, f"{page}: missing image {src}"
    if Path(page).name in registry.CHAPTERS:  # a chapter; the parameters page is a reference table
        assert images, f"{page}: a chapter without a figure"
    # no error output of any kind from an executed cell
    for bad in ("Traceback (most recent call last)", 'class="output traceback"', "output stderr",
                "Error in building"):
        assert bad not in dom, f"{page}: error output ({bad})"


def test_intro_screenshot_is_not_blank(html, tmp_path):
    shot = tmp_path / "intro.png"
    subprocess.run([CHROMIUM, *FLAGS, f"--user-data-dir={tmp_path / 'p'}", WINDOW,
                    f"--screenshot={shot}", (html / "book" / "intro.html").as_uri()], capture_output=True,
                   timeout=120, check=True)
    assert shot.stat().st_size > 30_000  # a rendered page with the framework figure, not an empty canvas


#: runs in the page after load and writes what the page rules need into a <pre id="wlppm-measure"> as JSON
MEASURE_JS = r"""
window.addEventListener("load", () => setTimeout(() => {
  const art = document.querySelector("article.bd-article") || document.querySelector("main");
  const cs = getComputedStyle(art);
  const column = art.clientWidth - parseFloat(cs.paddingLeft) - parseFloat(cs.paddingRight);
  const what = (el) => `<${el.tagName.toLowerCase()} class="${el.className}"> ` +
    el.textContent.trim().replace(/\s+/g, " ").slice(0, 80);
  const wide = [];
  art.querySelectorAll("table, pre, figure, img").forEach((el) => {
    const w = Math.max(el.getBoundingClientRect().width, el.scrollWidth);
    if (w > column + 2) wide.push({element: what(el), width: Math.round(w), column: Math.round(column)});
  });
  const uncaptioned = [];
  art.querySelectorAll("img").forEach((img) => {
    const fig = img.closest("figure");
    if (!fig || !fig.querySelector("figcaption .caption-number"))
      uncaptioned.push(what(fig || img.parentElement) + " src=" + img.getAttribute("src").slice(0, 60));
  });
  // a table that a cell shows says what it is: its own caption, or the numbered caption of the figure it is in
  const untitled = [];
  art.querySelectorAll("div.cell_output table, div.output table").forEach((t) => {
    const own = t.querySelector(":scope > caption");
    const fig = t.closest("figure");
    if (!(own && own.textContent.trim()) && !(fig && fig.querySelector("figcaption .caption-number")))
      untitled.push(what(t));
  });
  // two tables of one page captioned alike are told apart by nothing but their position; a captioned table is
  // numbered, as a figure is, so that prose and readers can cite it
  const seen = new Map();
  const unnumbered = [];
  const numbers = new Map();
  art.querySelectorAll("table > caption").forEach((c) => {
    const number = c.querySelector(".caption-number");
    const text = c.textContent.replace(number ? number.textContent : "", "").trim().replace(/\s+/g, " ");
    if (text) seen.set(text, (seen.get(text) || 0) + 1);
    if (text && !number) unnumbered.push(text.slice(0, 80));
    if (number) numbers.set(number.textContent.trim(), (numbers.get(number.textContent.trim()) || 0) + 1);
  });
  const renumbered = [...numbers].filter(([, k]) => k > 1).map(([label, k]) => `${k} x ${label}`);
  // a word or a number of a table cell is not split across two lines (a line breaks at an ASCII space, after a
  // hyphen or a slash, or at a <wbr>, which splits the text node; a thin space inside a number is no break)
  const broken = [];
  art.querySelectorAll("table td, table th").forEach((cell) => {
    const walker = document.createTreeWalker(cell, NodeFilter.SHOW_TEXT);
    for (let n = walker.nextNode(); n; n = walker.nextNode()) {
      for (const m of n.data.matchAll(/[^ \t\n\r\-\/\u2013\u2014]+[\-\/\u2013\u2014]?/g)) {
        const r = document.createRange();
        r.setStart(n, m.index);
        r.setEnd(n, m.index + m[0].length);
        const tops = new Set([...r.getClientRects()].filter((q) => q.width > 0).map((q) => Math.round(q.top)));
        if (tops.size > 1) broken.push(m[0] + " in: " + what(cell.closest("table")).slice(0, 60));
      }
    }
  });
  // a number in the text is written as the tables write it: a minus sign, not a hyphen-minus; a power of ten or a
  // superscript, not e-notation or a caret; a space before a per cent sign. Code, math and URLs are verbatim.
  const typography = [];
  const verbatim = "code, pre, kbd, samp, mjx-container, script, style, div.cell_input";
  const faults = [/(?<![\w.\-\u2212\/])-(?=\.?\d)/, /(?<![\w.])\d+(?:\.\d+)?[eE][+\-]?\d+\b/, /\^/, /\d%/];
  const texts = document.createTreeWalker(art, NodeFilter.SHOW_TEXT);
  for (let n = texts.nextNode(); n; n = texts.nextNode()) {
    const el = n.parentElement;
    if (el.closest(verbatim) || (el.closest("a") && el.closest("a").textContent.includes("://"))) continue;
    for (const f of faults) {
      const m = n.data.match(f);
      if (m) typography.push(n.data.slice(Math.max(0, m.index - 30), m.index + 20).replace(/\s+/g, " "));
    }
  }
  const repeated = [...seen].filter(([, k]) => k > 1).map(([text, k]) => `${k} x ${text.slice(0, 100)}`);
  const inputs = [];
  art.querySelectorAll("div.cell_input").forEach((el) => {
    const cell = el.closest("div.cell");
    if (!cell || !cell.classList.contains("tag_hide-input")) inputs.push(what(el));
  });
  const out = document.createElement("pre");
  out.id = "wlppm-measure";
  out.textContent = JSON.stringify({column, wide, uncaptioned, untitled, repeated, unnumbered, renumbered, broken,
                                   typography, inputs});
  document.body.appendChild(out);
}, 500));
"""


def measure(page: Path, profile: Path) -> dict:
    """The page rules' measurements of `page` in Chromium: the text column's width (px), the elements wider than
    it, the images without a numbered caption, the tables of cell outputs without a caption, the captions that
    two tables of the page share, the captions without a number, the numbers that two tables share, the words of
    table cells split across lines, the numbers of the text not written as the tables write them, the visible
    input cells."""
    probe = page.with_name(page.stem + ".measure.html")
    probe.write_text(page.read_text().replace("</body>", f"<script>{MEASURE_JS}</script></body>"))
    run = subprocess.run([CHROMIUM, *FLAGS, WINDOW, f"--user-data-dir={profile}", "--dump-dom", probe.as_uri()],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr[-2000:]
    found = re.search(r'<pre id="wlppm-measure"[^>]*>(.*?)</pre>', run.stdout, flags=re.S)
    assert found, f"{page.name}: the measuring script did not run"
    return json.loads(unescape(found.group(1)))


def _page_rule_params():
    return [pytest.param(p, marks=pytest.mark.xfail(strict=True, reason="not yet converted to the page rules "
                                                    "(issue 13); if it passes, remove it from NOT_CONVERTED"))
            if p in NOT_CONVERTED else p for p in _pages()]


@pytest.mark.parametrize("page", _page_rule_params())
def test_page_rules(html, page, tmp_path):
    m = measure(html / f"{page}.html", tmp_path / "profile")
    assert m["column"] > 400, f"{page}: text column of {m['column']} px: the layout did not load"
    problems = [f"wider than the text column ({w['width']} > {w['column']} px): {w['element']}" for w in m["wide"]]
    problems += [f"figure without a numbered caption: {u}" for u in m["uncaptioned"]]
    problems += [f"table without a caption: {u}" for u in m["untitled"]]
    problems += [f"tables captioned alike: {r}" for r in m["repeated"]]
    problems += [f"table caption without a number: {u}" for u in m["unnumbered"]]
    problems += [f"tables numbered alike: {r}" for r in m["renumbered"]]
    problems += [f"a word of a table cell split across lines: {b}" for b in m["broken"]]
    problems += [f"a number not written as the tables write it (report.typeset): {t}" for t in m["typography"]]
    problems += [f"visible input cell (tag it remove-input, or hide-input if the code teaches): {i}"
                 for i in m["inputs"]]
    assert not problems, f"{page}:\n" + "\n".join(problems)


def test_page_rules_find_each_fault_of_a_made_page(tmp_path):
    """The rules measured on a page made here with one of each fault, and one table of each kind that is fine:
    a wide table, a figure without a number, a cell's table without a caption, two tables captioned alike (their
    numbers aside), a caption without a number, a word of a cell split across lines, a number in the text written
    as Python formats it (beside the same numbers written right, and in code and a URL), two tables numbered
    alike, a visible input cell."""
    if CHROMIUM is None:
        pytest.skip("Chromium is not installed (apt-get install chromium)")

    def captioned(k, caption, cell):
        return (f"<div class='cell_output'><table><caption><span class='caption-number'>Table {k} </span>"
                f"{caption}</caption><tr><td>{cell}</td></tr></table></div>")

    tables = (captioned(1, "Fine", "a breakable<wbr>identifier")
              + "<div class='cell_output'><table><tr><td>no caption</td></tr></table></div>"
              + captioned(2, "Twice", 2) + captioned(3, "Twice", 2)
              + "<table><caption>Unnumbered</caption><tr><td>4</td></tr></table>"
              + "<table><caption><span class='caption-number'>Table 4 </span>Narrow</caption><tr>"
                "<td style='width:40px;overflow-wrap:anywhere'>incomprehensibilities 0.25</td>"
                "<td style='width:20px'>1\u20093\u2009346 1\u202f3\u202f346</td></tr></table>"
              + captioned(4, "Numbered as Narrow", 1)
              + "<table><caption><span class='caption-number'>Table 5 </span>Wide</caption><tr>"
                "<td style='min-width:2000px'>3</td></tr></table>")
    page = tmp_path / "made.html"
    prose = ("<p>fine: −0.5, NCHRP 1-37A, 3.3 × 10⁻⁴, kg m², 95 %, <code>-1 1e-3 a^b 5%</code>, "
             "<a href='https://x.org/-2015-'>https://x.org/-2015-</a></p>"
             "<p>rho = -0.5</p><p>p = 6.85e-05</p><p>kg m^2</p><p>41% of it</p>")
    page.write_text("<html><body><main><article class='bd-article' style='width:600px'>" + prose +
                    "<figure><img src='data:image/gif;base64,R0lGODlhAQABAAAAACw='></figure>"
                    f"<div class='cell'><div class='cell_input'>x = 1</div></div>"
                    f"<div class='cell tag_hide-input'><div class='cell_input'>y = 2</div></div>{tables}"
                    "</article></main></body></html>")
    m = measure(page, tmp_path / "profile")
    assert m["column"] == pytest.approx(600, abs=1)
    assert [w["element"].split()[-1] for w in m["wide"]] == ["Wide3"]
    assert len(m["uncaptioned"]) == 1 and [u.split("> ")[1] for u in m["untitled"]] == ["no caption"]
    assert m["repeated"] == ["2 x Twice"] and [i.split("> ")[1] for i in m["inputs"]] == ["x = 1"]
    assert m["unnumbered"] == ["Unnumbered"] and [b.split(" in: ")[0] for b in m["broken"]] == [
        "incomprehensibilities", "1\u20093\u2009346"]
    assert m["renumbered"] == ["2 x Table 4"]
    assert m["typography"] == ["rho = -0.5", "p = 6.85e-05", "kg m^2", "41% of it"]


def test_not_converted_names_real_pages():
    assert NOT_CONVERTED <= set(_pages())
