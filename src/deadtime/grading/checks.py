"""Automatic checks that run inside the exercise notebooks.

A check is a named, weighted test of the student's work::

    from deadtime import grading

    grading.check(
        "ex1-phase", points=2, timeout=10,
        test=lambda: grading.expect_close(phase_lag, 57.2958, rtol=1e-3, name="phase_lag"),
    )

    def _t():
        r = my_function(1.0)
        grading.expect_type(r, float, name="my_function(1.0)")
        assert abs(r - 2.0) < 1e-6, f"my_function(1.0) returned {r:.4g}, expected 2"

    grading.check("ex2-function", points=3, test=_t, hint="look at the sign of the delay")
    grading.summary()

Output (deterministic text, so that nbval can compare it -- no timings, no
memory addresses, no tracebacks)::

    [ex1-phase] passed: 2/2 points
    [ex2-function] 0/3 points: raised NameError: name 'my_function' is not defined Hint: look at the sign of the delay
    Total: 2/5 points
      [ex2-function] 0/3 points: raised NameError: name 'my_function' is not defined Hint: look at the sign of the delay

Rules
-----
* :func:`check` calls ``test()``.  Returning (whatever the value) means the
  check passed: all ``points`` are awarded (there is no partial credit inside a
  check; split an exercise into several checks instead).
* ``AssertionError`` -> the message is the assertion's text (for a bare
  ``assert`` without text: ``assertion failed: <the assert line>``).  Any other
  exception, also one raised by the student's code (``NameError``,
  ``TypeError``, ``NotImplementedError``, ``SystemExit``...) gives
  ``raised <Type>: <message>``.  A test that runs longer than ``timeout``
  seconds gives ``timed out after <timeout> s (an infinite loop, or a
  simulation that is too long?)``.
* :func:`check` never raises (except ``KeyboardInterrupt``, so that the
  Jupyter "interrupt" button keeps working) and never prints a traceback.  It
  returns a :class:`CheckResult`, which displays as nothing in Jupyter (the
  printed line already says everything), so a check may be the last line of a
  cell.
* Timeouts use ``SIGALRM`` (``signal.setitimer``) when called on the main
  thread of a POSIX process -- which is where Jupyter kernels run cells; the
  previous handler and timer are restored afterwards.  Otherwise the test runs
  in a daemon thread that is abandoned after ``timeout`` seconds (it cannot be
  killed; it keeps running in the background).  Long computations inside a
  single C call (a huge ``numpy`` operation) are only interrupted when they
  return to Python.
* Every result goes into a process-wide registry, keyed by exercise name:
  re-running a check with the same name replaces the earlier result (and
  keeps its position).  :func:`results` returns them in order, :func:`summary`
  prints the total, :func:`reset` empties the registry.  The grader
  (:mod:`deadtime.grading.grade`) reads :func:`results` at the end of the
  executed notebook.

The ``expect_*`` helpers raise ``AssertionError`` with messages written for
students: :func:`expect_close` (one number), :func:`expect_array` (shape and
values) and :func:`expect_type`.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import signal
import threading
import time
import traceback
from typing import Any, Callable

import numpy as np

__all__ = [
    "CheckResult",
    "check",
    "expect_close",
    "expect_type",
    "expect_array",
    "results",
    "summary",
    "reset",
]

#: Interval (seconds) at which the SIGALRM timer re-fires after the timeout, in
#: case the student's code swallowed the first interruption (``except:``).
_REFIRE_INTERVAL = 0.1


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
    """Outcome of one :func:`check`.

    A frozen dataclass: :func:`check` creates one per call, records it in the
    registry (see :func:`results`) and returns it.  Each parameter below is
    also a read-only attribute of the same name.  The grader receives the
    results as :meth:`to_dict` dicts.

    Parameters
    ----------
    exercise : str
        The name given to :func:`check` (e.g. ``"ex1-phase"``).
    points : int or float
        Points obtained: ``max_points`` if passed, else 0.
    max_points : int or float
        The ``points`` argument of :func:`check`.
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
        """The line printed by :func:`check`, e.g. ``[ex1] passed: 2/2 points``.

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

        This is what the grading notebook prints (as JSON) for the grader to
        read back.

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
        # The line was already printed by check(); showing the return value
        # again as ``Out[..]`` would only add noise to the notebook.
        return None


_registry: dict[str, CheckResult] = {}
_registry_lock = threading.Lock()


def _record(result: CheckResult) -> None:
    with _registry_lock:
        _registry[result.exercise] = result


def results() -> list[CheckResult]:
    """All recorded results, in the order in which the exercises were first checked.

    Re-running a check with the same exercise name replaces its result but
    keeps its position.  The grader reads this list at the end of the
    executed notebook.

    Returns
    -------
    list of CheckResult
        A copy: changing the list does not change the registry.

    Examples
    --------
    >>> from deadtime.grading.checks import check, reset, results
    >>> reset()
    >>> _ = check("ex1", 1, test=lambda: 1 / 0)
    [ex1] 0/1 points: raised ZeroDivisionError: division by zero
    >>> _ = check("ex2", 1, test=lambda: None)
    [ex2] passed: 1/1 points
    >>> _ = check("ex1", 1, test=lambda: None)   # fixed: replaces the first result
    [ex1] passed: 1/1 points
    >>> [(r.exercise, r.passed) for r in results()]
    [('ex1', True), ('ex2', True)]
    >>> reset()
    """
    with _registry_lock:
        return list(_registry.values())


def reset() -> None:
    """Forget all recorded results.

    Results are kept in one process-wide registry, so a notebook run twice
    in the same kernel, or tests calling :func:`check`, should start (and
    end) with ``reset()``.

    Examples
    --------
    >>> from deadtime.grading.checks import check, reset, results
    >>> reset()
    >>> _ = check("ex1", 1, test=lambda: None)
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

    The lines for failed checks are the same as the ones :func:`check`
    printed, indented by two spaces.  The totals are over all results
    recorded so far (see :func:`results`); this is only feedback for the
    student, the grader recomputes the points from the source notebook.

    Examples
    --------
    >>> from deadtime.grading.checks import check, expect_close, reset, summary
    >>> reset()
    >>> _ = check("ex1-phase", 2, test=lambda: expect_close(57.3, 57.2958, rtol=1e-3))
    [ex1-phase] passed: 2/2 points
    >>> _ = check("ex2-gain", 3, test=lambda: expect_close(None, 0.5, name="K"), hint="K = y_inf / u")
    [ex2-gain] 0/3 points: `K` is still None: replace None with your answer Hint: K = y_inf / u
    >>> summary()
    Total: 2/5 points
      [ex2-gain] 0/3 points: `K` is still None: replace None with your answer Hint: K = y_inf / u
    >>> reset()
    """
    res = results()
    got = sum(r.points for r in res)
    total = sum(r.max_points for r in res)
    lines = [f"Total: {format_number(got)}/{format_number(total)} points"]
    lines += ["  " + r.line() for r in res if not r.passed]
    print("\n".join(lines), flush=True)


# --------------------------------------------------------------------------
# running a test with a time limit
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


def check(
    exercise: str,
    points: float,
    test: Callable[[], Any],
    timeout: float | None = 30,
    hint: str | None = None,
) -> CheckResult:
    """Run ``test()`` and award ``points`` for exercise ``exercise`` if it does not raise.

    Prints exactly one line, ``[ex] passed: 2/2 points`` or
    ``[ex] 0/2 points: <message>[ Hint: <hint>]``.  Never raises, except
    ``KeyboardInterrupt``.  An ``AssertionError`` gives its own text as the
    message; any other exception (also one from the student's code, e.g. a
    ``NameError`` for a variable not defined yet) gives
    ``raised <Type>: <message>``; a test running longer than ``timeout``
    gives ``timed out after <timeout> s (...)``.  All or nothing: there is
    no partial credit inside one check.

    Parameters
    ----------
    exercise : str
        Name of the check, unique within the notebook (``"ex1-phase"``).  The
        grader matches results by this name.
    points : int or float
        Points awarded when the test passes.
    test : callable
        Called without arguments.  It should raise ``AssertionError`` (with a
        helpful message; see :func:`expect_close` & co.) when the work is wrong.
    timeout : float, optional
        Seconds after which the test is abandoned and the check fails
        (``None`` or ``<= 0``: no limit).  Default 30.
    hint : str, optional
        Appended to the message when the check fails: ``... Hint: <hint>``.

    Returns
    -------
    CheckResult
        Also recorded in the registry (see :func:`results`).  In Jupyter it
        displays as nothing, so a check may be the last line of a cell.

    See Also
    --------
    expect_close, expect_array, expect_type : tests with messages for students.
    summary : print the total.

    Examples
    --------
    >>> from deadtime.grading.checks import check, expect_close, reset
    >>> reset()
    >>> phase_lag = 57.2958
    >>> r = check("ex1-phase", points=2,
    ...           test=lambda: expect_close(phase_lag, 57.2958, rtol=1e-3, name="phase_lag"))
    [ex1-phase] passed: 2/2 points
    >>> r.passed, r.points
    (True, 2)

    An error in the student's code is reported, not raised:

    >>> r = check("ex2-function", 3, test=lambda: my_function(1.0), hint="define my_function first")
    [ex2-function] 0/3 points: raised NameError: name 'my_function' is not defined Hint: define my_function first

    A test that takes too long is abandoned after ``timeout`` seconds:

    >>> import time
    >>> r = check("ex3-loop", 1, test=lambda: time.sleep(10), timeout=0.1)
    [ex3-loop] 0/1 points: timed out after 0.1 s (an infinite loop, or a simulation that is too long?)
    >>> reset()
    """
    exercise = str(exercise)
    try:
        max_points: float = float(points)
        if not math.isfinite(max_points) or max_points < 0:
            raise ValueError
        if max_points.is_integer():
            max_points = int(max_points)
    except (TypeError, ValueError):
        result = CheckResult(
            exercise, 0, 0, False, f"check() needs a non-negative number of points, got {points!r}"
        )
        _record(result)
        print(result.line(), flush=True)
        return result

    message = ""
    try:
        if timeout is None or timeout <= 0:
            test()
            outcome = None
        elif _can_use_alarm():
            outcome = _run_with_alarm(test, float(timeout))
        else:
            outcome = _run_in_thread(test, float(timeout))
        if outcome is _TIMED_OUT:
            message = (
                f"timed out after {format_number(timeout)} s "
                "(an infinite loop, or a simulation that is too long?)"
            )
    except KeyboardInterrupt:
        raise
    except AssertionError as exc:
        message = _assertion_message(exc)
    except _CheckTimeout:  # pragma: no cover - defensive, handled in _run_with_alarm
        message = f"timed out after {format_number(timeout)} s (an infinite loop, or a simulation that is too long?)"
    except BaseException as exc:  # noqa: BLE001 - a check must never raise
        message = _exception_message(exc)

    passed = not message
    if not passed:
        if hint:
            message = f"{message} Hint: {hint}"
    result = CheckResult(exercise, max_points if passed else 0, max_points, passed, message)
    _record(result)
    try:
        print(result.line(), flush=True)
    except Exception:  # noqa: BLE001 - e.g. a student replaced sys.stdout by something broken
        pass
    return result


# --------------------------------------------------------------------------
# expectations
# --------------------------------------------------------------------------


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
    return type(value).__name__


def _still_none(name: str) -> AssertionError:
    if name.endswith(")"):  # a call: the function still has its stub body
        return AssertionError(f"`{name}` returned None: write the function's body (it still returns None)")
    return AssertionError(f"`{name}` is still None: replace None with your answer")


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
            raise AssertionError(
                f"`{name}` should be a single number, got {_describe(value)}"
                + (" (use float(...) or index it)" if value.size == 1 else "")
            )
    if _is_bool(value):
        raise AssertionError(f"`{name}` should be a number, got bool")
    if isinstance(value, numbers.Real):
        return float(value)
    if isinstance(value, numbers.Complex):
        if allow_complex:
            return complex(value)
        raise AssertionError(f"`{name}` should be a real number, got complex ({value})")
    raise AssertionError(f"`{name}` should be a number, got {_describe(value)}")


def expect_close(value: Any, expected: Any, rtol: float = 1e-6, atol: float = 0.0, name: str = "value") -> Any:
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
    AssertionError: `phase_lag` = 12.3 but the expected value is about 57.3 (relative error 79 %)
    >>> expect_close(0.0012, 0.0, atol=1e-3, name="offset")
    Traceback (most recent call last):
        ...
    AssertionError: `offset` = 0.0012 but the expected value is about 0 (absolute error 0.0012)
    >>> expect_close(None, 2.0, name="gain(1.0)")
    Traceback (most recent call last):
        ...
    AssertionError: `gain(1.0)` returned None: write the function's body (it still returns None)
    """
    if np.ndim(expected) != 0:
        return expect_array(value, expected, rtol=rtol, atol=atol, name=name)
    exp = expected.item() if isinstance(expected, np.ndarray) else expected
    exp = complex(exp) if isinstance(exp, complex) or np.iscomplexobj(exp) else float(exp)
    v = _as_scalar(value, name, allow_complex=isinstance(exp, complex))
    if isinstance(v, float) and math.isnan(v):
        if isinstance(exp, float) and math.isnan(exp):
            return value
        raise AssertionError(f"`{name}` is nan (not a number) but the expected value is about {format(exp, '.4g')}")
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
    raise AssertionError(msg)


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


def expect_type(value: Any, types: type | tuple[type, ...], name: str = "value") -> Any:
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
    AssertionError: `r` should be a number, got str
    >>> expect_type((1, 2), (np.ndarray, list), name="P")
    Traceback (most recent call last):
        ...
    AssertionError: `P` should be a numpy array or a list, got tuple
    """
    tup = types if isinstance(types, tuple) else (types,)
    if any(_matches_type(value, t) for t in tup):
        return value
    if value is None:
        raise _still_none(name)
    words = [_type_word(t) for t in tup]
    wanted = words[0] if len(words) == 1 else ", ".join(words[:-1]) + " or " + words[-1]
    raise AssertionError(f"`{name}` should be {wanted}, got {_describe(value)}")


def _fmt_index(idx: tuple[int, ...]) -> str:
    return "[" + ", ".join(str(int(i)) for i in idx) + "]"


def expect_array(value: Any, expected: Any, rtol: float = 1e-6, atol: float = 0.0, name: str = "value") -> Any:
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
    AssertionError: `y` should have shape (3,), got shape (4,)
    >>> expect_array([[1, 2, 3]], [[1], [2], [3]], name="G")
    Traceback (most recent call last):
        ...
    AssertionError: `G` should have shape (3, 1), got shape (1, 3) (transposed?)
    >>> expect_array([0.0, 1.0, 2.0, 1.5, 9.0], [0, 1, 2, 2, 4], name="y")
    Traceback (most recent call last):
        ...
    AssertionError: `y` differs from the expected values at 2 of 5 positions; first at index [3]: 1.5 instead of about 2
    """
    if value is None:
        raise _still_none(name)
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError) as exc:  # e.g. ragged nested lists
        raise AssertionError(f"`{name}` should be an array of numbers, got {_describe(value)} ({exc})") from None
    if arr.dtype.kind not in "biufc":
        raise AssertionError(f"`{name}` should be an array of numbers, got {_describe(value)}")
    exp = np.asarray(expected)
    if arr.shape != exp.shape:
        msg = f"`{name}` should have shape {exp.shape}, got shape {arr.shape}"
        if arr.ndim > 1 and arr.shape == exp.shape[::-1]:
            msg += " (transposed?)"
        elif arr.size == exp.size and arr.size > 1:
            msg += " (same number of elements: reshape or flatten it?)"
        raise AssertionError(msg)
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
    raise AssertionError(
        f"`{name}` differs from the expected values at {len(bad)} of {exp.size} positions"
        f"{where}: {sv} instead of about {se}"
    )

