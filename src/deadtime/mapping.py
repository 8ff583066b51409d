"""Constraint mapping (thesis section 3.2.1, eqs. 3.19-3.29, Algorithm 4).

A PID (or any controller that does not plan ahead) can still respect output
limits if, at every sample, the limits on the *future outputs* are turned
into limits on the *current control*. The model predicts, as GPC does with a
control horizon of one (eq. 3.21: the control is held after ``k``),

``y_hat(k+d+j) = f_j + g_j (u(k) - u(k-1))``,   ``j = 1 ... N``   (eq. 3.23)

where ``f_j`` is the free response (nothing changes from now on) and ``g_j``
the step response of the model. Each output limit then bounds ``u(k)``
(eq. 3.26); the tightest bounds over the horizon (eq. 3.27), together with the
magnitude and rate limits (eq. 3.29), give the interval ``[U_min, U_max]``
(:func:`deadtime.output_bounds` and :func:`deadtime.control_interval`, in
:mod:`deadtime.limits` with the :class:`~deadtime.limits.ControlLimiter` that
applies them).
When the controller's ``u(k)`` leaves it, ``u(k)`` is clipped to it and an
anti-windup scheme keeps the controller's memory consistent (Algorithm 4).

The predictions are those of :class:`deadtime.GPC` with ``Nu = 1`` (eq. 2.27,
future noise zero), so the mapping works for any :class:`deadtime.DiscreteModel`:
first order with dead time as eq. 3.19, integrating, unstable or higher order.

When the output limits cannot be met inside the magnitude and rate limits,
the hard limits win by default (:func:`deadtime.control_interval`);
``infeasible="drop"`` drops the output constraint for that sample instead.
"""

from __future__ import annotations

import numpy as np

from .gpc import DTCGPC, GPC

__all__ = ["ConstraintMapping"]


class ConstraintMapping:
    """Turn output limits into limits on ``u(k)`` with the model's predictions (section 3.2.1, Algorithm 4).

    With the control held after ``k`` (eq. 3.21) each prediction is affine
    in ``u(k)``, ``y_hat(k+d+j) = f_j + g_j (u(k) - u(k-1))`` (eq. 3.23), so
    each output limit gives a bound on ``u(k)`` (eq. 3.26) and the tightest
    over the horizon are ``u_y_min``, ``u_y_max`` (eq. 3.27).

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
    infeasible : {"hard", "drop"}, optional, keyword only
        What a sample gets when its output limits cannot be met inside the
        magnitude and rate limits (the bounds of eq. 3.27 miss the hard
        interval, or are empty). ``"hard"`` (the default) returns the bounds
        as they are, and the controller's :class:`deadtime.ControlLimiter`
        lets the hard limits win (:func:`deadtime.control_interval`: the
        control goes to the end of the hard interval nearest the output
        bound, and the sample is counted in ``limiter.infeasible``).
        ``"drop"`` drops the output constraint for that sample: :meth:`bounds`
        returns ``(-inf, inf)``, so only the magnitude and rate limits clip the
        law's control, and the sample is counted in ``dropped``. This is one
        reading of the "relaxed" output limits of Fig. 21 (section 3.2.2).
    limits : Limits, optional, keyword only
        The magnitude and rate limits (its ``u`` and ``du``; ``y`` is ignored)
        that ``infeasible="drop"`` tests the bounds against: the controller's
        own ``limits=``. Required for ``"drop"``, ignored for ``"hard"``.

    Use it through a controller (``limits=Limits(..., y=(lo, hi))``,
    ``mapping=ConstraintMapping(model, N)``, see :class:`deadtime.LinearController`),
    which calls, at every sample, :meth:`bounds` with the measured output and
    :meth:`update` with the applied control. Attributes after each call:
    ``f`` (the free response), ``g`` (the step response, fixed), ``dropped``
    (samples whose output constraint ``infeasible="drop"`` dropped so far;
    the rule itself is ``infeasible_rule``).

    Examples
    --------
    The IPDT of section 3.2.2, ``e^-s/s`` at 0.1 s, ``N = 9``, output limits
    ``[0, 1.1]``. At rest ``f = 0`` and ``g_j = 0.1 j``, so ``u(k) >= 0`` and
    ``u(k) <= min 1.1/g_j = 1.1/0.9``:

    >>> import deadtime as dt
    >>> cm = dt.ConstraintMapping("exp(-s)/s", N=9, Ts=0.1)
    >>> cm
    ConstraintMapping(N=9, d=10, Ts=0.1)
    >>> lo, hi = cm.bounds(0.0, 0.0, (0.0, 1.1))
    >>> print(f"{lo:.4f} {hi:.4f} {1.1 / 0.9:.4f}")
    0.0000 1.2222 1.2222

    After ``u = 0.5`` has been applied the free response rises to
    ``f_j = 0.05 (j + 1)``, and the interval moves with it:

    >>> cm.update(0.5)
    >>> lo, hi = cm.bounds(0.0, 0.5, (0.0, 1.1))
    >>> print(f"{lo:.4f} {hi:.4f}")
    -0.0556 1.1667

    With ``infeasible="drop"`` a sample whose output limits are out of reach
    loses its output constraint. Here ``y(k) = 1.5`` is measured at rest: the
    predictions stay above ``1.1`` for any ``u(k) >= 0``, and the magnitude
    limits do not allow the negative control the bound asks for:

    >>> lim = dt.Limits(u=(0.0, 0.6), du=(-0.1, 0.1), y=(0.0, 1.1))
    >>> cm = dt.ConstraintMapping("exp(-s)/s", N=9, Ts=0.1, infeasible="drop", limits=lim)
    >>> cm.bounds(1.5, 0.0, lim.y), cm.dropped
    ((-inf, inf), 1)
    """

    def __init__(self, model, N, Ts=None, Fr=None, *, infeasible="hard", limits=None):
        if infeasible not in ("hard", "drop"):
            raise ValueError(f'infeasible must be "hard" or "drop", got {infeasible!r}')
        if infeasible == "drop":
            if limits is None or not (hasattr(limits, "u") and hasattr(limits, "du")):
                raise TypeError(
                    'infeasible="drop" needs limits=deadtime.Limits(u=..., du=...), the magnitude and rate '
                    f"limits to test the output bounds against; got {type(limits).__name__}"
                )
            if limits.u is None and limits.du is None:
                raise ValueError('infeasible="drop" needs magnitude (u) or rate (du) limits in limits=, got neither')
        self.infeasible_rule = infeasible
        self.limits = limits if infeasible == "drop" else None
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
        """Return to the initial state: empty output and control histories, ``f = 0``, no dropped samples."""
        self._gpc.reset()
        self.f = np.zeros(self.N)
        self.dropped = 0

    def free_response(self, y):
        """Push the measured ``y(k)`` and return the free response ``f`` (length N) of eq. 3.23.

        ``f_j`` is ``y_hat(k+d+j)`` if the control stays at ``u(k-1)``.

        Parameters
        ----------
        y : float
            The measured output ``y(k)`` (pushed into the history: call once per sample).

        Returns
        -------
        ndarray, length ``N``
            Also stored as ``f``.

        Examples
        --------
        Without ``Fr`` the predictor of an integrating model extrapolates the
        measured slope: a single measurement of 0.2 from rest predicts
        ``0.2 + (10 + j) 0.2``, which is why noise scatters the bounds.

        >>> import deadtime as dt
        >>> cm = dt.ConstraintMapping("exp(-s)/s", N=9, Ts=0.1)
        >>> cm.free_response(0.2).round(4).tolist()[:3]
        [2.4, 2.6, 2.8]
        """
        y1, u1 = self._gpc.push_output(float(y))   # the GPC's own memory of y and du
        self.f = self._gpc.free_response(y1, u1)
        return self.f

    def bounds(self, y, u_prev, y_limits):
        """The bounds ``(u_y_min, u_y_max)`` on ``u(k)`` of eq. (3.27) for this sample (pushes ``y(k)`` into the history).

        The same numbers as :func:`deadtime.output_bounds` (tested), with the parts that
        depend only on the model computed once. Combine them with the
        magnitude and rate limits by :func:`deadtime.control_interval`
        (eq. 3.29). Predictions with ``g_j = 0`` (``u(k)`` cannot move them)
        are skipped; if all are, the bounds are infinite.

        Parameters
        ----------
        y : float
            The measured output ``y(k)``.
        u_prev : float
            The control applied at the last sample, ``u(k-1)``.
        y_limits : (float, float)
            ``(y_min, y_max)``; ``±inf`` for a one-sided limit.

        Returns
        -------
        (float, float)
            ``u_y_min``, ``u_y_max``; the interval may be empty
            (``u_y_min > u_y_max``) when the output limits cannot be met.
            With ``infeasible="drop"``, ``(-inf, inf)`` when the bounds cannot
            be met inside the magnitude and rate limits (counted in ``dropped``).

        Examples
        --------
        >>> import deadtime as dt
        >>> cm = dt.ConstraintMapping("exp(-s)/s", N=9, Ts=0.1)
        >>> print("{:.4f} {:.4f}".format(*cm.bounds(0.0, 0.0, (0.0, 1.1))))
        0.0000 1.2222
        """
        f = self.free_response(y)
        if not self._inv_g.size:
            return -np.inf, np.inf
        f = f[self._use]
        a = (y_limits[0] - f) * self._inv_g
        b = (y_limits[1] - f) * self._inv_g
        lower = np.where(self._pos, a, b)
        upper = np.where(self._pos, b, a)
        lo, hi = float(lower.max()) + u_prev, float(upper.min()) + u_prev
        if self.infeasible_rule == "drop" and not self._reachable(lo, hi, u_prev):
            self.dropped += 1
            return -np.inf, np.inf
        return lo, hi

    def _reachable(self, lo, hi, u_prev):
        """Whether ``[lo, hi]`` is non-empty and meets the hard interval (the test of control_interval)."""
        h_lo, h_hi = -np.inf, np.inf
        if self.limits.u is not None:
            h_lo, h_hi = self.limits.u
        if self.limits.du is not None:
            h_lo = max(h_lo, u_prev + self.limits.du[0])
            h_hi = min(h_hi, u_prev + self.limits.du[1])
        return lo <= hi and not (lo > h_hi or hi < h_lo)

    def predict(self, u, u_prev):
        """Predicted ``y(k+d+1) ... y(k+d+N)`` if ``u(k) = u`` is applied and then held (eq. 3.23).

        Uses the free response of the last :meth:`bounds` (or
        :meth:`free_response`) call.

        Parameters
        ----------
        u : float
            Candidate control ``u(k)``.
        u_prev : float
            ``u(k-1)``.

        Returns
        -------
        ndarray, length ``N``
            ``f + g (u - u_prev)``.

        Examples
        --------
        >>> import deadtime as dt
        >>> cm = dt.ConstraintMapping("exp(-s)/s", N=9, Ts=0.1)
        >>> cm.predict(0.5, 0.0).round(4).tolist()[-1]       # 0.9 * 0.5
        0.45
        """
        return self.f + self.g * (float(u) - float(u_prev))

    def update(self, u_applied):
        """Record the control really applied at this sample (the predictions use the applied increments).

        Parameters
        ----------
        u_applied : float
            ``u(k)`` as applied to the plant.
        """
        self._gpc.update(u_applied)

    def __repr__(self):
        fr = "" if self.Fr is None else ", filtered predictor"
        drop = "" if self.infeasible_rule == "hard" else ', infeasible="drop"'
        return f"ConstraintMapping(N={self.N}, d={self.model.d}, Ts={self.Ts:g}{fr}{drop})"
