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
1. The source's *plan* (:func:`load_plan`): its given cells (code without
   solution regions or checks) and its check cells, visible and hidden, are
   executed in the grader's own process, which defines the checks.  The
   solution regions never run there.
2. The submission's code cells, except its check cells, run in a kernel
   inside a bubblewrap sandbox (:class:`KernelSession`), in a temporary
   copy of the student's folder: the system is read-only, the solutions,
   the submissions and the outputs are hidden, there is no network, every
   process the notebook starts dies with the grading, and the address space
   is limited.  A cell past ``--timeout`` (or one that stops the kernel) is
   skipped and the notebook run again from a fresh copy without it.
3. Every check runs in the grader's process.  Its test sees the student's
   work only as *observations*: it asks the kernel for a variable's value,
   for what a function returns on inputs the test chose (drawn from the
   run's seed where they vary), or for an expression; the kernel answers
   with plain data (:mod:`deadtime.grading.observe`), which the test
   compares with its references.  A hidden check may ask the *solution*
   notebook, which runs in a kernel of its own, once per run.  The kernel
   never holds a reference or a comparison, so nothing it does can change a
   score but its answers.  Library functions a check puts out of reach
   (``library=``) raise while the student's code runs.
4. Each check's time limit is enforced from outside the kernel: past it the
   kernel is killed, the check gets 0 with a message that names the
   student's cell, the notebook is run again, and grading goes on.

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

What a submission can still do: compute the right answers (that is the
exercise), or get a library function past ``library=`` by re-executing the
library's source; the executed notebooks (``--executed DIR``) show what ran.
"""

from __future__ import annotations

import ast
import base64
import contextlib
import copy
import csv
import dataclasses
import io
import json
import math
import os
import pickle
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Iterator

import nbformat
import numpy as np

from .checks import (
    Check,
    ObservationTimeout,
    Student,
    StudentError,
    collecting,
    describe_call,
    evaluate,
    format_number,
    seed_for,
)
from .generate import (
    TAG_HIDDEN,
    TAG_SOLUTION_ONLY,
    cell_source,
    cell_tags,
    has_solution_markers,
    is_check_cell,
    python_only,
    read_notebook,
)
from .observe import decode

__all__ = [
    "CSV_COLUMNS",
    "ScoreRow",
    "PlannedCheck",
    "GradingPlan",
    "load_plan",
    "student_cells",
    "course_solutions",
    "KernelSession",
    "RemoteStudent",
    "find_submissions",
    "grade_notebook",
    "grade_submissions",
    "close_solution_kernels",
    "write_csv",
    "write_report",
    "not_graded",
    "sandbox_available",
    "SandboxUnavailable",
    "NO_SANDBOX_WARNING",
]

CSV_COLUMNS = ("student", "notebook", "exercise", "points", "max_points", "passed", "message")
_MAX_MESSAGE = 500
_MAX_NOTEBOOK_BYTES = 64 * 2**20
_MAX_SKIPPED = 3          # cells skipped after a time-out before the whole notebook gets 0
#: The guard module's text, run inside every observation cell (see deadtime.grading.guard).
GUARD_SOURCE = (Path(__file__).with_name("guard.py")).read_text(encoding="utf-8")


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
class PlannedCheck:
    """One check of a source notebook, as the grader will run it.

    Parameters
    ----------
    check : Check
        The check (name, points, test, time limit, hint, library).
    hidden : bool
        True for a check of a cell tagged ``hidden`` (not in the student version).
    cell_id : str
        The id of the source cell that defines it.

    Examples
    --------
    >>> from deadtime.grading.checks import Check
    >>> from deadtime.grading.grade import PlannedCheck
    >>> PlannedCheck(Check("ex1", 2, lambda student: None), False, "check-ex1").check.points
    2
    """

    check: Check
    hidden: bool
    cell_id: str


@dataclasses.dataclass
class GradingPlan:
    """What the grader knows of a source notebook before it runs any submission.

    Built by :func:`load_plan`, which executes the source's *given* cells
    (code cells without solution regions and without checks: imports, the
    plant of the exercise...) and its check cells, visible and hidden, in the
    grader's own process, with :func:`deadtime.grading.checks.collecting`.
    The solution regions are never executed there.

    Parameters
    ----------
    checks : list of PlannedCheck
        In the order of the source.
    check_cells : set of str
        Ids of the source's check cells (the student's copies of them are not
        executed: the grader runs the checks itself).
    namespace : dict
        The namespace the checks were defined in (the given code's names).

    Attributes
    ----------
    max_points : int or float
        Sum of the checks' points.
    expected : dict of str to int or float
        Check name -> points, in order.

    Examples
    --------
    >>> from deadtime.grading.checks import Check
    >>> from deadtime.grading.grade import GradingPlan, PlannedCheck
    >>> plan = GradingPlan([PlannedCheck(Check("ex1", 2, lambda: None), False, "c3"),
    ...                     PlannedCheck(Check("ex1-general", 0.5, lambda: None), True, "c4")], {"c3", "c4"}, {})
    >>> plan.max_points, plan.expected
    (2.5, {'ex1': 2, 'ex1-general': 0.5})
    """

    checks: list
    check_cells: set
    namespace: dict

    @property
    def max_points(self) -> float:
        """Points available in the notebook: the sum of the checks' points."""
        return sum(p.check.points for p in self.checks)

    @property
    def expected(self) -> dict:
        """Check name -> points, in the source's order."""
        return {p.check.exercise: p.check.points for p in self.checks}


_PLANS: dict = {}


def load_plan(source_path: str | os.PathLike) -> GradingPlan:
    """Read a source notebook and define its checks in this process (cached per file and modification time).

    Parameters
    ----------
    source_path : str or os.PathLike
        The solution notebook.

    Returns
    -------
    GradingPlan

    Raises
    ------
    ValueError
        If a check cell holds a solution region, a check name appears
        twice, or a given or check cell raises (the message names the cell).
    OSError
        If the file cannot be read.

    Examples
    --------
    >>> import os, tempfile
    >>> import nbformat
    >>> from nbformat.v4 import new_code_cell, new_notebook
    >>> from deadtime.grading.grade import load_plan
    >>> tmp = tempfile.TemporaryDirectory()
    >>> path = os.path.join(tmp.name, "01_gain.ipynb")
    >>> nbformat.write(new_notebook(cells=[
    ...     new_code_cell("from deadtime import grading\\nK_TRUE = 2.0"),
    ...     new_code_cell("### BEGIN SOLUTION\\nK = 2.0\\n### END SOLUTION"),
    ...     new_code_cell("@grading.check('ex1-gain', 2)\\ndef _(student):\\n"
    ...                   "    grading.expect_close(student.value('K'), K_TRUE, name='K')"),
    ... ]), path)
    >>> plan = load_plan(path)
    >>> plan.expected
    {'ex1-gain': 2}
    >>> tmp.cleanup()
    """
    path = Path(source_path).resolve()
    key = (str(path), path.stat().st_mtime_ns)
    if key in _PLANS:
        return _PLANS[key]
    source = read_notebook(path)
    namespace: dict = {"__name__": f"deadtime_checks_{path.stem}"}
    planned: list[PlannedCheck] = []
    check_cells: set = set()
    seen: set = set()
    sink = io.StringIO()
    for index, cell in enumerate(source.cells):
        if cell.get("cell_type") != "code" or TAG_SOLUTION_ONLY in cell_tags(cell):
            continue
        src = cell_source(cell)
        where = f"cell {index + 1} (id {cell.get('id')!r}) of {path.name}"
        is_check = is_check_cell(cell)
        if has_solution_markers(src):
            if is_check:
                raise ValueError(f"{where} is a check cell with a solution region")
            continue                                   # the solutions never run in the grader's process
        if is_check:
            check_cells.add(cell.get("id"))
        try:
            with collecting() as found, contextlib.redirect_stdout(sink), contextlib.redirect_stderr(sink):
                exec(compile(python_only(src), f"<{path.name} {where}>", "exec"), namespace)  # noqa: S102
        except Exception as exc:  # noqa: BLE001
            raise ValueError(f"{where} raised {type(exc).__name__}: {exc}") from None
        for spec in found:
            if spec.exercise in seen:
                raise ValueError(f"{where} defines the check {spec.exercise!r} a second time")
            seen.add(spec.exercise)
            planned.append(PlannedCheck(spec, TAG_HIDDEN in cell_tags(cell), cell.get("id")))
    plan = GradingPlan(planned, check_cells, namespace)
    _PLANS[key] = plan
    return plan


def course_solutions() -> list[Path]:
    """The solution folders of the course that holds this package, if it is a checkout: hidden from every kernel.

    A submission can find the package from ``deadtime.__file__`` and look
    beside it; the grader hides ``exercises/solutions`` there even when it
    grades against a copy of the solutions kept elsewhere.

    Returns
    -------
    list of pathlib.Path

    Examples
    --------
    >>> from deadtime.grading.grade import course_solutions
    >>> all(p.name == "solutions" for p in course_solutions())
    True
    """
    root = Path(__file__).resolve().parents[3]          # src/deadtime/grading/grade.py -> the checkout
    folder = root / "exercises" / "solutions"
    return [folder] if folder.is_dir() else []


def student_cells(submission, plan: GradingPlan) -> list:
    """The submission's code cells that the grader executes: everything but the check cells.

    The student version's check cells (``grading.run("...")``) and anything
    the student put in their place are not executed: the grader runs the
    checks itself, from the source.  Outputs are cleared.

    Parameters
    ----------
    submission : nbformat.NotebookNode
        The student's notebook.
    plan : GradingPlan
        The source's plan (its check cell ids).

    Returns
    -------
    list of nbformat.NotebookNode
        Fresh code cells, in order.

    Examples
    --------
    >>> from nbformat.v4 import new_code_cell, new_notebook
    >>> from deadtime.grading.grade import GradingPlan, student_cells
    >>> nb = new_notebook(cells=[new_code_cell("K = 2.0", id="answer"),
    ...                          new_code_cell('grading.run("ex1-gain")', id="check")])
    >>> [c.source for c in student_cells(nb, GradingPlan([], {"check"}, {}))]
    ['K = 2.0']
    """
    cells = []
    for cell in submission.cells:
        if cell.get("cell_type") != "code" or cell.get("id") in plan.check_cells:
            continue
        new = nbformat.v4.new_code_cell(cell_source(cell))
        if cell.get("id"):
            new["id"] = cell["id"]
        cells.append(new)
    return cells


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


#: Address space (bytes) a graded kernel may use; more raises MemoryError inside it.
DEFAULT_MEMORY = 6 * 2**30
#: Output (characters) kept per executed cell; the rest is dropped, so a flood cannot fill the grader's memory.
MAX_CELL_OUTPUT = 2 * 2**20
#: Restarts of a student's kernel (after a time-out or a crash) before the remaining checks get 0.
MAX_RESTARTS = 6
OBSERVATION_MIME = "application/vnd.deadtime.observation+json"

_LIMIT_MEMORY = ("import os, resource, sys; n = int(sys.argv[1]); "
                 "resource.setrlimit(resource.RLIMIT_AS, (n, n)); os.execvp(sys.argv[2], sys.argv[2:])")


def _kernel_manager(kernel_name: str, tmp: Path, workdir: Path, hide: list[Path], sandbox: bool, memory: int | None):
    """A jupyter_client kernel manager whose kernel runs with a memory limit, inside bwrap if ``sandbox``.

    The kernel talks to the grader over IPC sockets in ``tmp``.
    """
    from jupyter_client.manager import AsyncKernelManager   # nbclient's own kind: its cell timeouts need it

    prefix: list[str] = []
    if sandbox:
        prefix = [_SANDBOX_PROBE[0], *_sandbox_args(tmp, workdir, hide), "--"]
    if memory:
        prefix += [sys.executable, "-c", _LIMIT_MEMORY, str(int(memory))]

    class GradedKernelManager(AsyncKernelManager):
        def format_kernel_cmd(self, extra_arguments=None):
            return [*prefix, *super().format_kernel_cmd(extra_arguments)]

    (tmp / "home").mkdir(exist_ok=True)
    km = GradedKernelManager(kernel_name=kernel_name, transport="ipc", ip=str(tmp / "kernel"))
    km.connection_file = str(tmp / "kernel.json")
    return km


def _capped_client_class():
    from nbclient import NotebookClient

    class CappedClient(NotebookClient):
        """nbclient's client, keeping at most MAX_CELL_OUTPUT characters of output per cell."""

        kept: dict = {}

        def output(self, outs, msg, display_id, cell_index):
            content = msg.get("content", {})
            data = content.get("data", {}) if isinstance(content.get("data"), dict) else {}
            if OBSERVATION_MIME in data:                 # the grader's own answer channel: always kept
                return super().output(outs, msg, display_id, cell_index)
            size = len(str(content.get("text", ""))) + sum(len(str(v)) for v in data.values())
            used = self.kept.get(cell_index, 0)
            self.kept[cell_index] = used + size
            if used + size > MAX_CELL_OUTPUT:
                if used <= MAX_CELL_OUTPUT:
                    outs.append(nbformat.v4.new_output(
                        "stream", name="stderr",
                        text=f"[the grader dropped this cell's output beyond {MAX_CELL_OUTPUT // 2**20} MiB]\n"))
                    self.kept[cell_index] = MAX_CELL_OUTPUT + 1
                return None
            return super().output(outs, msg, display_id, cell_index)

    return CappedClient


def _first_line(cell) -> str:
    for line in cell_source(cell).split("\n"):
        if line.strip():
            return line.strip()[:60]
    return ""


def _defined_names(source: str) -> set:
    try:
        tree = ast.parse(python_only(source))
    except SyntaxError:
        return set()
    names = set()
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, (ast.Assign, ast.AnnAssign, ast.AugAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            for t in targets:
                for sub in ast.walk(t):
                    if isinstance(sub, ast.Name):
                        names.add(sub.id)
    return names


_OBSERVE_TEMPLATE = '''\
def __deadtime_observe():
    import base64, json, pickle
    from IPython.display import display
    from deadtime.grading.observe import encode, evaluate
    kind, target, args, kwargs, library = pickle.loads(base64.b64decode({request!r}))
    guard = {{"__name__": "deadtime_guard"}}
    exec({guard!r}, guard)
    space = globals()
    try:
        if kind in ("value", "call") and target not in space:
            out = {{"missing": target}}
        else:
            with guard["out_of_reach"](library if kind != "value" else ()):
                if kind == "value":
                    value = space[target]
                elif kind == "call":
                    value = space[target](*args, **kwargs)
                else:
                    value = evaluate(target, space)
                out = {{"ok": encode(value)}}
    except BaseException as exc:
        text = str(exc).strip()
        out = {{"raised": type(exc).__name__, "text": text.splitlines()[0][:300] if text else ""}}
    display({{{mime!r}: json.dumps(out)}}, raw=True)
__deadtime_observe()
del __deadtime_observe
'''


class KernelSession:
    """A notebook's code cells executed in a (sandboxed) kernel that stays up to answer observations.

    :meth:`start` copies the student's folder to a temporary directory and
    executes the cells there, one by one, each within ``timeout`` seconds.
    A cell that runs past the limit, or that kills the kernel, is replaced by
    a ``raise`` and everything starts again from a fresh copy (up to three
    such cells; then the notebook cannot be graded).  :meth:`observe` runs
    one grader-written cell that evaluates what a check asks for; past the
    check's time limit (or if the kernel dies) the kernel is killed and the
    session restarted from scratch, so the next check finds the student's
    work as it was.

    Parameters
    ----------
    cells : list of nbformat.NotebookNode
        The code cells to execute, in order.
    path : pathlib.Path
        The notebook file (its folder is the kernel's working directory).
    base_dir : pathlib.Path or None
        The folder copied to the temporary directory (None: the notebook only).
    timeout : float or None
        Limit per cell, in seconds.
    kernel_name : str
        Jupyter kernel.
    sandbox : bool
        Run the kernel in bubblewrap.
    hide : list of pathlib.Path
        Paths the sandbox shows empty.
    memory : int or None
        Address-space limit of the kernel, in bytes.

    Examples
    --------
    Sessions start Jupyter kernels, so this example is not run as a test:

    >>> s = KernelSession(cells, Path("alice/01.ipynb"), Path("alice"), 60, "python3", True, [], None)  # doctest: +SKIP
    >>> s.start()                                   # doctest: +SKIP
    >>> s.observe("call", "double", (1.5,), {}, (), 10)   # doctest: +SKIP
    3.0
    >>> s.close()                                   # doctest: +SKIP
    """

    def __init__(self, cells, path, base_dir, timeout, kernel_name, sandbox, hide, memory) -> None:
        self.cells = [copy.deepcopy(c) for c in cells]
        self.path, self.base_dir = Path(path), (Path(base_dir) if base_dir is not None else None)
        self.timeout, self.kernel_name, self.sandbox = timeout, kernel_name, sandbox
        self.hide, self.memory = list(hide), memory
        self.skipped: list[int] = []
        self.restarts = 0
        self.observations: list = []            # the grader's cells, kept for --executed
        self.executed = None                    # the cells as last executed
        self._stack: contextlib.ExitStack | None = None
        self._client = None
        self._km = None
        self.dead_reason: str | None = None

    # -- life cycle ------------------------------------------------------
    def _open(self) -> None:
        from jupyter_core.utils import run_sync

        stack = contextlib.ExitStack()
        tmp = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="deadtime-grade-")))
        work = tmp / "work"
        if self.base_dir is not None:
            shutil.copytree(self.base_dir, work, symlinks=True, ignore=shutil.ignore_patterns(".ipynb_checkpoints"))
            workdir = work / self.path.parent.relative_to(self.base_dir)
        else:
            work.mkdir()
            workdir = work
        km = _kernel_manager(self.kernel_name, tmp, workdir, self.hide, self.sandbox, self.memory)
        stack.callback(_stop, km)
        client = _capped_client_class()(
            nbformat.v4.new_notebook(), km=km, timeout=None, kernel_name=self.kernel_name, allow_errors=True,
            record_timing=False, startup_timeout=120, resources={"metadata": {"path": str(workdir)}})
        client.kept = {}
        quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}   # the kernel's own start-up chatter
        stack.enter_context(client.setup_kernel(env=_kernel_env(), cwd=str(workdir), **quiet))
        self._stack, self._client, self._km = stack, client, km
        run_sync(km.is_alive)()

    def close(self) -> None:
        """Stop the kernel (and every process it started) and remove the temporary copy."""
        stack, self._stack, self._client, self._km = self._stack, None, None, None
        if stack is not None:
            try:
                stack.close()
            except Exception:  # noqa: BLE001 - the kernel may be gone already
                pass

    def _set_timeout(self, seconds: float | None) -> None:
        self._client.timeout = None if seconds is None else max(1, math.ceil(seconds))   # nbclient: whole seconds

    def _run_cells(self) -> tuple[str | None, int | None]:
        from nbclient.exceptions import CellTimeoutError, DeadKernelError

        self.executed = [copy.deepcopy(c) for c in self.cells]
        self._client.nb.cells = self.executed             # nbclient looks cells up by index in its notebook
        for i, cell in enumerate(self.executed):
            if i in self.skipped:
                cell["source"] = ("raise TimeoutError('this cell ran past the time limit or stopped the kernel; "
                                  "the grader skipped it')")
            self._set_timeout(self.timeout)
            try:
                self._client.execute_cell(cell, i)
            except CellTimeoutError:
                return (f"timed out: a cell ran longer than the {format_number(self.timeout)} s limit "
                        f"(the cell starting with {_first_line(cell)!r})"), i
            except DeadKernelError:
                return (f"the kernel died in the cell starting with {_first_line(cell)!r} (it ended the Python "
                        "process, or ran out of memory)"), i
            except Exception as exc:  # noqa: BLE001 - one broken notebook must not stop the grading
                return f"could not execute the notebook: {type(exc).__name__}: {exc}", None
        return None, None

    def start(self) -> str | None:
        """Execute the cells; return None, or why the notebook cannot be graded at all.

        Returns
        -------
        str or None
        """
        while True:
            try:
                self._open()
            except Exception as exc:  # noqa: BLE001
                self.close()
                return f"could not start a kernel: {type(exc).__name__}: {exc}"
            reason, cell = self._run_cells()
            if reason is None:
                return None
            self.close()
            if cell is None or cell in self.skipped or len(self.skipped) >= _MAX_SKIPPED:
                return reason
            self.skipped.append(cell)

    def restart(self) -> None:
        """Kill the kernel and start again from a fresh copy (the known skipped cells stay skipped)."""
        self.close()
        self.restarts += 1
        if self.restarts > MAX_RESTARTS:
            self.dead_reason = f"the kernel was restarted {MAX_RESTARTS} times; the remaining checks were not run"
            return
        reason = self.start()
        if reason:
            self.dead_reason = f"after a restart the notebook could not run again: {reason}"

    # -- observations ----------------------------------------------------
    def where(self, target: str) -> str:
        """The student's cell that defines the names of ``target`` (for messages), or ``""``.

        Parameters
        ----------
        target : str
            A name, or an expression whose names are looked up.

        Returns
        -------
        str
            ``"your cell starting with 'def f(x):'"`` for the last cell that defines one of them.
        """
        try:
            names = {n.id for n in ast.walk(ast.parse(target, mode="eval")) if isinstance(n, ast.Name)}
        except SyntaxError:
            names = {target}
        found = ""
        for i, cell in enumerate(self.cells):
            if names & _defined_names(cell_source(cell)):
                found = f"your cell starting with {_first_line(cell)!r}"
        return found

    def observe(self, kind: str, target: str, args: tuple, kwargs: dict, library: tuple, seconds: float | None):
        """Evaluate one observation in the kernel and return the decoded value.

        Parameters
        ----------
        kind : {"value", "call", "evaluate"}
            See :meth:`deadtime.grading.checks.Student.observe`.
        target : str
            A name, or an expression written by the check.
        args : tuple
            Arguments of a call (pickled by the grader, unpickled in the kernel).
        kwargs : dict
            Keyword arguments of a call.
        library : tuple of str
            Library functions out of reach during the call.
        seconds : float or None
            Time limit.

        Returns
        -------
        object

        Raises
        ------
        StudentError
            The student's code raised, a name is missing, or the kernel died.
        ObservationTimeout
            Past ``seconds``; the session was restarted.
        """
        from nbclient.exceptions import CellTimeoutError, DeadKernelError

        what = describe_call(target, args, kwargs) if kind == "call" else target
        if self.dead_reason or self._client is None:
            raise StudentError(what, "NotRun", self.dead_reason or "the notebook is not running")
        request = base64.b64encode(pickle.dumps((kind, target, tuple(args), dict(kwargs), tuple(library)))).decode()
        cell = nbformat.v4.new_code_cell(_OBSERVE_TEMPLATE.format(request=request, guard=GUARD_SOURCE,
                                                                  mime=OBSERVATION_MIME))
        self.observations.append(cell)
        self._client.nb.cells.append(cell)
        self._set_timeout(seconds)
        try:
            self._client.execute_cell(cell, len(self._client.nb.cells) - 1)
        except CellTimeoutError:
            self.restart()
            raise ObservationTimeout(what, seconds, self.where(target)) from None
        except DeadKernelError:
            self.restart()
            raise StudentError(what, "KernelDied", "the kernel died while running it (did the code end the "
                                                   "Python process, or use up the memory?)") from None
        answers = [o["data"][OBSERVATION_MIME] for o in cell.get("outputs", [])
                   if o.get("output_type") == "display_data" and OBSERVATION_MIME in o.get("data", {})]
        if len(answers) != 1:
            raise StudentError(what, "ObservationError",
                               f"the grader got {len(answers)} answers instead of one (was the display or the "
                               "output machinery changed?)")
        try:
            data = json.loads(answers[0]) if isinstance(answers[0], str) else answers[0]
            if not isinstance(data, dict):
                raise ValueError("not a dict")
            if "ok" in data:
                return decode(data["ok"])
            if "missing" in data:
                raise StudentError(target, "")
            return_type, text = str(data.get("raised", "Exception"))[:80], str(data.get("text", ""))[:300]
        except (ValueError, TypeError) as exc:
            raise StudentError(what, "ObservationError", f"the answer could not be read ({exc})") from None
        raise StudentError(what, return_type, text)


class RemoteStudent(Student):
    """A :class:`~deadtime.grading.checks.Student` whose observations run in a :class:`KernelSession`.

    The check's time limit counts the time spent in the kernel: each
    observation gets what is left of it.

    Parameters
    ----------
    session : KernelSession
        The student's (or the solution's) running notebook.
    library : sequence of str
        Library functions out of reach while the student's code runs.
    seconds : float or None
        The check's time limit.
    memo : dict, optional
        Cache of observations (the solution's answers are the same for every
        student of a run).

    Examples
    --------
    >>> issubclass(RemoteStudent, Student)
    True
    """

    def __init__(self, session: KernelSession, library=(), seconds: float | None = None, memo: dict | None = None):
        self.session, self.library, self.memo = session, tuple(library), memo
        self.limit = self.left = seconds

    def observe(self, kind: str, target: str, args: tuple = (), kwargs: dict | None = None):
        """Observe ``target`` in the kernel (see :meth:`deadtime.grading.checks.Student.observe`).

        Parameters
        ----------
        kind : {"value", "call", "evaluate"}
            What to observe.
        target : str
            A name or an expression.
        args : tuple, optional
            Arguments of a call.
        kwargs : dict, optional
            Keyword arguments of a call.

        Returns
        -------
        object
        """
        kwargs = dict(kwargs or {})
        key = None
        if self.memo is not None:
            key = pickle.dumps((kind, target, tuple(args), kwargs))
            if key in self.memo:
                ok, value = self.memo[key]
                if ok:
                    return copy.deepcopy(value)
                raise value
        what = describe_call(target, args, kwargs) if kind == "call" else target
        if self.left is not None and self.left <= 0:
            raise ObservationTimeout(what, self.limit, self.session.where(target))
        start = time.monotonic()
        try:
            value = self.session.observe(kind, target, args, kwargs, self.library, self.left)
        except StudentError as exc:
            if key is not None:
                self.memo[key] = (False, exc)
            raise
        finally:
            if self.left is not None:
                self.left -= time.monotonic() - start
        if key is not None:
            self.memo[key] = (True, copy.deepcopy(value))
        return value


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


def _short(msg: str) -> str:
    msg = " ".join(str(msg).split())
    return msg if len(msg) <= _MAX_MESSAGE else msg[: _MAX_MESSAGE - 3] + "..."


# The solutions' kernels of this process, one per source notebook, with their answers: started when a check
# first asks for a reference and kept for the whole run (the answers are the same for every student).
_SOLUTIONS: dict = {}


def close_solution_kernels() -> None:
    """Stop the kernels that run the solution notebooks (started by hidden checks that ask for references).

    Examples
    --------
    >>> close_solution_kernels()          # nothing running: nothing to do
    """
    while _SOLUTIONS:
        _, (session, _memo) = _SOLUTIONS.popitem()
        session.close()


def _solution_student(source_path: Path, source, plan: GradingPlan, *, kernel_name, sandbox, hide, memory, seconds):
    key = (str(source_path.resolve()), source_path.stat().st_mtime_ns)
    if key not in _SOLUTIONS:
        cells = [nbformat.v4.new_code_cell(cell_source(c)) for c in source.cells
                 if c.get("cell_type") == "code" and c.get("id") not in plan.check_cells
                 and TAG_SOLUTION_ONLY not in cell_tags(c)]
        session = KernelSession(cells, source_path, source_path.parent, None, kernel_name, sandbox, hide, memory)
        reason = session.start()
        if reason:
            session.dead_reason = f"the solution notebook could not run: {reason}"
        _SOLUTIONS[key] = (session, {})
        if len(_SOLUTIONS) == 1:
            import multiprocessing.util

            multiprocessing.util.Finalize(None, close_solution_kernels, exitpriority=10)   # worker processes
    session, memo = _SOLUTIONS[key]
    return RemoteStudent(session, (), seconds, memo)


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
    seed: int = 0,
    memory: int | None = DEFAULT_MEMORY,
) -> list[ScoreRow]:
    """Grade one submitted notebook against its source; return its CSV rows (the last is TOTAL).

    The submission's cells (not its check cells) run in a sandboxed kernel;
    then every check of the source, visible and hidden, runs in this
    process and observes that kernel (see :mod:`deadtime.grading.checks`).
    Nothing raises for a bad submission: a notebook that cannot be read or
    run gives a single ``TOTAL`` row with 0 points and the reason.  The
    submission is never modified.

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
        Time limit per cell of the student's notebook, in seconds, ``> 0``
        (rounded up to a whole second, the resolution of the kernel client);
        None: no limit.  Default 120.  A cell past the limit (or one that
        stops the kernel) is skipped and the notebook runs again from a
        fresh copy without it (up to three cells; then the notebook gets 0).
        Each check has its own limit, enforced the same way.
    kernel_name : str, optional, keyword-only
        Jupyter kernel to run; default ``"python3"``.
    executed_path : str or os.PathLike, optional, keyword-only
        Where to save the executed notebook with the grader's observation
        cells (to look at a surprising score); default None, not saved.
    sandbox : bool, optional, keyword-only
        Run the kernel inside bubblewrap (default True): the system is
        read-only, there is no network, the kernel and everything it starts
        live in their own PID namespace and die with the grading, and only
        the notebook's temporary copy can be written.  Raises
        :class:`SandboxUnavailable` where ``bwrap`` cannot run; False runs
        the kernel as the grader's user (see :data:`NO_SANDBOX_WARNING`).
    hide : sequence of path-like, optional, keyword-only
        Folders (or files) the sandboxed kernel must not see, e.g. the
        solutions and the other submissions; they appear empty inside.
    seed : int, optional, keyword-only
        The grading run's seed: the checks' ``rng`` draws from it.
    memory : int or None, optional, keyword-only
        Address-space limit of the kernel in bytes (default 6 GiB); beyond
        it the student's code gets ``MemoryError``.

    Returns
    -------
    list of ScoreRow
        One row per check of the source (in its order), then ``TOTAL``.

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
    if timeout is not None and not timeout > 0:
        raise ValueError(f"timeout must be a number of seconds > 0, or None for no limit; got {timeout!r}")
    try:
        source = read_notebook(source_path)
        plan = load_plan(source_path)
    except Exception as exc:  # noqa: BLE001
        return [ScoreRow(student, notebook, "TOTAL", 0, 0, False, _short(f"cannot read the source {source_path}: {exc}"))]

    def fatal(reason: str) -> list[ScoreRow]:
        return [ScoreRow(student, notebook, "TOTAL", 0, plan.max_points, False, _short(reason))]

    submission, problem = _read_submission(path, Path(base_dir) if base_dir is not None else None)
    if problem:
        return fatal(f"could not read the notebook: {problem}")
    if sandbox and not sandbox_available():
        raise SandboxUnavailable(
            "no sandbox: bubblewrap (bwrap, Debian package 'bubblewrap') is missing or cannot create "
            "namespaces here; install it, or pass --no-sandbox (sandbox=False) for trusted notebooks")
    hidden = [Path(h).resolve() for h in hide] + [Path(source_path).resolve().parent, *course_solutions()]
    session = KernelSession(student_cells(submission, plan), path, base_dir, timeout, kernel_name, sandbox,
                            hidden, memory)
    rows: list[ScoreRow] = []
    try:
        reason = session.start()
        if reason:
            _save_executed(session, executed_path)
            return fatal(reason)
        for planned in plan.checks:
            spec = planned.check
            limit = spec.timeout if spec.timeout is not None else timeout    # never without a limit
            remote = RemoteStudent(session, spec.library, limit)
            given = {"student": remote,
                     "rng": np.random.default_rng(seed_for(f"{Path(source_path).stem}/{spec.exercise}", seed))}
            if "solution" in spec.parameters:
                given["solution"] = _solution_student(
                    Path(source_path), source, plan, kernel_name=kernel_name, sandbox=sandbox, hide=hidden,
                    memory=memory, seconds=None if spec.timeout is None else 4 * spec.timeout + 60)
            kwargs = {p: given[p] for p in spec.parameters}
            result = evaluate(spec, lambda: spec.test(**kwargs))
            rows.append(ScoreRow(student, notebook, spec.exercise, result.points, result.max_points, result.passed,
                                 _short(result.message)))
        _save_executed(session, executed_path)
    finally:
        session.close()
    n_passed = sum(r.passed for r in rows)
    notes = [f"{n_passed} of {len(rows)} checks passed"]
    if session.skipped:
        cells = ", ".join(repr(_first_line(session.cells[i])) for i in session.skipped)
        notes.append(f"skipped after running past the {format_number(timeout)} s limit or stopping the kernel: "
                     f"the cell(s) starting with {cells}")
    if session.restarts:
        notes.append(f"the kernel was restarted {session.restarts} time(s) after a check ran too long or "
                     "stopped it")
    rows.append(ScoreRow(student, notebook, "TOTAL", sum(r.points for r in rows), sum(r.max_points for r in rows),
                         bool(rows) and n_passed == len(rows), _short("; ".join(notes))))
    return rows


def _save_executed(session: KernelSession, executed_path) -> None:
    if executed_path is None:
        return
    nb = nbformat.v4.new_notebook()
    cells = list(session.executed or session.cells)
    nb.cells = cells + [c for c in session.observations if not any(c is d for d in cells)]
    executed_path = Path(executed_path)
    executed_path.parent.mkdir(parents=True, exist_ok=True)
    nbformat.write(nb, os.fspath(executed_path))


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


def write_report(rows: list[ScoreRow], out: str | os.PathLike, *, seed: int | None = None) -> None:
    """Write ``rows`` as JSON: per student and notebook, the total and every check with its message.

    Written whole to a temporary file and then renamed, like :func:`write_csv`.

    Parameters
    ----------
    rows : list of ScoreRow
        The rows of :func:`grade_submissions`.
    out : str or os.PathLike
        The JSON file to write.
    seed : int, optional, keyword-only
        The run's seed, recorded under ``"_run"`` so that a grading can be
        repeated with the same inputs (``--seed``).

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
    if seed is not None:
        data["_run"] = {"seed": int(seed)}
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
    seed: int | None = None,
    memory: int | None = DEFAULT_MEMORY,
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
    seed : int, optional, keyword-only
        Seed of the checks' varying inputs, the same for every student of
        the run; default None: a new random seed, written in the report.
    memory : int or None, optional, keyword-only
        Address-space limit of each kernel, in bytes; default 6 GiB.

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
    if seed is None:
        import secrets

        seed = secrets.randbelow(2**32)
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
                          timeout=timeout, kernel_name=kernel_name, sandbox=sandbox, hide=hide, seed=seed,
                          memory=memory,
                          executed_path=(Path(executed) / student / notebook) if executed else None))
    if jobs == 1 or len(tasks) < 2:
        try:
            for task in tasks:
                if verbose:
                    print(f"grading {task['student']}/{task['notebook']}", file=sys.stderr, flush=True)
                rows.extend(_grade_task(task))
        finally:
            close_solution_kernels()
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
            write_report(rows, report, seed=seed)
    if verbose:
        _print_summary(rows)
        if out is not None:
            print(f"wrote {out} ({len(rows)} rows)")
    return rows
