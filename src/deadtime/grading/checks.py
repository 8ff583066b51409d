"""Checks of the graded exercises: tests that see the student's work only through observations.

A check is a test function decorated with :func:`check`.  It never reads the
student's namespace directly: it asks a :class:`Student` for what it needs
(the value of a variable, what a function returns on the check's inputs, an
expression evaluated in the student's kernel), gets back plain data (see
:mod:`deadtime.grading.observe`) and compares it with its own references::

    from deadtime import grading

    @grading.check("ex1-zoh", points=2, library=["deadtime.c2d"],
                   hint="a1 is minus the pole e^(-Ts/tau)")
    def _(student):
        b0, a1, d = grading.expect_tuple(student.call("zoh_fopdt", 18.7, 13.7, 8.0, 1.0), ("b0", "a1", "d"),
                                         name="zoh_fopdt(18.7, 13.7, 8, 1)")
        grading.expect_type(d, int, name="d")
        grading.expect_close(a1, -np.exp(-1 / 13.7), rtol=1e-9, name="a1")

The test may take any of three parameters, by name:

``student``
    a :class:`Student`: :meth:`Student.value`, :meth:`Student.call`,
    :meth:`Student.function`, :meth:`Student.evaluate`.
``rng``
    a :class:`numpy.random.Generator` for inputs that vary.  The grader seeds
    it per grading run, so hard-coded answers fail; in a notebook it is seeded
    from the check's name, so the output is the same on every run.
``solution``
    a :class:`Student` for the instructor's solution (hidden checks only):
    the grader runs the solution notebook in a kernel of its own and caches
    its answers for the whole run.

Where a check runs
------------------
* In the **solution notebook** (and its CI run), the decorator runs the check
  at once against the notebook itself and prints one line.
* In the **student version** the check cell is only ``grading.run("ex1-zoh")``:
  the visible checks live in ``checks/<notebook>.py`` next to the notebook
  (written by ``deadtime-exercises generate``), so the cell shows no
  reference values.  :func:`run` loads that file and runs the check against
  the student's notebook, for feedback.
* The **grader** (:mod:`deadtime.grading.grade`) runs every check, hidden ones
  too, in its own process: the student's kernel only answers observation
  requests, so it never holds a reference value or a comparison and cannot
  change a score.  The grader also enforces each check's ``timeout`` from
  outside the kernel.

Messages and points
-------------------
All or nothing: a test that returns passes (all ``points``), one that raises
fails (0 points) with a message:

* an ``AssertionError`` gives its text, e.g. from the ``expect_*`` helpers:
  :func:`expect_close`, :func:`expect_array` and :func:`expect_type` judge
  values; :func:`expect_tuple` (several results of a function),
  :func:`expect_shape` and :func:`expect_coefficients` judge the form of an
  answer before the check compares it;
* the student's code raising gives ``zoh_fopdt(18.7, 13.7, 8, 1) raised
  ValueError: ...``; a name that is not defined says so;
* a test past ``timeout`` seconds gives ``timed out after 10 s in ...``.

The check's ``hint`` is added to failures about the *value* (a wrong
number, a failed assertion), not to failures about the *form* of the answer
(``None``, a wrong type or shape, an undefined name, an exception), which
carry their own advice; an ``expect_*`` call's own ``hint=`` replaces it.
:func:`check` never raises (except ``KeyboardInterrupt``) and never prints a
traceback.  Results go into a process-wide registry (:func:`results`,
:func:`summary`, :func:`reset`); re-running a check replaces its result.
"""

from __future__ import annotations

import ast
import contextlib
import dataclasses
import functools
import inspect
import math
import numbers
import pickle
import signal
import threading
import time
import traceback
import zlib
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .guard import out_of_reach, resolve
from .observe import Opaque, decode, encode
from .observe import evaluate as evaluate_expression

__all__ = [
    "CheckResult",
    "Check",
    "check",
    "run",
    "Student",
    "LocalStudent",
    "StudentError",
    "ObservationTimeout",
    "ExpectationFailed",
    "expect_close",
    "expect_type",
    "expect_array",
    "expect_shape",
    "expect_tuple",
    "expect_coefficients",
    "results",
    "summary",
    "reset",
]

#: Interval (seconds) at which the SIGALRM timer re-fires after the timeout, in
#: case the student's code swallowed the first interruption (``except:``).
_REFIRE_INTERVAL = 0.1
#: The test parameters a check may ask for.
TEST_PARAMETERS = ("student", "rng", "solution")


# --------------------------------------------------------------------------
# results and registry
# --------------------------------------------------------------------------


def format_number(x: Any) -> str:
    """Format a number of points or seconds: ``2``, ``0.5``, ``1.25``."""
    try:
        f = float(x)
    except (TypeError, ValueError):
        return str(x)
    if math.isfinite(f) and f.is_integer():
        return str(int(f))
    return f"{f:g}"


@dataclasses.dataclass(frozen=True)
class CheckResult:
    """Outcome of one check.

    A frozen dataclass: running a check creates one, records it in the
    registry (see :func:`results`) and returns it.  Each parameter below is
    also a read-only attribute of the same name.

    Parameters
    ----------
    exercise : str
        The check's name (e.g. ``"ex1-phase"``).
    points : int or float
        Points obtained: ``max_points`` if passed, else 0.
    max_points : int or float
        The check's ``points``.
    passed : bool
        Whether the test returned without raising.
    message : str, optional
        Empty when passed (the default), otherwise why it failed (including
        the hint).

    Examples
    --------
    >>> from deadtime.grading.checks import CheckResult
    >>> ok = CheckResult("ex1-phase", 2, 2, True)
    >>> ok.line()
    '[ex1-phase] passed: 2/2 points'
    >>> bad = CheckResult("ex2", 0, 1.5, False, "`r` is still None: replace None with your answer")
    >>> print(bad)
    [ex2] 0/1.5 points: `r` is still None: replace None with your answer
    >>> bad.to_dict()["max_points"]
    1.5
    """

    exercise: str
    points: float
    max_points: float
    passed: bool
    message: str = ""

    def line(self) -> str:
        """The line printed for this result, e.g. ``[ex1] passed: 2/2 points``.

        A failed check gives ``[ex1] 0/2 points: <message>``.  Points are
        written as ``2`` or ``0.5`` (no trailing ``.0``).  ``str(result)``
        is the same line.

        Returns
        -------
        str
            One line, without a newline at the end.
        """
        if self.passed:
            return f"[{self.exercise}] passed: {format_number(self.points)}/{format_number(self.max_points)} points"
        return f"[{self.exercise}] {format_number(self.points)}/{format_number(self.max_points)} points: {self.message}"

    def to_dict(self) -> dict:
        """A JSON-serialisable dict with the five fields.

        Returns
        -------
        dict
            ``{"exercise": ..., "points": ..., "max_points": ...,
            "passed": ..., "message": ...}``.
        """
        return dataclasses.asdict(self)

    def __str__(self) -> str:
        return self.line()

    def _ipython_display_(self) -> None:
        # The line was already printed; showing the return value again as
        # ``Out[..]`` would only add noise to the notebook.
        return None


_registry: dict[str, CheckResult] = {}
_registry_lock = threading.Lock()


def _record(result: CheckResult) -> None:
    with _registry_lock:
        _registry[result.exercise] = result


def results() -> list[CheckResult]:
    """All recorded results, in the order in which the exercises were first checked.

    Re-running a check with the same exercise name replaces its result but
    keeps its position.

    Returns
    -------
    list of CheckResult
        A copy: changing the list does not change the registry.

    Examples
    --------
    >>> from deadtime.grading.checks import check, reset, results
    >>> reset()
    >>> @check("ex1", 1)
    ... def _():
    ...     1 / 0
    [ex1] 0/1 points: raised ZeroDivisionError: division by zero
    >>> @check("ex2", 1)
    ... def _():
    ...     pass
    [ex2] passed: 1/1 points
    >>> [(r.exercise, r.passed) for r in results()]
    [('ex1', False), ('ex2', True)]
    >>> reset()
    """
    with _registry_lock:
        return list(_registry.values())


def reset() -> None:
    """Forget all recorded results.

    Results are kept in one process-wide registry, so a notebook run twice
    in the same kernel, or tests running checks, should start (and end)
    with ``reset()``.

    Examples
    --------
    >>> from deadtime.grading.checks import check, reset, results
    >>> reset()
    >>> @check("ex1", 1)
    ... def _():
    ...     pass
    [ex1] passed: 1/1 points
    >>> len(results())
    1
    >>> reset()
    >>> results()
    []
    """
    with _registry_lock:
        _registry.clear()


def summary() -> None:
    """Print ``Total: X/Y points`` and one line per check that did not pass.

    The lines for failed checks are the ones the checks printed, indented by
    two spaces.  This is feedback for the student only: the grader runs the
    checks again itself, hidden ones too.

    Examples
    --------
    >>> from deadtime.grading.checks import check, expect_close, reset, summary
    >>> reset()
    >>> @check("ex1-phase", 2)
    ... def _():
    ...     expect_close(57.3, 57.2958, rtol=1e-3)
    [ex1-phase] passed: 2/2 points
    >>> @check("ex2-gain", 3, hint="K = y_inf / u")
    ... def _():
    ...     expect_close(None, 0.5, name="K")
    [ex2-gain] 0/3 points: `K` is still None: replace None with your answer
    >>> summary()
    Total: 2/5 points
      [ex2-gain] 0/3 points: `K` is still None: replace None with your answer
    >>> reset()
    """
    res = results()
    got = sum(r.points for r in res)
    total = sum(r.max_points for r in res)
    lines = [f"Total: {format_number(got)}/{format_number(total)} points"]
    lines += ["  " + r.line() for r in res if not r.passed]
    print("\n".join(lines), flush=True)


# --------------------------------------------------------------------------
# what a check sees of the student's work
# --------------------------------------------------------------------------


def describe_value(value: Any) -> str:
    """A short text for one argument in a message: ``0.5``, ``array of shape (40,)``, ``DelayedTF``."""
    if isinstance(value, (bool, np.bool_)) or value is None:
        return repr(value)
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        return format(float(value), ".4g")
    if isinstance(value, str):
        return repr(value) if len(value) <= 30 else repr(value[:27] + "...")
    if isinstance(value, np.ndarray):
        if value.size > 4:
            return f"array of shape {value.shape}"
        return " ".join(np.array2string(value, precision=4, separator=", ").split())   # one line, also for 2-D
    if isinstance(value, (tuple, list)) and len(value) <= 4:
        inner = ", ".join(describe_value(v) for v in value)
        return f"({inner}{',' if len(value) == 1 else ''})" if isinstance(value, tuple) else f"[{inner}]"
    if isinstance(value, (tuple, list)):
        return f"{type(value).__name__} of {len(value)}"
    text = str(value)
    return text if len(text) <= 40 else type(value).__name__


def describe_call(name: str, args=(), kwargs=None) -> str:
    """How a call of the student's function is written in messages: ``zoh_fopdt(18.7, 13.7, 8, 1)``."""
    parts = [describe_value(a) for a in args] + [f"{k}={describe_value(v)}" for k, v in (kwargs or {}).items()]
    return f"{name}({', '.join(parts)})"


class StudentError(Exception):
    """The student's code raised, or a name is missing, while a check observed it.

    Parameters
    ----------
    what : str
        What was observed, as the messages write it (``"zoh_fopdt(1, 2, 3, 0.1)"``).
    type_name : str
        The type of the exception in the student's code, or ``""`` for a name
        that is not defined.
    text : str
        Its message.

    Examples
    --------
    >>> print(StudentError("f(1)", "ValueError", "negative"))
    f(1) raised ValueError: negative
    >>> print(StudentError("f", "", ""))
    `f` is not defined: run the cell that defines it (and check its spelling)
    """

    def __init__(self, what: str, type_name: str, text: str = "") -> None:
        self.what, self.type_name, self.text = str(what), str(type_name), str(text)
        super().__init__(self.message())

    def message(self) -> str:
        """The message of a check failed by this error.

        Returns
        -------
        str
        """
        if not self.type_name:
            return f"`{self.what}` is not defined: run the cell that defines it (and check its spelling)"
        if self.type_name == "LibraryOutOfReach":
            return f"{self.what} used the library's answer: {self.text}"
        if self.type_name in ("KernelDied", "NotRun", "ObservationError"):
            verb = {"KernelDied": "stopped the kernel", "NotRun": "could not be run",
                    "ObservationError": "could not be observed"}[self.type_name]
            return f"{self.what} {verb}: {self.text}"
        return f"{self.what} raised {self.type_name}: {self.text}" if self.text else f"{self.what} raised {self.type_name}"


class ObservationTimeout(Exception):
    """An observation of the student's code ran past the check's time limit.

    Parameters
    ----------
    what : str
        What was observed (``"T0_for_Ms(ipdt(1, 1), 1.9)"``).
    seconds : float
        The check's time limit.
    where : str, optional
        The student's cell that holds the code, e.g.
        ``"cell 11, starting with 'def T0_for_Ms(plant, Ms_target):'"``.

    Examples
    --------
    >>> print(ObservationTimeout("f(1)", 10, "cell 3, starting with 'def f(x):'"))
    timed out after 10 s in f(1) (cell 3, starting with 'def f(x):'): an infinite loop, or a computation that is too long?
    """

    def __init__(self, what: str, seconds: float, where: str = "") -> None:
        self.what, self.seconds, self.where = str(what), seconds, str(where)
        super().__init__(self.message())

    def message(self) -> str:
        """The message of a check failed by this time-out.

        Returns
        -------
        str
        """
        where = f" ({self.where})" if self.where else ""
        inside = f" in {self.what}" if self.what else ""
        return (f"timed out after {format_number(self.seconds)} s{inside}{where}: an infinite loop, "
                "or a computation that is too long?")


class Student:
    """What a check sees of a notebook: observations, never the namespace itself.

    Subclasses implement :meth:`observe`; :class:`LocalStudent` observes a
    namespace in the same process, the grader's ``RemoteStudent`` a
    sandboxed kernel.  Every value comes back through
    :func:`deadtime.grading.observe.encode` / ``decode``, so a check sees
    tuples, lists, ``int``/``float``/``complex``, numeric numpy arrays,
    strings and :class:`~deadtime.grading.observe.Opaque` stand-ins for
    anything else.

    Examples
    --------
    >>> from deadtime.grading.checks import LocalStudent
    >>> s = LocalStudent({"double": lambda x: 2 * x, "gain": 3})
    >>> s.call("double", 1.5), s.value("gain")
    (3.0, 3)
    >>> f = s.function("double")
    >>> f(2)
    4
    """

    def observe(self, kind: str, target: str, args: tuple = (), kwargs: dict | None = None) -> Any:
        """Observe ``target``; the one method a subclass implements.

        Parameters
        ----------
        kind : {"value", "call", "evaluate"}
            The value of the variable ``target``; the result of calling the
            function ``target`` with ``args`` and ``kwargs``; or the value of
            the expression ``target``.
        target : str
            A name, or (``"evaluate"``) an expression written by the check.
        args : tuple, optional
            Positional arguments of the call.
        kwargs : dict, optional
            Keyword arguments of the call.

        Returns
        -------
        object
            The decoded value.

        Raises
        ------
        StudentError
            If the student's code raised, or the name is not defined.
        ObservationTimeout
            If the grader stopped the observation at the check's time limit.
        """
        raise NotImplementedError

    def value(self, name: str) -> Any:
        """The value of the student's variable ``name``.

        Parameters
        ----------
        name : str
            The variable.

        Returns
        -------
        object
            Its decoded value.
        """
        return self.observe("value", name)

    def call(self, name: str, *args: Any, **kwargs: Any) -> Any:
        """What the student's function ``name`` returns for ``args`` and ``kwargs``.

        Parameters
        ----------
        name : str
            The function.
        *args : object
            Positional arguments (any picklable value: they are built by the check).
        **kwargs : object
            Keyword arguments.

        Returns
        -------
        object
            The decoded return value.
        """
        return self.observe("call", name, args, kwargs)

    def function(self, name: str) -> Callable[..., Any]:
        """A callable that calls the student's function ``name`` (see :meth:`call`).

        Parameters
        ----------
        name : str
            The function.

        Returns
        -------
        callable
        """

        def proxy(*args, **kwargs):
            return self.call(name, *args, **kwargs)

        proxy.__name__ = name
        return proxy

    def evaluate(self, expression: str) -> Any:
        """The value of ``expression`` evaluated in the student's namespace.

        For answers that are objects (a controller, a simulation result):
        ask for the numbers derived from them, e.g.
        ``student.evaluate("run(pid_er_cm(9)).u_applied")``.  The expression is
        the check's text, never the student's.

        Parameters
        ----------
        expression : str
            A Python expression written by the check.

        Returns
        -------
        object
            Its decoded value.
        """
        return self.observe("evaluate", expression)


class LocalStudent(Student):
    """Observe a namespace in this process (a notebook's own globals).

    Used when a check runs inside a notebook: a solution notebook checking
    itself, or a student running the visible checks for feedback.  The
    values still make the round trip through encode/decode, so the check
    sees what the grader would see.

    Parameters
    ----------
    namespace : dict
        The notebook's globals.
    library : sequence of str, optional
        Library functions out of reach while the student's code runs (see
        :func:`deadtime.grading.guard.out_of_reach`).

    Examples
    --------
    >>> import numpy as np
    >>> from deadtime.grading.checks import LocalStudent, StudentError
    >>> s = LocalStudent({"np": np, "f": lambda x: np.sqrt(x)})
    >>> s.call("f", 4.0)
    2.0
    >>> s.evaluate("np.arange(3)")
    array([0, 1, 2])
    >>> try:
    ...     s.value("g")
    ... except StudentError as exc:
    ...     print(exc)
    `g` is not defined: run the cell that defines it (and check its spelling)
    """

    def __init__(self, namespace: dict, library=()) -> None:
        self.namespace = namespace
        self.library = tuple(library)

    def observe(self, kind: str, target: str, args: tuple = (), kwargs: dict | None = None) -> Any:
        """Observe ``target`` in the namespace (see :meth:`Student.observe`).

        Parameters
        ----------
        kind : {"value", "call", "evaluate"}
            What to observe.
        target : str
            A name or an expression.
        args : tuple, optional
            Positional arguments of a call.
        kwargs : dict, optional
            Keyword arguments of a call.

        Returns
        -------
        object
            The decoded value.
        """
        kwargs = dict(kwargs or {})
        if kind not in ("value", "call", "evaluate"):
            raise ValueError(f"kind must be 'value', 'call' or 'evaluate', got {kind!r}")
        what = describe_call(target, args, kwargs) if kind == "call" else target
        if kind in ("value", "call") and target not in self.namespace:
            raise StudentError(target, "")
        try:
            with out_of_reach(self.library if kind != "value" else ()):
                if kind == "value":
                    value = self.namespace[target]
                elif kind == "call":
                    # the student gets copies, as in the grader (where the arguments travel pickled): a
                    # function that changes its arguments in place cannot change the check's own data
                    args, kwargs = pickle.loads(pickle.dumps((tuple(args), kwargs)))
                    value = self.namespace[target](*args, **kwargs)
                else:
                    value = evaluate_expression(target, self.namespace)   # names, attributes, calls: never eval
                data = encode(value)
        except (KeyboardInterrupt, _CheckTimeout):
            raise
        except BaseException as exc:  # noqa: BLE001 - the student's code may raise anything, SystemExit too
            raise StudentError(what, type(exc).__name__, _first_line(exc)) from None
        return decode(data)


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0][:300] if text else ""


# --------------------------------------------------------------------------
# checks
# --------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Check:
    """A named, weighted test (what :func:`check` makes of a decorated function).

    Parameters
    ----------
    exercise : str
        The check's name, unique in the course (``"ex1-zoh"``).
    points : int or float
        Points for passing.
    test : callable
        The test; its parameters are some of ``student``, ``rng``,
        ``solution``.
    timeout : float or None, optional
        Seconds the whole test may take; None: no limit.  Default 30.
    hint : str or None, optional
        Added to failures about the answer's value (see the module docstring).
    library : tuple of str, optional
        Library functions out of reach while the student's code runs.

    Attributes
    ----------
    parameters : tuple of str
        The test's parameters, in order.

    Examples
    --------
    >>> from deadtime.grading.checks import Check
    >>> c = Check("ex1", 2, lambda student, rng: None)
    >>> c.parameters
    ('student', 'rng')
    """

    exercise: str
    points: float
    test: Callable[..., Any]
    timeout: float | None = 30
    hint: str | None = None
    library: tuple = ()

    @property
    def parameters(self) -> tuple:
        """The test's parameter names (a subset of ``student``, ``rng``, ``solution``)."""
        return tuple(inspect.signature(self.test).parameters)


_collectors: list[list] = []


@contextlib.contextmanager
def collecting():
    """Inside this block :func:`check` only collects the checks it defines; it runs none.

    The grader executes a solution notebook's check cells in its own process
    like this, and :func:`run` loads a ``checks/<notebook>.py`` file.

    Yields
    ------
    list of Check
        Filled as the checks are defined.

    Examples
    --------
    >>> from deadtime.grading.checks import check, collecting
    >>> with collecting() as found:
    ...     @check("ex1", 2)
    ...     def _(student):
    ...         pass
    >>> [(c.exercise, c.points) for c in found]
    [('ex1', 2)]
    """
    found: list = []
    _collectors.append(found)
    try:
        yield found
    finally:
        _collectors.remove(found)


def seed_for(exercise: str, run_seed: int | None = None) -> list[int]:
    """The seed of a check's ``rng``: from its name, and the grading run's seed if there is one."""
    key = zlib.crc32(str(exercise).encode())
    return [key] if run_seed is None else [int(run_seed), key]


def check(exercise: str, points: float, *, timeout: float | None = 30, hint: str | None = None, library=()):
    """Define a check: decorate its test (see the module docstring).

    In a notebook the check runs at once against the notebook's own globals
    and prints one line: ``[ex] passed: 2/2 points`` or ``[ex] 0/2 points:
    <message>``.  Inside :func:`collecting` (the grader, :func:`run`) it is
    only recorded.

    Parameters
    ----------
    exercise : str
        The check's name, unique in the course (``"ex1-zoh"``); the grader
        and the scores table know it by this name.
    points : int or float
        Points for passing, ``>= 0``.
    timeout : float or None, optional, keyword-only
        Seconds the test may take (``None``: no limit).  Default 30.  The
        grader counts the time spent in the student's code and enforces it
        from outside the student's kernel (``None`` there means the
        grader's ``--timeout``); in a notebook it times the whole test,
        the check's own computations included.
    hint : str or None, optional, keyword-only
        Added to failures about the value of the answer.
    library : sequence of str, optional, keyword-only
        Dotted paths of library functions or classes that the exercise asks
        the student to do without (``["deadtime.c2d"]``): they raise
        ``LibraryOutOfReach`` while the student's code runs.

    Returns
    -------
    callable
        The decorator; it returns the :class:`Check`.

    Raises
    ------
    ValueError
        For an empty name, negative points, a timeout that is not > 0 or a
        library path that names nothing; TypeError for a test whose
        parameters are not among ``student``, ``rng``, ``solution``.

    Examples
    --------
    >>> from deadtime import grading
    >>> grading.reset()
    >>> ns = {"zoh_gain": lambda K, a: K * (1 - a)}
    >>> @grading.check("ex1-gain", points=2, hint="b0 = K (1 - a)")
    ... def _(student):
    ...     b0 = student.call("zoh_gain", 2.0, 0.9)
    ...     grading.expect_close(b0, 0.2, rtol=1e-9, name="zoh_gain(2, 0.9)")
    [ex1-gain] 0/2 points: `zoh_gain` is not defined: run the cell that defines it (and check its spelling)

    (The doctest's namespace has no ``zoh_gain``; a notebook that defines it passes.)

    >>> grading.reset()
    """
    exercise = str(exercise)
    if not exercise.strip():
        raise ValueError("exercise must be a non-empty name, e.g. 'ex1-zoh'")
    try:
        max_points = float(points)
    except (TypeError, ValueError):
        raise ValueError(f"points must be a number >= 0, got {points!r}") from None
    if not math.isfinite(max_points) or max_points < 0:
        raise ValueError(f"points must be a number >= 0, got {points!r}")
    max_points = int(max_points) if max_points.is_integer() else max_points
    if timeout is not None and not (isinstance(timeout, numbers.Real) and timeout > 0 and math.isfinite(timeout)):
        raise ValueError(f"timeout must be a number of seconds > 0, or None; got {timeout!r}")
    if isinstance(library, str):
        library = [library]
    library = tuple(str(p) for p in library)
    for path in library:
        resolve(path)                    # a path that names nothing is the check's error, found here

    def decorator(test: Callable[..., Any]) -> Check:
        params = tuple(inspect.signature(test).parameters)
        unknown = [p for p in params if p not in TEST_PARAMETERS]
        if unknown:
            raise TypeError(f"the test of check {exercise!r} takes {', '.join(unknown)}: a test may only take "
                            "student, rng and solution")
        spec = Check(exercise, max_points, test, timeout, hint, library)
        if _collectors:
            _collectors[-1].append(spec)
            return spec
        run_local(spec, getattr(test, "__globals__", {}))
        return spec

    return decorator


def run_local(spec: Check, namespace: dict, *, solution_namespace: dict | None = None) -> CheckResult:
    """Run ``spec`` against ``namespace`` in this process; print, record and return its result.

    Parameters
    ----------
    spec : Check
        The check.
    namespace : dict
        The notebook's globals (the student's work).
    solution_namespace : dict, optional
        Where ``solution`` observes; default ``namespace`` (a solution
        notebook checking itself).

    Returns
    -------
    CheckResult
    """
    student = LocalStudent(namespace, spec.library)
    solution = LocalStudent(namespace if solution_namespace is None else solution_namespace)
    rng = np.random.default_rng(seed_for(spec.exercise))
    given = {"student": student, "rng": rng, "solution": solution}
    kwargs = {p: given[p] for p in spec.parameters}

    def call():
        spec.test(**kwargs)

    if spec.timeout is None:
        runner = None
    elif _can_use_alarm():
        runner = _run_with_alarm
    else:
        runner = _run_in_thread

    def timed():
        if runner is None:
            call()
        elif runner(call, float(spec.timeout)) is _TIMED_OUT:
            raise ObservationTimeout("", spec.timeout)

    result = evaluate(spec, timed)
    emit(result)
    return result


def evaluate(spec: Check, call: Callable[[], Any]) -> CheckResult:
    """Call ``call()`` (the check's test, with its arguments bound) and turn the outcome into a result.

    Never raises, except ``KeyboardInterrupt``.  See the module docstring
    for the messages and the hint rule.

    Parameters
    ----------
    spec : Check
        The check (its name, points and hint).
    call : callable
        Runs the test.

    Returns
    -------
    CheckResult
        Not recorded or printed (see :func:`emit`).
    """
    message = ""
    try:
        call()
    except KeyboardInterrupt:
        raise
    except ExpectationFailed as exc:
        message = exc.text
        own = exc.hint
        if own:
            message = f"{message} Hint: {own}"
        elif exc.kind == "value" and spec.hint:
            message = f"{message} Hint: {spec.hint}"
    except AssertionError as exc:
        message = _assertion_message(exc)
        if spec.hint:
            message = f"{message} Hint: {spec.hint}"
    except (StudentError, ObservationTimeout) as exc:
        message = exc.message()
    except _CheckTimeout:  # pragma: no cover - handled in _run_with_alarm
        message = ObservationTimeout("", spec.timeout).message()
    except BaseException as exc:  # noqa: BLE001 - a check must never raise
        message = _exception_message(exc)
    passed = not message
    return CheckResult(spec.exercise, spec.points if passed else 0, spec.points, passed, message)


def emit(result: CheckResult) -> None:
    """Record ``result`` in the registry and print its line."""
    _record(result)
    try:
        print(result.line(), flush=True)
    except Exception:  # noqa: BLE001 - e.g. a student replaced sys.stdout by something broken
        pass


def check_names(source: str) -> list[str]:
    """The names of the checks that ``source`` defines with literal ``@...check("name", ...)`` decorators."""
    try:
        tree = ast.parse(source)
    except SyntaxError:
        return []
    names = []
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            for dec in node.decorator_list:
                if (isinstance(dec, ast.Call) and dec.args and isinstance(dec.args[0], ast.Constant)
                        and isinstance(dec.args[0].value, str)
                        and (getattr(dec.func, "attr", None) == "check" or getattr(dec.func, "id", None) == "check")):
                    names.append(dec.args[0].value)
    return names


#: Folder, next to a student's notebook, that holds the visible checks.
CHECKS_FOLDER = "checks"


def run(exercise: str) -> CheckResult:
    """Run the visible check ``exercise`` against the calling notebook (the student version's check cells).

    The check is read from ``checks/*.py`` in the working directory (the
    notebook's folder), the file ``deadtime-exercises generate`` writes from
    the solution notebook.  Prints one line, like :func:`check`.

    Parameters
    ----------
    exercise : str
        The check's name.

    Returns
    -------
    CheckResult

    Examples
    --------
    Without a ``checks`` folder, the message says what is missing:

    >>> from deadtime import grading
    >>> grading.reset()
    >>> r = grading.run("ex9-nothing")                       # doctest: +ELLIPSIS
    [ex9-nothing] 0/0 points: no visible check named 'ex9-nothing' in checks/*.py ...
    >>> grading.reset()
    """
    frame = inspect.currentframe()
    caller = frame.f_back.f_globals if frame is not None and frame.f_back is not None else {}
    del frame
    exercise = str(exercise)
    folder = Path.cwd() / CHECKS_FOLDER
    for path in sorted(folder.glob("*.py")):
        try:
            source = path.read_text(encoding="utf-8")
        except OSError:
            continue
        if exercise not in check_names(source):
            continue
        namespace = dict(caller)
        namespace["__name__"] = f"deadtime_checks_{path.stem}"
        try:
            with collecting() as found:
                exec(compile(source, str(path), "exec"), namespace)  # noqa: S102 - the course's own checks
        except Exception as exc:  # noqa: BLE001
            result = CheckResult(exercise, 0, 0, False,
                                 f"the checks in {path.name} could not be loaded ({_exception_message(exc)}): "
                                 "run the notebook's cells from the top first")
            emit(result)
            return result
        for spec in found:
            if spec.exercise == exercise:
                return run_local(spec, caller)
    result = CheckResult(exercise, 0, 0, False,
                         f"no visible check named {exercise!r} in {CHECKS_FOLDER}/*.py next to this notebook "
                         f"(looked in {folder})")
    emit(result)
    return result


# --------------------------------------------------------------------------
# running a test with a time limit (inside a notebook)
# --------------------------------------------------------------------------


class _CheckTimeout(BaseException):
    """Raised by the SIGALRM handler (a BaseException so ``except Exception`` in student code does not swallow it)."""


_TIMED_OUT = object()


def _can_use_alarm() -> bool:
    return (
        hasattr(signal, "setitimer")
        and hasattr(signal, "SIGALRM")
        and threading.current_thread() is threading.main_thread()
    )


def _run_with_alarm(test: Callable[[], Any], timeout: float) -> Any:
    """Run ``test()``; return ``_TIMED_OUT`` if it took too long, else None. Exceptions propagate."""
    armed = [True]

    def handler(signum, frame):  # noqa: ARG001
        if armed[0]:
            raise _CheckTimeout()

    def disarm():
        armed[0] = False
        while True:  # a last alarm could fire right here; retry until the timer is off
            try:
                signal.setitimer(signal.ITIMER_REAL, 0)
                return
            except _CheckTimeout:
                continue

    old_handler = signal.signal(signal.SIGALRM, handler)
    start = time.monotonic()
    old_delay, old_interval = signal.setitimer(signal.ITIMER_REAL, timeout, _REFIRE_INTERVAL)
    try:
        try:
            try:
                test()
            finally:
                disarm()
        except _CheckTimeout:
            disarm()
            return _TIMED_OUT
        return None
    finally:
        signal.signal(signal.SIGALRM, old_handler)
        if old_delay > 0:  # someone else had a timer running: give it back what is left
            remaining = max(old_delay - (time.monotonic() - start), 1e-3)
            signal.setitimer(signal.ITIMER_REAL, remaining, old_interval)


def _run_in_thread(test: Callable[[], Any], timeout: float) -> Any:
    """Run ``test()`` in a daemon thread; return ``_TIMED_OUT`` if it is still running after ``timeout``."""
    box: dict[str, BaseException] = {}

    def runner():
        try:
            test()
        except BaseException as exc:  # noqa: BLE001 - re-raised in the caller's thread
            box["exc"] = exc

    worker = threading.Thread(target=runner, name="deadtime-check", daemon=True)
    worker.start()
    worker.join(timeout)
    if worker.is_alive():
        return _TIMED_OUT
    if "exc" in box:
        raise box["exc"]
    return None


def _assertion_message(exc: AssertionError) -> str:
    text = str(exc).strip()
    if text:
        return text
    frames = traceback.extract_tb(exc.__traceback__)
    line = frames[-1].line if frames else ""
    return f"assertion failed: {line}" if line else "assertion failed"


def _exception_message(exc: BaseException) -> str:
    text = str(exc).strip()
    name = type(exc).__name__
    return f"raised {name}: {text}" if text else f"raised {name}"


# --------------------------------------------------------------------------
# expectations
# --------------------------------------------------------------------------


class ExpectationFailed(AssertionError):
    """An ``expect_*`` helper found the answer wrong: the message, what kind of failure, and an optional hint.

    An ``AssertionError``, so a check fails with its text.  ``kind`` tells the
    check whether its own hint applies: only to ``"value"`` failures (a wrong
    number); ``"missing"`` (still None), ``"type"`` and ``"shape"`` failures
    carry their own advice.

    Parameters
    ----------
    text : str
        The message for the student.
    kind : {"value", "missing", "type", "shape"}, optional
        Default ``"value"``.
    hint : str or None, optional
        A hint for this failure only (the ``hint=`` of the ``expect_*``
        call); it replaces the check's hint.

    Examples
    --------
    >>> from deadtime.grading.checks import ExpectationFailed, expect_type
    >>> try:
    ...     expect_type(2.5, int, name="d", hint="d counts samples: round L/Ts")
    ... except ExpectationFailed as exc:
    ...     print(exc.kind, "|", exc.text, "|", exc.hint)
    type | `d` should be an integer, got float | d counts samples: round L/Ts
    """

    def __init__(self, text: str, kind: str = "value", hint: str | None = None) -> None:
        super().__init__(text)
        self.text, self.kind, self.hint = str(text), kind, hint


def _hinted(fn: Callable[..., Any]) -> Callable[..., Any]:
    """Give the ``hint=`` of an ``expect_*`` call to the failure it raises."""
    signature = inspect.signature(fn)

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except ExpectationFailed as exc:
            try:
                hint = signature.bind(*args, **kwargs).arguments.get("hint")
            except TypeError:
                hint = None
            if hint:
                exc.hint = str(hint)
            raise
    return wrapper



def _fmt_pair(value: Any, expected: Any) -> tuple[str, str]:
    """Format two numbers with enough significant digits to tell them apart (4 at least)."""
    for digits in range(4, 17):
        a, b = format(value, f".{digits}g"), format(expected, f".{digits}g")
        if a != b:
            return a, b
    return a, b


def _fmt_percent(rel: float) -> str:
    pct = rel * 100
    if pct >= 10:
        return f"{pct:.0f}"
    return f"{pct:.2g}"


def _describe(value: Any) -> str:
    """Short type description of ``value`` for messages: ``str``, ``ndarray of shape (3,)``."""
    if isinstance(value, np.ndarray):
        return f"ndarray of shape {value.shape}"
    if isinstance(value, Opaque):
        return value.type_name
    return type(value).__name__


def _still_none(name: str) -> ExpectationFailed:
    if name.endswith(")"):  # a call: the function still has its stub body
        return ExpectationFailed(f"`{name}` returned None: write the function's body (or does one of its "
                                 "branches end without a return?)", "missing")
    return ExpectationFailed(f"`{name}` is still None: replace None with your answer", "missing")


def _is_bool(value: Any) -> bool:
    return isinstance(value, (bool, np.bool_))


def _as_scalar(value: Any, name: str, allow_complex: bool) -> complex | float:
    """Return ``value`` as a Python float/complex, or raise an AssertionError for students."""
    if value is None:
        raise _still_none(name)
    if isinstance(value, np.ndarray):
        if value.shape == () and value.dtype.kind in "iufc":
            value = value.item()
        else:
            raise ExpectationFailed(
                f"`{name}` should be a single number, got {_describe(value)}"
                + (" (use float(...) or index it)" if value.size == 1 else "")
            , "type")
    if _is_bool(value):
        raise ExpectationFailed(f"`{name}` should be a number, got bool", "type")
    if isinstance(value, numbers.Real):
        return float(value)
    if isinstance(value, numbers.Complex):
        if allow_complex:
            return complex(value)
        raise ExpectationFailed(f"`{name}` should be a real number, got complex ({value})", "type")
    raise ExpectationFailed(f"`{name}` should be a number, got {_describe(value)}", "type")


@_hinted
def expect_close(value: Any, expected: Any, rtol: float = 1e-6, atol: float = 0.0, name: str = "value",
                 hint: str | None = None) -> Any:
    """Assert that the number ``value`` is close to ``expected``.

    Close means ``|value - expected| <= atol + rtol * |expected|`` (as
    :func:`numpy.isclose`).  If ``expected`` is an array (not a scalar), this
    is :func:`expect_array`.  Returns ``value``.  A 0-d array or numpy scalar
    counts as a number; a complex ``value`` is accepted only if ``expected``
    is complex.  ``nan`` is close only to ``nan``.

    Messages (``AssertionError``)::

        `phase_lag` is still None: replace None with your answer
        `phase_lag` should be a number, got str
        `phase_lag` = 12.3 but the expected value is about 57.3 (relative error 79 %)
        `offset` = 0.0012 but the expected value is about 0 (absolute error 0.0012)
        `phase_lag` is nan (not a number) but the expected value is about 57.3

    Parameters
    ----------
    value : number
        The student's answer.
    expected : number or array_like
        The reference value (an array switches to :func:`expect_array`).
    rtol : float, optional
        Relative tolerance, default ``1e-6``.
    atol : float, optional
        Absolute tolerance, default 0; needed when ``expected`` is 0, where
        the relative tolerance allows nothing.
    name : str, optional
        How ``value`` is called in the messages (the student's variable or
        call, e.g. ``"phase_lag"`` or ``"gain(2.0)"``).  Default ``"value"``.
        A name ending in ``)`` is taken as a call: ``None`` then means the
        function body is still missing.
    hint : str, optional
        A hint for this failure; it replaces the check's own hint.

    Returns
    -------
    object
        ``value``, unchanged.

    Raises
    ------
    AssertionError
        With one of the messages above, when ``value`` is not close enough
        or not a number.

    Examples
    --------
    >>> from deadtime.grading.checks import expect_close
    >>> expect_close(57.3, 57.2958, rtol=1e-3, name="phase_lag")
    57.3
    >>> expect_close(12.3, 57.2958, rtol=1e-3, name="phase_lag")
    Traceback (most recent call last):
        ...
    deadtime.grading.checks.ExpectationFailed: `phase_lag` = 12.3 but the expected value is about 57.3 (relative error 79 %)
    >>> expect_close(0.0012, 0.0, atol=1e-3, name="offset")
    Traceback (most recent call last):
        ...
    deadtime.grading.checks.ExpectationFailed: `offset` = 0.0012 but the expected value is about 0 (absolute error 0.0012)
    >>> expect_close(None, 2.0, name="gain(1.0)")
    Traceback (most recent call last):
        ...
    deadtime.grading.checks.ExpectationFailed: `gain(1.0)` returned None: write the function's body (or does one of its branches end without a return?)
    """
    if np.ndim(expected) != 0:
        return expect_array(value, expected, rtol=rtol, atol=atol, name=name)
    exp = expected.item() if isinstance(expected, np.ndarray) else expected
    exp = complex(exp) if isinstance(exp, complex) or np.iscomplexobj(exp) else float(exp)
    v = _as_scalar(value, name, allow_complex=isinstance(exp, complex))
    if isinstance(v, float) and math.isnan(v):
        if isinstance(exp, float) and math.isnan(exp):
            return value
        raise ExpectationFailed(f"`{name}` is nan (not a number) but the expected value is about {format(exp, '.4g')}")
    if v == exp:
        return value
    diff = abs(v - exp)
    if math.isfinite(diff) and diff <= atol + rtol * abs(exp):
        return value
    sv, se = _fmt_pair(v, exp)
    msg = f"`{name}` = {sv} but the expected value is about {se}"
    if math.isfinite(diff):
        if exp != 0:
            msg += f" (relative error {_fmt_percent(diff / abs(exp))} %)"
        else:
            msg += f" (absolute error {format(diff, '.2g')})"
    raise ExpectationFailed(msg)


_TYPE_WORDS = {
    float: "a number",
    int: "an integer",
    complex: "a (complex) number",
    bool: "True or False",
    str: "a string",
    list: "a list",
    tuple: "a tuple",
    dict: "a dict",
    set: "a set",
    np.ndarray: "a numpy array",
    type(None): "None",
}


def _type_word(t: type) -> str:
    if t in _TYPE_WORDS:
        return _TYPE_WORDS[t]
    tname = getattr(t, "__name__", str(t))
    return ("an " if tname[:1].lower() in "aeiou" else "a ") + tname


def _matches_type(value: Any, t: type) -> bool:
    if t is float:  # any real number is fine where a float is asked for
        return isinstance(value, numbers.Real) and not _is_bool(value)
    if t is int:
        return isinstance(value, numbers.Integral) and not _is_bool(value)
    if t is complex:
        return isinstance(value, numbers.Complex) and not _is_bool(value)
    if t is bool:
        return _is_bool(value)
    return isinstance(value, t)


@_hinted
def expect_type(value: Any, types: type | tuple[type, ...], name: str = "value", hint: str | None = None) -> Any:
    """Assert that ``value`` is of one of ``types``; return ``value``.

    Numbers are judged by meaning, not by Python class: where ``float`` is
    asked for, ``int``, ``float``, ``numpy.floating`` and ``numpy.integer``
    are accepted (``bool`` is not); ``int`` accepts ``numpy.integer``;
    ``bool`` accepts ``numpy.bool_``.  Other types use ``isinstance``.

    Messages::

        `r` is still None: replace None with your answer
        `r` should be a number, got str
        `P` should be a numpy array or a list, got tuple

    Parameters
    ----------
    value : object
        The student's answer.
    types : type or tuple of type
        The accepted type(s), as for :func:`isinstance` (with the rules for
        numbers above).
    name : str, optional
        How ``value`` is called in the messages.  Default ``"value"``.
    hint : str, optional
        A hint for this failure; it replaces the check's own hint.

    Returns
    -------
    object
        ``value``, unchanged.

    Raises
    ------
    AssertionError
        With one of the messages above, when ``value`` has none of the types.

    Examples
    --------
    >>> import numpy as np
    >>> from deadtime.grading.checks import expect_type
    >>> expect_type(2, float, name="r")          # an int is a fine number
    2
    >>> expect_type("2.0", float, name="r")
    Traceback (most recent call last):
        ...
    deadtime.grading.checks.ExpectationFailed: `r` should be a number, got str
    >>> expect_type((1, 2), (np.ndarray, list), name="P")
    Traceback (most recent call last):
        ...
    deadtime.grading.checks.ExpectationFailed: `P` should be a numpy array or a list, got tuple
    """
    tup = types if isinstance(types, tuple) else (types,)
    if any(_matches_type(value, t) for t in tup):
        return value
    if value is None:
        raise _still_none(name)
    words = [_type_word(t) for t in tup]
    wanted = words[0] if len(words) == 1 else ", ".join(words[:-1]) + " or " + words[-1]
    raise ExpectationFailed(f"`{name}` should be {wanted}, got {_describe(value)}", "type")


def _number_array(value: Any, name: str) -> np.ndarray:
    """``value`` as an array of numbers, or the failure that says why it is not one."""
    if value is None:
        raise _still_none(name)
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError) as exc:  # e.g. ragged nested lists
        raise ExpectationFailed(f"`{name}` should be an array of numbers, got {_describe(value)} ({exc})", "type") from None
    if arr.dtype.kind not in "biufc":
        raise ExpectationFailed(f"`{name}` should be an array of numbers, got {_describe(value)}", "type")
    return arr


def _shape_failed(name: str, arr: np.ndarray, shape: tuple[int, ...], what: str | None = None) -> ExpectationFailed:
    """The failure for an array ``arr`` that should have ``shape``, saying if it looks transposed or reshaped."""
    wanted = f"shape {shape}" + (f" ({what})" if what else "")
    msg = f"`{name}` should have {wanted}, got shape {arr.shape}"
    if arr.ndim > 1 and arr.shape == shape[::-1]:
        msg += " (transposed?)"
    elif arr.size == math.prod(shape) and arr.size > 1:
        msg += " (same number of elements: reshape or flatten it?)"
    return ExpectationFailed(msg, "shape")


def _fmt_index(idx: tuple[int, ...]) -> str:
    return "[" + ", ".join(str(int(i)) for i in idx) + "]"


@_hinted
def expect_array(value: Any, expected: Any, rtol: float = 1e-6, atol: float = 0.0, name: str = "value",
                 hint: str | None = None) -> Any:
    """Assert that ``value`` is an array (or list...) of the expected shape, close to ``expected``.

    Elementwise closeness as :func:`numpy.isclose` (NaN equals NaN).
    Returns ``value``.  Anything :func:`numpy.asarray` turns into an array of
    numbers (list, tuple, ndarray) is accepted.  A shape mismatch says
    whether the array looks transposed, or has the right number of elements
    in the wrong shape.

    Messages::

        `y` is still None: replace None with your answer
        `y` should be an array of numbers, got str
        `y` should have shape (5,), got shape (4,)
        `y` differs from the expected values at 2 of 5 positions; first at index [3]: 1.5 instead of about 2

    Parameters
    ----------
    value : array_like
        The student's answer.
    expected : array_like
        The reference values; ``value`` must have exactly its shape.
    rtol : float, optional
        Relative tolerance per element, default ``1e-6``.
    atol : float, optional
        Absolute tolerance per element, default 0 (set it when some expected
        values are 0).
    name : str, optional
        How ``value`` is called in the messages.  Default ``"value"``.
    hint : str, optional
        A hint for this failure; it replaces the check's own hint.

    Returns
    -------
    object
        ``value``, unchanged.

    Raises
    ------
    AssertionError
        With one of the messages above, when the shape or some values are
        wrong, or ``value`` is not an array of numbers.

    Examples
    --------
    >>> from deadtime.grading.checks import expect_array
    >>> expect_array([0.0, 1.0, 2.0], [0, 1, 2], name="y")
    [0.0, 1.0, 2.0]
    >>> expect_array([0.0, 1.0, 2.0, 3.0], [0, 1, 2], name="y")
    Traceback (most recent call last):
        ...
    deadtime.grading.checks.ExpectationFailed: `y` should have shape (3,), got shape (4,)
    >>> expect_array([[1, 2, 3]], [[1], [2], [3]], name="G")
    Traceback (most recent call last):
        ...
    deadtime.grading.checks.ExpectationFailed: `G` should have shape (3, 1), got shape (1, 3) (transposed?)
    >>> expect_array([0.0, 1.0, 2.0, 1.5, 9.0], [0, 1, 2, 2, 4], name="y")
    Traceback (most recent call last):
        ...
    deadtime.grading.checks.ExpectationFailed: `y` differs from the expected values at 2 of 5 positions; first at index [3]: 1.5 instead of about 2
    """
    arr = _number_array(value, name)
    exp = np.asarray(expected)
    if arr.shape != exp.shape:
        raise _shape_failed(name, arr, exp.shape)
    if exp.dtype.kind in "biufc" and arr.dtype.kind in "biufc":
        ok = np.isclose(arr, exp, rtol=rtol, atol=atol, equal_nan=True)
    else:
        ok = arr == exp
    ok = np.asarray(ok, dtype=bool)
    if ok.all():
        return value
    bad = np.argwhere(~ok)
    idx = tuple(bad[0])
    got_v, exp_v = arr[idx].item(), exp[idx].item()
    sv, se = _fmt_pair(got_v, exp_v)
    where = f"; first at index {_fmt_index(idx)}" if idx else ""
    raise ExpectationFailed(
        f"`{name}` differs from the expected values at {len(bad)} of {exp.size} positions"
        f"{where}: {sv} instead of about {se}"
    )



@_hinted
def expect_shape(value: Any, shape: int | tuple[int, ...], name: str = "value", what: str | None = None,
                 hint: str | None = None) -> np.ndarray:
    """Assert that ``value`` is an array (or list...) of numbers of the given shape; return it as an array.

    The form half of :func:`expect_array`, for an answer whose values the
    check then compares in its own way (a slice of it, one element, a
    property of the whole).  Its messages are those of :func:`expect_array`,
    with ``what`` saying what the shape means::

        `y_p` is still None: replace None with your answer
        `y_p` should be an array of numbers, got str
        `y_p` should have shape (121,) (one value per sample), got shape (120,)
        `y_p` should have shape (121,) (one value per sample), got float

    Parameters
    ----------
    value : array_like
        The student's answer: a numpy array, a list or a tuple of numbers.
    shape : int or tuple of int
        The shape it must have (an int ``n`` means ``(n,)``).
    name : str, optional
        How ``value`` is called in the messages.  Default ``"value"``.
    what : str, optional
        What the shape means, for the message (``"one value per sample"``).
    hint : str, optional
        A hint for this failure; it replaces the check's own hint.

    Returns
    -------
    numpy.ndarray
        ``numpy.asarray(value)``.

    Raises
    ------
    AssertionError
        With one of the messages above (an :class:`ExpectationFailed` of
        kind ``"missing"``, ``"type"`` or ``"shape"``).

    Examples
    --------
    >>> from deadtime.grading.checks import expect_shape
    >>> expect_shape([0.0, 0.5, 1.0], 3, name="y_p")
    array([0. , 0.5, 1. ])
    >>> expect_shape([0.0, 0.5], 3, name="y_p", what="one value per sample")
    Traceback (most recent call last):
        ...
    deadtime.grading.checks.ExpectationFailed: `y_p` should have shape (3,) (one value per sample), got shape (2,)
    >>> expect_shape(0.5, 3, name="y_p", what="one value per sample")
    Traceback (most recent call last):
        ...
    deadtime.grading.checks.ExpectationFailed: `y_p` should have shape (3,) (one value per sample), got float
    """
    shape = (int(shape),) if isinstance(shape, numbers.Integral) else tuple(int(n) for n in shape)
    arr = _number_array(value, name)
    if arr.shape == shape:
        return arr
    if not isinstance(value, (np.ndarray, list, tuple)):       # a single number where an array is wanted
        wanted = f"shape {shape}" + (f" ({what})" if what else "")
        raise ExpectationFailed(f"`{name}` should have {wanted}, got {_describe(value)}", "type")
    raise _shape_failed(name, arr, shape, what)


def _is_call(name: str) -> bool:
    return name.endswith(")")


def _function_of(name: str) -> str:
    return name.split("(", 1)[0].strip() or name


@_hinted
def expect_tuple(value: Any, parts: int | tuple[str, ...] | list[str], name: str = "value", *,
                 types: type | tuple[type, ...] = tuple, numbers: bool | tuple[str, ...] | list[str] = False,
                 hints: dict | None = None, hint: str | None = None) -> tuple:
    """Assert that ``value`` is a tuple of so many values (the results of a student's function); return them.

    For a function that returns several results, ``return b0, a1, d``.  The
    failures about the form of the answer come in this order, each with
    its own message (and, for a call with named parts, the hint ``return
    the 3 values as a tuple: return b0, a1, d``)::

        `zoh_fopdt(18.7, 13.7, 8, 1)` returned None: write the function's body (or does one of its branches end without a return?)
        `zoh_fopdt(18.7, 13.7, 8, 1)` returned (None, None, None): write the function's body (it still returns the stub)
        `zoh_fopdt(18.7, 13.7, 8, 1)` should be a tuple, got list
        `zoh_fopdt(18.7, 13.7, 8, 1)` should return 3 values (b0, a1, d), got 2
        `zoh_fopdt(18.7, 13.7, 8, 1)` returned None as a1
        the a1 that `zoh_fopdt(18.7, 13.7, 8, 1)` returned should be a number, got str

    The last two only for the parts listed in ``numbers``.  A ``name`` that
    does not end with ``)`` is a variable: ``should hold 3 values``, ``holds
    None as a1``.

    Parameters
    ----------
    value : object
        The student's answer.
    parts : int or sequence of str
        How many values it must hold, or their names (``("b0", "a1",
        "d")``): the messages then name them.
    name : str, optional
        How ``value`` is called in the messages; a name ending in ``)`` is a
        call.  Default ``"value"``.
    types : type or tuple of type, optional
        The accepted container types, as for :func:`expect_type`.  Default
        ``tuple``; ``(tuple, list)`` accepts a list too.
    numbers : bool or sequence of str, optional
        ``True``: every value must be a (real) number; a sequence of part
        names: those values only.  They are returned as ``float``.  Default
        ``False`` (the values are not looked at).
    hints : dict, optional
        A hint per part name, for the failures about that part.
    hint : str, optional
        A hint for every failure; it replaces the hints above and the check's.

    Returns
    -------
    tuple
        The values, with the ``numbers`` parts as ``float``.

    Raises
    ------
    AssertionError
        An :class:`ExpectationFailed` with one of the messages above: kind
        ``"missing"`` for a None, ``"type"`` for a wrong container or part,
        ``"shape"`` for a wrong count.  None of them gets the check's hint.

    Examples
    --------
    >>> from deadtime.grading.checks import ExpectationFailed, expect_tuple
    >>> expect_tuple((2, 0.5), ("wc", "DM"), name="p_control_margins(3, 2, 0.5)", numbers=True)
    (2.0, 0.5)
    >>> try:
    ...     expect_tuple((2.0,), ("wc", "DM"), name="p_control_margins(3, 2, 0.5)")
    ... except ExpectationFailed as exc:
    ...     print(exc.kind, "|", exc.text, "|", exc.hint)
    shape | `p_control_margins(3, 2, 0.5)` should return 2 values (wc, DM), got 1 | return the 2 values as a tuple: return wc, DM
    >>> expect_tuple((None, None), 2, name="p_control_margins(3, 2, 0.5)")
    Traceback (most recent call last):
        ...
    deadtime.grading.checks.ExpectationFailed: `p_control_margins(3, 2, 0.5)` returned (None, None): write the function's body (it still returns the stub)
    >>> expect_tuple((1.0, "x"), ("u", "e"), name="er_step(...)", numbers=["u", "e"], hints={"e": "e is a number"})
    Traceback (most recent call last):
        ...
    deadtime.grading.checks.ExpectationFailed: the e that `er_step(...)` returned should be a number, got str
    """
    if isinstance(parts, (int, np.integer)) and not _is_bool(parts):
        n, names = int(parts), None
    else:
        names = [str(p) for p in parts]
        n = len(names)
    if n < 1:
        raise ValueError(f"parts must be a count >= 1 or a non-empty sequence of names, got {parts!r}")
    labels = names or [f"value {i + 1}" for i in range(n)]
    if numbers is True:
        checked = list(range(n))
    elif numbers is False or numbers is None:
        checked = []
    else:
        wanted = [str(p) for p in numbers]
        unknown = [p for p in wanted if p not in labels]
        if unknown:
            raise ValueError(f"numbers names parts that are not in parts {labels}: {unknown}")
        checked = [labels.index(p) for p in wanted]
    hints = dict(hints or {})
    call = _is_call(name)
    form_hint = f"return the {n} values as a tuple: return {', '.join(names)}" if call and names else None
    what = f" ({', '.join(names)})" if names else ""

    if value is None:
        exc = _still_none(name)
        exc.hint = form_hint
        raise exc
    container = types if isinstance(types, tuple) else (types,)
    if isinstance(value, (tuple, list)) and value:
        looked_at = checked if checked and len(value) == n else range(len(value))
        if all(value[i] is None for i in looked_at):           # the stub's ``return None, None``
            shown = ", ".join("None" if v is None else "..." for v in value)
            shown = f"({shown},)" if len(value) == 1 else f"({shown})"
            text = (f"`{name}` returned {shown}: write the function's body (it still returns the stub)" if call else
                    f"`{name}` is {shown}: replace the Nones with your answer")
            raise ExpectationFailed(text, "missing", hint=form_hint)
    try:
        expect_type(value, container, name=name)
    except ExpectationFailed as exc:
        exc.hint = form_hint
        raise
    if len(value) != n:
        verb = "should return" if call else "should hold"
        raise ExpectationFailed(f"`{name}` {verb} {n} values{what}, got {len(value)}", "shape", hint=form_hint)
    out = list(value)
    for i in checked:
        v, part = value[i], labels[i]
        if v is None:
            where = f"`{name}` returned None as {part}" if call else f"`{name}` holds None as {part}"
            raise ExpectationFailed(where, "missing", hint=hints.get(part))
        if not _matches_type(v, float):
            where = f"the {part} that `{name}` returned" if call else f"{part} of `{name}`"
            raise ExpectationFailed(f"{where} should be a number, got {_describe(v)}", "type", hint=hints.get(part))
        out[i] = float(v)
    return tuple(out)


@_hinted
def expect_coefficients(value: Any, name: str = "value", *, order: str | None = "lowest power of z^-1 first",
                        real: bool = True, hint: str | None = None) -> np.ndarray:
    """Assert that ``value`` is one row of polynomial coefficients (a numerator, a denominator); return it.

    A numpy array, a list or a tuple of numbers, one-dimensional and not
    empty.  Messages (``order`` in the parentheses)::

        `num` is still None: replace None with your answer
        `num` should be a 1-d array of real coefficients (lowest power of z^-1 first), got float
        `num` should be a 1-d array of real coefficients (lowest power of z^-1 first), got shape (2, 3)
        `num` should be a 1-d array of real coefficients (lowest power of z^-1 first), got an empty array
        `num` should be a 1-d array of real coefficients (lowest power of z^-1 first), got complex values
        `num` should be a 1-d array of real coefficients (lowest power of z^-1 first), got list holding str

    Parameters
    ----------
    value : array_like
        The student's answer.
    name : str, optional
        How ``value`` is called in the messages.  Default ``"value"``.
    order : str or None, optional
        How the coefficients are ordered, for the messages.  Default
        ``"lowest power of z^-1 first"``; ``None`` says nothing.
    real : bool, optional
        Whether the coefficients must be real (default) or may be complex.
    hint : str, optional
        A hint for this failure; it replaces the check's own hint.

    Returns
    -------
    numpy.ndarray
        The coefficients, as ``float`` (``complex`` when ``real=False`` and
        some are complex).

    Raises
    ------
    AssertionError
        With one of the messages above (an :class:`ExpectationFailed` of
        kind ``"missing"`` or ``"type"``).

    Examples
    --------
    >>> from deadtime.grading.checks import expect_coefficients
    >>> expect_coefficients([1, -0.9], name="den")
    array([ 1. , -0.9])
    >>> expect_coefficients(([1.0, -1.0], [0.0]), name="A'")
    Traceback (most recent call last):
        ...
    deadtime.grading.checks.ExpectationFailed: `A'` should be a 1-d array of real coefficients (lowest power of z^-1 first), got tuple that numpy cannot make one row of numbers
    >>> expect_coefficients([[1.0, -1.0], [0.0, 1.0]], name="A'", order=None)
    Traceback (most recent call last):
        ...
    deadtime.grading.checks.ExpectationFailed: `A'` should be a 1-d array of real coefficients, got shape (2, 2)
    """
    if value is None:
        raise _still_none(name)
    wanted = f"`{name}` should be a 1-d array of {'real ' if real else ''}coefficients"
    wanted += f" ({order})" if order else ""

    def failed(got: str) -> ExpectationFailed:
        return ExpectationFailed(f"{wanted}, got {got}", "type")

    if not isinstance(value, (np.ndarray, list, tuple)):
        raise failed(_describe(value))
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError):                       # ragged: e.g. numpy's (quotient, remainder) pair
        raise failed(f"{_describe(value)} that numpy cannot make one row of numbers") from None
    if arr.dtype.kind not in "biufc":
        if arr.dtype.kind in "US":
            held = "str"
        elif arr.dtype.kind == "O":
            odd = [v for v in arr.flat if v is None or _is_bool(v) or not isinstance(v, numbers.Number)]
            held = "None" if odd and odd[0] is None else _describe(odd[0]) if odd else "objects"
        else:
            held = f"{arr.dtype} values"
        raise failed(f"{_describe(value)} holding {held}")
    if arr.ndim != 1:
        raise failed(f"shape {arr.shape}")
    if arr.size == 0:
        raise failed("an empty array")
    if arr.dtype.kind == "c":
        if real:
            raise failed("complex values")
        return arr.astype(complex)
    return arr.astype(float)
