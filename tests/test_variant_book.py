"""Issue 14: every chapter that reads ``$WLPPM_DATA`` runs on every variant folder (`tests/variants.py`) that can
give it a different page (`distinct_variants`), as the book build executes it (nbclient, cwd ``book/``): no cell raises, no output is a traceback, each section that
``check`` says the folder cannot run shows its admonition ("Skipped: <title>") and no other section does, and
every ``{glue}`` key and figure ``{numref}`` the chapter's prose uses exists on that folder (else
``WLPPM_DATA=DIR ./run.sh book``, which treats warnings as errors, would fail on the page). The README's promise
that the book reruns on another folder is checked on the thickness chapter (the quickest that closes a loop;
this was tests/test_rerun_book.py, which ran the chapter once more on a synthesised folder): on every variant
where its loop runs, the page names the folder and shows the loop's error computed by the package on that
folder, which differs from the bundled data's at the page's rounding (`reads_its_folder`).

Chapters that are not yet converted to the sections of `wlppm.study.report` are expected to fail (`NOT_CONVERTED`).
A converted chapter runs on the variants two at a time (two kernels; ``WLPPM_TEST_WORKERS=1`` runs one at a time).
"""

import os
import re
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import nbformat
import pytest
import variants
from nbclient import NotebookClient
from nbclient.exceptions import CellExecutionError

from wlppm import data
from wlppm.study import registry, report, thickness

REPO = Path(__file__).resolve().parent.parent
#: chapters not yet converted to degrade on other folders (issue 14); remove one when its test passes
NOT_CONVERTED: set[str] = set()
WORKERS = int(os.environ.get("WLPPM_TEST_WORKERS", min(2, os.cpu_count() or 1)))

#: a glue role ({glue:text}`key:.2f`) or directive (```{glue:figure} key, with its options)
GLUE_ROLE = re.compile(r"\{glue(?::text|:any|:md|:)?\}`([^`]+)`")
GLUE_DIRECTIVE = re.compile(r"(?:```|:::)\{glue(?::figure|:math|:)?\}[ \t]+(\S+)[ \t]*\n((?:[ \t]*:[\w-]+:.*\n)*)")
NUMREF = re.compile(r"\{numref\}`(?:[^`<]*<)?([^`>]+)>?`")


def execute(chapter: str, folder: Path) -> tuple[nbformat.NotebookNode, str | None]:
    """Execute ``book/<chapter>.ipynb`` with ``WLPPM_DATA=folder``; returns the notebook and the error, if any
    (its last line), instead of raising."""
    path = REPO / "book" / f"{chapter}.ipynb"
    nb = nbformat.read(path, as_version=4)
    env = {**os.environ, data.DATA_ENV: str(Path(folder).resolve()),
           "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])}
    client = NotebookClient(nb, timeout=900, startup_timeout=180, kernel_name="python3",
                            resources={"metadata": {"path": str(path.parent)}})
    try:
        client.execute(env=env)
    except CellExecutionError as err:
        return nb, re.sub(r"\x1b\[[0-9;]*m", "", str(err).strip().splitlines()[-1])  # no terminal colours
    return nb, None


def problems(chapter: str, nb, error, folder: Path) -> list[str]:
    """What is wrong with `chapter` executed on `folder` (empty: nothing)."""
    if error:
        return [f"a cell raised: {error}"]
    out = []
    markdown, glued, drawn = [], set(), set()
    for cell in nb.cells:
        if cell.cell_type == "markdown":
            markdown.append(cell.source)
            continue
        name = cell.metadata.get("mystnb", {}).get("figure", {}).get("name")
        for o in cell.get("outputs", []):
            if o.output_type == "error" or "Traceback (most recent call last)" in str(o.get("text", "")):
                out.append(f"a traceback in the output of: {cell.source[:60]!r}")
            if o.output_type == "stream" and o.name == "stderr":
                out.append(f"stderr output: {o.text[:120]!r}")
            key = o.get("metadata", {}).get("scrapbook", {}).get("name")
            if key:
                glued.add(key)
            md = o.get("data", {}).get("text/markdown")
            if md:
                markdown.append(md)
            if name and "image/png" in o.get("data", {}):
                drawn.add(name)
    text = "\n".join(markdown)
    d = data.load(folder)
    for sec in registry.sections(chapter).values():
        shown = f"Skipped: {sec.title}" in text
        if sec.missing(d) and not shown:
            out.append(f"section {sec.key!r} cannot run here but shows no admonition")
        if not sec.missing(d) and shown:
            out.append(f"section {sec.key!r} can run here but says it was skipped")
    keys = [r.split(":")[0] for r in GLUE_ROLE.findall(text) if "::" not in r]  # "doc.ipynb::key": another page
    keys += [k for k, options in GLUE_DIRECTIVE.findall(text) if ":doc:" not in options]
    for key in keys:
        if key not in glued:
            out.append(f"prose uses glue key {key!r}, which the chapter did not glue on this folder")
    figures = {c.metadata.get("mystnb", {}).get("figure", {}).get("name") for c in nb.cells} - {None}
    for ref in NUMREF.findall(text):
        if ref in figures and ref not in drawn:
            out.append(f"prose refers to figure {ref!r}, which was not drawn on this folder")
    return out


def _text_outputs(nb) -> str:
    """The text the page shows: streams, and per rich output its markdown (report.say), HTML (report.table) or
    plain text."""
    out = []
    for cell in nb.cells:
        for o in cell.get("outputs", []):
            if o.get("output_type") == "stream":
                out.append(o["text"])
            elif "data" in o:
                for mime in ("text/markdown", "text/html", "text/plain"):
                    if mime in o["data"]:
                        out.append(o["data"][mime])
                        break
    return "\n".join(out)


def reads_its_folder(chapter: str, nb, folder: Path) -> list[str]:
    """The thickness chapter read `folder`, not the bundled data: its name is on the page and so is the loop's
    error before (3 significant figures, `report.number`) computed by the package on `folder`, and not the
    bundled data's (empty: nothing wrong; other chapters and folders where the loop is skipped: not checked)."""
    d = data.load(folder)
    if chapter != "thickness" or thickness.SECTIONS["cross_validation"].missing(d):
        return []
    text = _text_outputs(nb)
    out = [] if f"data folder: {Path(folder).name}" in text.lower() else ["the page does not name the folder"]
    shown = report.number(thickness.close_loop(d).before)
    bundled = report.number(thickness.close_loop(data.load(REPO / "data" / "captif")).before)
    numbers = re.findall(r"\d+\.\d+", text)
    if shown == bundled:
        out.append(f"the loop's error before is {shown} here and on the bundled data: the check cannot tell")
    if shown not in numbers:
        out.append(f"the page does not show the loop's error before on this folder, {shown}")
    if bundled in numbers:
        out.append(f"the page shows the bundled data's loop error before, {bundled}")
    return out


def _chapters():
    return [pytest.param(c, marks=pytest.mark.xfail(strict=True, reason="not yet converted (issue 14); if it "
                                                    "passes, remove it from NOT_CONVERTED"))
            if c in NOT_CONVERTED else c for c in registry.data_chapters()]


def distinct_variants(chapter: str, folders: dict) -> list[str]:
    """The variants that can give `chapter` a different page: one per pattern of its sections that run and
    shape of the folder (wheel paths, stations per path, epochs). A chapter reads an optional file only in a
    section that declares it, so two folders of one shape on which the same sections run take the same code
    path. A chapter that reads the folder only in its sections (``FOLDER_ONLY_IN_SECTIONS``) needs one folder
    per pattern of sections whatever the shape."""
    only_sections = getattr(registry.CHAPTERS[chapter], "FOLDER_ONLY_IN_SECTIONS", False)
    seen = {}
    for name, folder in folders.items():
        d = data.load(folder)
        pattern = tuple(not s.missing(d) for s in registry.sections(chapter).values())
        shape = () if only_sections else (tuple(d.wheel_paths), tuple(d.stations.groupby("wheel_path").size()),
                                          tuple(sorted(d.profiles.cycles.unique())))
        seen.setdefault((pattern, shape), name)
    return list(seen.values())


@pytest.mark.parametrize("chapter", _chapters())
def test_chapter_runs_on_every_variant(variant_folders, chapter):
    names = list(variants.VARIANTS)
    if chapter in NOT_CONVERTED:  # expected to fail: stop at the first variant that shows it
        for name in names:
            nb, error = execute(chapter, variant_folders[name])
            found = problems(chapter, nb, error, variant_folders[name])
            assert not found, f"{chapter} on {name}: {found[0]}"
        return
    names = distinct_variants(chapter, {n: variant_folders[n] for n in names})
    with ThreadPoolExecutor(max_workers=WORKERS) as pool:
        runs = dict(zip(names, pool.map(lambda n: execute(chapter, variant_folders[n]), names)))
    found = [f"{chapter} on {name}: {p}" for name, (nb, error) in runs.items()
             for p in problems(chapter, nb, error, variant_folders[name])
             + ([] if error else reads_its_folder(chapter, nb, variant_folders[name]))]
    assert not found, "\n".join(found)


def test_not_converted_names_data_chapters():
    assert NOT_CONVERTED <= set(registry.data_chapters())
