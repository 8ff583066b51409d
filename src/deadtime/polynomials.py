"""Polynomials and rational functions in ``z^-1`` (and the few operations on polynomials in ``s``).

The discrete blocks of the course are fractions of polynomials in
``x = z^-1``, stored as coefficient arrays in **ascending** powers (``p[i]``
multiplies ``x^i``, the convention of :mod:`numpy.polynomial`): the model
``A(z^-1) y = z^-d B(z^-1) u(k-1)`` of eq. 2.27, the controller
``B_c/A_c`` of eq. 2.48, the filters ``F`` and ``F_r``. Continuous plants keep
python-control's convention (descending powers of ``s``); the two functions
that serve both say so with ``descending=True``.

What is here, once, for the whole package:

* :func:`normalized` (``den[0] = 1``) and :func:`trim` (drop the zero
  coefficients of the highest powers);
* :func:`cancel_common_roots`: remove the factors a numerator and a
  denominator share, with a check that the reduced fraction is the same
  function;
* :func:`unit_circle_winding` and :func:`count_zeros_in_unit_disc`: how many
  zeros a polynomial in ``x`` has inside the unit disc (poles of ``z`` outside
  the unit circle), by the argument principle, which stays reliable at the
  degrees that a dead time of a few hundred samples gives;
* :func:`evaluate_z`: a fraction in ``z^-1`` at ``z = e^{j w Ts}``;
* :func:`tf_to_z`, :func:`z_to_tf` and :func:`z_fraction`: python-control
  transfer functions (and the other ways a user may write a discrete block)
  to coefficient arrays in ``z^-1``, and back.
"""

from __future__ import annotations

import numpy as np
from numpy.polynomial import polynomial as npoly

from .validation import ParameterTypeError, is_real

__all__ = [
    "normalized",
    "trim",
    "cancel_common_roots",
    "unit_circle_winding",
    "count_zeros_in_unit_disc",
    "evaluate_z",
    "tf_to_z",
    "z_to_tf",
    "z_fraction",
]


# ------------------------------------------------------------ normal forms
def normalized(num, den):
    """Coefficients in powers of ``z^-1`` as float lists, scaled so that ``den[0] = 1``, trailing zeros dropped.

    Plain lists because the sample-by-sample filters run on Python floats
    (faster than numpy for the few coefficients of a controller).

    Parameters
    ----------
    num, den : array_like
        Numerator and denominator in ascending powers of ``z^-1``.

    Returns
    -------
    (list of float, list of float)

    Raises
    ------
    ValueError
        If ``den[0]`` is 0 or a coefficient is not finite.

    Examples
    --------
    >>> normalized([1.0, 0.5, 0.0], [2.0, -1.0])
    ([0.5, 0.25], [1.0, -0.5])
    """
    b = [float(v) for v in np.atleast_1d(np.asarray(num, dtype=float))]
    a = [float(v) for v in np.atleast_1d(np.asarray(den, dtype=float))]
    if not a or a[0] == 0.0:
        raise ValueError("den[0] (the leading denominator coefficient) must be non-zero")
    if not all(np.isfinite(b)) or not all(np.isfinite(a)):
        raise ValueError("filter coefficients must be finite")
    a0 = a[0]
    b = [v / a0 for v in b]
    a = [v / a0 for v in a]
    while len(b) > 1 and b[-1] == 0.0:
        b.pop()
    while len(a) > 1 and a[-1] == 0.0:
        a.pop()
    return b, a


def trim(p, descending=False):
    """Drop the zero coefficients of the highest powers; the zero polynomial is ``[0.0]``.

    Parameters
    ----------
    p : array_like
        Coefficients, in ascending powers (default) or descending ones.
    descending : bool
        True for python-control's order (the highest power first): the
        zeros are then dropped from the front.

    Returns
    -------
    ndarray of float

    Examples
    --------
    >>> trim([1.0, 2.0, 0.0, 0.0]).tolist()                 # 1 + 2x
    [1.0, 2.0]
    >>> trim([0.0, 0.0, 1.0, 2.0], descending=True).tolist()  # s + 2
    [1.0, 2.0]
    """
    p = np.atleast_1d(np.asarray(p, dtype=float))
    nz = np.flatnonzero(p)
    if nz.size == 0:
        return np.zeros(1)
    return p[nz[0]:].copy() if descending else p[: nz[-1] + 1].copy()


# -------------------------------------------------------- common factors
def _roots(p):
    """Roots of ``p`` (descending), or ``None`` if they cannot be computed reliably."""
    if p.size < 2:
        return np.zeros(0, dtype=complex)
    try:
        z = np.roots(p)
    except (np.linalg.LinAlgError, ValueError, FloatingPointError):
        return None
    return z if np.all(np.isfinite(z)) else None


def _sample_points(num, den):
    """Complex test points spread over the scales of the roots of num and den."""
    mags = []
    for p in (num, den):
        z = _roots(p)
        if z is not None:
            mags.extend(abs(z[z != 0]))
    lo, hi = (min(mags), max(mags)) if mags else (1.0, 1.0)
    radii = np.geomspace(lo / 10, hi * 10, 9)
    angles = np.array([np.pi / 2, np.pi / 3, 0.77 * np.pi, 0.13 * np.pi])
    return (radii[:, None] * np.exp(1j * angles[None, :])).ravel()


class _Reference:
    """The fraction n0/d0 (descending) evaluated once at the test points."""

    def __init__(self, n0, d0, pts):
        self.pts = pts
        r = np.abs(pts)
        self.r = r
        self.n = np.polyval(n0, pts)
        self.d = np.polyval(d0, pts)
        self.n_abs = np.polyval(np.abs(n0), r)
        self.d_abs = np.polyval(np.abs(d0), r)

    def mismatch(self, n1, d1):
        """Largest relative residual of n1/d1 == n0/d0 at the test points
        (cross-multiplied and scaled by the size of the terms, so that it is a
        rounding-error measure that does not blow up near roots)."""
        lhs = np.polyval(n1, self.pts) * self.d - self.n * np.polyval(d1, self.pts)
        scale = (np.polyval(np.abs(n1), self.r) * self.d_abs
                 + self.n_abs * np.polyval(np.abs(d1), self.r))
        with np.errstate(all="ignore"):
            err = np.abs(lhs) / scale
        if not np.all(np.isfinite(err)):
            return np.inf
        return float(err.max())


def _divide_monic(p, f):
    """Quotient of ``p`` by the monic ``f`` (descending; synthetic division, remainder dropped)."""
    m = f.size - 1
    n = p.size - 1 - m
    q = np.zeros(n + 1)
    work = [float(c) for c in p]
    for i in range(n + 1):
        c = work[i]
        q[i] = c
        if c:
            for j in range(1, m + 1):
                work[i + j] -= c * f[j]
    return q


def _deflate(p, factor, backward):
    """Quotient of ``p / factor`` for a monic ``factor`` (descending). ``backward`` divides the
    reversed polynomials, which is the stable direction for roots outside the unit circle."""
    if not backward:
        return _divide_monic(p, factor)
    rev = factor[::-1]
    return _divide_monic(p[::-1] / rev[0], rev / rev[0])[::-1]


def _clusters(z, ctol):
    """Groups of roots linked by distances below ``ctol`` (relative): [(mean, members)], upper half-plane only.

    A root of multiplicity ``m`` comes out of ``np.roots`` split into ``m``
    roots about ``eps^(1/m)`` apart (1e-8 for a double root, 1e-2 for an
    eighth-order one) around the true root; their mean is accurate to
    rounding. Single-linkage grouping keeps such a ring together.
    """
    z = list(z)
    label = list(range(len(z)))
    for i in range(len(z)):
        for j in range(i + 1, len(z)):
            if abs(z[i] - z[j]) <= ctol * max(1.0, abs(z[i])):
                a, b = label[i], label[j]
                if a != b:
                    label = [a if v == b else v for v in label]
    out = []
    for lab in sorted(set(label)):
        group = [z[i] for i in range(len(z)) if label[i] == lab]
        mean = complex(np.mean(group))
        if mean.imag >= -ctol * max(1.0, abs(mean)):
            out.append((mean, group))
    return out


def _cancel_descending(num, den, rtol, check_rtol, ctol=2e-2):
    if num.size < 2 or den.size < 2:
        return num, den
    ref = _Reference(num, den, _sample_points(num, den))
    rejected = []
    while num.size >= 2 and den.size >= 2:
        zn, zd = _roots(num), _roots(den)
        if zn is None or zd is None or zd.size == 0:
            break
        candidates = []                            # (closeness, root, multiplicity of the factor)
        num_clusters, den_clusters = _clusters(zn, ctol), _clusters(zd, ctol)
        repeated = [z for _, g in num_clusters + den_clusters if len(g) > 1 for z in g]
        for z in zn:
            if z.imag < 0 or any(z == q for q in repeated):
                continue  # the conjugate is handled with its pair; a split repeated root as a cluster below
            j = int(np.argmin(np.abs(zd - z)))
            p = zd[j]
            gap = abs(z - p)
            tol = rtol * max(abs(z), abs(p))
            if gap <= tol:
                r = (z + p) / 2
                if not any(abs(r - q) <= tol and k == 1 for q, k in rejected):
                    candidates.append((gap / max(abs(z), abs(p)), r, 1))
        # repeated roots: a cluster in num or den (or both) around the same point, tried after the single roots
        for mn, gn in num_clusters:
            for md, gd in den_clusters:
                gap = abs(mn - md)
                if max(len(gn), len(gd)) >= 2 and gap <= ctol * max(1.0, abs(mn)):
                    k = min(len(gn), len(gd))
                    r = md if len(gd) >= len(gn) else mn          # the mean of the larger cluster is the better one
                    if not any(abs(r - q) <= ctol * max(1.0, abs(r)) and kq == k for q, kq in rejected):
                        candidates.append((1.0 + gap, r, k))
        candidates.sort(key=lambda c: c[0])
        accepted = False
        for _, r, k in candidates:
            tol_real = (rtol if k == 1 else ctol) * abs(r)
            if abs(r.imag) <= tol_real:
                base = np.array([1.0, -r.real])
            else:
                base = np.array([1.0, -2.0 * r.real, abs(r) ** 2])
            factor = base
            for _ in range(k - 1):
                factor = np.convolve(factor, base)
            if factor.size > num.size or factor.size > den.size:
                rejected.append((r, k))
                continue
            best = None
            for backward in (False, True):
                qn = trim(_deflate(num, factor, backward), descending=True)
                qd = trim(_deflate(den, factor, backward), descending=True)
                if not (np.all(np.isfinite(qn)) and np.all(np.isfinite(qd))) or not np.any(qd):
                    continue
                err = ref.mismatch(qn, qd)
                if best is None or err < best[0]:
                    best = (err, qn, qd)
            if best is not None and best[0] <= check_rtol:
                num, den = best[1], best[2]
                accepted = True
                break
            rejected.append((r, k))
        if not accepted:
            break
    return num, den


def cancel_common_roots(num, den, *, descending=False, rtol=1e-9, check_rtol=1e-11):
    """Remove the factors that ``num`` and ``den`` share, keeping the fraction the same function.

    A factor ``(v - r)``, or the real quadratic of a complex pair, is removed
    only if a root of ``num`` and a root of ``den`` agree to ``rtol``
    (relative) *and* the reduced fraction still equals the original one to
    ``check_rtol`` at test points spread over the scales of the roots
    (cross-multiplied, relative to the size of the terms). A repeated root
    comes out of the eigenvalue solver split into a small cluster (a double
    root about ``1e-8`` apart); clusters of ``num`` and ``den`` around the
    same point are tried as a factor ``(v - r)^k`` with ``r`` their mean and
    ``k`` the smaller multiplicity, under the same check. Whatever fails the
    check is left alone, so the result is never a different function.

    Parameters
    ----------
    num, den : array_like
        Numerator and denominator coefficients.
    descending : bool
        False: ascending powers (``z^-1`` polynomials); True: descending
        powers (polynomials in ``s``).
    rtol : float
        How close a zero and a pole must be to be candidates.
    check_rtol : float
        How well the reduced fraction must match the original one.

    Returns
    -------
    (ndarray, ndarray)
        The reduced numerator and denominator, in the order they came in
        (scaled by the monic factors removed: divide by ``den[0]`` for the
        normal form).

    Examples
    --------
    >>> n, d = cancel_common_roots([1.0, -0.5], [1.0, -1.5, 0.5])   # (1 - 0.5x)/((1 - x)(1 - 0.5x))
    >>> (n / d[0]).round(12).tolist(), (d / d[0]).round(12).tolist()
    ([1.0], [1.0, -1.0])
    """
    num = trim(num, descending=descending)
    den = trim(den, descending=descending)
    if descending:
        return _cancel_descending(num, den, rtol, check_rtol)
    # the same routine on the reversed arrays: for a polynomial in x the reversed array, read in
    # descending powers, is the same polynomial, so the same factors are found
    n2, d2 = _cancel_descending(num[::-1].copy(), den[::-1].copy(), rtol, check_rtol)
    return n2[::-1].copy(), d2[::-1].copy()


# ------------------------------------------------------ the unit circle
def unit_circle_winding(p, max_points=2_000_000):
    """Winding number of ``p(e^{j theta})`` (ascending powers), theta from 0 to 2 pi, adaptively refined.

    By the argument principle it is the number of zeros of ``p`` inside the
    unit disc. Near a root close to the circle the phase turns by about pi
    over an arc as wide as the root's distance from it; arcs where one step
    turns the phase by more than 0.5 rad are split until none does, so roots
    very close to the circle (slow poles of sampled loops) are counted right.

    Parameters
    ----------
    p : array_like
        Coefficients in ascending powers.
    max_points : int
        Largest number of evaluation points before giving up.

    Returns
    -------
    int

    Raises
    ------
    ValueError
        If a root lies on the circle (to the resolution of the count).

    Examples
    --------
    >>> unit_circle_winding([0.25, -1.25, 1.0])      # (x - 0.25)(x - 1): one root inside
    Traceback (most recent call last):
        ...
    ValueError: a root lies on the unit circle
    >>> unit_circle_winding([0.125, -0.75, 1.0])     # (x - 0.25)(x - 0.5)
    2
    """
    p = np.asarray(p, dtype=float)
    theta = np.linspace(0.0, 2 * np.pi, max(4096, 16 * p.size) + 1)
    vals = npoly.polyval(np.exp(1j * theta), p)
    for _ in range(60):
        if np.any(vals == 0):
            raise ValueError("a root lies on the unit circle")
        step = np.angle(vals[1:] / vals[:-1])
        bad = np.flatnonzero(np.abs(step) > 0.5)
        if bad.size == 0:
            return int(round(np.sum(step) / (2 * np.pi)))
        if theta.size + 15 * bad.size > max_points:
            break
        extra = (theta[bad, None] + (theta[bad + 1] - theta[bad])[:, None] * np.arange(1, 16)[None, :] / 16).ravel()
        theta = np.concatenate([theta, extra])
        order = np.argsort(theta)
        theta = theta[order]
        vals = np.concatenate([vals, npoly.polyval(np.exp(1j * extra), p)])[order]
    raise ValueError("a root lies on the unit circle (to the resolution of the count)")


def count_zeros_in_unit_disc(p, strip_unit_roots=True):
    """Number of zeros of ``p(x)`` (ascending powers) with ``|x| < 1``: poles outside the unit circle in ``z``.

    Parameters
    ----------
    p : array_like
        Coefficients in ascending powers of ``x = z^-1``.
    strip_unit_roots : bool
        Divide out the roots at ``x = 1`` and ``x = -1`` first (an integrator,
        or a pole at the Nyquist frequency, is not an unstable pole of a
        controller); otherwise a root on the circle raises ``ValueError``.

    Returns
    -------
    int

    Examples
    --------
    >>> count_zeros_in_unit_disc([1.0, -2.5])      # 1 - 2.5 z^-1: a pole at z = 2.5
    1
    >>> count_zeros_in_unit_disc([1.0, -1.0])      # an integrator
    0
    """
    p = trim(p)
    scale = np.sum(np.abs(p))
    for root in ((1.0, -1.0) if strip_unit_roots else ()):  # integrators, Nyquist-frequency poles
        while p.size > 1 and abs(npoly.polyval(root, p)) < 1e-9 * scale:
            p, _ = npoly.polydiv(p, np.array([1.0, -1.0 / root]) * (-root))
            p = trim(p)
    if p.size < 2:
        return 0
    return unit_circle_winding(p)


# --------------------------------------------------- frequency response
def evaluate_z(num, den, w, Ts):
    """``num(z^-1)/den(z^-1)`` at ``z = e^{j w Ts}`` (coefficients in ascending powers of ``z^-1``).

    Parameters
    ----------
    num, den : array_like
        Numerator and denominator in ascending powers of ``z^-1``.
    w : float or array_like
        Angular frequencies (rad/s).
    Ts : float
        Sampling period (s).

    Returns
    -------
    complex ndarray of the shape of ``w``

    Examples
    --------
    >>> evaluate_z([0.0, 1.0], [1.0, -0.5], [0.0, 1.0], 0.1).round(4)     # z^-1/(1 - 0.5 z^-1)
    array([2.    +0.j    , 1.9412-0.3915j])
    """
    x = np.exp(-1j * np.asarray(w, dtype=float) * Ts)
    return npoly.polyval(x, np.asarray(num, dtype=float)) / npoly.polyval(x, np.asarray(den, dtype=float))


# -------------------------------------------------- python-control <-> z^-1
def tf_to_z(tf, name="the transfer function"):
    """Numerator and denominator of a discrete SISO python-control TF in ascending powers of ``z^-1``.

    ``num(z)/den(z)`` with ``deg den - deg num = r`` is
    ``z^-r num(z^-1 ...)/den(z^-1 ...)``: the numerator array starts with
    ``r`` zeros.

    Parameters
    ----------
    tf : control.TransferFunction
        Discrete (``dt > 0``) and SISO.
    name : str
        How error messages name it.

    Returns
    -------
    (ndarray, ndarray)

    Raises
    ------
    ValueError
        If the transfer function is not causal.

    Examples
    --------
    >>> import control
    >>> n, d = tf_to_z(control.tf([0.5], [1.0, -0.5], 0.1))
    >>> n.tolist(), d.tolist()
    ([0.0, 0.5], [1.0, -0.5])
    """
    num = np.trim_zeros(np.asarray(tf.num[0][0], dtype=float), "f")
    den = np.trim_zeros(np.asarray(tf.den[0][0], dtype=float), "f")
    if num.size == 0:
        num = np.zeros(1)
    if num.size > den.size:
        raise ValueError(f"{name} is not causal (numerator degree in z above the denominator's)")
    lag = den.size - num.size
    return np.concatenate([np.zeros(lag), num]), den


def z_to_tf(num, den, Ts):
    """The discrete python-control ``TransferFunction`` in ``z`` of ``num(z^-1)/den(z^-1)``.

    Multiplying numerator and denominator by ``z^n`` (``n`` the larger
    degree) turns powers of ``z^-1`` into powers of ``z``.

    Parameters
    ----------
    num, den : array_like
        Ascending powers of ``z^-1``.
    Ts : float
        Sampling period (s), the ``dt`` of the result.

    Returns
    -------
    control.TransferFunction

    Examples
    --------
    >>> G = z_to_tf([0.0, 0.5], [1.0, -0.5], 0.1)          # 0.5 z^-1/(1 - 0.5 z^-1) = 0.5/(z - 0.5)
    >>> G.num[0][0].tolist(), G.den[0][0].tolist(), G.dt
    ([0.5], [1.0, -0.5], 0.1)
    """
    import control

    num = np.atleast_1d(np.asarray(num, dtype=float))
    den = np.atleast_1d(np.asarray(den, dtype=float))
    n = max(num.size, den.size)
    num_z = np.trim_zeros(np.concatenate([num, np.zeros(n - num.size)]), "f")
    den_z = np.concatenate([den, np.zeros(n - den.size)])
    return control.tf(num_z if num_z.size else np.zeros(1), den_z, Ts)


def z_fraction(obj, Ts, name, *, continuous="error"):
    """A discrete block as ``(num, den)`` in ascending powers of ``z^-1`` with ``den[0] = 1``.

    The one converter behind every controller, filter and predictor block of
    the package, so they all accept the same things.

    Parameters
    ----------
    obj : number, (num, den) pair, or python-control TransferFunction
        A static gain; coefficient arrays in powers of ``z^-1``; or a SISO
        transfer function. A discrete one must have ``dt == Ts``.
    Ts : float
        The sampling period of the block's user (s).
    name : str
        How error messages name the block.
    continuous : {"error", "tustin"}
        What to do with a continuous TF (``dt`` 0 or None): refuse it
        (``LinearController``: discretizing a controller is a design choice;
        use ``LinearController.from_continuous``) or discretize it by Tustin's
        method (the Smith predictors, as the CSPS tool does).

    Returns
    -------
    (ndarray, ndarray)

    Raises
    ------
    ParameterTypeError
        For anything else.
    ValueError
        For non-finite coefficients, ``den[0] = 0``, a non-SISO TF, a
        continuous TF with ``continuous="error"``, or a sampling period that
        differs from ``Ts``.

    Examples
    --------
    >>> n, d = z_fraction(([2.0, -1.0], [2.0, -2.0]), 0.1, "C")
    >>> n.tolist(), d.tolist()
    ([1.0, -0.5], [1.0, -1.0])
    >>> import control
    >>> n, d = z_fraction(control.tf([1.0], [1.0, 1.0]), 0.1, "Fr", continuous="tustin")
    >>> round(float(n.sum() / d.sum()), 12)                    # the static gain is kept
    1.0
    """
    if continuous not in ("error", "tustin"):
        raise ValueError(f"continuous must be 'error' or 'tustin', got {continuous!r}")
    if is_real(obj):
        if not np.isfinite(obj):
            raise ValueError(f"{name} must be finite, got {obj!r}")
        return np.array([float(obj)]), np.ones(1)
    import control

    if isinstance(obj, control.TransferFunction):
        if obj.ninputs != 1 or obj.noutputs != 1:
            raise ValueError(f"{name} must be SISO")
        if obj.dt in (0, None):
            if continuous == "error":
                raise ValueError(
                    f"{name} is a continuous (or unspecified-dt) transfer function; discretize it "
                    f"first, e.g. LinearController.from_continuous(C, Ts)"
                )
            obj = control.sample_system(obj, Ts, method="tustin")
        elif obj.dt is True:
            raise ValueError(f"{name} is discrete with an unspecified sampling period (dt=True); give it dt={Ts}")
        elif abs(obj.dt - Ts) > 1e-12 * Ts:
            raise ValueError(f"{name} has dt={obj.dt} but the controller runs with Ts={Ts}")
        num, den = tf_to_z(obj, name)
        return num / den[0], den / den[0]
    if isinstance(obj, (tuple, list)) and len(obj) == 2:
        num = np.atleast_1d(np.asarray(obj[0], dtype=float))
        den = np.atleast_1d(np.asarray(obj[1], dtype=float))
        if num.ndim != 1 or den.ndim != 1 or den.size == 0 or den[0] == 0:
            raise ValueError(f"{name}: (num, den) must be 1-D coefficient arrays in z^-1 with den[0] != 0")
        if not (np.all(np.isfinite(num)) and np.all(np.isfinite(den))):
            raise ValueError(f"{name} has non-finite coefficients")
        return num / den[0], den / den[0]
    raise ParameterTypeError(
        f"{name} must be a number, a (num, den) pair in z^-1, or a python-control TransferFunction, "
        f"got {type(obj).__name__}"
    )
