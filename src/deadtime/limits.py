"""Limits on the control, its increments and the output, and what a controller does with them.

* :class:`Limits`: ``u`` (magnitude), ``du`` (increment per sample) and ``y``
  (output) limits, the constraints of eq. 2.40.
* :func:`limit_code`: which magnitude or increment limit a control sits on.
* :func:`output_bounds` and :func:`control_interval`: constraint mapping
  (section 3.2.1), the output limits turned into an interval for ``u(k)``
  (eqs. 3.26-3.29).
* :class:`ControlLimiter`: what a controller that knows its limits does at
  every sample: clip its control into that interval.

Everything here is plain arithmetic on the limits; the predictions that
constraint mapping needs come from an object passed in (``mapping=``, for
instance a :class:`deadtime.ConstraintMapping`), so this module sits at the
bottom of the package and every controller can use it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .validation import ParameterTypeError, check_pair

__all__ = ["Limits", "limit_code", "output_bounds", "control_interval", "ControlLimiter"]


@dataclass(frozen=True)
class Limits:
    """Actuator and output limits (the constraints of eq. 2.40).

    Parameters
    ----------
    u : (u_min, u_max) or None
        Magnitude limits of the control signal.
    du : (du_min, du_max) or None
        Limits of its increment per sample, ``u(k) - u(k-1)`` (the thesis's
        Δu); the interval must contain 0 (holding ``u`` must be allowed).
    y : (y_min, y_max) or None
        Output limits.

    The actuator enforces ``u`` and ``du``; output limits cannot be enforced
    by an actuator, they are recorded for controllers that handle them (GPC,
    constraint mapping) and for plots. Use ``None`` or ``±inf`` for "no limit".

    Examples
    --------
    >>> lim = Limits(u=(0.0, 1.0), du=(-0.1, 0.1))
    >>> lim.u, lim.y
    ((0.0, 1.0), None)
    >>> Limits.coerce(None)
    Limits(u=None, du=None, y=None)
    """

    u: tuple | None = None
    du: tuple | None = None
    y: tuple | None = None

    def __post_init__(self):
        object.__setattr__(self, "u", check_pair("Limits.u", self.u))
        object.__setattr__(self, "du", check_pair("Limits.du", self.du))
        object.__setattr__(self, "y", check_pair("Limits.y", self.y))
        if self.du is not None and not (self.du[0] <= 0.0 <= self.du[1]):
            raise ValueError(f"Limits.du must contain 0 (holding u must be allowed), got {self.du}")

    @classmethod
    def coerce(cls, limits, name="limits"):
        """``limits`` itself if it is a :class:`Limits`, no limits for None; anything else is refused.

        Parameters
        ----------
        limits : Limits or None
            What the user passed.
        name : str
            How the error message names it.

        Returns
        -------
        Limits

        Raises
        ------
        ParameterTypeError
            If ``limits`` is neither None nor a :class:`Limits`.
        """
        if limits is None:
            return cls()
        if not isinstance(limits, cls):
            raise ParameterTypeError(f"{name} must be a deadtime.Limits, got {type(limits).__name__}")
        return limits


def limit_code(u, du, limits, tol=1e-9):
    """Which magnitude or increment limit ``u`` (= ``u(k-1) + du``) sits on.

    Parameters
    ----------
    u : float
        The control ``u(k)``.
    du : float
        Its increment ``u(k) - u(k-1)``.
    limits : Limits
        The limits.
    tol : float
        Relative tolerance of "sits on".

    Returns
    -------
    str
        "u_max", "u_min", "du_max", "du_min" (tested in this order) or "".

    Examples
    --------
    >>> limit_code(1.0, 0.05, Limits(u=(0.0, 1.0), du=(-0.1, 0.1)))
    'u_max'
    >>> limit_code(0.5, -0.1, Limits(u=(0.0, 1.0), du=(-0.1, 0.1)))
    'du_min'
    """
    for pair, value, names in ((limits.u, u, ("u_min", "u_max")), (limits.du, du, ("du_min", "du_max"))):
        if pair is not None:
            lo, hi = pair
            if value >= hi - tol * max(1.0, abs(hi)):
                return names[1]
            if value <= lo + tol * max(1.0, abs(lo)):
                return names[0]
    return ""


def output_bounds(f, g, u_prev, y_limits):
    """Bounds on ``u(k)`` that keep ``f + g (u(k) - u(k-1))`` inside ``y_limits`` (eqs. 3.26-3.27).

    Each predicted output ``y_hat(k+d+j) = f_j + g_j (u(k) - u(k-1))``
    (eq. 3.23) bounds ``u(k)`` from one side per output limit (eq. 3.26); the
    tightest bounds over the horizon are the result (eq. 3.27).

    Parameters
    ----------
    f, g : arrays of length N
        Free response and step response over the horizon after the dead time.
    u_prev : float
        ``u(k-1)``.
    y_limits : (y_min, y_max)
        ``±inf`` for a side without a limit.

    Returns
    -------
    (u_y_min, u_y_max) : floats
        ``-inf``/``inf`` where nothing binds. A step-response coefficient
        ``g_j < 0`` swaps the roles of the two limits (eq. 3.26 is written for
        ``g_j > 0``); ``g_j = 0`` (the control has no effect on that sample)
        bounds nothing. The interval can be empty (``u_y_min > u_y_max``)
        when the limits cannot all be met.

    Examples
    --------
    >>> lo, hi = output_bounds([0.5, 0.6], [0.1, 0.2], 0.0, (0.0, 1.0))   # 0 <= f + g u <= 1
    >>> round(lo, 12), round(hi, 12)
    (-3.0, 2.0)
    """
    f = np.asarray(f, dtype=float)
    g = np.asarray(g, dtype=float)
    ylo, yhi = (float(v) for v in y_limits)
    scale = max(float(np.max(np.abs(g))), 1e-300) if g.size else 1.0
    use = np.abs(g) > 1e-12 * scale
    f, g = f[use], g[use]
    lo, hi = -np.inf, np.inf
    if g.size:
        with np.errstate(invalid="ignore"):
            a = (ylo - f) / g + u_prev       # bound from y_min
            b = (yhi - f) / g + u_prev       # bound from y_max
        pos = g > 0
        lower = np.where(pos, a, b)
        upper = np.where(pos, b, a)
        lower = lower[~np.isnan(lower)]
        upper = upper[~np.isnan(upper)]
        if lower.size:
            lo = float(np.max(lower))
        if upper.size:
            hi = float(np.min(upper))
    return lo, hi


def control_interval(u_prev, limits, u_y=(-np.inf, np.inf)):
    """``[U_min, U_max]`` of eq. (3.29) and which limit sets each end.

    Parameters
    ----------
    u_prev : float
        ``u(k-1)``, the control applied at the previous sample.
    limits : Limits
        Magnitude (``u``) and rate (``du``) limits; they are hard.
    u_y : (u_y_min, u_y_max)
        Bounds from the output limits (:func:`output_bounds`).

    Returns
    -------
    (U_min, U_max, code_min, code_max, feasible)
        ``code_*`` name the limit at each end: "u_min", "du_min", "y_min"
        (and the ``max`` ones), or "" when the end is unbounded.
        Magnitude and rate limits cannot be broken by the actuator, so they
        win: if the output bounds do not meet them (or are empty, when the
        output limits cannot all be met) ``feasible`` is False and the output
        bound that cannot be met is dropped. The interval is then the hard
        one, shrunk towards the output bound that is still reachable; an
        empty output interval collapses to its midpoint, clipped into the
        hard interval.

    Examples
    --------
    >>> control_interval(0.5, Limits(u=(0.0, 1.0), du=(-0.1, 0.1)), u_y=(-1.0, 0.55))
    (0.4, 0.55, 'du_min', 'y_max', True)
    """
    lo, hi, clo, chi = -np.inf, np.inf, "", ""
    if limits.u is not None:
        lo, clo = limits.u[0], "u_min"
        hi, chi = limits.u[1], "u_max"
    if limits.du is not None:
        v = u_prev + limits.du[0]
        if v > lo:
            lo, clo = v, "du_min"
        v = u_prev + limits.du[1]
        if v < hi:
            hi, chi = v, "du_max"
    ylo, yhi = u_y
    if ylo <= yhi:
        if ylo > hi or yhi < lo:          # the output interval lies outside the hard one
            if ylo > hi:
                lo = hi
                clo = chi
            else:
                hi = lo
                chi = clo
            return lo, hi, clo, chi, False
        if ylo > lo:
            lo, clo = ylo, "y_min"
        if yhi < hi:
            hi, chi = yhi, "y_max"
        return lo, hi, clo, chi, True
    mid = 0.5 * (ylo + yhi)
    if mid >= hi:
        return hi, hi, chi, chi, False
    if mid <= lo:
        return lo, lo, clo, clo, False
    return mid, mid, "y_min", "y_max", False


_MAPPING_METHODS = ("bounds", "update", "reset")


class ControlLimiter:
    """What a controller does with the limits it knows: clip ``u(k)`` into ``[U_min, U_max]`` (eq. 3.29).

    Parameters
    ----------
    limits : Limits, optional
        The limits the controller knows (default: none).
    mapping : object, optional
        Constraint mapping: anything with ``bounds(y, u_prev, y_limits)``
        returning ``(u_y_min, u_y_max)`` (eq. 3.27), ``update(u_applied)`` and
        ``reset()``, such as :class:`deadtime.ConstraintMapping`. It needs
        output limits in ``limits``.

    :meth:`clip` returns the control to send and the name of the limit that
    set it ("" when none did); :meth:`update` records the applied control.
    ``infeasible`` counts the samples at which the output limits could not be
    met inside the magnitude and rate limits (see :func:`control_interval`).

    Examples
    --------
    >>> lim = ControlLimiter(Limits(u=(0.0, 1.0), du=(-0.1, 0.1)))
    >>> lim.clip(0.3, y=0.0)          # u(k-1) = 0: the increment limit binds
    (0.1, 'du_max')
    """

    def __init__(self, limits=None, mapping=None):
        limits = Limits.coerce(limits)
        if mapping is not None and not all(callable(getattr(mapping, m, None)) for m in _MAPPING_METHODS):
            raise ParameterTypeError(
                f"mapping must be a deadtime.ConstraintMapping (or an object with bounds(), update() and reset()), "
                f"got {type(mapping).__name__}"
            )
        if mapping is not None and limits.y is None:
            raise ValueError("mapping= needs output limits: pass limits=Limits(..., y=(y_min, y_max))")
        self.limits = limits
        self.mapping = mapping
        self.active = limits.u is not None or limits.du is not None or mapping is not None
        self.reset()

    def reset(self):
        """Back to rest: ``u(k-1) = 0``, no infeasible samples, the mapping's memory cleared."""
        self.u_prev = 0.0
        self.infeasible = 0
        if self.mapping is not None:
            self.mapping.reset()

    def clip(self, u, y):
        """The control to send and the limit that set it.

        Parameters
        ----------
        u : float
            The control the law wants.
        y : float
            The measured output (for the mapping's predictions).

        Returns
        -------
        (float, str)
        """
        if not self.active:
            return u, ""
        u_y = (-np.inf, np.inf)
        if self.mapping is not None:
            u_y = self.mapping.bounds(y, self.u_prev, self.limits.y)
        lo, hi, clo, chi, ok = control_interval(self.u_prev, self.limits, u_y)
        if not ok:
            self.infeasible += 1
        if u > hi:
            return hi, chi
        if u < lo:
            return lo, clo
        return u, ""

    def update(self, u_applied):
        """Record the control the actuator really applied.

        Parameters
        ----------
        u_applied : float
            The applied control.
        """
        self.u_prev = float(u_applied)
        if self.mapping is not None:
            self.mapping.update(u_applied)
