"""Argument checks shared by the whole package.

Every public function of ``deadtime`` checks what it is given before it
computes anything, so that a wrong argument gives one clear message instead
of a NaN or a traceback from deep inside numpy. The checks live here, once;
each message names the parameter, repeats the value it got and states the
allowed range::

    >>> check_positive("T0", -1.0)
    Traceback (most recent call last):
        ...
    ValueError: T0 must be a finite number > 0, got -1.0

A value of the wrong *type* (a string, a bool, None where a number is
expected) raises :class:`ParameterTypeError`, which is both a
``TypeError`` and a ``ValueError``, so callers may catch either. Booleans
are refused as numbers on purpose: ``True`` is an ``int`` to Python, but a
gain of ``True`` is always a mistake.

This module is the bottom layer of the package: it imports nothing from
``deadtime``.
"""

from __future__ import annotations

import math
import numbers

__all__ = [
    "ParameterTypeError",
    "is_real",
    "check_real",
    "check_positive",
    "check_nonnegative",
    "check_nonzero",
    "check_integer",
    "check_sampling_period",
    "check_pair",
]


class ParameterTypeError(TypeError, ValueError):
    """A parameter has the wrong type (for instance a string or a bool where a number is expected).

    It derives from both ``TypeError`` and ``ValueError`` (as numpy's
    ``AxisError`` derives from ``ValueError`` and ``IndexError``), so code
    that catches either keeps working.

    Parameters
    ----------
    *args : object
        As for any exception: usually one string, the message, which names
        the parameter, repeats the value it got and says what was expected.
    **kwargs
        None are accepted (the constructor is the built-in exception's).

    Examples
    --------
    >>> try:
    ...     check_real("K", "2")
    ... except ValueError as exc:
    ...     print(exc)
    K must be a finite number, got '2' (a str, not a real number)
    >>> issubclass(ParameterTypeError, TypeError), issubclass(ParameterTypeError, ValueError)
    (True, True)
    """


def is_real(value):
    """True for a real number (Python or numpy) that is not a bool.

    Parameters
    ----------
    value : object
        Anything.

    Returns
    -------
    bool

    Examples
    --------
    >>> is_real(2), is_real(2.5), is_real(True), is_real("2"), is_real(1j)
    (True, True, False, False, False)
    """
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _fmt(v):
    return f"{v:g}" if isinstance(v, float) else str(v)


def _range_text(low, high, low_open, high_open, nonzero):
    """``> 0``, ``>= 0``, ``in [0, 1)``, ``non-zero`` ... for the messages."""
    if low is not None and high is not None:
        return f"in {'(' if low_open else '['}{_fmt(low)}, {_fmt(high)}{')' if high_open else ']'}"
    if low is not None:
        return f"{'>' if low_open else '>='} {_fmt(low)}"
    if high is not None:
        return f"{'<' if high_open else '<='} {_fmt(high)}"
    return ""


def check_real(name, value, *, low=None, high=None, low_open=False, high_open=False, nonzero=False,
               low_text=None):
    """Return ``value`` as a float after checking that it is a finite real number in the allowed range.

    Parameters
    ----------
    name : str
        The parameter's name as the user wrote it (it may carry a short
        description, e.g. ``"Ts (sampling period)"``).
    value : object
        The value to check.
    low, high : float, optional
        Bounds of the allowed range (None: unbounded on that side).
    low_open, high_open : bool
        Exclude the bound itself (``> low`` rather than ``>= low``).
    nonzero : bool
        Refuse 0.
    low_text : str, optional
        How to write ``low`` in the message (e.g. ``"Ts = 0.1"``).

    Returns
    -------
    float

    Raises
    ------
    ParameterTypeError
        If ``value`` is not a real number, or is a bool.
    ValueError
        If it is NaN, infinite or out of range.

    Examples
    --------
    >>> check_real("gain", 3)
    3.0
    >>> check_real("gain", float("nan"))
    Traceback (most recent call last):
        ...
    ValueError: gain must be a finite number, got nan
    >>> check_real("error", 1.5, low=0.0, high=1.0, high_open=True)
    Traceback (most recent call last):
        ...
    ValueError: error must be a finite number in [0, 1), got 1.5
    """
    rng = _range_text(low, high, low_open, high_open, nonzero)
    if low_text is not None and low is not None and high is None:
        rng = f"{'>' if low_open else '>='} {low_text}"
    what = "a finite non-zero number" if nonzero else "a finite number"
    allowed = f"{name} must be {what}{' ' + rng if rng else ''}"
    if not is_real(value):
        raise ParameterTypeError(f"{allowed}, got {value!r} (a {type(value).__name__}, not a real number)")
    v = float(value)
    bad = not math.isfinite(v) or (nonzero and v == 0.0)
    if low is not None:
        bad = bad or v < low or (low_open and v == low)
    if high is not None:
        bad = bad or v > high or (high_open and v == high)
    if bad:
        raise ValueError(f"{allowed}, got {value!r}")
    return v


def check_positive(name, value):
    """A finite real number ``> 0``, as a float.

    Parameters
    ----------
    name, value : str, object
        The parameter's name (for the message) and its value, as in :func:`check_real`.

    Examples
    --------
    >>> check_positive("tau", 2)
    2.0
    """
    return check_real(name, value, low=0.0, low_open=True)


def check_nonnegative(name, value):
    """A finite real number ``>= 0``, as a float.

    Parameters
    ----------
    name, value : str, object
        The parameter's name (for the message) and its value, as in :func:`check_real`.

    Examples
    --------
    >>> check_nonnegative("Td", 0)
    0.0
    """
    return check_real(name, value, low=0.0)


def check_nonzero(name, value):
    """A finite real number other than 0, as a float.

    Parameters
    ----------
    name, value : str, object
        The parameter's name (for the message) and its value, as in :func:`check_real`.

    Examples
    --------
    >>> check_nonzero("K", -2)
    -2.0
    """
    return check_real(name, value, nonzero=True)


def check_integer(name, value, low=None, high=None):
    """An integer (Python or numpy, not a bool) in ``[low, high]``, as an int.

    Parameters
    ----------
    name : str
        The parameter's name, for the message.
    value : object
        The value to check.
    low, high : int, optional
        Inclusive bounds (None: unbounded on that side).

    Returns
    -------
    int

    Raises
    ------
    ParameterTypeError
        If ``value`` is not an integer.
    ValueError
        If it is out of range.

    Examples
    --------
    >>> check_integer("N", 9, low=1)
    9
    >>> check_integer("Nu", 3, low=1, high=2)
    Traceback (most recent call last):
        ...
    ValueError: Nu must be an integer in 1 .. 2, got 3
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ParameterTypeError(f"{name} must be an integer, got {value!r}")
    v = int(value)
    if (low is not None and v < low) or (high is not None and v > high):
        if low is not None and high is not None:
            rng = f"in {low} .. {high}"
        elif low is not None:
            rng = f">= {low}"
        else:
            rng = f"<= {high}"
        raise ValueError(f"{name} must be an integer {rng}, got {v}")
    return v


def check_sampling_period(Ts, name="Ts (sampling period)"):
    """A sampling period: a finite number of seconds ``> 0``, as a float.

    Parameters
    ----------
    Ts : object
        The value to check.
    name : str
        How the message names it.

    Returns
    -------
    float

    Examples
    --------
    >>> check_sampling_period(0.1)
    0.1
    >>> check_sampling_period(0)
    Traceback (most recent call last):
        ...
    ValueError: Ts (sampling period) must be a finite number > 0, got 0
    """
    return check_real(name, Ts, low=0.0, low_open=True)


def check_pair(name, value):
    """A ``(low, high)`` pair of numbers with ``low < high`` (``±inf`` allowed), or None.

    Parameters
    ----------
    name : str
        The parameter's name, for the message.
    value : pair of numbers or None
        The value to check; None stands for "no limit".

    Returns
    -------
    tuple of two floats, or None

    Examples
    --------
    >>> check_pair("Limits.u", (0, float("inf")))
    (0.0, inf)
    >>> check_pair("Limits.u", (1, 0))
    Traceback (most recent call last):
        ...
    ValueError: Limits.u must satisfy low < high, got (1.0, 0.0)
    """
    if value is None:
        return None
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError) as exc:
        raise ParameterTypeError(f"{name} must be a (low, high) pair of numbers or None, got {value!r}") from exc
    if math.isnan(lo) or math.isnan(hi) or not lo < hi:
        raise ValueError(f"{name} must satisfy low < high, got ({lo}, {hi})")
    return (lo, hi)
