"""Anti-windup for linear discrete controllers (thesis section 2.3).

A controller ``C(z^-1) = B_c(z^-1)/A_c(z^-1)`` (eq. 2.48) computes ``u(k)``
from the error; the actuator applies ``u_r(k)``, which differs from ``u(k)``
when a limit is hit. Each scheme here is a *law*: an object that computes
``u(k)`` from ``e(k)`` (``compute``) and is then told what was applied
(``correct``). What it does with that knowledge is the scheme:

``None``
    nothing: the memories keep the controller's own ``u`` (the loop winds up;
    this is what plain clipping by the actuator gives).
``"IA"``, incremental (velocity) algorithm, eqs. 2.49-2.51
    the law computes the increment ``Δu(k)`` and ``u(k) = u(k-1) + Δu(k)``;
    under a limit the stored increment is ``u_r(k) - u(k-1)``. For a
    controller with integral action, ``A_c = (1 - z^-1) A'``, the increment is
    ``Δu = (B_c/A') e``: the integrator is the sum ``u(k-1) + Δu(k)`` outside
    the law, which is what makes the scheme anti-windup. Eq. 2.49 as printed,
    ``Δu = (B_c/A_c) Δe``, keeps a second copy of the integrator inside the
    recursion of the increments; a clipped increment is then integrated
    there for ever and leaves a permanent offset after every saturation
    (see the errata page). A controller without integral action (``A_c(1) !=
    0``, e.g. the pure-gain primary controller of an FSP for an integrating
    model) has no integrator to keep outside: the law then runs eq. 2.49 as
    printed on the increments of ``e``, the applied control is the running
    sum of the clipped increments, every clipped part of an increment is
    lost for good and the law acquires an offset after each saturation. It
    is allowed, because the thesis's CSPS tool offers it (Fig. 27), with an
    :class:`IncrementalWithoutIntegrator` warning (a ``UserWarning``);
    ``ia_as_printed=True`` asks for that recursion explicitly and silences it.
``"ER"``, error recalculation, eqs. 2.59-2.64 and Algorithm 2
    under a limit the stored error is the one that would have produced
    ``u_r(k)``: ``e*(k) = (u_r(k) - sum b_ci e(k-i) + sum a_ci u(k-i))/b_c0``,
    and the stored control is ``u_r(k)``.
``"RG"``, reference governor, eqs. 2.70-2.74 and Algorithm 3
    the reference is recalculated instead of the error,
    ``r*(k) = y(k) + (u_r(k) - u_aux)/b_c0``. For a one-degree-of-freedom
    law (``e = r - y``) this stores exactly the same numbers as ER; with a
    reference filter ``F(z)`` in front, the governor acts on the reference
    *entering* the filter, so the filter's memory is corrected too (see
    :class:`ReferenceFilter`).
``"BC"``, back-calculation, eqs. 2.52-2.58 and Algorithm 1
    only for the parallel PID (:class:`BackCalculationPID`): the integral
    part is corrected by ``(T_s/T_t)(u_r(k) - u(k))``.

Every scheme is bumpless: while ``u_r(k) = u(k)`` it stores the same numbers
as the plain law, so switching it on or off does not change an unsaturated
response. Because each law only needs ``u_r(k)``, the same code serves
magnitude limits, rate limits and the interval of constraint mapping
(:mod:`deadtime.mapping`): whatever made ``u_r`` differ from ``u``.
"""

from __future__ import annotations

import warnings

import numpy as np

from .limits import ControlLimiter
from .polynomials import normalized
from .validation import check_real

__all__ = ["SCHEMES", "AntiWindupLaw", "BackCalculationPID", "ReferenceFilter", "ControlPath", "check_scheme",
           "IncrementalWithoutIntegrator"]

SCHEMES = (None, "IA", "BC", "ER", "RG")
_TOL = 1e-12


class IncrementalWithoutIntegrator(UserWarning):
    """``antiwindup="IA"`` on a law without integral action: it runs, but it is no anti-windup.

    The incremental algorithm (eqs. 2.49-2.51) adds each increment of the
    law to the applied control. A law without an integrator (``A_c(1) !=
    0``) has no operating point of its own to come back to, so the clipped
    part of every increment is lost for good and the law keeps an offset
    after each saturation. Filter it with :func:`warnings.simplefilter` or
    pass ``ia_as_printed=True`` to :class:`AntiWindupLaw` when that is the
    point (the lessons show it).

    Parameters
    ----------
    *args : object
        As for any warning: the message, which says what the law will do.
    **kwargs
        None are accepted (the constructor is the built-in warning's).

    Examples
    --------
    >>> import warnings
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     law = AntiWindupLaw([0.5], [1.0], "IA")          # a pure gain
    >>> caught[0].category.__name__, issubclass(caught[0].category, UserWarning)
    ('IncrementalWithoutIntegrator', True)
    """


def check_scheme(scheme, allow_bc=True):
    """Validate the name of an anti-windup scheme of section 2.3 and return it in capitals.

    Parameters
    ----------
    scheme : None or str
        ``None`` (no anti-windup) or one of "IA" (incremental algorithm,
        eqs. 2.49-2.51), "BC" (back-calculation, eqs. 2.52-2.58), "ER"
        (error recalculation, eqs. 2.59-2.64) or "RG" (reference governor,
        eqs. 2.70-2.74), in any case.
    allow_bc : bool, optional
        Whether "BC" is accepted (default True). Back-calculation needs the
        parallel PID form, so controllers other than PIDs pass False.

    Returns
    -------
    None or str
        ``None`` or the upper-case name.

    Raises
    ------
    ValueError
        For an unknown name, or "BC" with ``allow_bc=False``.

    Examples
    --------
    >>> check_scheme("er"), check_scheme(None)
    ('ER', None)
    >>> check_scheme("BC", allow_bc=False)            # doctest: +ELLIPSIS
    Traceback (most recent call last):
        ...
    ValueError: antiwindup='BC' (back-calculation, eqs. 2.52-2.58) needs the parallel PID form...
    """
    if scheme is None:
        return None
    if not isinstance(scheme, str) or scheme.upper() not in SCHEMES[1:]:
        raise ValueError(f"antiwindup must be None, 'IA', 'BC', 'ER' or 'RG', got {scheme!r}")
    scheme = scheme.upper()
    if scheme == "BC" and not allow_bc:
        raise ValueError(
            "antiwindup='BC' (back-calculation, eqs. 2.52-2.58) needs the parallel PID form and its integral "
            "part; it exists for PID controllers (SeriesPID.controller). For other controllers use 'IA', "
            "'ER' or 'RG'"
        )
    return scheme


class AntiWindupLaw:
    """``u = B_c(z^-1)/A_c(z^-1) e`` run sample by sample with an anti-windup scheme.

    Parameters
    ----------
    num, den : sequences
        ``B_c`` and ``A_c`` in ascending powers of ``z^-1`` (eq. 2.48);
        ``den`` is normalised so that ``a_c0 = 1``.
    scheme : None, "IA", "ER" or "RG"
        See the module docstring. ER and RG divide by ``b_c0``, which must be
        non-zero (a controller with a pure delay in front cannot recalculate
        its current error).
    ia_as_printed : bool
        For "IA" only: run eq. 2.49 literally, on the increments of ``e`` with
        the whole ``A_c``, to show in the lessons what goes wrong. Without it
        "IA" divides the integrator out of a law with integral action; a law
        without integral action runs eq. 2.49 literally too (there is no
        integrator to divide out) and an :class:`IncrementalWithoutIntegrator`
        warning says that the law will lose every clipped part of its
        increments. ``ia_as_printed=True`` asks for it on purpose: no warning.

    The direct form keeps the last ``q`` errors and ``s`` controls
    (``q = len(num) - 1``, ``s = len(den) - 1``), or their increments for IA,
    exactly as the equations are written. :meth:`compute` stores the sample
    as if nothing saturated; :meth:`correct` then rewrites the newest entries
    when the applied control differs (a law whose ``correct`` is never
    called is simply the linear controller).

    Examples
    --------
    The PI ``(0.6 - 0.5 z^-1)/(1 - z^-1)`` (``b_c0 = 0.6``) wants 0.6; the
    actuator applies 0.5. Error recalculation stores
    ``e*(k) = e(k) + (u_r(k) - u(k))/b_c0`` (eq. 2.62), so the next control
    starts from the applied 0.5 instead of the wanted 0.6:

    >>> law = AntiWindupLaw([0.6, -0.5], [1.0, -1.0], "ER")
    >>> law.compute(1.0)
    0.6
    >>> round(law.correct(0.5), 6)              # e*(k) - e(k) = -0.1/0.6
    -0.166667
    >>> round(law.compute(1.0), 6)              # 0.6 - 0.5 e*(k-1) + u_r(k-1)
    0.683333

    Windup in numbers: ten samples of error 1 against an actuator limited to
    ``[0, 1]``, then the error turns to -0.5. Without anti-windup the law's
    memory has wound up to ``u = 1.5`` and its control is still 0.7; IA and
    ER continue from the applied 1 (they differ in the past error they keep:
    IA the real one, ER the recalculated ``e*``):

    >>> for scheme in (None, "IA", "ER"):
    ...     law = AntiWindupLaw([0.6, -0.5], [1.0, -1.0], scheme)
    ...     for e in [1.0] * 10 + [-0.5]:
    ...         u = law.compute(e)
    ...         _ = law.correct(min(max(u, 0.0), 1.0))    # the actuator clips to [0, 1]
    ...     print(scheme, f"{u:.4f}")
    None 0.7000
    IA 0.2000
    ER 0.4991

    IA on a pure gain ``u = 0.5 e`` (no integral action) behind the limits
    ``[-1, 1]``: the applied control is the running sum of the clipped
    increments. The error 4 asks for 2, the actuator applies 1, and the lost
    1 is never made up: when the error falls to 1 the law applies
    ``1 + 0.5 (1 - 4) = -0.5`` instead of ``0.5``:

    >>> law = AntiWindupLaw([0.5], [1.0], "IA", ia_as_printed=True)   # explicit: no warning
    >>> for e in (4.0, 1.0):
    ...     u = law.compute(e)
    ...     _ = law.correct(min(max(u, -1.0), 1.0))
    ...     print(f"{u:.2f}")
    2.00
    -0.50
    """

    __slots__ = ("b", "a", "scheme", "_e", "_u", "_de", "_du", "_e_prev", "_u_prev", "_last",
                 "_ib", "_ia", "_velocity")

    def __init__(self, num, den, scheme=None, *, ia_as_printed=False):
        self.b, self.a = normalized(num, den)
        scheme = check_scheme(scheme, allow_bc=False)
        # IA: the law of the increments. With an integrator in A_c it is B_c/A' acting on e (velocity
        # form); otherwise B_c/A_c acting on the increments of e (eq. 2.49).
        self._velocity = False
        self._ib, self._ia = self.b, self.a
        if scheme == "IA" and not ia_as_printed:
            a_arr = np.array(self.a)
            if len(self.a) < 2 or abs(a_arr.sum()) > 1e-9 * np.abs(a_arr).sum():
                warnings.warn(
                    "antiwindup='IA' on a controller without integral action (A_c(1) != 0): there is no "
                    "integrator to keep outside the law, so the incremental algorithm (eqs. 2.49-2.51) makes the "
                    "applied control the running sum of the clipped increments; every clipped part of an "
                    "increment is lost for good and the law acquires an offset after each saturation. This is "
                    "not anti-windup for this law: use 'ER' or 'RG' to keep its operating point "
                    "(ia_as_printed=True runs it on purpose without this warning)",
                    IncrementalWithoutIntegrator, stacklevel=2)
            else:
                q, _ = np.polynomial.polynomial.polydiv(a_arr, [1.0, -1.0])
                self._velocity = True
                self._ia = [float(v) for v in q] if q.size else [1.0]
        if scheme in ("ER", "RG") and abs(self.b[0]) < 1e-14:
            raise ValueError(
                f"antiwindup={scheme!r} divides by b_c0 (eqs. 2.62, 2.71), but this controller has b_c0 = 0; "
                "use 'IA'"
            )
        self.scheme = scheme
        self.reset()

    @property
    def b0(self):
        return self.b[0]

    def reset(self):
        """Back to rest: all stored errors, controls and increments are zero."""
        q, s = len(self.b) - 1, len(self.a) - 1
        self._e = [0.0] * (q + 1)      # e(k) ... e(k-q)   (index 0 is the newest, filled by compute)
        self._u = [0.0] * (s + 1)      # u(k) ... u(k-s)
        self._de = [0.0] * len(self._ib)   # IA: the law's input (e, or its increments) ...
        self._du = [0.0] * len(self._ia)   # ... and the increments of u
        self._e_prev = 0.0
        self._u_prev = 0.0
        self._last = None

    def compute(self, e):
        """Control ``u(k)`` of eq. 2.59 (IA: eqs. 2.49-2.50) for the error ``e(k)``; the sample is stored as unsaturated.

        Parameters
        ----------
        e : float
            Error ``e(k)`` (for a 2DOF controller, ``F r(k) - y(k)``).

        Returns
        -------
        float
            The law's control ``u(k)``, before any limit.
        """
        b, a = self.b, self.a
        e = float(e)
        if self.scheme == "IA":
            x = e if self._velocity else e - self._e_prev              # eq. 2.49 (or its velocity form)
            _push(self._de, x)
            ib, ia = self._ib, self._ia
            du = 0.0
            for i, v in enumerate(self._de):
                du += ib[i] * v
            for i in range(1, len(self._du)):
                du -= ia[i] * self._du[i - 1]
            _push(self._du, du)
            u_prev = self._u_prev
            u = u_prev + du                                            # eq. 2.50
            self._e_prev, self._u_prev = e, u
            self._last = (e, u, u_prev)
            return u
        _push(self._e, e)                                              # eq. 2.59
        u = 0.0
        for i, v in enumerate(self._e):
            u += b[i] * v
        for i in range(1, len(self._u)):
            u -= a[i] * self._u[i - 1]
        _push(self._u, u)
        self._last = (e, u, 0.0)
        return u

    def correct(self, u_applied):
        """Rewrite this sample's memories per the scheme, the actuator having applied ``u_applied``.

        Nothing changes when ``u_applied`` equals the computed ``u(k)``
        (bumpless), when the scheme is None, or when :meth:`compute` has not
        been called since the last correction. Otherwise IA stores the
        increment ``u_r(k) - u(k-1)`` (eq. 2.51); ER and RG store
        ``u_r(k)`` and the error ``e*(k)`` that would have produced it
        (eq. 2.64, Algorithm 2 lines 11-13).

        Parameters
        ----------
        u_applied : float
            The control ``u_r(k)`` the actuator really applied.

        Returns
        -------
        float
            ``e*(k) - e(k) = (u_r(k) - u(k))/b_c0`` for ER and RG (what the
            reference governor adds to the reference, eq. 2.71); 0.0 otherwise.
        """
        if self._last is None or self.scheme is None:
            return 0.0
        e, u, u_prev = self._last
        self._last = None
        ur = float(u_applied)
        if abs(ur - u) <= _TOL * max(1.0, abs(u)):
            return 0.0
        if self.scheme == "IA":                                        # eq. 2.51
            self._du[0] = ur - u_prev
            self._u_prev = ur
            return 0.0
        b, a = self.b, self.a                                          # Algorithm 2, lines 11-13 (eq. 2.64)
        aux1 = ur
        for i in range(1, len(self._u)):
            aux1 += a[i] * self._u[i]
        aux2 = 0.0
        for i in range(1, len(self._e)):
            aux2 += b[i] * self._e[i]
        e_star = (aux1 - aux2) / b[0]
        self._e[0] = e_star
        self._u[0] = ur
        return e_star - e


def _push(hist, value):
    """Shift a newest-first history by one sample and put ``value`` in front."""
    for i in range(len(hist) - 1, 0, -1):
        hist[i] = hist[i - 1]
    if hist:
        hist[0] = value


class ReferenceFilter:
    """``r_f = F(z^-1) r`` in direct form, whose current input can be corrected (for the reference governor).

    :meth:`compute` returns ``r_f(k)``; :meth:`correct` replaces the stored
    reference by ``r*(k) = r(k) + shift/f_0`` so that ``r_f(k)`` moves by ``shift``.

    Parameters
    ----------
    num, den : sequences of float
        ``F = num/den`` in ascending powers of ``z^-1``; ``den`` is
        normalised so that its first coefficient is 1. The reference governor
        needs ``f_0 = num[0] != 0``.

    Examples
    --------
    With ``F = 0.5/(1 - 0.5 z^-1)`` a unit reference gives ``r_f = 0.5``; to
    lower that by 0.1 the governor must store ``r* = 1 - 0.1/0.5 = 0.8``:

    >>> f = ReferenceFilter([0.5], [1.0, -0.5])
    >>> f.compute(1.0)
    0.5
    >>> round(f.correct(-0.1), 6)
    0.8
    >>> round(f.compute(1.0), 6)                # 0.5 * 1 + 0.5 * (0.5 - 0.1)
    0.7
    """

    __slots__ = ("b", "a", "_r", "_rf")

    def __init__(self, num, den):
        self.b, self.a = normalized(num, den)
        self.reset()

    @property
    def f0(self):
        return self.b[0]

    def reset(self):
        """Back to rest: zero past references and filter outputs."""
        self._r = [0.0] * len(self.b)
        self._rf = [0.0] * len(self.a)

    def compute(self, r):
        """The filtered reference ``r_f(k) = F(z^-1) r(k)``.

        Parameters
        ----------
        r : float
            Reference ``r(k)`` entering the filter.

        Returns
        -------
        float
        """
        b, a = self.b, self.a
        _push(self._r, float(r))
        rf = 0.0
        for i, v in enumerate(self._r):
            rf += b[i] * v
        for i in range(1, len(self._rf)):
            rf -= a[i] * self._rf[i - 1]
        _push(self._rf, rf)
        return rf

    def correct(self, shift):
        """Move this sample's output by ``shift``: the stored reference becomes ``r*(k) = r(k) + shift/f_0``.

        Parameters
        ----------
        shift : float
            Change of ``r_f(k)`` (0 leaves the filter as it is).

        Returns
        -------
        float
            The stored reference ``r*(k)``.
        """
        if shift:
            self._r[0] += shift / self.b[0]
            self._rf[0] += shift
        return self._r[0]


class BackCalculationPID:
    """The parallel PID of eq. (2.52) with back-calculation (eqs. 2.53-2.58, Algorithm 1).

    ``u = K_p e + K_i/s e + K_d s/(T_f s + 1) e``, discretized part by part:

    ``method="backward"``
        exactly eqs. 2.54-2.56: ``u_i(k) = u_i(k-1) + K_i T_s e(k)`` and
        ``u_d(k) = (K_d [e(k) - e(k-1)] + T_f u_d(k-1))/(T_f + T_s)``
        (the thesis calls the derivative filter time ``alpha`` there);
    ``method="tustin"``
        the same three parts by Tustin's method. Tustin's map is linear, so
        the sum is exactly the Tustin discretization of the whole PID: the
        law equals :class:`deadtime.PIDController` while nothing saturates.

    When the applied control differs from ``u(k)`` the integral part becomes
    ``u_i*(k) = u_i(k) + (T_s/T_t)(u_r(k) - u(k))`` (eq. 2.57). Algorithm 1
    also re-forms ``u(k)`` with ``u_i*``; with ``T_t >= T_s`` that value lies
    between ``u(k)`` and ``u_r(k)``, so the actuator applies ``u_r(k)`` either
    way and doing the correction at :meth:`correct` gives the same loop.

    ``Tt`` (the tracking time, seconds) must be given and be at least ``T_s``:
    with ``T_t < T_s`` Algorithm 1's re-formed control would overshoot
    ``u_r(k)`` and the two implementations would differ. A common choice is
    Åström and Hägglund's ``sqrt(T_i T_d)`` of the series PID, which is what
    :meth:`deadtime.SeriesPID.controller` uses by default.

    Parameters
    ----------
    Kp : float
        Proportional gain.
    Ki : float
        Integral gain (1/s; non-zero: back-calculation acts on the integral part).
    Kd : float
        Derivative gain (seconds; 0 gives a PI). It may be negative when the
        "derivative" part is a lag (see :meth:`deadtime.SeriesPID.parallel`).
    Tf : float
        Time constant of the derivative filter (seconds; eq. 2.52's
        ``alpha``). ``>= 0``, and ``> 0`` when ``Kd != 0``; with
        ``method="backward"`` also ``-Ts/2 < Tf < 0`` (a discrete PID from a
        GPC can have a negative one, eq. 5.48).
    Ts : float
        Sampling period (seconds, > 0).
    Tt : float
        Tracking time (seconds, ``>= Ts``): the integral part recovers
        ``Ts/Tt`` of the saturation error per sample.
    method : {"tustin", "backward"}, optional
        Discretization of the parts (default "tustin"; see above).

    Examples
    --------
    A PI with ``Kp = 0.5``, ``Ki = 1`` s^-1, ``Ts = 0.1`` s, ``Tt = 0.5`` s,
    by backward differences: the error 1 gives ``0.5 + 0.1 = 0.6``; the
    actuator applies 0.4, so the integral part loses ``(0.1/0.5) 0.2 = 0.04``
    (eq. 2.57):

    >>> law = BackCalculationPID(0.5, 1.0, 0.0, 0.0, Ts=0.1, Tt=0.5, method="backward")
    >>> law.compute(1.0)
    0.6
    >>> law.correct(0.4)
    0.0
    >>> round(law.u_i, 6), round(law.compute(1.0), 6)
    (0.06, 0.66)
    """

    scheme = "BC"

    def __init__(self, Kp, Ki, Kd, Tf, Ts, Tt, method="tustin"):
        for name, v in (("Kp", Kp), ("Ki", Ki), ("Kd", Kd), ("Tf", Tf), ("Ts", Ts)):
            check_real(name, v)
        if Ki == 0:
            raise ValueError("back-calculation needs integral action: Ki must be non-zero")
        if Ts <= 0:
            raise ValueError(f"Ts must be > 0, got {Ts!r}")
        if Tf < 0 and (method == "tustin" or Tf <= -Ts / 2):
            raise ValueError(
                f"Tf = {Tf!r}: the derivative filter must be stable; Tf >= 0, or with method='backward' "
                f"Tf > -Ts/2 (a discrete PID from a GPC can have a negative filter parameter, eq. 5.48)"
            )
        if method not in ("tustin", "backward"):
            raise ValueError(f"method must be 'tustin' or 'backward', got {method!r}")
        self.Kp, self.Ki, self.Kd, self.Tf, self.Ts = float(Kp), float(Ki), float(Kd), float(Tf), float(Ts)
        self.method = method
        self.Tt = check_real("Tt (tracking time, seconds)", Tt, low=float(Ts), low_text=f"Ts = {Ts:g}")
        if method == "backward" and self.Tf == 0.0 and self.Kd != 0.0:
            raise ValueError("method='backward' with Kd != 0 needs Tf > 0")
        if method == "tustin" and self.Tf == 0.0 and self.Kd != 0.0:
            raise ValueError("an unfiltered derivative (Tf = 0) has no Tustin form; give Tf > 0")
        self.reset()

    def reset(self):
        """Back to rest: zero integral and derivative parts and past error."""
        self.u_i = 0.0
        self.u_d = 0.0
        self._e_prev = 0.0
        self._u = None

    def compute(self, e):
        """Control ``u(k) = u_p(k) + u_i(k) + u_d(k)`` (eq. 2.53) for ``e(k)``; the parts are stored as unsaturated.

        Parameters
        ----------
        e : float
            Error ``e(k)``.

        Returns
        -------
        float
            The law's control ``u(k)``, before any limit.
        """
        e = float(e)
        Ts = self.Ts
        up = self.Kp * e                                                          # eq. 2.54
        if self.method == "backward":
            ui = self.u_i + self.Ki * Ts * e                                       # eq. 2.55
            ud = (self.Kd * (e - self._e_prev) + self.Tf * self.u_d) / (self.Tf + Ts) if self.Kd else 0.0
        else:
            ui = self.u_i + 0.5 * self.Ki * Ts * (e + self._e_prev)
            if self.Kd:
                ud = (2 * self.Kd * (e - self._e_prev) - (Ts - 2 * self.Tf) * self.u_d) / (2 * self.Tf + Ts)
            else:
                ud = 0.0
        u = up + ui + ud                                                           # eq. 2.53
        self.u_i, self.u_d, self._e_prev = ui, ud, e
        self._u = u
        return u

    def correct(self, u_applied):
        """Back-calculation: ``u_i(k) += (Ts/Tt)(u_r(k) - u(k))`` when they differ (eq. 2.57).

        Parameters
        ----------
        u_applied : float
            The control ``u_r(k)`` the actuator really applied.

        Returns
        -------
        float
            Always 0.0 (the error is not recalculated; the return value keeps
            the interface of :meth:`AntiWindupLaw.correct`).
        """
        u = self._u
        self._u = None
        if u is None:
            return 0.0
        e_cf = float(u_applied) - u
        if abs(e_cf) > _TOL * max(1.0, abs(u)):
            self.u_i += self.Ts / self.Tt * e_cf
        return 0.0

    def polynomials(self):
        """The linear law (no saturation) as ``(num, den)`` in ascending powers of ``z^-1``, ``den[0] = 1``.

        Returns
        -------
        (numpy.ndarray, numpy.ndarray)
            The product of the parts' denominators, not reduced: a PI
            (``Kd = 0``) by Tustin's method keeps a cancelling pole-zero pair
            at ``z = -1``.
        """
        Ts, Kp, Ki, Kd, Tf = self.Ts, self.Kp, self.Ki, self.Kd, self.Tf
        P = np.polynomial.polynomial
        if self.method == "backward":
            ni, di = np.array([Ki * Ts]), np.array([1.0, -1.0])
            nd, dd = Kd * np.array([1.0, -1.0]), np.array([Tf + Ts, -Tf])
        else:
            ni, di = 0.5 * Ki * Ts * np.array([1.0, 1.0]), np.array([1.0, -1.0])
            nd, dd = 2 * Kd * np.array([1.0, -1.0]), np.array([2 * Tf + Ts, Ts - 2 * Tf])
        den = P.polymul(di, dd)
        num = P.polyadd(P.polyadd(Kp * den, P.polymul(ni, dd)), P.polymul(nd, di))
        return num / den[0], den / den[0]


class ControlPath:
    """Reference filter, law and limits of one controller: ``u = law(F r - y_fb)``, clipped, with anti-windup.

    Shared by :class:`deadtime.LinearController` (``y_fb = y``) and
    :class:`deadtime.FilteredSmithPredictor` (``y_fb`` = the prediction
    ``y_p``). ``F`` is (num, den) in powers of ``z^-1`` or None; ``law`` an
    :class:`AntiWindupLaw` or :class:`BackCalculationPID`; ``limits`` and
    ``mapping`` those of :class:`deadtime.limits.ControlLimiter`.

    After :meth:`compute`: ``u_unconstrained`` (the law's control) and
    ``active_limit`` (the limit the returned control sits on, or ""); after
    :meth:`update`: ``r_governed``, the reference the filter stored (the
    reference governor's ``r*(k)``, otherwise ``r(k)``).

    Parameters
    ----------
    law : AntiWindupLaw or BackCalculationPID
        The feedback law and its anti-windup scheme.
    F : (num, den) or None, optional
        Reference filter in ascending powers of ``z^-1`` (default: none,
        ``F = 1``). The reference governor needs ``num[0] != 0``.
    limits : Limits, optional
        Limits the controller enforces itself (default: none).
    mapping : object, optional
        Constraint mapping for the output limits in ``limits`` (section
        3.2.1), e.g. a :class:`deadtime.ConstraintMapping`.

    Examples
    --------
    Reference governor (eqs. 2.70-2.74) behind ``F = 0.5/(1 - 0.5 z^-1)``:
    the PI ``(0.6 - 0.5 z^-1)/(1 - z^-1)`` wants ``0.6 * 0.5 = 0.3`` for a
    unit step, the limit is 0.2, so the governor stores the reference
    ``r* = 2/3`` whose filtered value ``1/3`` gives exactly ``0.6/3 = 0.2``:

    >>> import deadtime as dt
    >>> law = AntiWindupLaw([0.6, -0.5], [1.0, -1.0], "RG")
    >>> path = ControlPath(law, F=([0.5], [1.0, -0.5]), limits=dt.Limits(u=(0.0, 0.2)))
    >>> u = path.compute(1.0, 0.0, 0.0)
    >>> round(u, 6), round(path.u_unconstrained, 6), path.active_limit
    (0.2, 0.3, 'u_max')
    >>> path.update(u)
    >>> round(path.r_governed, 6)
    0.666667
    """

    def __init__(self, law, F=None, limits=None, mapping=None):
        self.law = law
        self.scheme = law.scheme
        self.ref = None if F is None else ReferenceFilter(*F)
        if self.scheme == "RG" and self.ref is not None and abs(self.ref.f0) < 1e-14:
            raise ValueError("antiwindup='RG' needs a reference filter with f_0 != 0 (it divides by it)")
        self.limiter = ControlLimiter(limits, mapping)
        self.reset()

    def reset(self):
        """Back to rest: the law, the reference filter and the limiter are reset."""
        self.law.reset()
        if self.ref is not None:
            self.ref.reset()
        self.limiter.reset()
        self.u_unconstrained = 0.0
        self.active_limit = ""
        self.r_governed = 0.0

    def compute(self, r, y_fb, y):
        """Control ``u(k) = law(F r(k) - y_fb(k))``, clipped into the limits the controller knows.

        Parameters
        ----------
        r : float
            Reference ``r(k)``.
        y_fb : float
            The fed-back signal: the measured output for a plain controller,
            the prediction ``y_p(k)`` for a Smith predictor.
        y : float
            Measured output ``y(k)`` (for the predictions of constraint mapping).

        Returns
        -------
        float
            The control to send (``u_unconstrained`` keeps the law's value).
        """
        self.r_governed = float(r)
        rf = self.ref.compute(r) if self.ref is not None else float(r)
        u = self.law.compute(rf - y_fb)
        self.u_unconstrained = u
        u, self.active_limit = self.limiter.clip(u, y)
        return u

    def update(self, u_applied):
        """Tell the law and the limiter the applied control; the reference governor then corrects the filter.

        Parameters
        ----------
        u_applied : float
            The control ``u_r(k)`` the actuator really applied.
        """
        corr = self.law.correct(u_applied)
        if corr and self.scheme == "RG":
            # the governor changes the reference entering F (eq. 2.71)
            self.r_governed = self.ref.correct(corr) if self.ref is not None else self.r_governed + corr
        self.limiter.update(u_applied)
