"""Continuous plants with an exact dead time.

A :class:`DelayedTF` is a rational transfer function times ``exp(-delay*s)``:

    P(s) = num(s) / den(s) * e^(-L s)

with ``num`` and ``den`` in descending powers of ``s`` (the convention of
python-control and numpy) and the dead time ``L`` in seconds (or in whatever
time unit the model uses; the course keeps one unit per example).

The three first-order models of the thesis (section 2.1.3) have constructors:
:func:`fopdt`, :func:`ipdt` and :func:`ufopdt`.
"""

from __future__ import annotations

import numbers

import numpy as np

from .parse import parse_transfer_function
from .polynomials import trim
from .validation import ParameterTypeError, check_nonnegative, check_nonzero, check_positive, is_real

__all__ = ["DelayedTF", "fopdt", "ipdt", "ufopdt", "parse_plant", "as_delayed_tf"]


def _as_poly(coeffs, name):
    """Return a 1-D float array of polynomial coefficients with leading zeros removed."""
    if isinstance(coeffs, numbers.Number):
        coeffs = [coeffs]
    try:
        arr = np.atleast_1d(np.asarray(coeffs, dtype=float))
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be a sequence of real numbers, got {coeffs!r}") from exc
    if arr.ndim != 1:
        raise ValueError(f"{name} must be one-dimensional (descending powers of s), got shape {arr.shape}")
    if arr.size == 0:
        raise ValueError(f"{name} must have at least one coefficient")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} has a non-finite coefficient: {arr.tolist()}")
    return trim(arr, descending=True)


def _check_delay(delay):
    return check_nonnegative("delay (dead time, seconds)", delay)


class DelayedTF:
    """A continuous SISO transfer function with an exact input dead time.

    Parameters
    ----------
    num, den : array_like
        Numerator and denominator coefficients in descending powers of ``s``.
    delay : float, optional
        Dead time ``L >= 0`` in seconds.

    The model must be proper (``deg num <= deg den``) and non-zero. The
    denominator is scaled so that its leading coefficient is 1.

    Examples
    --------
    >>> P = DelayedTF([1.0], [1.0, 1.0], delay=2.0)   # e^(-2s)/(s+1)
    >>> print(f"{abs(P.freqresp(1.0)):.6f}")
    0.707107
    """

    __array_priority__ = 100  # so that numpy scalars defer to our __rmul__

    def __init__(self, num, den, delay=0.0):
        num = _as_poly(num, "num")
        den = _as_poly(den, "den")
        if not np.any(den):
            raise ValueError("den must not be the zero polynomial")
        if not np.any(num):
            raise ValueError("num is zero: the plant would have no effect on the output")
        if num.size > den.size:
            raise ValueError(
                f"the transfer function is improper (numerator degree {num.size - 1} > "
                f"denominator degree {den.size - 1}); a physical plant must be proper"
            )
        lead = den[0]
        self.num = num / lead
        self.den = den / lead
        if not (np.any(self.num) and np.all(np.isfinite(self.num)) and np.all(np.isfinite(self.den))):
            raise ValueError("the coefficients over- or underflow when the denominator is made monic; rescale them")
        self.delay = _check_delay(delay)

    # ------------------------------------------------------------------ basics
    @property
    def order(self):
        """Degree of the denominator."""
        return self.den.size - 1

    @property
    def is_strictly_proper(self):
        return self.num.size < self.den.size

    def poles(self):
        """Poles of the rational part (roots of ``den``)."""
        return np.roots(self.den) if self.order else np.zeros(0)

    def zeros(self):
        """Zeros of the rational part (roots of ``num``)."""
        return np.roots(self.num) if self.num.size > 1 else np.zeros(0)

    def dcgain(self):
        """Static gain P(0); ``inf`` for plants with an integrator."""
        d0 = self.den[-1]
        n0 = self.num[-1]
        if d0 == 0:
            return np.inf if n0 != 0 else np.nan
        return n0 / d0

    def __call__(self, s):
        """Evaluate P(s) at complex ``s`` (scalar or array), delay included."""
        s = np.asarray(s, dtype=complex)
        return np.polyval(self.num, s) / np.polyval(self.den, s) * np.exp(-self.delay * s)

    def freqresp(self, w):
        """Frequency response ``P(jw) = num(jw)/den(jw) e^(-jwL)`` with the exact delay.

        Parameters
        ----------
        w : float or array_like
            Angular frequencies in rad/s (``w >= 0`` in the usual plots).

        Returns
        -------
        complex ndarray
            ``P(jw)``, with the shape of ``w``.

        Examples
        --------
        For ``2 e^(-3s)/(4s + 1)`` at the corner frequency ``1/T = 0.25`` rad/s the
        gain is ``2/sqrt(2)`` and the phase ``-pi/4 - L w = -0.785 - 0.75`` rad:

        >>> import numpy as np
        >>> r = fopdt(2.0, 4.0, 3.0).freqresp(0.25)
        >>> print(f"{abs(r):.4f} {np.angle(r):.4f}")
        1.4142 -1.5354
        """
        w = np.asarray(w, dtype=float)
        return self(1j * w)

    # ------------------------------------------------------------ conversions
    def to_tf(self, pade=None):
        """Rational part as a python-control ``TransferFunction``, optionally with a Padé delay.

        The delay is dropped unless ``pade`` is an integer order, in which case
        it is replaced by a Padé approximation of that order (``control.pade``);
        order 1 is the approximant ``(1 - sL/2)/(1 + sL/2)`` of eq. 2.16.

        Parameters
        ----------
        pade : int, optional
            Order of the Padé approximant of ``e^(-Ls)`` (``>= 1``); None drops
            the delay.

        Returns
        -------
        control.TransferFunction
            Continuous (``dt = 0``).

        Examples
        --------
        With ``L = 2`` s the first-order Padé approximant puts a zero at ``s = 2/L = 1``:

        >>> import control
        >>> G = DelayedTF([1.0], [1.0, 1.0], 2.0).to_tf(pade=1)
        >>> control.zeros(G).real.round(6).tolist(), control.poles(G).real.round(6).tolist()
        ([1.0], [-1.0, -1.0])
        """
        import control

        tf = control.tf(self.num, self.den)
        if pade is not None and self.delay > 0:
            nd, dd = control.pade(self.delay, int(pade))
            tf = tf * control.tf(nd, dd)
        return tf

    @classmethod
    def from_tf(cls, tf, delay=0.0):
        """Build from a continuous SISO python-control ``TransferFunction`` and a dead time.

        python-control has no exact delay, so it is given separately. If ``tf``
        is already a :class:`DelayedTF` its delay is kept and ``delay`` is added.

        Parameters
        ----------
        tf : control.TransferFunction or DelayedTF
            Continuous (``dt = 0``), SISO and proper.
        delay : float, optional
            Dead time to attach (seconds, ``>= 0``).

        Returns
        -------
        DelayedTF

        Raises
        ------
        TypeError
            If ``tf`` is neither a python-control transfer function nor a :class:`DelayedTF`.
        ValueError
            If it is discrete or not SISO.

        Examples
        --------
        >>> import control
        >>> print(DelayedTF.from_tf(control.tf([1.0], [1.0, 1.0]), delay=2.0))
        1/(s + 1) * exp(-2*s)
        """
        if isinstance(tf, DelayedTF):
            return cls(tf.num, tf.den, tf.delay + _check_delay(delay))
        try:
            import control
        except ImportError:  # pragma: no cover - control is a hard dependency
            control = None
        if control is None or not isinstance(tf, control.TransferFunction):
            raise TypeError(f"expected a control.TransferFunction or DelayedTF, got {type(tf).__name__}")
        if tf.ninputs != 1 or tf.noutputs != 1:
            raise ValueError("only SISO transfer functions are supported")
        if tf.dt not in (0, None):
            raise ValueError(f"expected a continuous-time transfer function (dt=0), got dt={tf.dt}")
        num = np.asarray(tf.num[0][0], dtype=float)
        den = np.asarray(tf.den[0][0], dtype=float)
        return cls(num, den, delay)

    # ------------------------------------------------------------- algebra
    def __mul__(self, other):
        other = as_delayed_tf(other, allow_scalar=True)
        return DelayedTF(np.polymul(self.num, other.num), np.polymul(self.den, other.den),
                         self.delay + other.delay)

    __rmul__ = __mul__

    def __neg__(self):
        return DelayedTF(-self.num, self.den, self.delay)

    def __eq__(self, other):
        if not isinstance(other, DelayedTF):
            return NotImplemented
        return (self.num.shape == other.num.shape and self.den.shape == other.den.shape
                and np.allclose(self.num, other.num, rtol=1e-12, atol=1e-14)
                and np.allclose(self.den, other.den, rtol=1e-12, atol=1e-14)
                and abs(self.delay - other.delay) <= 1e-12 * max(1.0, self.delay))

    __hash__ = None

    # ------------------------------------------------------------ display
    def __repr__(self):
        return f"DelayedTF(num={self.num.tolist()}, den={self.den.tolist()}, delay={self.delay:g})"

    def __str__(self):
        num = _poly_str(self.num)
        den = _poly_str(self.den)
        delay = f" * exp(-{self.delay:.12g}*s)" if self.delay else ""
        wrap = lambda p, txt: f"({txt})" if np.count_nonzero(p) > 1 or txt.startswith("-") else txt  # noqa: E731
        if den == "1":
            return f"{num}{delay}"
        return f"{wrap(self.num, num)}/{wrap(self.den, den)}{delay}"


def _poly_str(p):
    """Plain-text polynomial in s, in the syntax :func:`parse_plant` reads back."""
    n = p.size - 1
    terms = []
    for i, c in enumerate(p):
        if c == 0:
            continue
        k = n - i
        mag = abs(c)
        coef = f"{mag:.12g}"
        if k == 0:
            body = coef
        else:
            power = "s" if k == 1 else f"s^{k}"
            body = power if mag == 1 else f"{coef}*{power}"
        sign = "-" if c < 0 else "+"
        terms.append((sign, body))
    if not terms:
        return "0"
    first_sign, first = terms[0]
    out = ("-" if first_sign == "-" else "") + first
    for sign, body in terms[1:]:
        out += f" {sign} {body}"
    return out


def as_delayed_tf(obj, allow_scalar=False):
    """Coerce ``obj`` to a :class:`DelayedTF` (the one entry point for "a plant" in the package).

    Accepts a :class:`DelayedTF`, a continuous python-control
    ``TransferFunction`` (no delay), a plant string such as
    ``"1/(s+1)*exp(-2*s)"`` (see :func:`deadtime.parse_plant`) and, with
    ``allow_scalar``, a real number (a static gain).

    Parameters
    ----------
    obj : DelayedTF, control.TransferFunction, str or float
        The plant. A :class:`DelayedTF` is returned as it is (not copied).
    allow_scalar : bool, optional
        Accept a real number as the static gain ``obj e^(0 s)`` (default False).

    Returns
    -------
    DelayedTF

    Raises
    ------
    ParameterTypeError
        If ``obj`` is none of the accepted types (a number without ``allow_scalar``).
    ValueError
        If a string does not parse as a proper plant.

    Examples
    --------
    >>> as_delayed_tf("exp(-s)/s")
    DelayedTF(num=[1.0], den=[1.0, 0.0], delay=1)
    >>> as_delayed_tf(2.0, allow_scalar=True)
    DelayedTF(num=[2.0], den=[1.0], delay=0)
    >>> as_delayed_tf(2.0)
    Traceback (most recent call last):
        ...
    deadtime.validation.ParameterTypeError: expected a DelayedTF, a control.TransferFunction or a plant string, got float
    """
    if isinstance(obj, DelayedTF):
        return obj
    if isinstance(obj, str):
        return parse_plant(obj)
    if allow_scalar and is_real(obj):
        return DelayedTF([float(obj)], [1.0])
    try:
        import control

        if isinstance(obj, control.TransferFunction):
            return DelayedTF.from_tf(obj)
    except ImportError:  # pragma: no cover
        pass
    raise ParameterTypeError(
        f"expected a DelayedTF, a control.TransferFunction or a plant string, got {type(obj).__name__}"
    )


def fopdt(K, tau, L):
    """First-order plus dead time (FOPDT): ``K e^(-L s) / (tau s + 1)`` (section 2.1.3, stable case).

    The stable first-order model of the thesis, ``G_n(s) = K_G/(sT + 1)``
    with the dead time ``L_n``; its step response starts after ``L`` and
    reaches 63 % of ``K`` one time constant later.

    Parameters
    ----------
    K : float
        Static gain, finite and non-zero.
    tau : float
        Time constant ``T`` in seconds, ``> 0``.
    L : float
        Dead time in seconds, ``>= 0``.

    Returns
    -------
    DelayedTF
        With a monic denominator: ``(K/tau) e^(-Ls)/(s + 1/tau)``.

    Examples
    --------
    >>> P = fopdt(2.0, 4.0, 3.0)
    >>> print(P)
    0.5/(s + 0.25) * exp(-3*s)
    >>> float(P.dcgain()), P.poles().tolist()
    (2.0, [-0.25])
    """
    return DelayedTF([check_nonzero("K", K)], [check_positive("tau", tau), 1.0], L)


def ipdt(K, L):
    """Integrating plus dead time (IPDT): ``K e^(-L s) / s`` (section 2.1.3, integrating case).

    The output ramps with slope ``K`` per unit of constant input, ``L``
    seconds after the input changes; the model ``e^-s/s`` is the running
    example of sections 3.1 and 3.2 (eqs. 3.8 and 3.30).

    Parameters
    ----------
    K : float
        Gain (slope of the output per unit input, 1/s), finite and non-zero.
    L : float
        Dead time in seconds, ``>= 0``.

    Returns
    -------
    DelayedTF

    Examples
    --------
    >>> P = ipdt(1.0, 1.0)
    >>> print(P)
    1/s * exp(-1*s)
    >>> P.dcgain()
    inf
    """
    return DelayedTF([check_nonzero("K", K)], [1.0, 0.0], L)


def ufopdt(K, tau, L):
    """Unstable first-order plus dead time (UFOPDT): ``K e^(-L s) / (tau s - 1)`` (section 2.1.3, unstable case).

    Its pole is at ``s = +1/tau``: the Smith predictor cannot control it,
    the filtered Smith predictor can (section 2.1.2).

    Parameters
    ----------
    K : float
        Gain, finite and non-zero (the static gain ``P(0)`` is ``-K``).
    tau : float
        Time constant ``T`` of the unstable pole in seconds, ``> 0``.
    L : float
        Dead time in seconds, ``>= 0``.

    Returns
    -------
    DelayedTF

    Examples
    --------
    The unstable example of Fig. 6, ``e^(-0.4 s)/(s - 1)``:

    >>> P = ufopdt(1.0, 1.0, 0.4)
    >>> print(P)
    1/(s - 1) * exp(-0.4*s)
    >>> P.poles().tolist()
    [1.0]
    """
    return DelayedTF([check_nonzero("K", K)], [check_positive("tau", tau), -1.0], L)


def parse_plant(text, *, max_degree=30):
    """Parse a CSPS-style plant string into a :class:`DelayedTF`.

    Parameters
    ----------
    text : str
        The plant, e.g. ``"2*exp(-5*s)/(s*(s+1)*(0.5*s+1))"``. See the
        grammar in :mod:`deadtime.parse`: numbers, ``s``, ``+ - * /``, ``^`` or ``**``
        with integer exponents, parentheses and ``exp(-L*s)``.
    max_degree : int, optional
        Largest polynomial degree allowed anywhere during parsing.

    Returns
    -------
    DelayedTF
        With a monic denominator and common factors cancelled.

    Raises
    ------
    TypeError
        If ``text`` is not a string.
    ValueError
        For anything that is not a proper, non-zero rational transfer function
        times ``exp(-L*s)`` with ``L >= 0``; the message names the offending
        token and its 0-based position.

    Examples
    --------
    >>> parse_plant("1/(s+1)*exp(-2*s)")
    DelayedTF(num=[1.0], den=[1.0, 1.0], delay=2)
    >>> P = parse_plant("-3*exp(-1.5*s)/(2*s+1)")
    >>> P.num.tolist(), P.den.tolist(), P.delay
    ([-1.5], [1.0, 0.5], 1.5)
    >>> parse_plant("(s+1)/((s+1)*(s+2))")
    DelayedTF(num=[1.0], den=[1.0, 2.0], delay=0)
    >>> parse_plant("1/s^2") == parse_plant("1/s**2") == parse_plant("s^-2")
    True
    >>> parse_plant("exp(-s)^2/s").delay
    2.0
    >>> parse_plant("2s/(s+1)^2")
    Traceback (most recent call last):
        ...
    ValueError: missing operator before name 's' at position 1: implicit multiplication is not allowed, write 2*s
    >>> parse_plant("s^2")
    Traceback (most recent call last):
        ...
    ValueError: the plant is improper (numerator degree 2 > denominator degree 0); a physical plant must be proper
    """
    num, den, delay = parse_transfer_function(text, max_degree=max_degree)
    return DelayedTF(num, den, delay)
