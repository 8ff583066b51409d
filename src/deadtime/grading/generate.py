"""Generate the student versions of the exercise notebooks from their solutions.

Layout
------
Each exercise is written once, *with* its solution, in
``exercises/solutions/<name>.ipynb`` (the *source*).  The student version
``exercises/<name>.ipynb`` is generated from it by::

    deadtime-exercises generate            # or: python -m deadtime.grading generate

and must never be edited by hand (edit the source and regenerate).

Solution regions
----------------
Inside any code cell (markdown cells are left alone)::

    def f(x):
        ### BEGIN SOLUTION
        return 2 * x
        ### END SOLUTION
        ### STUB: return None

becomes, in the student version::

    def f(x):
        # YOUR CODE HERE
        return None

* The region between the markers (markers included) is replaced by
  ``# YOUR CODE HERE`` at the indentation of the ``### BEGIN SOLUTION`` line.
* Every ``### STUB: <code>`` line becomes ``<code>`` at the indentation of the
  ``###`` (everything after ``STUB:`` and one optional space is kept, so
  ``### STUB:     x = 1`` yields ``x = 1`` indented four more columns).  In
  the solution these lines are inert comments.  STUB lines are not allowed
  inside a region.
* A region *directly* followed by STUB line(s) is replaced by
  ``# YOUR CODE HERE`` and the stubs; a region without them by
  ``# YOUR CODE HERE`` and ``pass`` (same indentation), so the cell is still
  valid Python.
* Check cells (see :func:`is_check_cell`) must not contain regions: the
  grader executes the source's check cells in its own process.
* Several regions per cell are allowed; nested, unterminated or unmatched
  markers raise :class:`SolutionMarkerError` naming the notebook, the cell
  (1-based number and id) and the line.  As a guard against leaking
  solutions, a student cell that still mentions ``BEGIN SOLUTION`` or
  ``END SOLUTION`` (a malformed marker) is an error too.

Tags (cell metadata ``tags``)
-----------------------------
* ``hidden``: a check cell left out of the student version and of
  ``checks/<name>.py``; the grader runs it after all the student's cells.
* ``solution-only``: left out of the student version (explanations of the
  solution, plots of the reference answer...); never run by the grader.
* ``nbval-check-output``: removed from the student version.

Visible check cells
-------------------
A visible check cell (it defines ``@grading.check("name", points, ...)``
tests) becomes ``grading.run("name")``, one line per check, so the student
sees no reference values; its code is written, with the other visible
checks of the notebook, to ``checks/<name>.py`` next to the student version
(:func:`visible_checks_text`), where :func:`deadtime.grading.checks.run`
finds it.  A cell that only calls ``grading.summary()`` stays as it is.

Other changes in the student version: outputs and execution counts are
cleared (and the ``execution`` timing metadata), cell ids are kept (the
grader matches check cells by id), the notebook is written as nbformat 4.5,
and the notebook metadata gets::

    "deadtime": {
        "generated_from": "solutions/<name>.ipynb",   # source, relative to the student version
        "source_sha256": "...",   # sha256 of the source's cell sources, see source_sha256()
        "student_sha256": "..."   # sha256 of the generated cells' types+sources, see content_sha256()
    }

A source without cell ids (nbformat < 4.5) gets deterministic ids
``cell-<index>`` when read by this module, so the student version and the
grader agree; save the sources with a recent Jupyter to get real ids.

Regeneration
------------
:func:`generate_student_versions` never overwrites a file a student (or a
careless instructor) has changed: a target that exists and has no
``deadtime`` metadata, or whose current cell types+sources no longer hash to
its ``student_sha256``, is skipped with the warning (on stderr)::

    skipped exercises/x.ipynb: modified since it was generated (use --force to overwrite)

Unmodified targets are rewritten (left untouched when the result is
byte-identical); ``force=True`` overwrites everything.  ``check=True``
writes nothing and reports the targets that are missing, out of date with
their source, or modified (CI runs ``deadtime-exercises generate --check``;
exit code 1 if anything is reported).

Printed lines (one per notebook)::

    created exercises/x.ipynb
    updated exercises/x.ipynb
    unchanged exercises/x.ipynb
    overwrote exercises/x.ipynb: it had been modified (--force)
    skipped exercises/x.ipynb: modified since it was generated (use --force to overwrite)
    error exercises/solutions/x.ipynb: <reason>
    # with --check:
    ok exercises/x.ipynb
    missing exercises/x.ipynb: not generated yet
    out-of-date exercises/x.ipynb: the source changed since it was generated
    modified exercises/x.ipynb: modified since it was generated
"""

from __future__ import annotations

import ast
import copy
import dataclasses
import hashlib
import json
import os
import re
import shutil
import sys
from pathlib import Path
from typing import Iterable

import nbformat

from .checks import CHECKS_FOLDER

__all__ = [
    "student_copy",
    "SolutionMarkerError",
    "GenerateResult",
    "strip_solutions",
    "make_student_notebook",
    "generate_student_versions",
    "read_notebook",
    "source_sha256",
    "content_sha256",
    "is_check_cell",
    "find_checks",
    "check_cell_for_students",
    "visible_checks_text",
    "cell_tags",
    "has_solution_markers",
]

METADATA_KEY = "deadtime"
TAG_HIDDEN = "hidden"
TAG_SOLUTION_ONLY = "solution-only"
TAG_NBVAL_CHECK_OUTPUT = "nbval-check-output"
YOUR_CODE_HERE = "# YOUR CODE HERE"

_BEGIN = re.compile(r"^(?P<indent>[ \t]*)###[ \t]*BEGIN SOLUTION[ \t]*\r?$")
_END = re.compile(r"^(?P<indent>[ \t]*)###[ \t]*END SOLUTION[ \t]*\r?$")
_STUB = re.compile(r"^(?P<indent>[ \t]*)###[ \t]*STUB:(?: )?(?P<code>.*?)[ \t]*\r?$")
_LEAK = re.compile(r"(BEGIN|END)[ _]SOLUTION", re.IGNORECASE)
_CHECK_CALL = re.compile(r"(?:\bgrading\s*\.\s*|(?<![\w.]))check\s*\(")
_DEF_CHECK = re.compile(r"\bdef\s+check\s*\(")


class SolutionMarkerError(ValueError):
    """Unbalanced or malformed ``### BEGIN/END SOLUTION`` / ``### STUB:`` markers.

    Raised by :func:`strip_solutions` and :func:`make_student_notebook`;
    :func:`generate_student_versions` catches it and reports the notebook as
    ``error``.  The message names the notebook, the cell (1-based number and
    id) and the line, so the instructor can fix the source.  A subclass of
    :class:`ValueError`.

    Parameters
    ----------
    *args : object
        As for :class:`ValueError`: normally one string, the message.
    **kwargs
        None accepted: the signature is the one inherited from
        :class:`ValueError`, which rejects keyword arguments.

    Examples
    --------
    >>> from deadtime.grading.generate import SolutionMarkerError, strip_solutions
    >>> try:
    ...     strip_solutions("### END SOLUTION", where="01_x.ipynb, cell 2")
    ... except SolutionMarkerError as exc:
    ...     print(exc)
    01_x.ipynb, cell 2, line 1: '### END SOLUTION' without a matching '### BEGIN SOLUTION'
    """


# --------------------------------------------------------------------------
# notebooks: reading, hashing, classifying cells
# --------------------------------------------------------------------------


def cell_source(cell) -> str:
    """The source of a notebook cell as one string (nbformat keeps it as a string or a list of lines)."""
    src = cell.get("source", "")
    return "".join(src) if isinstance(src, list) else src


def cell_tags(cell) -> list[str]:
    """The cell's metadata tags (a list, possibly empty).

    Parameters
    ----------
    cell : dict or nbformat.NotebookNode
        A notebook cell; a missing ``metadata`` or ``tags`` (or ``None``)
        counts as no tags.

    Returns
    -------
    list of str
        A new list: changing it does not change the cell.

    Examples
    --------
    >>> from nbformat.v4 import new_code_cell
    >>> from deadtime.grading.generate import cell_tags
    >>> cell_tags(new_code_cell("x = 1", metadata={"tags": ["hidden"]}))
    ['hidden']
    >>> cell_tags({"cell_type": "code", "source": ""})
    []
    """
    return list(cell.get("metadata", {}).get("tags", []) or [])


def read_notebook(path: str | os.PathLike) -> nbformat.NotebookNode:
    """Read a notebook as nbformat 4.5.

    Cells without an id (notebooks older than 4.5) get deterministic ids
    ``cell-<index>`` (never random ones), so that reading the same source
    twice gives the same ids.  The student version and the grader both read
    the sources with this function, so they agree on the ids of the check
    cells.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.ipynb`` file.

    Returns
    -------
    nbformat.NotebookNode
        The notebook, ``nbformat`` 4 and ``nbformat_minor`` at least 5.

    Examples
    --------
    >>> import os, tempfile
    >>> import nbformat
    >>> from nbformat.v4 import new_code_cell, new_notebook
    >>> from deadtime.grading.generate import read_notebook
    >>> old = new_notebook(cells=[new_code_cell("x = 1"), new_code_cell("y = 2")])
    >>> old.nbformat_minor = 4                     # saved before cell ids existed
    >>> for cell in old.cells:
    ...     del cell["id"]
    >>> tmp = tempfile.TemporaryDirectory()
    >>> path = os.path.join(tmp.name, "01_x.ipynb")
    >>> nbformat.write(old, path)
    >>> nb = read_notebook(path)
    >>> [cell.id for cell in nb.cells], nb.nbformat_minor
    (['cell-0', 'cell-1'], 5)
    >>> tmp.cleanup()
    """
    nb = nbformat.read(os.fspath(path), as_version=4)
    md = nb.setdefault("metadata", nbformat.NotebookNode())
    if "orig_nbformat" in md or md.get("orig_nbformat_minor", 5) < 5:  # converted: random ids
        for cell in nb.cells:
            cell.pop("id", None)
    md.pop("orig_nbformat", None)
    md.pop("orig_nbformat_minor", None)
    used = {c.get("id") for c in nb.cells}
    for i, cell in enumerate(nb.cells):
        if not cell.get("id"):
            cid, n = f"cell-{i}", 1
            while cid in used:
                n += 1
                cid = f"cell-{i}-{n}"
            cell["id"] = cid
            used.add(cid)
    nb["nbformat_minor"] = max(5, int(nb.get("nbformat_minor", 5)))
    return nb


def _sha(obj) -> str:
    data = json.dumps(obj, ensure_ascii=False, separators=(",", ":"))
    return hashlib.sha256(data.encode("utf-8")).hexdigest()


def source_sha256(nb) -> str:
    """sha256 (hex) of the JSON list of the notebook's cell sources (``["src1", "src2", ...]``).

    Stored as ``source_sha256`` in the metadata of the student version, so
    that ``generate --check`` can tell when a source changed after its
    student version was generated.  Cell types, outputs, metadata and ids do
    not count.

    Parameters
    ----------
    nb : nbformat.NotebookNode
        The (source) notebook.

    Returns
    -------
    str
        64 hexadecimal digits.

    Examples
    --------
    >>> import hashlib, json
    >>> from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook
    >>> from deadtime.grading.generate import source_sha256
    >>> nb = new_notebook(cells=[new_markdown_cell("# Ex. 1"), new_code_cell("x = 1")])
    >>> data = json.dumps(["# Ex. 1", "x = 1"], separators=(",", ":")).encode()
    >>> source_sha256(nb) == hashlib.sha256(data).hexdigest()
    True
    """
    return _sha([cell_source(c) for c in nb.cells])


def content_sha256(nb) -> str:
    r"""sha256 (hex) of the JSON list ``[[cell_type, source], ...]`` of the notebook's cells.

    Outputs, metadata and ids do not count: running a student notebook does
    not make it "modified", editing a cell does.  Stored as
    ``student_sha256`` in the metadata of the student version;
    :func:`generate_student_versions` compares it with the hash of the
    current file before overwriting it.

    Parameters
    ----------
    nb : nbformat.NotebookNode
        The notebook.

    Returns
    -------
    str
        64 hexadecimal digits.

    Examples
    --------
    >>> from nbformat.v4 import new_code_cell, new_notebook, new_output
    >>> from deadtime.grading.generate import content_sha256
    >>> nb = new_notebook(cells=[new_code_cell("x = 1")])
    >>> before = content_sha256(nb)
    >>> nb.cells[0].outputs.append(new_output("stream", text="1\n"))    # running it
    >>> content_sha256(nb) == before
    True
    >>> nb.cells[0].source = "x = 2"                                    # editing it
    >>> content_sha256(nb) == before
    False
    """
    return _sha([[c.get("cell_type", ""), cell_source(c)] for c in nb.cells])


def is_check_cell(cell) -> bool:
    """True for a code cell tagged ``hidden`` or whose source calls ``grading.check(`` (or a bare ``check(``).

    Check cells are the ones the grader takes from the source notebook (a
    student's edits to them do not count); they must not contain solution
    regions.  The test is textual: ``def check(`` does not count, and
    ``x.check(`` for another ``x`` does not either.

    Parameters
    ----------
    cell : dict or nbformat.NotebookNode
        A notebook cell; markdown and raw cells are never check cells.

    Returns
    -------
    bool

    Examples
    --------
    >>> from nbformat.v4 import new_code_cell, new_markdown_cell
    >>> from deadtime.grading.generate import is_check_cell
    >>> is_check_cell(new_code_cell('grading.check("ex1", 2, test=_t)'))
    True
    >>> is_check_cell(new_code_cell("assert x > 0", metadata={"tags": ["hidden"]}))
    True
    >>> is_check_cell(new_code_cell("result = model.check(data)"))
    False
    >>> is_check_cell(new_markdown_cell("Run `grading.check(...)` below."))
    False
    """
    if cell.get("cell_type") != "code":
        return False
    if TAG_HIDDEN in cell_tags(cell):
        return True
    src = _DEF_CHECK.sub("", cell_source(cell))
    return bool(_CHECK_CALL.search(src))


def python_only(src: str) -> str:
    """Blank out IPython-only lines (magics, shell escapes) so that :mod:`ast` can parse the rest."""
    lines = []
    for line in src.split("\n"):
        stripped = line.lstrip()
        lines.append("" if stripped.startswith(("%", "!", "?")) else line)
    return "\n".join(lines)


def find_checks(source: str) -> tuple[list[tuple[str, float]], bool]:
    r"""Statically find the ``check(...)`` calls in a cell's source.

    Returns ``(checks, complete)``: ``checks`` lists ``(exercise, points)``
    for every call whose exercise name and points are literals; ``complete``
    is False if some call could not be resolved that way (name built at run
    time, loop...) or the source does not parse.  The grader takes the points
    from here, not from what the executed notebook reports.  IPython-only
    lines (``%magic``, ``!shell``) are ignored.

    Parameters
    ----------
    source : str
        The source of one (check) cell.

    Returns
    -------
    checks : list of (str, int or float)
        ``(exercise, points)`` of the literal calls, points as ``int`` when
        whole.
    complete : bool
        True if every ``check(...)`` call was understood.

    Examples
    --------
    >>> from deadtime.grading.generate import find_checks
    >>> find_checks('grading.check("ex1-phase", 2, test=_t)\ncheck("ex2", points=0.5, test=_u)')
    ([('ex1-phase', 2), ('ex2', 0.5)], True)
    >>> find_checks('for i in range(3):\n    grading.check(f"ex3-{i}", 1, test=_t)')
    ([], False)
    """
    try:
        tree = ast.parse(python_only(source))
    except SyntaxError:
        return [], False
    found: list[tuple[str, float]] = []
    complete = True
    for node in ast.walk(tree):
        if not isinstance(node, ast.Call):
            continue
        func = node.func
        is_check = (isinstance(func, ast.Attribute) and func.attr == "check") or (
            isinstance(func, ast.Name) and func.id == "check"
        )
        if not is_check:
            continue
        args = list(node.args)
        kwargs = {k.arg: k.value for k in node.keywords if k.arg}
        ex_node = args[0] if args else kwargs.get("exercise")
        pt_node = args[1] if len(args) > 1 else kwargs.get("points")
        if (
            isinstance(ex_node, ast.Constant)
            and isinstance(ex_node.value, str)
            and isinstance(pt_node, ast.Constant)
            and isinstance(pt_node.value, (int, float))
            and not isinstance(pt_node.value, bool)
        ):
            pts = pt_node.value
            found.append((ex_node.value, int(pts) if float(pts).is_integer() else float(pts)))
        else:
            complete = False
    return found, complete


# --------------------------------------------------------------------------
# solution regions
# --------------------------------------------------------------------------


def strip_solutions(source: str, where: str = "cell") -> str:
    r"""Replace the solution regions of one cell's source and activate its STUB lines.

    ``where`` names the cell in error messages (``"01_x.ipynb, cell 3 (id 'abc')"``).
    Raises :class:`SolutionMarkerError` for unbalanced markers.

    Each ``### BEGIN SOLUTION`` ... ``### END SOLUTION`` region (markers
    included) becomes ``# YOUR CODE HERE`` at the indentation of its BEGIN
    line, followed by the ``### STUB: <code>`` lines right after it, made
    active, or by ``pass`` when there are none.  Other lines are kept.

    Parameters
    ----------
    source : str
        The source of one code cell of the solution notebook.
    where : str, optional
        Names the cell in error messages; default ``"cell"``.

    Returns
    -------
    str
        The source of the student's cell.

    Raises
    ------
    SolutionMarkerError
        For nested, unterminated or unmatched markers, a STUB line inside a
        region, or a line still mentioning ``BEGIN SOLUTION`` /
        ``END SOLUTION`` after stripping (a malformed marker).

    Examples
    --------
    >>> from deadtime.grading.generate import strip_solutions
    >>> source = '''def delay_phase(w, L):
    ...     ### BEGIN SOLUTION
    ...     return w * L
    ...     ### END SOLUTION
    ...     ### STUB: return None'''
    >>> print(strip_solutions(source))
    def delay_phase(w, L):
        # YOUR CODE HERE
        return None

    Without STUB lines, ``pass`` keeps the cell valid Python:

    >>> print(strip_solutions("for k in range(3):\n    ### BEGIN SOLUTION\n    y[k] = k\n    ### END SOLUTION"))
    for k in range(3):
        # YOUR CODE HERE
        pass
    >>> strip_solutions("### BEGIN SOLUTION\nx = 1", where="01_x.ipynb, cell 3")
    Traceback (most recent call last):
        ...
    deadtime.grading.generate.SolutionMarkerError: 01_x.ipynb, cell 3, line 1: '### BEGIN SOLUTION' without a matching '### END SOLUTION'
    """
    lines = source.split("\n")
    out: list[str] = []
    n = len(lines)
    i = 0

    def fail(lineno: int, what: str) -> None:
        raise SolutionMarkerError(f"{where}, line {lineno}: {what}")

    while i < n:
        line = lines[i]
        begin = _BEGIN.match(line)
        if begin:
            j = i + 1
            while j < n and not _END.match(lines[j]):
                if _BEGIN.match(lines[j]):
                    fail(j + 1, f"'### BEGIN SOLUTION' inside the region opened on line {i + 1} (regions cannot be nested)")
                if _STUB.match(lines[j]):
                    fail(j + 1, "'### STUB:' line inside a solution region (put it right after '### END SOLUTION')")
                j += 1
            if j >= n:
                fail(i + 1, "'### BEGIN SOLUTION' without a matching '### END SOLUTION'")
            k = j + 1
            stubs = []
            while k < n and (stub := _STUB.match(lines[k])):
                stubs.append(stub)
                k += 1
            indent = begin["indent"]
            out.append(indent + YOUR_CODE_HERE)
            if stubs:
                out.extend((s["indent"] + s["code"]).rstrip() for s in stubs)
            else:
                out.append(indent + "pass")
            i = k
            continue
        if _END.match(line):
            fail(i + 1, "'### END SOLUTION' without a matching '### BEGIN SOLUTION'")
        stub = _STUB.match(line)
        if stub:
            out.append((stub["indent"] + stub["code"]).rstrip())
        else:
            out.append(line)
        i += 1

    result = "\n".join(out)
    for lineno, line in enumerate(out, start=1):
        if _LEAK.search(line):
            raise SolutionMarkerError(
                f"{where}: the student version still contains {line.strip()!r} "
                f"(line {lineno}); malformed marker? Use exactly '### BEGIN SOLUTION' / '### END SOLUTION' on their own lines"
            )
    return result


def has_solution_markers(source: str) -> bool:
    r"""True if ``source`` contains a ``### BEGIN SOLUTION`` or ``### END SOLUTION`` line.

    Only whole marker lines count (any indentation); the words inside a
    comment or a string do not.

    Parameters
    ----------
    source : str
        The source of one cell.

    Returns
    -------
    bool

    Examples
    --------
    >>> from deadtime.grading.generate import has_solution_markers
    >>> has_solution_markers("x = 1\n    ### BEGIN SOLUTION\n    x = 2\n    ### END SOLUTION")
    True
    >>> has_solution_markers("print('see the BEGIN SOLUTION marker')")
    False
    """
    return any(_BEGIN.match(line) or _END.match(line) for line in source.split("\n"))


def check_cell_for_students(source: str, where: str = "cell") -> str:
    r"""The student version of a visible check cell: one ``grading.run("name")`` line per check it defines.

    The checks' code goes to ``checks/<notebook>.py`` (see
    :func:`visible_checks_text`), so the cell shows no reference values.

    Parameters
    ----------
    source : str
        The check cell's source in the solution notebook.
    where : str, optional
        Names the cell in error messages.

    Returns
    -------
    str

    Raises
    ------
    SolutionMarkerError
        If the cell defines no check with a literal name.

    Examples
    --------
    >>> from deadtime.grading.generate import check_cell_for_students
    >>> print(check_cell_for_students('@grading.check("ex1-zoh", 2)\ndef _(student):\n    pass'))
    grading.run("ex1-zoh")
    """
    names = [name for name, _ in find_checks(source)[0]]
    if not names:
        if "grading.summary(" in source or "grading.run(" in source:
            return source
        raise SolutionMarkerError(f"{where}: a visible check cell must define its checks with literal names "
                                  "(@grading.check(\"ex1-name\", points, ...))")
    return "\n".join(f"grading.run({json.dumps(name)})" for name in names)


def visible_checks_text(nb, *, source_name: str = "notebook") -> str:
    r"""The text of ``checks/<notebook>.py``: the visible check cells of a solution notebook, in order.

    :func:`deadtime.grading.checks.run` executes it in a copy of the
    student's namespace, so the checks see the notebook's given code
    (imports, the exercise's plant) as the solution notebook does.

    Parameters
    ----------
    nb : nbformat.NotebookNode
        The solution notebook.
    source_name : str, optional, keyword-only
        The notebook's name, written in the file's first line.

    Returns
    -------
    str
        Python source, ending with a newline; empty if there are no visible checks.

    Examples
    --------
    >>> from nbformat.v4 import new_code_cell, new_notebook
    >>> from deadtime.grading.generate import visible_checks_text
    >>> nb = new_notebook(cells=[new_code_cell('@grading.check("ex1", 1)\ndef _(student):\n    pass', id="c1")])
    >>> print(visible_checks_text(nb, source_name="01_x.ipynb"))  # doctest: +ELLIPSIS
    # The visible checks of 01_x.ipynb, written by `deadtime-exercises generate`: do not edit.
    ...
    # cell c1
    @grading.check("ex1", 1)
    def _(student):
        pass
    <BLANKLINE>
    """
    parts = []
    for cell in nb.cells:
        tags = cell_tags(cell)
        if not is_check_cell(cell) or TAG_HIDDEN in tags or TAG_SOLUTION_ONLY in tags:
            continue
        src = cell_source(cell)
        if not find_checks(src)[0]:
            continue
        parts.append(f"# cell {cell.get('id')}\n{src.rstrip()}\n")
    if not parts:
        return ""
    header = (f"# The visible checks of {Path(source_name).name}, written by `deadtime-exercises generate`: "
              "do not edit.\n# grading.run(\"<name>\") in the notebook runs one of them against your work.\n")
    return header + "\n\n".join(parts)


def _cell_where(source_name: str, index: int, cell) -> str:
    cid = cell.get("id")
    return f"{source_name}, cell {index + 1}" + (f" (id {cid!r})" if cid else "")


def make_student_notebook(nb, *, source_name: str = "notebook", generated_from: str | None = None):
    r"""Return the student version of the solution notebook ``nb`` (which is not modified).

    ``source_name`` is used in error messages; ``generated_from`` (default:
    ``"solutions/<source_name's file name>"``) is recorded in the metadata.
    See the module docstring for what is changed.

    In short: cells tagged ``hidden`` or ``solution-only`` are left out, the
    solution regions of the code cells are replaced (:func:`strip_solutions`),
    outputs and execution counts are cleared, the ``nbval-check-output`` tag
    is removed, cell ids are kept, and the metadata gets a ``"deadtime"``
    entry (``generated_from``, ``source_sha256``, ``student_sha256``).

    Parameters
    ----------
    nb : nbformat.NotebookNode
        The solution notebook (e.g. from :func:`read_notebook`).
    source_name : str, optional, keyword-only
        Names the notebook in error messages; default ``"notebook"``.
    generated_from : str, optional, keyword-only
        Path of the source relative to the student version, recorded in the
        metadata; default ``"solutions/" + <file name of source_name>``.

    Returns
    -------
    nbformat.NotebookNode
        A new notebook (nbformat 4.5 or later); ``nb`` is not modified.

    Raises
    ------
    SolutionMarkerError
        For malformed markers, and for a check cell (or hidden cell) that
        contains a solution region.

    Examples
    --------
    >>> from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook
    >>> from deadtime.grading.generate import make_student_notebook
    >>> source = new_notebook(cells=[
    ...     new_markdown_cell("Compute the phase lag (degrees) of a 1 s delay at 1 rad/s."),
    ...     new_code_cell("### BEGIN SOLUTION\nphase_lag = 57.2958\n### END SOLUTION\n### STUB: phase_lag = None"),
    ...     new_code_cell('grading.check("ex1", 2, test=lambda: grading.expect_close(phase_lag, 57.2958))'),
    ...     new_code_cell('grading.check("ex1-hidden", 1, test=_t)', metadata={"tags": ["hidden"]}),
    ... ])
    >>> student = make_student_notebook(source, source_name="exercises/solutions/01_phase.ipynb")
    >>> len(student.cells)                    # the hidden check is left out
    3
    >>> print(student.cells[1].source)
    # YOUR CODE HERE
    phase_lag = None
    >>> student.metadata["deadtime"]["generated_from"]
    'solutions/01_phase.ipynb'
    >>> [cell.id for cell in student.cells] == [cell.id for cell in source.cells[:3]]
    True
    """
    student = copy.deepcopy(nb)
    cells = []
    for index, cell in enumerate(nb.cells):
        tags = cell_tags(cell)
        if TAG_HIDDEN in tags or TAG_SOLUTION_ONLY in tags:
            if TAG_HIDDEN in tags and has_solution_markers(cell_source(cell)):
                raise SolutionMarkerError(
                    f"{_cell_where(source_name, index, cell)}: a hidden check cell cannot contain a solution region"
                )
            continue
        new = copy.deepcopy(cell)
        meta = new.setdefault("metadata", nbformat.NotebookNode())
        meta.pop("execution", None)
        if TAG_NBVAL_CHECK_OUTPUT in tags:
            tags = [t for t in tags if t != TAG_NBVAL_CHECK_OUTPUT]
            if tags:
                meta["tags"] = tags
            else:
                meta.pop("tags", None)
        if new.get("cell_type") == "code":
            where = _cell_where(source_name, index, cell)
            if is_check_cell(cell) and has_solution_markers(cell_source(cell)):
                raise SolutionMarkerError(
                    f"{where}: a check cell (it calls grading.check) cannot contain a solution region; "
                    "put the check in a cell of its own"
                )
            if is_check_cell(cell):
                new["source"] = check_cell_for_students(cell_source(cell), where)
            else:
                new["source"] = strip_solutions(cell_source(cell), where)
            new["outputs"] = []
            new["execution_count"] = None
        cells.append(new)
    student["cells"] = cells
    student["nbformat"] = 4
    student["nbformat_minor"] = max(5, int(nb.get("nbformat_minor", 5)))
    if generated_from is None:
        generated_from = "solutions/" + Path(source_name).name
    student.setdefault("metadata", nbformat.NotebookNode())[METADATA_KEY] = {
        "generated_from": generated_from,
        "source_sha256": source_sha256(nb),
        "student_sha256": content_sha256(student),
    }
    return student


# --------------------------------------------------------------------------
# regenerating a folder
# --------------------------------------------------------------------------


@dataclasses.dataclass
class GenerateResult:
    """What :func:`generate_student_versions` did (or would do) with one notebook.

    ``status`` is one of ``created``, ``updated``, ``unchanged``,
    ``overwritten``, ``skipped``, ``error`` and, with ``check=True``, ``ok``,
    ``missing``, ``out-of-date``, ``modified``.

    Parameters
    ----------
    name : str
        The exercise, the file stem (``"01_phase"``).
    source : str
        Path of the solution notebook.
    target : str
        Path of the student version.
    status : str
        One of the statuses above.
    message : str, optional
        Details shown after the path (``"not generated yet"``...); default
        empty.

    Attributes
    ----------
    problem : bool
        True for the statuses that make the command fail (exit code 1):
        ``error``, ``missing``, ``out-of-date``, ``modified``.

    Examples
    --------
    >>> from deadtime.grading.generate import GenerateResult
    >>> r = GenerateResult("01_phase", "exercises/solutions/01_phase.ipynb", "exercises/01_phase.ipynb", "created")
    >>> r.line(), r.problem
    ('created exercises/01_phase.ipynb', False)
    >>> r = GenerateResult("01_phase", "exercises/solutions/01_phase.ipynb", "exercises/01_phase.ipynb",
    ...                    "missing", "not generated yet")
    >>> r.line(), r.problem
    ('missing exercises/01_phase.ipynb: not generated yet', True)
    """

    name: str
    source: str
    target: str
    status: str
    message: str = ""

    @property
    def problem(self) -> bool:
        """True for the statuses that make the command fail (exit code 1)."""
        return self.status in {"error", "missing", "out-of-date", "modified"}

    def line(self) -> str:
        """The line printed for this notebook, e.g. ``created exercises/01_x.ipynb``.

        ``<status> <path>[: <message>]``; the path is the target, except for
        ``error`` (the source is at fault), and ``overwritten`` is written
        ``overwrote``.

        Returns
        -------
        str
            One line, without a newline at the end.
        """
        path = self.source if self.status == "error" else self.target
        verb = "overwrote" if self.status == "overwritten" else self.status
        return f"{verb} {path}" + (f": {self.message}" if self.message else "")


def _is_modified(existing) -> bool:
    """True if the student notebook ``existing`` is not exactly what the generator wrote."""
    meta = existing.get("metadata", {}).get(METADATA_KEY)
    if not isinstance(meta, dict) or "student_sha256" not in meta:
        return True
    return content_sha256(existing) != meta["student_sha256"]


def _normalise_name(name: str) -> str:
    base = os.path.basename(os.fspath(name).rstrip("/\\"))
    return base[: -len(".ipynb")] if base.endswith(".ipynb") else base


def _relpath(target: Path, start: Path) -> str:
    try:
        return Path(os.path.relpath(target.resolve(), start.resolve())).as_posix()
    except ValueError:  # different drives on Windows
        return target.resolve().as_posix()


def generate_student_versions(
    solutions: str | os.PathLike = "exercises/solutions",
    out: str | os.PathLike = "exercises",
    names: Iterable[str] | None = None,
    *,
    force: bool = False,
    check: bool = False,
    verbose: bool = True,
) -> list[GenerateResult]:
    r"""(Re)generate ``out/<name>.ipynb`` from ``solutions/<name>.ipynb``.

    Parameters
    ----------
    solutions, out : path
        Folder of the sources, folder of the student versions.
    names : iterable of str, optional
        Exercises to process (``"01_x"``, ``"01_x.ipynb"`` or a path; only the
        file name counts).  Default: every ``*.ipynb`` in ``solutions``.
    force : bool
        Overwrite student versions even if they were modified.
    check : bool
        Write nothing; report targets that are missing, out of date or modified.
    verbose : bool
        Print one line per notebook (problems on stderr, the rest on stdout).

    Returns
    -------
    list of GenerateResult
        The command fails (exit code 1) if any has ``.problem``.

    Notes
    -----
    A source that cannot be converted (missing, unreadable, malformed
    markers) gives an ``error`` result and the other notebooks are still
    processed.  A target that was edited after it was generated is
    ``skipped`` (not overwritten) unless ``force``.

    Examples
    --------
    Generate, regenerate, then protect a student's edit:

    >>> import os, tempfile
    >>> import nbformat
    >>> from nbformat.v4 import new_code_cell, new_notebook
    >>> from deadtime.grading.generate import generate_student_versions
    >>> tmp = tempfile.TemporaryDirectory()
    >>> solutions, out = os.path.join(tmp.name, "solutions"), tmp.name
    >>> os.mkdir(solutions)
    >>> source = new_notebook(cells=[new_code_cell("### BEGIN SOLUTION\nK = 2.0\n### END SOLUTION")])
    >>> nbformat.write(source, os.path.join(solutions, "01_gain.ipynb"))
    >>> def statuses(**kwargs):
    ...     return [(r.name, r.status) for r in generate_student_versions(solutions, out, verbose=False, **kwargs)]
    >>> statuses()
    [('01_gain', 'created')]
    >>> statuses()
    [('01_gain', 'unchanged')]
    >>> student = nbformat.read(os.path.join(out, "01_gain.ipynb"), as_version=4)
    >>> student.cells[0].source = "K = 2.0"                   # a student works in it
    >>> nbformat.write(student, os.path.join(out, "01_gain.ipynb"))
    >>> statuses()
    [('01_gain', 'skipped')]
    >>> statuses(check=True)
    [('01_gain', 'modified')]
    >>> statuses(force=True)
    [('01_gain', 'overwritten')]
    >>> tmp.cleanup()
    """
    solutions = Path(solutions)
    out = Path(out)
    if names:
        wanted = [_normalise_name(n) for n in names]
    else:
        wanted = sorted(p.stem for p in solutions.glob("*.ipynb") if p.is_file())
    report: list[GenerateResult] = []

    for name in wanted:
        src_path = solutions / f"{name}.ipynb"
        dst_path = out / f"{name}.ipynb"
        res = GenerateResult(name, str(src_path), str(dst_path), "")
        report.append(res)
        try:
            if not src_path.is_file():
                raise FileNotFoundError("no such source notebook")
            source = read_notebook(src_path)
            student = make_student_notebook(
                source, source_name=str(src_path), generated_from=_relpath(src_path, dst_path.parent)
            )
            text = nbformat.writes(student)
            if not text.endswith("\n"):
                text += "\n"
            checks_text = visible_checks_text(source, source_name=src_path.name)
        except Exception as exc:  # noqa: BLE001 - report and go on with the next notebook
            res.status, res.message = "error", (str(exc) or type(exc).__name__)
            continue

        existing = None
        existing_text = None
        if dst_path.exists():
            try:
                existing_text = dst_path.read_text(encoding="utf-8")
                existing = nbformat.reads(existing_text, as_version=4)
            except Exception:  # noqa: BLE001 - unreadable counts as modified
                existing = None
        modified = dst_path.exists() and (existing is None or _is_modified(existing))
        checks_path = out / CHECKS_FOLDER / f"{name}.py"
        try:
            checks_existing = checks_path.read_text(encoding="utf-8") if checks_path.exists() else None
        except OSError:
            checks_existing = None
        checks_stale = checks_existing != (checks_text or None)

        if check:
            if not dst_path.exists():
                res.status, res.message = "missing", "not generated yet"
            elif modified:
                res.status, res.message = "modified", "modified since it was generated"
            else:
                stored = existing["metadata"][METADATA_KEY]
                new = student["metadata"][METADATA_KEY]
                if (stored.get("source_sha256"), stored.get("student_sha256")) != (
                    new["source_sha256"],
                    new["student_sha256"],
                ):
                    res.status, res.message = "out-of-date", "the source changed since it was generated"
                elif checks_stale:
                    res.status, res.message = "out-of-date", f"{CHECKS_FOLDER}/{name}.py differs from the source's checks"
                else:
                    res.status = "ok"
            continue

        if checks_stale:                               # the visible checks: always the source's, never edited
            checks_path.parent.mkdir(parents=True, exist_ok=True)
            if checks_text:
                checks_path.write_text(checks_text, encoding="utf-8")
            else:
                checks_path.unlink(missing_ok=True)

        if modified and not force:
            res.status = "skipped"
            res.message = "modified since it was generated (use --force to overwrite)"
            continue
        if existing_text == text:
            res.status = "updated" if checks_stale else "unchanged"
            continue
        dst_path.parent.mkdir(parents=True, exist_ok=True)
        dst_path.write_text(text, encoding="utf-8")
        if modified:
            res.status, res.message = "overwritten", "it had been modified (--force)"
        else:
            res.status = "updated" if existing_text is not None else "created"

    if verbose:
        for res in report:
            stream = sys.stderr if (res.problem or res.status == "skipped") else sys.stdout
            print(res.line(), file=stream, flush=True)
    return report


# What a student copy holds: the course without its solutions (paths from the repository root).
STUDENT_COPY_FILES = ("README.md", "requirements.txt", "pyproject.toml", "_config.yml", "_toc.yml", "conftest.py")
STUDENT_COPY_FOLDERS = ("src", "book", "docs")
_NOT_COPIED = shutil.ignore_patterns("__pycache__", "*.egg-info", ".ipynb_checkpoints", "_build", "*.pyc")


def student_copy(root: str | os.PathLike, out: str | os.PathLike, *,
                 solutions: str | os.PathLike = "exercises/solutions", verbose: bool = True) -> Path:
    """Write the course for students into the new folder ``out``: lessons, package and exercises, no solutions.

    Students must not work in the instructor's repository, whose
    ``exercises/solutions`` holds every answer and the hidden checks. The
    copy has the lessons (``book/``), the package (``src/``, so that
    ``pip install -r requirements.txt`` works), the book's configuration,
    and ``exercises/`` regenerated from the solutions at this moment (so it
    is never out of date). It has no ``exercises/solutions``, no tests and
    no benchmarks, and the function checks that no solution marker and no
    hidden check cell reached it.

    Parameters
    ----------
    root : str or os.PathLike
        The course repository.
    out : str or os.PathLike
        The folder to create; it must not exist yet (or be empty).
    solutions : str or os.PathLike, optional
        The source notebooks, relative to ``root`` (default ``exercises/solutions``).
    verbose : bool, optional
        Print what was written.

    Returns
    -------
    pathlib.Path
        ``out``.

    Raises
    ------
    FileExistsError
        If ``out`` exists and is not empty.
    FileNotFoundError
        If ``root`` has no solutions folder.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from deadtime.grading.generate import student_copy
    >>> tmp = tempfile.TemporaryDirectory()
    >>> copy = student_copy(Path(__file__).parents[3], Path(tmp.name) / "course", verbose=False)  # doctest: +SKIP
    >>> sorted(p.name for p in (copy / "exercises").iterdir())[:1]  # doctest: +SKIP
    ['01_dead_time.ipynb']
    >>> repo = Path(tmp.name) / "repo"
    >>> (repo / "exercises" / "solutions").mkdir(parents=True)
    >>> student_copy(repo, repo, verbose=False)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
        ...
    FileExistsError: ... exists and is not empty: the student copy needs a new folder
    >>> tmp.cleanup()
    """
    root, out = Path(root), Path(out)
    sol = root / solutions
    if not sol.is_dir():
        raise FileNotFoundError(f"no solutions folder {sol} (the course to copy is the instructor's repository)")
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise FileExistsError(f"{out} exists and is not empty: the student copy needs a new folder")
    out.mkdir(parents=True, exist_ok=True)
    for name in STUDENT_COPY_FILES:
        if (root / name).is_file():
            shutil.copy2(root / name, out / name)
    for name in STUDENT_COPY_FOLDERS:
        if (root / name).is_dir():
            shutil.copytree(root / name, out / name, ignore=_NOT_COPIED)
    generate_student_versions(sol, out / "exercises", verbose=False)
    leaks = []
    for path in out.rglob("*.ipynb"):
        nb = read_notebook(path)
        for cell in nb.cells:
            if has_solution_markers(cell_source(cell)) or TAG_HIDDEN in cell_tags(cell):
                leaks.append(str(path.relative_to(out)))
                break
    if leaks:
        shutil.rmtree(out)
        raise SolutionMarkerError(f"the student copy would contain solutions or hidden checks in {leaks}; "
                                  "nothing was written")
    if verbose:
        n = len(list((out / "exercises").glob("*.ipynb")))
        print(f"wrote the student copy to {out}: lessons, package and {n} exercise notebooks, no solutions")
    return out
