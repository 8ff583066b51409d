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
    """A sum of steps ``sum_i A_i * 1(t >= t_i)`` plus a constant.

    Signals add, subtract and scale; calling one on an array of times returns
    its values. A step switches on at its instant (within a relative tolerance
    of 1e-9, so that ``k*Ts`` rounding does not delay a step by one sample).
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
    """A step of ``amplitude`` switching on at time ``at`` (seconds)."""
    return Signal([(check_real("amplitude", amplitude), check_real("at (seconds)", at))])


def as_signal_array(sig, t, name):
    """Values of a signal description at the instants ``t``.

    ``sig`` may be None (zero), a number (constant), a :class:`Signal` or any
    callable of time (called on the whole array, or sample by sample if that
    fails), or an array with one value per instant.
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
