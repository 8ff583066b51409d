"""Test signals: steps and sums of steps, evaluated at sampling instants.

>>> r = step(1.0, at=1.0) + step(-0.5, at=50.0)
>>> r([0.0, 1.0, 60.0]).tolist()
[0.0, 1.0, 0.5]
"""

from __future__ import annotations

import numbers

import numpy as np

from .validation import check_real, is_real

__all__ = ["Signal", "step", "as_signal_array"]


class Signal:
    """A piecewise-constant test signal: a sum of steps ``sum_i A_i * 1(t >= t_i)`` plus a constant.

    This is how the course writes the reference ``r`` and the load
    disturbance ``q`` of a simulation, e.g. the reference step at ``t_r`` and
    the load step at ``t_p`` that the performance index J of eq. 2.75 is
    measured on. Signals add, subtract, negate and scale by real numbers (the
    result is again a :class:`Signal`); calling one on an array of times
    returns its values there. A step switches on at its instant, within a
    relative tolerance of 1e-9, so that the rounding of ``k*Ts`` does not
    delay a step by one sample.

    Usually built with :func:`step` rather than directly.

    Parameters
    ----------
    steps : iterable of (float, float) pairs, optional
        The steps as ``(amplitude, time)`` pairs, the time in seconds; each
        adds ``amplitude`` from its time on. Empty by default (a constant
        signal). Stored as the tuple ``steps``.
    offset : float, optional
        The constant value before every step (default 0). Stored as
        ``offset``.

    Examples
    --------
    A unit reference step at 1 s, and a load that switches on at 20 s and
    off again at 30 s:

    >>> r = Signal([(1.0, 1.0)])
    >>> q = Signal([(0.5, 20.0), (-0.5, 30.0)])
    >>> q([0.0, 20.0, 25.0, 30.0]).tolist()
    [0.0, 0.5, 0.5, 0.0]
    >>> 2 * r - 1
    step(2, at=1) + -1
    >>> (2 * r - 1)([0.0, 1.0]).tolist()
    [-1.0, 1.0]
    """

    def __init__(self, steps=(), offset=0.0):
        self.steps = tuple((float(a), float(t)) for a, t in steps)
        self.offset = float(offset)

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        out = np.full(t.shape, self.offset)
        for amp, at in self.steps:
            out = out + amp * (t >= at - 1e-9 * max(1.0, abs(at)))
        return out

    def __add__(self, other):
        if isinstance(other, Signal):
            return Signal(self.steps + other.steps, self.offset + other.offset)
        if isinstance(other, numbers.Real):
            return Signal(self.steps, self.offset + float(other))
        return NotImplemented

    __radd__ = __add__

    def __neg__(self):
        return self * -1.0

    def __sub__(self, other):
        return self + (-other)

    def __rsub__(self, other):
        return (-self) + other

    def __mul__(self, k):
        if not isinstance(k, numbers.Real):
            return NotImplemented
        return Signal([(a * k, t) for a, t in self.steps], self.offset * k)

    __rmul__ = __mul__

    def __repr__(self):
        parts = [f"step({a:g}, at={t:g})" for a, t in self.steps]
        if self.offset or not parts:
            parts.append(f"{self.offset:g}")
        return " + ".join(parts)


def step(amplitude=1.0, at=0.0):
    """The step signal ``amplitude * 1(t >= at)``, as a :class:`Signal`.

    Steps are the test signals of the thesis: a reference step at ``t_r``
    and a load step at ``t_p`` (eq. 2.75). Build other piecewise-constant
    signals by adding and scaling steps.

    Parameters
    ----------
    amplitude : float, optional
        Height of the step, in the units of the signal (default 1); may be
        negative.
    at : float, optional
        Time at which the step switches on, in seconds (default 0). The
        signal is ``0`` before and ``amplitude`` from this instant on.

    Returns
    -------
    Signal

    Raises
    ------
    ParameterTypeError, ValueError
        If ``amplitude`` or ``at`` is not a finite real number.

    Examples
    --------
    A reference step of 1 at 1 s and a load step of -0.2 at 50 s, as in the
    case study of section 3.2.2:

    >>> r = step(1.0, at=1.0)
    >>> q = step(-0.2, at=50.0)
    >>> q([0.0, 49.9, 50.0]).tolist()
    [0.0, 0.0, -0.2]

    A pulse is the difference of two steps:

    >>> pulse = step(1.0, at=2.0) - step(1.0, at=3.0)
    >>> pulse([1.0, 2.0, 2.5, 3.0]).tolist()
    [0.0, 1.0, 1.0, 0.0]
    """
    return Signal([(check_real("amplitude", amplitude), check_real("at (seconds)", at))])


def as_signal_array(sig, t, name):
    """The values of a signal description at the sampling instants ``t``, as a float array.

    This is how :func:`deadtime.simulate` reads its ``r=`` and ``q=``
    arguments: every accepted form of a signal becomes one value per
    sampling instant.

    Parameters
    ----------
    sig : None, float, Signal, callable or array_like
        The signal. None means zero; a number a constant; a :class:`Signal`
        or any other callable of time (seconds) is called on the whole array
        ``t`` (and, if that raises or cannot be broadcast to ``t``'s shape,
        once per instant); an array must hold exactly one value per instant.
    t : numpy.ndarray
        The sampling instants in seconds, a 1-D float array (``t.size`` is
        used, so a list is not accepted).
    name : str
        The name of the signal, used in error messages (e.g. ``"r"``).

    Returns
    -------
    numpy.ndarray
        Float array of shape ``(t.size,)``.

    Raises
    ------
    TypeError
        If ``sig`` is none of the accepted forms.
    ValueError
        If an array ``sig`` has the wrong number of values, or if the values
        are not all finite.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(5) * 0.5                     # Ts = 0.5 s
    >>> as_signal_array(step(2.0, at=1.0), t, "r").tolist()
    [0.0, 0.0, 2.0, 2.0, 2.0]
    >>> as_signal_array(0.3, t, "q").tolist()
    [0.3, 0.3, 0.3, 0.3, 0.3]
    >>> as_signal_array(np.sin, t, "r").round(3).tolist()
    [0.0, 0.479, 0.841, 0.997, 0.909]
    >>> as_signal_array([1.0, 2.0], t, "q")
    Traceback (most recent call last):
        ...
    ValueError: q has 2 values but the simulation has 5 samples
    """
    n = t.size
    if sig is None:
        return np.zeros(n)
    if is_real(sig):
        out = np.full(n, float(sig))
    elif callable(sig):
        try:
            out = np.asarray(sig(t), dtype=float)
            if out.shape != t.shape:
                out = np.broadcast_to(out, t.shape).astype(float)
        except Exception:
            out = np.array([float(sig(tk)) for tk in t])
    else:
        try:
            out = np.asarray(sig, dtype=float)
        except (TypeError, ValueError) as exc:
            raise TypeError(f"{name} must be a number, a signal (e.g. step(1, at=0)), a callable or an array") from exc
        if out.shape != (n,):
            raise ValueError(f"{name} has {out.size} values but the simulation has {n} samples")
    if not np.all(np.isfinite(out)):
        raise ValueError(f"{name} has non-finite values")
    return out
