"""Constraint mapping (thesis section 3.2.1, eqs. 3.19-3.29, Algorithm 4).

A PID (or any controller that does not plan ahead) can still respect output
limits if, at every sample, the limits on the *future outputs* are turned
into limits on the *current control*. The model predicts, as GPC does with a
control horizon of one (eq. 3.21: the control is held after ``k``),

``y_hat(k+d+j) = f_j + g_j (u(k) - u(k-1))``,   ``j = 1 ... N``   (eq. 3.23)

where ``f_j`` is the free response (nothing changes from now on) and ``g_j``
the step response of the model. Each output limit then bounds ``u(k)``
(eq. 3.26); the tightest bounds over the horizon (eq. 3.27), together with the
magnitude and rate limits (eq. 3.29), give the interval ``[U_min, U_max]``.
When the controller's ``u(k)`` leaves it, ``u(k)`` is clipped to it and an
anti-windup scheme keeps the controller's memory consistent (Algorithm 4).

The predictions are those of :class:`deadtime.GPC` with ``Nu = 1`` (eq. 2.27,
future noise zero), so the mapping works for any :class:`deadtime.DiscreteModel`:
first order with dead time as eq. 3.19, integrating, unstable or higher order.
"""

from __future__ import annotations

import numpy as np

__all__ = ["ConstraintMapping", "output_bounds", "control_interval"]


def output_bounds(f, g, u_prev, y_limits):
    """Bounds on ``u(k)`` that keep ``f + g (u(k) - u(k-1))`` inside ``y_limits`` (eqs. 3.26-3.27).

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
    (u_y_min, u_y_max) : floats (``-inf``/``inf`` where nothing binds). A
    step-response coefficient ``g_j < 0`` swaps the roles of the two limits
    (eq. 3.26 is written for ``g_j > 0``); ``g_j = 0`` (the control has no
    effect on that sample) bounds nothing. The interval can be empty
    (``u_y_min > u_y_max``) when the limits cannot all be met.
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


class ConstraintMapping:
    """Turn output limits into limits on ``u(k)`` with the model's predictions (Algorithm 4).

    Parameters
    ----------
    model : DiscreteModel, or a continuous plant (then ``Ts`` is required)
        The model the predictions use (``A y = z^{-d} B u(k-1)``).
    N : int
        Prediction horizon after the dead time: the outputs ``y(k+d+1) ...
        y(k+d+N)`` are kept inside the limits (section 3.2.2 uses ``N = 9``).
    Ts : float, optional
        Sampling period for a continuous model.
    Fr : (num, den) in z^-1, number or python-control TF, optional
        Predictor filter. Without it the predictions are the GPC's, started
        from the measured outputs (eq. 2.27, as section 3.2.1 writes them);
        for an integrating model they extrapolate the measured slope, so
        measurement noise makes the bounds on ``u(k)`` jump by far more than
        the control range. With ``Fr`` they are the DTC-GPC's: the delay-free
        model started from the filtered prediction ``y_p = S u + F_r y`` of
        ``y(k+d)`` (:class:`deadtime.DTCGPC`), which filters the noise out of
        the bounds. ``Fr`` must meet the conditions of
        :class:`deadtime.FilteredSmithPredictor`.

    Use it through a controller (``limits=Limits(..., y=(lo, hi))``,
    ``mapping=ConstraintMapping(model, N)``, see :class:`deadtime.LinearController`),
    which calls, at every sample, :meth:`bounds` with the measured output and
    :meth:`update` with the applied control. Attributes after each call:
    ``f`` (the free response), ``g`` (the step response, fixed).
    """

    def __init__(self, model, N, Ts=None, Fr=None):
        from .gpc import DTCGPC, GPC

        if Fr is None:
            self._gpc = GPC(model, N, Nu=1, lam=1.0, Ts=Ts)   # only its predictor is used
        else:
            self._gpc = DTCGPC(model, N, Nu=1, lam=1.0, Fr=Fr, Ts=Ts)
        self.Fr = None if Fr is None else self._gpc.Fr
        self.model = self._gpc.model
        self.N = self._gpc.N
        self.Ts = self._gpc.Ts
        self.g = self._gpc.G[:, 0].copy()
        # what output_bounds does at every sample, prepared once: the samples u(k) moves, 1/g, signs
        scale = max(float(np.max(np.abs(self.g))), 1e-300)
        self._use = np.abs(self.g) > 1e-12 * scale
        self._inv_g = 1.0 / self.g[self._use]
        self._pos = self._inv_g > 0
        self.reset()

    def reset(self):
        self._gpc.reset()
        self.f = np.zeros(self.N)

    def free_response(self, y):
        """Push the measured ``y(k)`` and return the free response ``f`` (length N)."""
        y1, u1 = self._gpc._history_for_prediction(float(y))   # the GPC's own memory of y and du
        self.f = self._gpc.free_response(y1, u1)
        return self.f

    def bounds(self, y, u_prev, y_limits):
        """``(u_y_min, u_y_max)`` of eq. (3.27) for this sample (pushes ``y(k)`` into the history).

        The same numbers as :func:`output_bounds` (tested), with the parts that
        depend only on the model computed once.
        """
        f = self.free_response(y)
        if not self._inv_g.size:
            return -np.inf, np.inf
        f = f[self._use]
        a = (y_limits[0] - f) * self._inv_g
        b = (y_limits[1] - f) * self._inv_g
        lower = np.where(self._pos, a, b)
        upper = np.where(self._pos, b, a)
        return float(lower.max()) + u_prev, float(upper.min()) + u_prev

    def predict(self, u, u_prev):
        """Predicted ``y(k+d+1) ... y(k+d+N)`` if ``u(k) = u`` is applied and then held."""
        return self.f + self.g * (float(u) - float(u_prev))

    def update(self, u_applied):
        """The control really applied at this sample."""
        self._gpc.update(u_applied)

    def __repr__(self):
        fr = "" if self.Fr is None else ", filtered predictor"
        return f"ConstraintMapping(N={self.N}, d={self.model.d}, Ts={self.Ts:g}{fr})"


class ControlLimiter:
    """What a controller does with the limits it knows: clip ``u(k)`` into ``[U_min, U_max]`` (eq. 3.29).

    Holds the controller's ``limits`` and optional :class:`ConstraintMapping`;
    :meth:`clip` returns the control to send and the name of the limit that
    set it ("" when none did); :meth:`update` records the applied control.
    ``infeasible`` counts the samples at which the output limits could not be
    met inside the magnitude and rate limits (see :func:`control_interval`).
    """

    def __init__(self, limits=None, mapping=None):
        from .simulate import Limits

        if limits is None:
            limits = Limits()
        if not isinstance(limits, Limits):
            raise TypeError(f"limits must be a deadtime.Limits, got {type(limits).__name__}")
        if mapping is not None and not isinstance(mapping, ConstraintMapping):
            raise TypeError(f"mapping must be a deadtime.ConstraintMapping, got {type(mapping).__name__}")
        if mapping is not None and limits.y is None:
            raise ValueError("mapping= needs output limits: pass limits=Limits(..., y=(y_min, y_max))")
        self.limits = limits
        self.mapping = mapping
        self.active = limits.u is not None or limits.du is not None or mapping is not None
        self.reset()

    def reset(self):
        self.u_prev = 0.0
        self.infeasible = 0
        if self.mapping is not None:
            self.mapping.reset()

    def clip(self, u, y):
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
        self.u_prev = float(u_applied)
        if self.mapping is not None:
            self.mapping.update(u_applied)
