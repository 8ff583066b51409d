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
  grader runs the *source's* check cells, solution included.
* Several regions per cell are allowed; nested, unterminated or unmatched
  markers raise :class:`SolutionMarkerError` naming the notebook, the cell
  (1-based number and id) and the line.  As a guard against leaking
  solutions, a student cell that still mentions ``BEGIN SOLUTION`` or
  ``END SOLUTION`` (a malformed marker) is an error too.

Tags (cell metadata ``tags``)
-----------------------------
* ``hidden``: a check cell left out of the student version; the grader
  appends it at the end of the submitted notebook (so it runs after all the
  student's cells and cannot rely on cells after it).
* ``solution-only``: left out of the student version (explanations of the
  solution, plots of the reference answer...); never run by the grader.
* ``nbval-check-output``: removed from the student version.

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
import sys
from pathlib import Path
from typing import Iterable

import nbformat

__all__ = [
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
    """Unbalanced or malformed ``### BEGIN/END SOLUTION`` / ``### STUB:`` markers."""


# --------------------------------------------------------------------------
# notebooks: reading, hashing, classifying cells
# --------------------------------------------------------------------------


def cell_source(cell) -> str:
    """The source of a notebook cell as one string (nbformat keeps it as a string or a list of lines)."""
    src = cell.get("source", "")
    return "".join(src) if isinstance(src, list) else src


def cell_tags(cell) -> list[str]:
    """The cell's metadata tags (a list, possibly empty)."""
    return list(cell.get("metadata", {}).get("tags", []) or [])


def read_notebook(path: str | os.PathLike) -> nbformat.NotebookNode:
    """Read a notebook as nbformat 4.5.

    Cells without an id (notebooks older than 4.5) get deterministic ids
    ``cell-<index>`` (never random ones), so that reading the same source
    twice gives the same ids.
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
    """sha256 (hex) of the JSON list of the notebook's cell sources (``["src1", "src2", ...]``)."""
    return _sha([cell_source(c) for c in nb.cells])


def content_sha256(nb) -> str:
    """sha256 (hex) of the JSON list ``[[cell_type, source], ...]`` of the notebook's cells.

    Outputs, metadata and ids do not count: running a student notebook does
    not make it "modified", editing a cell does.
    """
    return _sha([[c.get("cell_type", ""), cell_source(c)] for c in nb.cells])


def is_check_cell(cell) -> bool:
    """True for a code cell tagged ``hidden`` or whose source calls ``grading.check(`` (or a bare ``check(``)."""
    if cell.get("cell_type") != "code":
        return False
    if TAG_HIDDEN in cell_tags(cell):
        return True
    src = _DEF_CHECK.sub("", cell_source(cell))
    return bool(_CHECK_CALL.search(src))


def _python_only(src: str) -> str:
    """Blank out IPython-only lines (magics, shell escapes) so that :mod:`ast` can parse the rest."""
    lines = []
    for line in src.split("\n"):
        stripped = line.lstrip()
        lines.append("" if stripped.startswith(("%", "!", "?")) else line)
    return "\n".join(lines)


def find_checks(source: str) -> tuple[list[tuple[str, float]], bool]:
    """Statically find the ``check(...)`` calls in a cell's source.

    Returns ``(checks, complete)``: ``checks`` lists ``(exercise, points)``
    for every call whose exercise name and points are literals; ``complete``
    is False if some call could not be resolved that way (name built at run
    time, loop...) or the source does not parse.
    """
    try:
        tree = ast.parse(_python_only(source))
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
    """Replace the solution regions of one cell's source and activate its STUB lines.

    ``where`` names the cell in error messages (``"01_x.ipynb, cell 3 (id 'abc')"``).
    Raises :class:`SolutionMarkerError` for unbalanced markers.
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
    """True if ``source`` contains a ``### BEGIN SOLUTION`` or ``### END SOLUTION`` line."""
    return any(_BEGIN.match(line) or _END.match(line) for line in source.split("\n"))


def _cell_where(source_name: str, index: int, cell) -> str:
    cid = cell.get("id")
    return f"{source_name}, cell {index + 1}" + (f" (id {cid!r})" if cid else "")


def make_student_notebook(nb, *, source_name: str = "notebook", generated_from: str | None = None):
    """Return the student version of the solution notebook ``nb`` (which is not modified).

    ``source_name`` is used in error messages; ``generated_from`` (default:
    ``"solutions/<source_name's file name>"``) is recorded in the metadata.
    See the module docstring for what is changed.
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
    """(Re)generate ``out/<name>.ipynb`` from ``solutions/<name>.ipynb``.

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
                else:
                    res.status = "ok"
            continue

        if modified and not force:
            res.status = "skipped"
            res.message = "modified since it was generated (use --force to overwrite)"
            continue
        if existing_text == text:
            res.status = "unchanged"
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
