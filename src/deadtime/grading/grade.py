"""Grade submitted exercise notebooks by executing them with their source's checks.

::

    deadtime-exercises grade submissions/ --solutions exercises/solutions --out scores.csv

Submissions
-----------
``SUBMISSIONS`` is a folder with one subfolder per student holding that
student's notebooks (``submissions/alice/01_x.ipynb``; nested folders are
searched too, ``.ipynb_checkpoints`` and other dot-folders are ignored).  A
notebook at the top level (``submissions/bob.ipynb``... or
``submissions/01_x.ipynb``) is graded with the student name taken from its
file stem.  Each notebook is matched to ``<solutions>/<file name>``; a
notebook with an unknown name gets a ``TOTAL`` row with 0/0 points and a
message, nothing crashes.  The submissions are never modified.

How a notebook is graded
------------------------
1. The *check cells* of the source are the code cells tagged ``hidden`` or
   calling ``grading.check(`` (:func:`deadtime.grading.generate.is_check_cell`).
   Every cell of the submission whose id is that of a visible check cell is
   replaced by the source's version (editing a check cell, e.g. to claim more
   points, changes nothing); visible check cells whose id is not in the
   submission are appended; then the hidden cells are appended; then a
   final cell printing one line ``__DEADTIME_RESULTS__ <json list of
   CheckResult.to_dict()>``.  A cell ``from deadtime import grading`` is put
   first, in case the student deleted the import.
2. The student's folder is copied to a temporary directory, and the notebook
   executed there (the kernel's working directory) with nbclient:
   ``allow_errors=True`` (an error in one cell does not stop the others),
   kernel ``python3``, ``timeout`` seconds per cell, ``MPLBACKEND=Agg``
   unless set, and the folder holding the ``deadtime`` package prepended to
   ``PYTHONPATH``.
3. The results line is parsed.  Points come from the *source*: the exercise
   names and points of literal ``check("name", points, ...)`` calls in the
   source's check cells (:func:`deadtime.grading.generate.find_checks`) are
   authoritative -- a passed check gets the source's points, checks that the
   student added are ignored, and a check of the source that did not run
   gets a row with 0 points (``did not run: its cell raised NameError: ...``).
4. A notebook that cannot be executed at all (unreadable / invalid JSON,
   kernel death, a cell running longer than ``timeout``, no results line)
   gets a single ``TOTAL`` row with 0 points and the reason.

Output
------
CSV columns ``student,notebook,exercise,points,max_points,passed,message``:
one row per check and one row with exercise ``TOTAL`` per notebook (message
``"2 of 3 checks passed"`` or the reason of a failure).  Points are written
as ``2`` or ``0.5``, ``passed`` as ``True``/``False``.  Rows are sorted by
student, then notebook; checks keep the source's order.

Standard output gets a short summary per student::

    alice: 5/5 points
      01_x.ipynb: 5/5 points
    bob: 0/5 points
      01_x.ipynb: 0/5 points (0 of 2 checks passed)

and ``wrote scores.csv (6 rows)``; progress lines (``grading alice/01_x.ipynb``)
go to stderr.

Caveat: checks run in the student's kernel, so a determined student can still
cheat (e.g. by monkeypatching ``deadtime.grading``); the grader only makes the
obvious tampering ineffective.  Keep the executed notebooks
(``--executed DIR``) to look at surprising scores.
"""

from __future__ import annotations

import copy
import csv
import math
import dataclasses
import json
import os
import shutil
import sys
import tempfile
from pathlib import Path
from typing import Iterator

import nbformat

from .checks import format_number
from .generate import (
    TAG_HIDDEN,
    TAG_SOLUTION_ONLY,
    cell_source,
    cell_tags,
    find_checks,
    has_solution_markers,
    is_check_cell,
    read_notebook,
)

__all__ = [
    "RESULTS_MARKER",
    "CSV_COLUMNS",
    "ScoreRow",
    "GradingPlan",
    "build_grading_notebook",
    "find_submissions",
    "grade_notebook",
    "grade_submissions",
    "write_csv",
    "write_report",
    "not_graded",
    "sandbox_available",
    "SandboxUnavailable",
    "NO_SANDBOX_WARNING",
]

RESULTS_MARKER = "__DEADTIME_RESULTS__"
CSV_COLUMNS = ("student", "notebook", "exercise", "points", "max_points", "passed", "message")
_MAX_MESSAGE = 500
_MAX_NOTEBOOK_BYTES = 64 * 2**20
_MAX_SKIPPED = 3          # cells skipped after a time-out before the whole notebook gets 0

_SETUP_SOURCE = "from deadtime import grading"
_RESULTS_SOURCE = (
    "import json as _deadtime_json\n"
    "import deadtime.grading.checks as _deadtime_checks\n"
    f"print({RESULTS_MARKER!r} + ' ' + _deadtime_json.dumps("
    "[_r.to_dict() for _r in _deadtime_checks.results()]))"
)


@dataclasses.dataclass
class ScoreRow:
    """One row of the scores CSV.

    A notebook gives one row per check of its source and a last row with
    exercise ``TOTAL`` (the sums, and a summary or the reason of a failure
    as message).  The fields are the columns :data:`CSV_COLUMNS`, in order.

    Parameters
    ----------
    student : str
        The student's folder name (or the file stem of a top-level notebook).
    notebook : str
        Path of the notebook relative to the student's folder (POSIX).
    exercise : str
        The check's exercise name, or ``"TOTAL"``.
    points : int or float
        Points obtained.
    max_points : int or float
        Points available (from the source notebook).
    passed : bool
        Whether the check passed (for ``TOTAL``: all of them did).
    message : str, optional
        Why the check failed, or the summary of a ``TOTAL`` row; default
        empty.

    Examples
    --------
    >>> from deadtime.grading.grade import ScoreRow
    >>> row = ScoreRow("alice", "01_phase.ipynb", "ex1-phase", 2, 2, True)
    >>> row.as_csv()
    ['alice', '01_phase.ipynb', 'ex1-phase', '2', '2', 'True', '']
    """

    student: str
    notebook: str
    exercise: str
    points: float
    max_points: float
    passed: bool
    message: str = ""

    def as_csv(self) -> list[str]:
        """The row as the strings written to the CSV, in the order of :data:`CSV_COLUMNS`.

        Points are written as ``2`` or ``0.5``, ``passed`` as ``True`` or
        ``False``.

        Returns
        -------
        list of str
            Seven strings.
        """
        return [
            self.student,
            self.notebook,
            self.exercise,
            format_number(self.points),
            format_number(self.max_points),
            str(bool(self.passed)),
            self.message,
        ]


@dataclasses.dataclass
class GradingPlan:
    """What the source says about its checks (from :func:`build_grading_notebook`).

    ``expected`` maps exercise name -> points (source order); ``complete`` is
    False if some check call could not be read statically (then results for
    other names are accepted too); ``cell_of`` maps exercise name -> id of
    the cell (in the grading notebook) that runs it.

    Parameters
    ----------
    expected : dict of str to int or float
        Exercise name -> points, in the order of the source.  These points
        are authoritative, whatever the executed notebook reports.
    complete : bool
        False if some ``check(...)`` call of the source could not be read
        statically; results for names not in ``expected`` are then accepted
        with their reported points, otherwise they are ignored.
    cell_of : dict of str to str
        Exercise name -> id of the cell of the grading notebook that runs the
        check (to report the error of a check that did not run).

    Attributes
    ----------
    max_points : int or float
        The sum of ``expected``'s points.

    Examples
    --------
    >>> from deadtime.grading.grade import GradingPlan
    >>> plan = GradingPlan({"ex1": 2, "ex2": 0.5}, True, {"ex1": "c3", "ex2": "c5"})
    >>> plan.max_points
    2.5
    """

    expected: dict[str, float]
    complete: bool
    cell_of: dict[str, str]

    @property
    def max_points(self) -> float:
        """Points available in the notebook: the sum of ``expected``'s points."""
        return sum(self.expected.values())


def _code_cell(source: str, cell_id: str):
    cell = nbformat.v4.new_code_cell(source)
    cell["id"] = cell_id
    return cell


def _fresh_copy(cell):
    new = copy.deepcopy(cell)
    new["outputs"] = []
    new["execution_count"] = None
    new.setdefault("metadata", nbformat.NotebookNode()).pop("execution", None)
    return new


def build_grading_notebook(submission, source) -> tuple[nbformat.NotebookNode, GradingPlan]:
    r"""Return the notebook to execute for ``submission`` (not modified) and the :class:`GradingPlan`.

    Raises ValueError if a check cell of the source contains a solution region.

    The grading notebook is the submission with its outputs cleared, a first
    cell ``from deadtime import grading``, every visible check cell replaced
    by the source's version (matched by cell id; those the student deleted
    are appended), the hidden check cells appended, and a last cell printing
    ``__DEADTIME_RESULTS__ <json>``.  Cells tagged ``solution-only`` are
    never used.

    Parameters
    ----------
    submission : nbformat.NotebookNode
        The student's notebook.
    source : nbformat.NotebookNode
        The solution notebook it was generated from (read with
        :func:`deadtime.grading.generate.read_notebook`, so the cell ids
        agree).

    Returns
    -------
    notebook : nbformat.NotebookNode
        The notebook to execute.
    plan : GradingPlan
        The source's exercise names and points.

    Raises
    ------
    ValueError
        If a check cell of the source contains a solution region.

    Examples
    --------
    >>> from nbformat.v4 import new_code_cell, new_notebook
    >>> from deadtime.grading.generate import make_student_notebook
    >>> from deadtime.grading.grade import build_grading_notebook
    >>> source = new_notebook(cells=[
    ...     new_code_cell("### BEGIN SOLUTION\nK = 2.0\n### END SOLUTION\n### STUB: K = None", id="answer"),
    ...     new_code_cell('grading.check("ex1", 2, test=lambda: grading.expect_close(K, 2.0))', id="check"),
    ...     new_code_cell('grading.check("ex1-hidden", 1, test=lambda: None)', id="hidden",
    ...                   metadata={"tags": ["hidden"]}),
    ... ])
    >>> submission = make_student_notebook(source)
    >>> submission.cells[1].source = 'grading.check("ex1", 100, test=lambda: None)'   # tampering
    >>> nb, plan = build_grading_notebook(submission, source)
    >>> [cell.id for cell in nb.cells]
    ['deadtime-grader-setup', 'answer', 'check', 'hidden', 'deadtime-grader-results']
    >>> nb.cells[2].source == source.cells[1].source        # the source's check is back
    True
    >>> plan.expected, plan.complete, plan.max_points
    ({'ex1': 2, 'ex1-hidden': 1}, True, 3)
    """
    nb = copy.deepcopy(submission)
    for cell in nb.cells:
        if cell.get("cell_type") == "code":
            cell["outputs"] = []
            cell["execution_count"] = None
    used_ids = {c.get("id") for c in nb.cells}

    def unique_id(wanted: str) -> str:
        cid, n = wanted, 1
        while cid in used_ids:
            n += 1
            cid = f"{wanted}-grader{n}"
        used_ids.add(cid)
        return cid

    expected: dict[str, float] = {}
    cell_of: dict[str, str] = {}
    complete = True
    appended_visible, appended_hidden = [], []
    for index, cell in enumerate(source.cells):
        if TAG_SOLUTION_ONLY in cell_tags(cell) or not is_check_cell(cell):
            continue
        src = cell_source(cell)
        if has_solution_markers(src):
            raise ValueError(
                f"cell {index + 1} (id {cell.get('id')!r}) of the source is a check cell with a solution region"
            )
        found, ok = find_checks(src)
        complete = complete and ok
        hidden = TAG_HIDDEN in cell_tags(cell)
        cid = cell.get("id")
        if not hidden and cid and any(c.get("id") == cid for c in nb.cells):
            for i, sub_cell in enumerate(nb.cells):
                if sub_cell.get("id") == cid:
                    nb.cells[i] = _fresh_copy(cell)
            graded_id = cid
        else:
            new = _fresh_copy(cell)
            new["id"] = unique_id(cid or f"deadtime-check-{index}")
            (appended_hidden if hidden else appended_visible).append(new)
            graded_id = new["id"]
        for exercise, points in found:
            expected.setdefault(exercise, points)
            cell_of.setdefault(exercise, graded_id)

    nb.cells.insert(0, _code_cell(_SETUP_SOURCE, unique_id("deadtime-grader-setup")))
    nb.cells.extend(appended_visible)
    nb.cells.extend(appended_hidden)
    nb.cells.append(_code_cell(_RESULTS_SOURCE, unique_id("deadtime-grader-results")))
    return nb, GradingPlan(expected, complete, cell_of)


# --------------------------------------------------------------------------
# execution
# --------------------------------------------------------------------------


def _kernel_env() -> dict[str, str]:
    env = os.environ.copy()
    root = str(Path(__file__).resolve().parents[2])        # the folder that holds the deadtime package
    parts = [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p]
    if root not in parts:
        env["PYTHONPATH"] = os.pathsep.join([root, *parts])
    env.setdefault("MPLBACKEND", "Agg")
    return env


class SandboxUnavailable(RuntimeError):
    """No sandbox can run here: the grader refuses to grade untrusted notebooks without one.

    Parameters
    ----------
    *args : object
        The message, which says what is missing and how to go on.
    **kwargs
        None are accepted (the constructor is the built-in exception's).

    Examples
    --------
    >>> issubclass(SandboxUnavailable, RuntimeError)
    True
    """


NO_SANDBOX_WARNING = (
    "grading WITHOUT a sandbox: each notebook runs as you, so a submission can read the solutions, the hidden "
    "checks and the other submissions, write anywhere you can, use the network, and leave processes running "
    "after the grader exits. Use --no-sandbox only for notebooks you trust."
)

_SANDBOX_PROBE: list = []


def sandbox_available() -> bool:
    """True if bubblewrap (``bwrap``) can run a sandbox on this machine (tried once, then remembered).

    Returns
    -------
    bool

    Examples
    --------
    >>> isinstance(sandbox_available(), bool)
    True
    """
    if not _SANDBOX_PROBE:
        import subprocess

        exe = shutil.which("bwrap")
        ok = False
        if exe:
            try:
                ok = subprocess.run([exe, "--ro-bind", "/", "/", "--dev", "/dev", "--proc", "/proc",
                                     "--unshare-all", "--die-with-parent", "true"],
                                    capture_output=True, timeout=20).returncode == 0
            except (OSError, subprocess.SubprocessError):
                ok = False
        _SANDBOX_PROBE.append(exe if ok else None)
    return _SANDBOX_PROBE[0] is not None


def _sandbox_args(tmp: Path, workdir: Path, hide: list[Path]) -> list[str]:
    """bwrap arguments: the whole system read-only, no network, its own PIDs, /tmp empty, ``hide`` empty.

    The only writable place is the submission's temporary folder ``tmp`` (its
    copy of the student's folder and the kernel's sockets); the folders in
    ``hide`` (solutions, other submissions, outputs) are covered by empty
    ones, files by ``/dev/null``.
    """
    args = ["--ro-bind", "/", "/", "--dev", "/dev", "--proc", "/proc", "--tmpfs", "/tmp"]
    for h in hide:
        if h.is_dir():
            args += ["--tmpfs", str(h)]
        elif h.exists():
            args += ["--ro-bind", "/dev/null", str(h)]
    args += ["--bind", str(tmp), str(tmp),
             "--unshare-all", "--die-with-parent", "--new-session", "--chdir", str(workdir),
             "--unsetenv", "JPY_PARENT_PID",               # ipykernel would take the namespace's init for its parent
             "--setenv", "HOME", str(tmp / "home"), "--setenv", "TMPDIR", str(tmp / "home")]
    return args


def _sandboxed_kernel_manager(kernel_name: str, tmp: Path, workdir: Path, hide: list[Path]):
    """A jupyter_client KernelManager whose kernel starts inside bwrap and talks over IPC sockets in ``tmp``."""
    from jupyter_client.manager import AsyncKernelManager   # nbclient's own kind: its cell timeouts need it

    bwrap = _SANDBOX_PROBE[0]
    args = _sandbox_args(tmp, workdir, hide)

    class SandboxedKernelManager(AsyncKernelManager):
        def format_kernel_cmd(self, extra_arguments=None):
            return [bwrap, *args, "--", *super().format_kernel_cmd(extra_arguments)]

    (tmp / "home").mkdir(exist_ok=True)
    km = SandboxedKernelManager(kernel_name=kernel_name, transport="ipc", ip=str(tmp / "kernel"))
    km.connection_file = str(tmp / "kernel.json")
    return km


def _first_line(cell) -> str:
    for line in cell_source(cell).split("\n"):
        if line.strip():
            return line.strip()[:60]
    return ""


def _read_submission(path: Path, base_dir: Path | None):
    """``(notebook, None)``, or ``(None, why it cannot be graded)`` in words a student understands."""
    if path.is_symlink() or (base_dir is not None and _links_out(path, Path(base_dir))):
        return None, "it is a symbolic link (submit the notebook file itself)"
    try:
        raw = path.read_bytes()
    except OSError as exc:
        return None, f"could not read the file: {exc.strerror or exc}"
    if not raw.strip():
        return None, "the file is empty (0 bytes of notebook)"
    if len(raw) > _MAX_NOTEBOOK_BYTES:
        return None, (f"the notebook is {len(raw) / 2**20:.0f} MiB, more than the {_MAX_NOTEBOOK_BYTES / 2**20:.0f} MiB "
                      "allowed (clear the outputs before submitting)")
    try:
        data = json.loads(raw.decode("utf-8"))
    except UnicodeDecodeError:
        return None, "not a notebook: the file is not UTF-8 text (was another file renamed to .ipynb?)"
    except json.JSONDecodeError as exc:
        return None, f"not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg}); the file may be truncated"
    if not isinstance(data, dict) or "cells" not in data and "worksheets" not in data:
        return None, f"valid JSON, but not a notebook (a {type(data).__name__} without cells)"
    version = data.get("nbformat")
    if not isinstance(version, int) or isinstance(version, bool):
        return None, f"valid JSON, but not a notebook: its nbformat version is {version!r}, not a whole number"
    try:
        nb = nbformat.reads(raw.decode("utf-8"), as_version=4)
    except Exception as exc:  # noqa: BLE001 - nbformat raises a handful of types here
        minor = data.get("nbformat_minor")
        return None, (f"a notebook of format {version}.{minor} that cannot be read as format 4 "
                      f"({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''})")
    return nb, None


def _links_out(path: Path, base_dir: Path) -> bool:
    """True if ``path`` or a folder between it and ``base_dir`` is a symbolic link."""
    p = path
    while p != base_dir and p != p.parent:
        if p.is_symlink():
            return True
        p = p.parent
    return base_dir.is_symlink()


def _execute(nb, workdir: Path, timeout: float | None, kernel_name: str, km=None) -> tuple[str | None, int | None]:
    """Execute ``nb`` in place (in the kernel of ``km`` if given).

    Returns ``(reason, cell)``: ``reason`` is None, or why the notebook could not be executed; ``cell`` is
    the index of the cell that ran past the time limit, if that was the reason.
    """
    from nbclient import NotebookClient
    from nbclient.exceptions import CellTimeoutError, DeadKernelError

    client = NotebookClient(
        nb,
        km=km,
        timeout=None if timeout is None else max(1, math.ceil(timeout)),     # nbclient counts whole seconds
        kernel_name=kernel_name,
        allow_errors=True,
        record_timing=False,
        startup_timeout=120,
        resources={"metadata": {"path": str(workdir)}},
    )
    try:
        client.execute(env=_kernel_env())
    except CellTimeoutError:
        started = [i for i, c in enumerate(nb.cells) if c.get("cell_type") == "code" and c.get("execution_count")]
        which = f" (the cell starting with {_first_line(nb.cells[started[-1]])!r})" if started else ""
        return (f"timed out: a cell ran longer than the {format_number(timeout)} s limit{which}",
                started[-1] if started else None)
    except DeadKernelError:
        return "the kernel died (out of memory, or the notebook ended the Python process?)", None
    except Exception as exc:  # noqa: BLE001 - one broken notebook must not stop the grading
        return f"could not execute the notebook: {type(exc).__name__}: {exc}", None
    finally:
        if km is not None:
            _stop(km)
    return None, None


def _stop(km) -> None:
    """Stop a kernel we started ourselves (nbclient leaves a kernel it was given running).

    Killing the sandbox's bwrap process takes its PID namespace down with it: every process the
    notebook started dies here, detached or not.
    """
    from jupyter_core.utils import run_sync

    try:
        if run_sync(km.is_alive)():
            run_sync(km.shutdown_kernel)(now=True)      # also removes its connection file and sockets
    except Exception:  # noqa: BLE001 - the kernel may already be gone
        pass


def _parse_results(nb) -> list[dict] | None:
    last = nb.cells[-1]
    text = "".join(
        o.get("text", "") for o in last.get("outputs", []) if o.get("output_type") == "stream" and o.get("name") == "stdout"
    )
    for line in reversed(text.splitlines()):
        if line.startswith(RESULTS_MARKER + " "):
            try:
                data = json.loads(line[len(RESULTS_MARKER) + 1 :])
            except ValueError:
                return None
            return data if isinstance(data, list) else None
    return None


def _cell_error(nb, cell_id: str | None) -> str | None:
    for cell in nb.cells:
        if cell.get("id") == cell_id:
            for out in cell.get("outputs", []):
                if out.get("output_type") == "error":
                    return f"{out.get('ename', 'Error')}: {out.get('evalue', '')}".rstrip(": ")
    return None


def _short(msg: str) -> str:
    msg = " ".join(str(msg).split())
    return msg if len(msg) <= _MAX_MESSAGE else msg[: _MAX_MESSAGE - 3] + "..."


def _rows_from_results(student, notebook, results, plan: GradingPlan, executed) -> list[ScoreRow]:
    rows: dict[str, ScoreRow] = {}
    ignored = []
    for r in results:
        try:
            exercise = str(r["exercise"])
            passed = r.get("passed") is True
            claimed = float(r.get("max_points", 0))
            message = str(r.get("message", ""))
        except (TypeError, ValueError, KeyError, AttributeError):
            continue
        if exercise in plan.expected:
            max_points = plan.expected[exercise]
        elif plan.complete:
            ignored.append(exercise)
            continue
        else:
            max_points = claimed
        rows[exercise] = ScoreRow(
            student, notebook, exercise, max_points if passed else 0, max_points, passed, _short(message)
        )
    ordered = []
    for exercise, max_points in plan.expected.items():
        if exercise in rows:
            ordered.append(rows.pop(exercise))
        else:
            err = _cell_error(executed, plan.cell_of.get(exercise))
            msg = f"did not run: its cell raised {err}" if err else "did not run"
            ordered.append(ScoreRow(student, notebook, exercise, 0, max_points, False, _short(msg)))
    ordered.extend(rows.values())
    n_passed = sum(r.passed for r in ordered)
    total_msg = f"{n_passed} of {len(ordered)} checks passed"
    if ignored:
        total_msg += "; ignored checks that are not in the source: " + ", ".join(sorted(set(ignored)))
    ordered.append(
        ScoreRow(
            student,
            notebook,
            "TOTAL",
            sum(r.points for r in ordered),
            sum(r.max_points for r in ordered),
            bool(ordered) and n_passed == len(ordered),
            _short(total_msg),
        )
    )
    return ordered


def grade_notebook(
    path: str | os.PathLike,
    source_path: str | os.PathLike,
    *,
    student: str,
    notebook: str | None = None,
    base_dir: str | os.PathLike | None = None,
    timeout: float | None = 120,
    kernel_name: str = "python3",
    executed_path: str | os.PathLike | None = None,
    sandbox: bool = True,
    hide: list | tuple = (),
) -> list[ScoreRow]:
    """Grade one submitted notebook against its source; return its CSV rows (the last is TOTAL).

    ``base_dir`` is the folder copied to the temporary working directory
    (default: nothing but the notebook itself is copied); the kernel runs in
    the copy of the notebook's folder.  ``executed_path``: where to save the
    executed grading notebook (optional).

    The notebook from :func:`build_grading_notebook` is executed with
    nbclient (errors in cells do not stop the execution) and the results it
    prints are turned into rows, with the points of the source.  Nothing
    raises: a notebook that cannot be read or executed (invalid JSON, dead
    kernel, a cell over ``timeout``...) gives a single ``TOTAL`` row with 0
    points and the reason as message.  The submission is never modified.

    Parameters
    ----------
    path : str or os.PathLike
        The submitted notebook.
    source_path : str or os.PathLike
        Its solution notebook (with the visible and hidden checks).
    student : str, keyword-only
        Student name written in the rows.
    notebook : str, optional, keyword-only
        Notebook name written in the rows; default: the file name of
        ``path``.
    base_dir : str or os.PathLike, optional, keyword-only
        The student's folder, copied whole to a temporary directory (so
        that data files next to the notebook are found); it must contain
        ``path``.  Default None: only the notebook is copied.
    timeout : float or None, optional, keyword-only
        Time limit per cell, in seconds, ``> 0`` (rounded up to a whole
        second, the resolution of the kernel client); None: no limit.
        Default 120. A cell past the limit is stopped from outside the
        kernel and skipped, and the notebook runs again from a fresh copy
        without it (up to three cells; then the notebook gets 0).
    kernel_name : str, optional, keyword-only
        Jupyter kernel to run; default ``"python3"``.
    executed_path : str or os.PathLike, optional, keyword-only
        Where to save the executed grading notebook (to look at a surprising
        score); default None, not saved.
    sandbox : bool, optional, keyword-only
        Run the kernel inside bubblewrap (default True): the system is
        read-only, there is no network, the kernel and everything it starts
        live in their own PID namespace and die with the grading, and only
        the notebook's temporary copy can be written. Raises
        :class:`SandboxUnavailable` where ``bwrap`` cannot run; False runs
        the kernel as the grader's user (see :data:`NO_SANDBOX_WARNING`).
    hide : sequence of path-like, optional, keyword-only
        Folders (or files) the sandboxed kernel must not see, e.g. the
        solutions and the other submissions; they appear empty inside.

    Returns
    -------
    list of ScoreRow
        One row per check of the source (in its order; checks added by the
        student are ignored), then the ``TOTAL`` row.

    Examples
    --------
    Grading starts a Jupyter kernel, so this example is not run as a test:

    >>> rows = grade_notebook("submissions/alice/01_phase.ipynb",   # doctest: +SKIP
    ...                       "exercises/solutions/01_phase.ipynb",
    ...                       student="alice", base_dir="submissions/alice")
    >>> [(r.exercise, r.points, r.max_points) for r in rows]        # doctest: +SKIP
    [('ex1-phase', 2, 2), ('ex2-function', 0, 3), ('TOTAL', 2, 5)]

    A problem before execution is a ``TOTAL`` row, not an exception:

    >>> from deadtime.grading.grade import grade_notebook
    >>> rows = grade_notebook("alice/01_phase.ipynb", "no-such-source.ipynb", student="alice")
    >>> [(r.student, r.notebook, r.exercise, r.points, r.passed) for r in rows]
    [('alice', '01_phase.ipynb', 'TOTAL', 0, False)]
    >>> rows[0].message.startswith("cannot read the source no-such-source.ipynb")
    True
    """
    path = Path(path)
    notebook = notebook or path.name
    try:
        source = read_notebook(source_path)
    except Exception as exc:  # noqa: BLE001
        return [ScoreRow(student, notebook, "TOTAL", 0, 0, False, _short(f"cannot read the source {source_path}: {exc}"))]

    def fatal(reason: str, max_points: float = 0) -> list[ScoreRow]:
        return [ScoreRow(student, notebook, "TOTAL", 0, max_points, False, _short(reason))]

    # max points known before execution, for the rows of notebooks that cannot run
    static_max = 0.0
    for cell in source.cells:
        if is_check_cell(cell) and TAG_SOLUTION_ONLY not in cell_tags(cell):
            static_max += sum(p for _, p in find_checks(cell_source(cell))[0])
    if timeout is not None and not timeout > 0:
        raise ValueError(f"timeout must be a number of seconds > 0, or None for no limit; got {timeout!r}")
    submission, problem = _read_submission(path, base_dir)
    if problem:
        return fatal(f"could not read the notebook: {problem}", static_max)
    try:
        nb, plan = build_grading_notebook(submission, source)
    except Exception as exc:  # noqa: BLE001
        return fatal(f"cannot grade: {exc}", static_max)

    if sandbox and not sandbox_available():
        raise SandboxUnavailable(
            "no sandbox: bubblewrap (bwrap, Debian package 'bubblewrap') is missing or cannot create "
            "namespaces here; install it, or pass --no-sandbox (sandbox=False) for trusted notebooks")
    # A cell that runs past the limit is skipped and the notebook run again from a fresh copy: the checks
    # that needed it lose their points, the others keep theirs (up to _MAX_SKIPPED cells, then 0 for all).
    original, skipped = nb, []
    while True:
        nb = copy.deepcopy(original)
        for i in skipped:
            nb.cells[i]["source"] = (f"raise TimeoutError('this cell ran longer than the {format_number(timeout)} s "
                                     f"limit; the grader skipped it')")
        with tempfile.TemporaryDirectory(prefix="deadtime-grade-") as tmp:
            work = Path(tmp) / "work"
            if base_dir is not None:
                base_dir = Path(base_dir)
                try:
                    shutil.copytree(base_dir, work, symlinks=True, ignore=shutil.ignore_patterns(".ipynb_checkpoints"))
                except (OSError, shutil.Error) as exc:
                    return fatal(f"could not copy the student's folder: {exc}", plan.max_points)
                workdir = work / path.parent.relative_to(base_dir)
            else:
                work.mkdir()
                shutil.copy2(path, work / path.name)
                workdir = work
            km = None
            if sandbox:
                hidden = [Path(h).resolve() for h in hide] + [Path(source_path).resolve().parent]
                km = _sandboxed_kernel_manager(kernel_name, Path(tmp), workdir, hidden)
            reason, cell = _execute(nb, workdir, timeout, kernel_name, km)
        if (reason and cell is not None and len(skipped) < _MAX_SKIPPED and cell not in skipped
                and cell < len(nb.cells) - 1):                # (never the grader's own results cell)
            skipped.append(cell)
            continue
        break

    if executed_path is not None:
        executed_path = Path(executed_path)
        executed_path.parent.mkdir(parents=True, exist_ok=True)
        nbformat.write(nb, os.fspath(executed_path))
    if reason:
        return fatal(reason, plan.max_points)
    results = _parse_results(nb)
    if results is None:
        err = _cell_error(nb, nb.cells[-1].get("id"))
        return fatal("no results: the grading cell " + (f"raised {err}" if err else "printed nothing"), plan.max_points)
    rows = _rows_from_results(student, notebook, results, plan, nb)
    if skipped:
        cells = ", ".join(repr(_first_line(original.cells[i])) for i in skipped)
        total = rows[-1]
        rows[-1] = dataclasses.replace(total, message=_short(
            f"{total.message}; skipped after running past the {format_number(timeout)} s limit: the cell(s) "
            f"starting with {cells}"))
    return rows


# --------------------------------------------------------------------------
# a whole folder
# --------------------------------------------------------------------------


def _ignored(name: str) -> bool:
    return name.startswith(".") or name == "__MACOSX"


def find_submissions(root: str | os.PathLike) -> Iterator[tuple[str, str, Path, Path | None]]:
    """Yield ``(student, notebook, path, base_dir)`` for every notebook under ``root``.

    ``notebook`` is the path relative to the student's folder (POSIX);
    ``base_dir`` is the student's folder, or None for a top-level notebook.

    Every sub-folder of ``root`` is a student, whose notebooks are searched
    recursively; a notebook directly in ``root`` is graded with its file
    stem as student name.  Dot-folders (``.ipynb_checkpoints``...) and
    ``__MACOSX`` are ignored.  The order is sorted, so it is reproducible.

    Parameters
    ----------
    root : str or os.PathLike
        The submissions folder.

    Yields
    ------
    student : str
        The student's folder name, or the stem of a top-level notebook.
    notebook : str
        The notebook's path relative to the student's folder.
    path : pathlib.Path
        The notebook file.
    base_dir : pathlib.Path or None
        The student's folder, or None for a top-level notebook.

    Examples
    --------
    >>> import os, tempfile
    >>> from pathlib import Path
    >>> from deadtime.grading.grade import find_submissions
    >>> tmp = tempfile.TemporaryDirectory()
    >>> root = Path(tmp.name)
    >>> for name in ["alice/01_phase.ipynb", "alice/part2/02_pi.ipynb",
    ...              "alice/.ipynb_checkpoints/01_phase-checkpoint.ipynb", "bob.ipynb"]:
    ...     (root / name).parent.mkdir(parents=True, exist_ok=True)
    ...     _ = (root / name).write_text("{}")
    >>> [(student, notebook, base is None) for student, notebook, _, base in find_submissions(root)]
    [('alice', '01_phase.ipynb', False), ('alice', 'part2/02_pi.ipynb', False), ('bob', 'bob.ipynb', True)]
    >>> tmp.cleanup()
    """
    root = Path(root)
    for entry in sorted(root.iterdir()):
        if _ignored(entry.name):
            continue
        if entry.is_dir():
            for nb_path in sorted(entry.rglob("*.ipynb")):
                rel = nb_path.relative_to(entry)
                if any(_ignored(part) for part in rel.parts) or not nb_path.is_file():
                    continue
                yield entry.name, rel.as_posix(), nb_path, entry
        elif entry.is_file() and entry.suffix == ".ipynb":
            yield entry.stem, entry.name, entry, None


def write_csv(rows: list[ScoreRow], out: str | os.PathLike) -> None:
    """Write ``rows`` to ``out`` with the header :data:`CSV_COLUMNS`.

    The file is UTF-8, written with :mod:`csv` (messages with commas or
    quotes are quoted); a missing parent folder is created.  An existing
    file is overwritten.

    Parameters
    ----------
    rows : list of ScoreRow
        The rows, in the order to write them (see :meth:`ScoreRow.as_csv`).
    out : str or os.PathLike
        The CSV file.

    Examples
    --------
    >>> import os, tempfile
    >>> from deadtime.grading.grade import ScoreRow, write_csv
    >>> rows = [ScoreRow("bob", "01_phase.ipynb", "ex1-phase", 0, 2, False, "`phase_lag` is still None"),
    ...         ScoreRow("bob", "01_phase.ipynb", "TOTAL", 0, 2, False, "0 of 1 checks passed")]
    >>> tmp = tempfile.TemporaryDirectory()
    >>> path = os.path.join(tmp.name, "grades", "scores.csv")
    >>> write_csv(rows, path)
    >>> with open(path, encoding="utf-8") as fh:
    ...     print(fh.read(), end="")
    student,notebook,exercise,points,max_points,passed,message
    bob,01_phase.ipynb,ex1-phase,0,2,False,`phase_lag` is still None
    bob,01_phase.ipynb,TOTAL,0,2,False,0 of 1 checks passed
    >>> tmp.cleanup()
    """
    out = Path(out)
    if out.parent != Path("."):
        out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp-{os.getpid()}")
    with open(tmp, "w", newline="", encoding="utf-8") as fh:       # written whole, then renamed: never half a file
        writer = csv.writer(fh)
        writer.writerow(CSV_COLUMNS)
        writer.writerows(r.as_csv() for r in rows)
    os.replace(tmp, out)


def _grade_task(task: dict) -> list[ScoreRow]:
    """:func:`grade_notebook` for one submission; whatever goes wrong becomes that submission's row."""
    try:
        return grade_notebook(**task)
    except Exception as exc:  # noqa: BLE001 - one submission must never stop the others
        return [ScoreRow(task["student"], task["notebook"], "TOTAL", 0, 0, False,
                         _short(f"the grader failed on this submission: {type(exc).__name__}: {exc}"))]


def not_graded(rows: list[ScoreRow]) -> list[ScoreRow]:
    """The TOTAL rows of the notebooks that could not be graded at all (unreadable, not run, a duplicate...).

    A notebook that ran has one row per check before its TOTAL row; one
    that could not be read or run has its TOTAL row alone, whose message
    says why.

    Parameters
    ----------
    rows : list of ScoreRow
        The rows of :func:`grade_submissions`.

    Returns
    -------
    list of ScoreRow

    Examples
    --------
    >>> from deadtime.grading.grade import ScoreRow, not_graded
    >>> rows = [ScoreRow("a", "01.ipynb", "ex1", 1, 1, True), ScoreRow("a", "01.ipynb", "TOTAL", 1, 1, True),
    ...         ScoreRow("b", "01.ipynb", "TOTAL", 0, 0, False, "could not read the notebook: empty")]
    >>> [r.student for r in not_graded(rows)]
    ['b']
    """
    checked = {(r.student, r.notebook) for r in rows if r.exercise != "TOTAL"}
    return [r for r in rows if r.exercise == "TOTAL" and (r.student, r.notebook) not in checked]


def write_report(rows: list[ScoreRow], out: str | os.PathLike) -> None:
    """Write ``rows`` as JSON: per student and notebook, the total and every check with its message.

    Written whole to a temporary file and then renamed, like :func:`write_csv`.

    Parameters
    ----------
    rows : list of ScoreRow
        The rows of :func:`grade_submissions`.
    out : str or os.PathLike
        The JSON file to write.

    Examples
    --------
    >>> import json, tempfile
    >>> from pathlib import Path
    >>> from deadtime.grading.grade import ScoreRow, write_report
    >>> tmp = tempfile.TemporaryDirectory()
    >>> path = Path(tmp.name) / "scores.json"
    >>> write_report([ScoreRow("a", "01.ipynb", "ex1", 0, 2, False, "`x` is still None"),
    ...               ScoreRow("a", "01.ipynb", "TOTAL", 0, 2, False, "0 of 1 checks passed")], path)
    >>> data = json.loads(path.read_text())
    >>> data["a"]["01.ipynb"]["checks"][0]["message"], data["a"]["01.ipynb"]["graded"]
    ('`x` is still None', True)
    >>> tmp.cleanup()
    """
    out = Path(out)
    skipped = {(r.student, r.notebook) for r in not_graded(rows)}
    data: dict = {}
    for r in rows:
        entry = data.setdefault(r.student, {}).setdefault(r.notebook, {"checks": []})
        if r.exercise == "TOTAL":
            entry.update(points=r.points, max_points=r.max_points, message=r.message,
                         graded=(r.student, r.notebook) not in skipped)
        else:
            entry["checks"].append({k: v for k, v in dataclasses.asdict(r).items() if k not in ("student", "notebook")})
    if out.parent != Path("."):
        out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp-{os.getpid()}")
    tmp.write_text(json.dumps(data, indent=1, ensure_ascii=False) + "\n", encoding="utf-8")
    os.replace(tmp, out)


def _print_summary(rows: list[ScoreRow]) -> None:
    totals = [r for r in rows if r.exercise == "TOTAL"]
    students: dict[str, list[ScoreRow]] = {}
    for r in totals:
        students.setdefault(r.student, []).append(r)
    for student, nbs in students.items():
        got = sum(r.points for r in nbs)
        of = sum(r.max_points for r in nbs)
        print(f"{student}: {format_number(got)}/{format_number(of)} points")
        for r in nbs:
            extra = "" if r.passed else f" ({r.message})"
            print(f"  {r.notebook}: {format_number(r.points)}/{format_number(r.max_points)} points{extra}")


def grade_submissions(
    submissions: str | os.PathLike,
    solutions: str | os.PathLike = "exercises/solutions",
    out: str | os.PathLike | None = "scores.csv",
    *,
    timeout: float | None = 120,
    kernel_name: str = "python3",
    executed: str | os.PathLike | None = None,
    verbose: bool = True,
    report: str | os.PathLike | None = None,
    jobs: int = 1,
    sandbox: bool = True,
) -> list[ScoreRow]:
    """Grade every notebook in ``submissions``; write the CSV ``out`` (unless None); return the rows.

    ``timeout`` is the limit per cell, in seconds.  ``executed``: a folder
    where the executed notebooks are saved as ``<student>/<notebook>``.
    See the module docstring for the details.

    The notebooks are found with :func:`find_submissions` and graded one by
    one with :func:`grade_notebook`, each against the source of the same
    file name in ``solutions``; a notebook with an unknown name gets a
    ``TOTAL`` row with 0/0 points.  Rows are sorted by student, then
    notebook.

    Parameters
    ----------
    submissions : str or os.PathLike
        Folder with one sub-folder per student.
    solutions : str or os.PathLike, optional
        Folder of the source notebooks; default ``"exercises/solutions"``.
    out : str or os.PathLike or None, optional
        CSV file to write (see :func:`write_csv`); default ``"scores.csv"``;
        None writes nothing.
    timeout : float or None, optional, keyword-only
        Time limit per cell, in seconds; default 120.
    kernel_name : str, optional, keyword-only
        Jupyter kernel to run; default ``"python3"``.
    executed : str or os.PathLike, optional, keyword-only
        Folder where the executed notebooks are saved; default None, not
        saved.
    verbose : bool, optional, keyword-only
        Print progress (stderr) and a summary per student (stdout); default
        True.
    report : str or os.PathLike, optional, keyword-only
        Also write the rows as a JSON report (see :func:`write_report`),
        when ``out`` is written; default None.
    jobs : int, optional, keyword-only
        How many notebooks are graded at the same time (worker processes,
        each driving its own kernel); default 1. The rows do not depend on it.
    sandbox : bool, optional, keyword-only
        Grade every notebook in a sandbox (see :func:`grade_notebook`; the
        solutions, the submissions folder and the outputs are hidden from
        it); default True. Without one available,
        :class:`SandboxUnavailable` is raised before anything runs.

    Returns
    -------
    list of ScoreRow
        All rows, as written to ``out``. A notebook appears more than once in
        a student's folder: the copy nearest the top is graded and each
        other copy gets a TOTAL row that says so.

    Raises
    ------
    FileNotFoundError
        If ``submissions`` is not a folder or ``solutions`` holds no
        ``*.ipynb``.
    ValueError
        For a ``timeout`` that is not > 0 or a ``jobs`` below 1.

    Examples
    --------
    Grading starts one Jupyter kernel per notebook, so this example is not
    run as a test:

    >>> rows = grade_submissions("submissions", "exercises/solutions", "scores.csv")  # doctest: +SKIP
    alice: 5/5 points
      01_phase.ipynb: 5/5 points
    bob: 0/5 points
      01_phase.ipynb: 0/5 points (0 of 2 checks passed)
    wrote scores.csv (6 rows)

    A missing folder is reported before anything is executed:

    >>> from deadtime.grading.grade import grade_submissions
    >>> grade_submissions("no-such-folder")
    Traceback (most recent call last):
        ...
    FileNotFoundError: no submissions folder no-such-folder
    """
    submissions, solutions = Path(submissions), Path(solutions)
    if not submissions.is_dir():
        raise FileNotFoundError(f"no submissions folder {submissions}")
    sources = {p.name: p for p in sorted(solutions.glob("*.ipynb")) if p.is_file()}
    if not sources:
        raise FileNotFoundError(f"no source notebooks (*.ipynb) in {solutions}")

    if timeout is not None and not timeout > 0:
        raise ValueError(f"timeout must be a number of seconds > 0, or None for no limit; got {timeout!r}")
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs must be a whole number >= 1 (notebooks graded at the same time), got {jobs!r}")
    if sandbox and not sandbox_available():
        raise SandboxUnavailable(
            "no sandbox: bubblewrap (bwrap, Debian package 'bubblewrap') is missing or cannot create namespaces "
            "here; install it, or pass --no-sandbox (sandbox=False) for notebooks you trust")
    hide = [submissions.resolve(), solutions.resolve()]
    for extra in (out, report, executed):
        if extra is not None:
            hide.append(Path(extra).resolve())
    rows: list[ScoreRow] = []
    tasks: list[dict] = []
    found = list(find_submissions(submissions))
    # the same exercise twice in one student's folder: the one nearest the top is graded, the others say so
    graded_as: dict[tuple[str, str], str] = {}
    for student, notebook, path, _ in sorted(found, key=lambda f: (f[0], f[1].count("/"), f[1])):
        graded_as.setdefault((student, path.name), notebook)
    for student, notebook, path, base_dir in found:
        first = graded_as[(student, path.name)]
        if first != notebook:
            rows.append(ScoreRow(student, notebook, "TOTAL", 0, 0, False,
                                 _short(f"a second copy of {path.name}: only {first} is graded")))
            continue
        source = sources.get(path.name)
        if source is None:
            rows.append(
                ScoreRow(
                    student, notebook, "TOTAL", 0, 0, False,
                    _short(f"no exercise named {path.name} in {solutions} (known: {', '.join(sources)})"),
                )
            )
            continue
        tasks.append(dict(path=path, source_path=source, student=student, notebook=notebook, base_dir=base_dir,
                          timeout=timeout, kernel_name=kernel_name, sandbox=sandbox, hide=hide,
                          executed_path=(Path(executed) / student / notebook) if executed else None))
    if jobs == 1 or len(tasks) < 2:
        for task in tasks:
            if verbose:
                print(f"grading {task['student']}/{task['notebook']}", file=sys.stderr, flush=True)
            rows.extend(_grade_task(task))
    else:
        # each notebook runs in its own kernel process already; the workers only drive them
        import concurrent.futures
        import multiprocessing

        with concurrent.futures.ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
            futures = [pool.submit(_grade_task, task) for task in tasks]
            for task, fut in zip(tasks, futures):
                rows.extend(fut.result())
                if verbose:
                    print(f"graded {task['student']}/{task['notebook']}", file=sys.stderr, flush=True)
    rows.sort(key=lambda r: (r.student, r.notebook))  # stable: keeps the checks' order
    if out is not None:
        write_csv(rows, out)
        if report is not None:
            write_report(rows, report)
    if verbose:
        _print_summary(rows)
        if out is not None:
            print(f"wrote {out} ({len(rows)} rows)")
    return rows
