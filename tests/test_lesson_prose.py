"""The lessons' prose: numbers come from the page (glue), links read well in JupyterLab too.

These checks read the stored notebooks, so they run in a second, without a kernel. The book
build (`jupyter-book build . -W`) then checks the same things on freshly executed notebooks.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from myst_nb.core.variables import format_plain_text

ROOT = Path(__file__).resolve().parents[1]
LESSONS = sorted((ROOT / "book").rglob("*.ipynb"))
NOTEBOOKS = LESSONS + sorted((ROOT / "exercises").rglob("*.ipynb"))

# {glue}`key`, {glue:text}`key:.2f`, {glue:}`key`, ...: the role, the key and an optional format spec
GLUE_ROLE = re.compile(r"\{glue(?::(?P<kind>\w*))?\}`(?P<key>[^`:]+)(?::(?P<spec>[^`]*))?`")


def _cells(path):
    return json.loads(path.read_text(encoding="utf-8"))["cells"]


def _source(cell):
    src = cell["source"]
    return "".join(src) if isinstance(src, list) else src


def _glued(cells):
    """The values the stored outputs glue, by name (their text/plain form, as myst-nb reads it)."""
    found = {}
    for cell in cells:
        for out in cell.get("outputs", []):
            meta = out.get("metadata", {}).get("scrapbook")
            if meta:
                data = out.get("data", {})
                text = data.get(meta.get("mime_prefix", "") + "text/plain", data.get("text/plain"))
                found[meta["name"]] = "".join(text) if isinstance(text, list) else text
    return found


def _rel(path):
    return str(path.relative_to(ROOT))


def test_there_are_lessons_with_glued_numbers():
    assert len(LESSONS) >= 9
    assert sum(len(_glued(_cells(p))) for p in LESSONS) > 300


@pytest.mark.parametrize("path", NOTEBOOKS, ids=_rel)
def test_no_myst_doc_roles(path):
    # {doc} roles show as raw text in JupyterLab; relative Markdown links work in both places
    bad = [_source(c)[:60] for c in _cells(path) if c["cell_type"] == "markdown" and "{doc}" in _source(c)]
    assert not bad, f"{_rel(path)}: write a Markdown link ([text](../dtc/smith.ipynb)) instead of {{doc}} in {bad}"


@pytest.mark.parametrize("path", LESSONS, ids=_rel)
def test_every_glued_number_in_the_prose_is_on_the_page_and_formats(path):
    cells = _cells(path)
    glued = _glued(cells)
    problems = []
    for cell in cells:
        if cell["cell_type"] != "markdown":
            continue
        for m in GLUE_ROLE.finditer(_source(cell)):
            key, spec = m["key"].strip(), m["spec"]
            if key not in glued:
                problems.append(f"{key}: not glued by any stored output")
                continue
            if m["kind"] == "text" and spec:
                try:
                    format_plain_text(glued[key], spec)
                except Exception as exc:  # what myst-nb would turn into a build warning
                    problems.append(f"{key}: {glued[key]!r} does not format with {spec!r} ({exc})")
    assert not problems, f"{_rel(path)}:\n" + "\n".join(problems)


@pytest.mark.parametrize("path", LESSONS, ids=_rel)
def test_each_glue_name_is_glued_once(path):
    names = []
    for cell in _cells(path):
        for out in cell.get("outputs", []):
            meta = out.get("metadata", {}).get("scrapbook")
            if meta:
                names.append(meta["name"])
    twice = sorted({n for n in names if names.count(n) > 1})
    assert not twice, f"{_rel(path)}: glued more than once (the prose would show the last): {twice}"
