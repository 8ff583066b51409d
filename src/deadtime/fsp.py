"""The T0 design of the filtered Smith predictor (thesis section 2.1.3).

One tuning parameter, ``T0`` (the desired closed-loop time constant), sets
the whole FSP of a first-order model with dead time (Fig. 4):

* the primary controller (eq. 2.8) places the delay-free closed-loop poles
  at ``s = -1/T0``: a PI with ``tau_i = T`` and ``K = T/(T0 K_G)`` for the
  stable model ``K_G/(sT + 1)``; a P with ``K = 1/(T0 K_G)`` for the
  integrating model ``K_G/s``; a PI with ``tau_i = T0 (2 + T0/T)`` and
  ``K = (T0 + 2T)/(T0 K_G)`` (a double pole at ``-1/T0``) for the unstable
  model ``K_G/(sT - 1)``;
* the robustness filter ``F_r = (1 + beta s)/(1 + s T_f)`` (eqs. 2.9-2.10)
  with ``T_f = T0`` (stable, integrating) or ``T_f = tau_i`` (unstable), and
  ``beta`` chosen so that the open-loop pole of the model leaves the load
  disturbance response ``H_yq`` of eq. (3.7);
* the reference filter ``F = (1 + s T_r)/(1 + s tau_i)`` (eq. 2.11), used in
  the unstable case to cancel the zero of the PI (``F = 1`` otherwise).

:func:`fsp_tuning` returns an :class:`FSPDesign` whose ``freqresp`` is the
equivalent one-degree-of-freedom controller of eq. (2.12), so
``margins(design, plant)`` gives Ms and the delay margin of the FSP loop,
and whose :meth:`FSPDesign.controller` builds the discrete FSP of Fig. 3 for
:func:`deadtime.simulate`.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass

import numpy as np

from .mapping import ConstraintMapping
from .plants import DelayedTF, as_delayed_tf
from .smith import FilteredSmithPredictor
from .validation import check_positive, check_real

__all__ = ["FirstOrderModel", "first_order_model", "fsp_tuning", "FSPDesign", "lead_lag"]

_KINDS = ("stable", "integrating", "unstable")


@dataclass(frozen=True)
class FirstOrderModel:
    """A first-order model with dead time: the three models of the T0 design (section 2.1.3).

    ``kind`` is ``"stable"`` (``K_G e^{-Ls}/(sT + 1)``), ``"integrating"``
    (``K_G e^{-Ls}/s``, ``T`` is ``nan``) or ``"unstable"``
    (``K_G e^{-Ls}/(sT - 1)``). Usually obtained from a plant with
    :func:`first_order_model`; the fields are not checked here.

    Parameters
    ----------
    kind : {"stable", "integrating", "unstable"}
        Which of the three models.
    K : float
        The gain ``K_G`` (for the integrating model, the slope per unit input, 1/s).
    T : float
        Time constant in seconds, ``> 0``; ``nan`` for the integrating model.
    L : float
        Dead time ``L_n`` in seconds, ``>= 0``.

    Examples
    --------
    >>> m = FirstOrderModel("unstable", 1.0, 1.0, 0.4)    # the unstable plant of Fig. 6
    >>> print(m.plant())
    1/(s - 1) * exp(-0.4*s)
    >>> print(m.fast_model())
    1/(s - 1)
    """

    kind: str
    K: float
    T: float
    L: float

    def plant(self):
        """The model as a :class:`deadtime.DelayedTF`."""
        if self.kind == "stable":
            return DelayedTF([self.K], [self.T, 1.0], self.L)
        if self.kind == "integrating":
            return DelayedTF([self.K], [1.0, 0.0], self.L)
        return DelayedTF([self.K], [self.T, -1.0], self.L)

    def fast_model(self):
        """``G_n(s)``: the model without its dead time."""
        P = self.plant()
        return DelayedTF(P.num, P.den, 0.0)


def first_order_model(plant, *, name="plant"):
    """Recognise a first-order model with dead time and return its parameters ``K_G``, ``T``, ``L``.

    The kind (stable, integrating, unstable) is read from the pole of the
    model: ``b e^{-Ls}/(s - p)`` is stable for ``p < 0`` (``T = -1/p``,
    ``K_G = b T``), integrating for ``p = 0`` (``K_G = b``) and unstable for
    ``p > 0`` (``T = 1/p``, written ``K_G e^{-Ls}/(sT - 1)``). Anything else
    (a zero, a second pole) is refused: reduce the plant to such a model
    first.

    Parameters
    ----------
    plant : DelayedTF, control.TransferFunction or str
        The model, of the form ``b e^{-Ls}/(s - p)`` up to scaling.
    name : str, optional
        How the error message names it.

    Returns
    -------
    FirstOrderModel

    Raises
    ------
    ValueError
        If the plant is not first order with a constant numerator.

    Examples
    --------
    >>> first_order_model("2*exp(-3*s)/(4*s + 1)")
    FirstOrderModel(kind='stable', K=2.0, T=4.0, L=3.0)
    >>> first_order_model("exp(-s)/s").kind
    'integrating'
    >>> first_order_model("exp(-0.4*s)/(s - 1)")
    FirstOrderModel(kind='unstable', K=1.0, T=1.0, L=0.4)
    >>> first_order_model("1/(s + 1)^2", name="G")
    Traceback (most recent call last):
        ...
    ValueError: G must be a first-order model with dead time, K e^(-Ls)/(sT + 1), K e^(-Ls)/s or K e^(-Ls)/(sT - 1); got 1/(s^2 + 2*s + 1) (numerator degree 0, denominator degree 2)
    """
    P = as_delayed_tf(plant)
    if P.num.size != 1 or P.den.size != 2:
        raise ValueError(
            f"{name} must be a first-order model with dead time, K e^(-Ls)/(sT + 1), K e^(-Ls)/s or "
            f"K e^(-Ls)/(sT - 1); got {P} (numerator degree {P.num.size - 1}, denominator degree "
            f"{P.den.size - 1})"
        )
    b = float(P.num[0])  # den is monic: b / (s - p)
    p = -float(P.den[1])
    L = float(P.delay)
    scale = max(abs(p), 1.0)
    if abs(p) <= 1e-12 * scale:
        return FirstOrderModel("integrating", b, float("nan"), L)
    T = 1.0 / abs(p)
    if p < 0:
        return FirstOrderModel("stable", b * T, T, L)
    return FirstOrderModel("unstable", b * T, T, L)


def lead_lag(s, t_zero, t_pole):
    """``(1 + s t_zero)/(1 + s t_pole)`` at complex ``s``, or 1 when ``t_zero`` is None.

    The reference filter of eq. 2.11, ``F(s) = (1 + s T_r)/(1 + s tau_i)``,
    shared by the FSP of the unstable case and the series PID.

    Parameters
    ----------
    s : complex or array_like
        Where to evaluate.
    t_zero : float or None
        Time constant of the zero (``T_r``); None means no filter.
    t_pole : float
        Time constant of the pole (``tau_i`` or ``T_i``).

    Returns
    -------
    complex ndarray of the shape of ``s``

    Examples
    --------
    >>> complex(lead_lag(1j, 1.0, 1.0))
    (1+0j)
    >>> lead_lag(np.array([0.0, 2j]), None, 3.0).tolist()
    [(1+0j), (1+0j)]
    """
    s = np.asarray(s, dtype=complex)
    if t_zero is None:
        return np.ones(s.shape, dtype=complex)
    return (1 + s * t_zero) / (1 + s * t_pole)


def _primary(m, T0):
    """(K, tau_i) of the primary controller; tau_i = inf means a P controller."""
    if m.kind == "stable":
        return m.T / (T0 * m.K), m.T
    if m.kind == "integrating":
        return 1.0 / (T0 * m.K), np.inf
    tau_i = T0 * (2.0 + T0 / m.T)
    return (T0 + 2.0 * m.T) / (T0 * m.K), tau_i


def _beta_exact(m, T0):
    """beta that removes the model pole from H_yq (eq. 3.7) with the exact delay.

    The delay-free loop is ``CG/(1+CG) = (1 + s tau_i)/(1 + s T0)^2`` (unstable) or
    ``1/(1 + s T0)`` (stable, integrating); ``H_yq`` has no pole at ``p`` when
    ``F_r(p) e^{-Lp} CG/(1+CG)(p) = 1``. For the integrating model the pole is at
    ``s = 0``, where that condition always holds; the condition that removes the
    second, steady-state factor (zero offset under a load step) gives
    ``beta = 2 T0 + L``.
    """
    if m.kind == "integrating":
        return 2.0 * T0 + m.L
    if m.kind == "stable":
        # F_r(p) e^{-Lp} / (1 + p T0) = 1, p = -1/T, F_r = (1 + beta s)/(1 + s T0)
        return m.T * (1.0 - (1.0 - T0 / m.T) ** 2 * np.exp(-m.L / m.T))
    # p = 1/T, F_r = (1 + beta s)/(1 + s tau_i), loop (1 + s tau_i)/(1 + s T0)^2
    return m.T * ((1.0 + T0 / m.T) ** 2 * np.exp(m.L / m.T) - 1.0)


def _beta_pade(m, T0):
    """The same condition with e^{-Ls} replaced by its first-order Padé approximant (eq. 2.16).

    This ``beta`` is the ``T_i`` of the PID of eqs. 2.18-2.20.
    """
    if m.kind == "integrating":
        return 2.0 * T0 + m.L
    T, L = m.T, m.L
    if m.kind == "stable":
        if 2 * T + L == 0:  # pragma: no cover - T > 0
            raise ValueError("degenerate model")
        return T * (1.0 - (2 * T - L) * (T - T0) ** 2 / ((2 * T + L) * T ** 2))
    if L >= 2 * T:
        raise ValueError(
            f"the Padé-based beta (eq. 2.20) needs L < 2T for an unstable model; got L = {L:g}, T = {T:g}"
        )
    return (T0 * (2 * T + T0) * (2 + L / T) + 2 * L * T) / (2 * T - L)


@contextlib.contextmanager
def tuning_arithmetic(model, T0):
    """Context for the arithmetic of a tuning rule: an overflow becomes a ValueError that says why.

    A huge ``T0`` overflows the squares of the rules, and the exact ``beta`` of an
    unstable model grows like ``e^{L/T}``: past ``L/T`` of about 700 it is not
    a floating-point number any more (and long before that no FSP is practical).
    numpy's overflows are made to raise with :func:`numpy.errstate`.
    """
    try:
        with np.errstate(over="raise", invalid="raise"):
            yield
    except (OverflowError, FloatingPointError) as exc:
        m = model
        ratio = "" if m.kind == "integrating" else f", L/T = {m.L / m.T:.4g}"
        raise ValueError(
            f"the T0 rule overflows for this {m.kind} model (T0 = {T0:g} s, L = {m.L:g} s{ratio}): "
            + ("an unstable pole this far inside the dead time needs a robustness filter with "
               "beta ~ T e^{L/T}, beyond floating point; no FSP can be implemented for it"
               if m.kind == "unstable" and m.L / m.T > 700 else
               "choose T0 within a few orders of magnitude of the dead time")
        ) from exc


def _poly_arg_change(roots, w1, w2):
    """Change of the continuous argument of ``prod (jw - z_i)`` from ``w1`` to ``w2`` (``w2`` may be inf).

    Each factor ``jw - z`` turns by less than pi along a segment of the imaginary axis that does not
    pass through ``z``, so the principal angle of the ratio of its two ends is its continuous change.
    """
    z = np.asarray(roots, dtype=complex)
    if z.size == 0:
        return 0.0
    end = np.full(z.shape, 1j) if np.isinf(w2) else 1j * w2 - z
    return float(np.sum(np.angle(end / (1j * w1 - z))))


def _modulus_crossings(a, b, w_lo):
    """The frequencies ``w > w_lo`` where ``|a(jw)| = |b(jw)|``, sorted, each refined to rounding.

    Candidates are the positive real roots of the even polynomial ``|a(jw)|^2 - |b(jw)|^2`` in ``w``
    and, as a safeguard against roots lost to the coefficients' dynamic range, the sign changes of
    ``log|a| - log|b|`` on a log grid up to ten times the largest candidate; every sign change is
    then bracketed between points of known sign and refined by ``brentq`` on
    ``log|a(jw)| - log|b(jw)|``, which is evaluated accurately at any frequency.
    """
    from scipy.optimize import brentq

    def f(w):
        s = 1j * np.asarray(w, dtype=float)
        return np.log(np.abs(np.polyval(a, s))) - np.log(np.abs(np.polyval(b, s)))

    jpow_a = np.array([1j ** k for k in range(a.size - 1, -1, -1)])
    jpow_b = np.array([1j ** k for k in range(b.size - 1, -1, -1)])
    A, B = a * jpow_a, b * jpow_b                      # a(jw), b(jw) as polynomials in w
    p = np.real(np.polysub(np.polymul(A, A.conj()), np.polymul(B, B.conj())))
    r = np.roots(np.trim_zeros(p, "f")) if np.count_nonzero(p) > 1 else np.zeros(0)
    cand = np.sort(np.abs(r.real[(np.abs(r.imag) <= 1e-6 * np.abs(r)) & (r.real > 0)]))
    top = 10.0 * max([w_lo] + [abs(z) for z in r])
    scan = np.logspace(np.log10(w_lo), np.log10(top), max(int(100 * np.log10(top / w_lo)), 2) + 1)
    pts = np.unique(np.concatenate([scan, cand, cand * (1 - 1e-9), cand * (1 + 1e-9)]))
    pts = pts[pts >= w_lo]
    fv = f(pts)
    out = []
    for i in np.flatnonzero(np.sign(fv[:-1]) * np.sign(fv[1:]) < 0):
        out.append(brentq(f, pts[i], pts[i + 1], xtol=1e-300, rtol=1e-15, maxiter=400))
    out += [float(w) for w, v in zip(pts, fv) if v == 0.0]
    return np.array(sorted(set(out)))


def _rhp_zero_count(Q, a, b, scale, delay=None):
    """Zeros in Re s > 0 of the retarded quasi-polynomial ``Q = a(s) + b(s) e^{-Ls}`` (``L = delay``).

    Argument principle along ``s = jw``: with ``k`` zeros at ``s = 0`` divided
    out, ``Q/s^k`` of degree ``n - k`` winds by ``pi/2 ((n - k) - 2 n_R)`` as
    ``w`` goes from 0 to infinity (``deg b < deg a`` makes the delay term vanish
    at high frequency, as for a polynomial). ``scale`` (rad/s) is a typical
    frequency of the loop.

    The winding is computed exactly, without sampling the fast turns of
    ``e^{-jwL}`` (an FSP of an unstable process with a long dead time has
    ``|b| > |a|`` up to ``w L`` of 1e10: billions of turns). The frequencies
    where ``|a(jw)| = |b(jw)|`` cut the axis into intervals; on one where
    ``|a| <= |b|``, ``Q = b e^{-jwL} (1 + (a/b) e^{jwL})`` and the last factor
    keeps a non-negative real part, so the argument of ``Q`` changes by that of
    ``b``, minus ``L`` times the length of the interval, plus the change of the
    principal argument of that factor between the two ends; where
    ``|a| >= |b|``, likewise with ``Q = a (1 + (b/a) e^{-jwL})``. The argument
    of a polynomial is followed through its roots.
    """
    a = np.trim_zeros(np.asarray(a, dtype=float), "f")
    b = np.trim_zeros(np.asarray(b, dtype=float), "f")
    n = a.size - 1
    if b.size >= a.size:
        raise ValueError("the quasi-polynomial is not of retarded type (deg b >= deg a)")
    if b.size and delay is None:
        raise TypeError("the delay of the quasi-polynomial is needed when b is not zero")
    L = float(delay or 0.0)
    # zeros at the origin: slope of log|Q| over a decade far below the loop's frequencies (and so low
    # that the delay turns by less than 1e-4 rad below it)
    w_lo = min(1e-5 * scale, 1e-4 / L) if L > 0 else 1e-5 * scale
    q1, q2 = abs(Q(1j * w_lo)), abs(Q(10j * w_lo))
    k = int(np.round(np.log10(q2 / q1))) if q1 > 0 else 0
    k = max(k, 0)
    ra = np.roots(a) if n > 0 else np.zeros(0)
    rb = np.roots(b) if b.size > 1 else np.zeros(0)
    cuts = _modulus_crossings(a, b, w_lo) if b.size else np.zeros(0)
    if cuts.size:
        w_lo = min(w_lo, 1e-3 * cuts[0])
    edges = np.concatenate([[w_lo], cuts, [np.inf]])

    def factor_arg(w, b_dominates):
        s = 1j * w
        if b_dominates:
            return np.angle(1.0 + np.polyval(a, s) / np.polyval(b, s) * np.exp(1j * w * L))
        return np.angle(1.0 + np.polyval(b, s) / np.polyval(a, s) * np.exp(-1j * w * L)) if b.size else 0.0

    delta = 0.0
    for w1, w2 in zip(edges[:-1], edges[1:]):
        mid = np.sqrt(w1 * w2) if np.isfinite(w2) else 2.0 * w1
        s_mid = 1j * mid
        b_dominates = bool(b.size) and abs(np.polyval(b, s_mid)) > abs(np.polyval(a, s_mid))
        if b_dominates:
            if np.isinf(w2):   # pragma: no cover - retarded type: |a| wins at high frequency
                raise RuntimeError("|b(jw)| > |a(jw)| at high frequency for a retarded quasi-polynomial")
            delta += _poly_arg_change(rb, w1, w2) - L * (w2 - w1) + factor_arg(w2, True) - factor_arg(w1, True)
        else:
            end = 0.0 if np.isinf(w2) else factor_arg(w2, False)
            delta += _poly_arg_change(ra, w1, w2) + end - factor_arg(w1, False)
    nr = ((n - k) - 2 * delta / np.pi) / 2
    return int(round(nr))


class FSPDesign:
    """A filtered Smith predictor designed by the T0 rule: the blocks of Fig. 4 and the equivalent controller of eq. 2.12.

    Build it with :func:`fsp_tuning`, which computes every field from the
    model and ``T0``; the constructor only stores them. The object answers
    two questions: how the continuous design looks in the frequency domain
    (:meth:`freqresp` is ``C_eq(jw)`` of eq. 2.12, so
    :func:`deadtime.margins` works on it), and how it is implemented
    (:meth:`controller` gives the discrete FSP of Fig. 3).

    Parameters
    ----------
    model : FirstOrderModel
        The first-order model the design uses.
    T0 : float
        Desired closed-loop time constant (seconds, ``> 0``).
    K, tau_i : float
        Gain and integral time (seconds) of the primary controller
        (eq. 2.8); ``tau_i = inf`` makes it a P controller.
    beta, Tf : float
        Zero and pole time constants (seconds) of the robustness filter
        ``F_r = (1 + beta s)/(1 + s Tf)`` (eqs. 2.9-2.10).
    Tr : float or None
        Zero time constant (seconds) of the reference filter (eq. 2.11), or
        None for ``F = 1``.
    beta_rule : {"exact", "pade", "manual"}
        How ``beta`` was obtained; :meth:`controller` redesigns ``F_r`` for
        the sampled model only when it is ``"exact"``.

    Attributes
    ----------
    model : FirstOrderModel
        The first-order model the design uses.
    T0 : float
        Desired closed-loop time constant (seconds).
    K, tau_i : float
        Primary controller ``C_FSP = K (1 + s tau_i)/(s tau_i)`` (eq. 2.8);
        ``tau_i = inf`` for the integrating case (a P controller).
    beta, Tf : float
        Robustness filter ``F_r = (1 + beta s)/(1 + s Tf)`` (eqs. 2.9-2.10).
    Tr : float or None
        Reference filter ``F = (1 + s Tr)/(1 + s tau_i)`` (eq. 2.11), used in
        the unstable case only (``None`` otherwise, ``F = 1``).
    dt : float
        Always 0 (a continuous design, python-control's convention), so that
        :func:`deadtime.margins` treats ``freqresp`` as a continuous controller.

    Examples
    --------
    The IPDT ``e^-s/s`` with ``T0 = 1`` s: a P controller ``K = 1/(T0 K_G) = 1``
    and ``F_r = (1 + 3s)/(1 + s)`` (``beta = 2 T0 + L``). The equivalent
    controller has integral action, so a load step leaves no offset (Fig. 15):
    at low frequency ``w |C_eq(jw)|`` tends to ``1/3.5`` (a series expansion of
    eq. 2.12 around ``s = 0``).

    >>> d = fsp_tuning("exp(-s)/s", T0=1.0)
    >>> d
    FSPDesign(integrating, T0=1: K=1, tau_i=inf, F_r=(1+3s)/(1+1s) [beta exact], Tr=None)
    >>> print(f"{1e-3 * abs(d.freqresp(1e-3)):.4f} {1 / 3.5:.4f}")
    0.2857 0.2857
    """

    dt = 0.0

    def __init__(self, model, T0, K, tau_i, beta, Tf, Tr, beta_rule):
        self.model = model
        self.T0 = T0
        self.K = K
        self.tau_i = tau_i
        self.beta = beta
        self.Tf = Tf
        self.Tr = Tr
        self.beta_rule = beta_rule

    # ----------------------------------------------------------- the blocks
    def primary(self, s):
        """The primary controller ``C_FSP(s) = K (1 + s tau_i)/(s tau_i)`` (eq. 2.8) at complex ``s``.

        Parameters
        ----------
        s : complex or array_like
            Points of the complex plane (``s = jw`` for a frequency response).

        Returns
        -------
        complex ndarray of the shape of ``s``
            The constant ``K`` for the integrating case (``tau_i = inf``).

        Examples
        --------
        Stable case ``e^(-0.5 s)/(s + 1)``, ``T0 = 0.5`` s: ``tau_i = T = 1`` s and
        ``K = T/(T0 K_G) = 2``, so ``C_FSP(j) = 2 (1 + j)/j = 2 - 2j``.

        >>> d = fsp_tuning("exp(-0.5*s)/(s + 1)", T0=0.5)
        >>> complex(d.primary(1j))
        (2-2j)
        """
        s = np.asarray(s, dtype=complex)
        if np.isinf(self.tau_i):
            return np.full(s.shape, self.K, dtype=complex)
        return self.K * (1 + s * self.tau_i) / (s * self.tau_i)

    def robustness_filter(self, s):
        """The robustness filter ``F_r(s) = (1 + beta s)/(1 + s Tf)`` (eqs. 2.9-2.10) at complex ``s``.

        Parameters
        ----------
        s : complex or array_like
            Points of the complex plane.

        Returns
        -------
        complex ndarray of the shape of ``s``

        Examples
        --------
        Unit static gain, and the gain ``beta/Tf`` at high frequency:

        >>> d = fsp_tuning("exp(-s)/s", T0=1.0)
        >>> complex(d.robustness_filter(0.0)), round(abs(complex(d.robustness_filter(1e6j))), 4)
        ((1+0j), 3.0)
        """
        s = np.asarray(s, dtype=complex)
        return (1 + self.beta * s) / (1 + self.Tf * s)

    def reference_filter(self, s):
        """The reference filter ``F(s) = (1 + s Tr)/(1 + s tau_i)`` (eq. 2.11) at complex ``s``; 1 unless the model is unstable.

        Parameters
        ----------
        s : complex or array_like
            Points of the complex plane.

        Returns
        -------
        complex ndarray of the shape of ``s``

        Examples
        --------
        For ``e^(-0.4 s)/(s - 1)`` and ``T0 = 1`` s, ``tau_i = T0 (2 + T0/T) = 3`` s
        and ``Tr = T0``, so ``F(j/3) = (1 + j/3)/(1 + j)``:

        >>> d = fsp_tuning("exp(-0.4*s)/(s - 1)", T0=1.0)
        >>> d.tau_i, d.Tr
        (3.0, 1.0)
        >>> print(f"{abs(complex(d.reference_filter(1j / 3))):.4f}")
        0.7454
        """
        return lead_lag(s, self.Tr, self.tau_i)

    def equivalent(self, s):
        """The equivalent controller ``C_eq(s) = C_FSP F_r / (1 + C_FSP G_n [1 - e^{-Ls} F_r])`` (eq. 2.12) at complex ``s``.

        Exact dead time (no Padé approximation, unlike the PID of eq. 2.17).
        With it the FSP loop is the one-degree-of-freedom loop ``C_eq P``
        behind the reference filter ``F_eq`` of Fig. 5.

        Parameters
        ----------
        s : complex or array_like
            Points of the complex plane.

        Returns
        -------
        complex ndarray of the shape of ``s``

        Examples
        --------
        >>> d = fsp_tuning("exp(-s)/s", T0=1.0)
        >>> print(f"{abs(complex(d.equivalent(0.5))):.4f}")
        1.7038
        """
        s = np.asarray(s, dtype=complex)
        n, a, b = self._polys()
        return np.polyval(n, s) / (np.polyval(a, s) + np.polyval(b, s) * np.exp(-self.model.L * s))

    def freqresp(self, w):
        """Frequency response ``C_eq(jw)`` (eq. 2.12): the feedback part of the equivalent 2DOF loop of Fig. 5.

        Parameters
        ----------
        w : float or array_like
            Angular frequencies in rad/s.

        Returns
        -------
        complex ndarray of the shape of ``w``

        Examples
        --------
        The FSP of an IPDT has integral action (``w |C_eq|`` constant at low frequency):

        >>> d = fsp_tuning("exp(-s)/s", T0=1.0)
        >>> print([f"{w * abs(d.freqresp(w)):.4f}" for w in (1e-3, 1e-2)])
        ['0.2857', '0.2858']
        """
        return self.equivalent(1j * np.asarray(w, dtype=float))

    def reference_equivalent(self, w):
        """Frequency response of the equivalent reference filter ``F_eq(jw) = F(jw)/F_r(jw)`` (eq. 2.12, Fig. 5).

        Parameters
        ----------
        w : float or array_like
            Angular frequencies in rad/s.

        Returns
        -------
        complex ndarray of the shape of ``w``

        Examples
        --------
        For the IPDT design ``F = 1`` and ``F_r = (1 + 3s)/(1 + s)``, so at 1 rad/s
        ``F_eq = (1 + j)/(1 + 3j) = 0.4 - 0.2j``:

        >>> d = fsp_tuning("exp(-s)/s", T0=1.0)
        >>> print(np.round(d.reference_equivalent([0.0, 1.0]), 4))
        [1. +0.j  0.4-0.2j]
        """
        s = 1j * np.asarray(w, dtype=float)
        return self.reference_filter(s) / self.robustness_filter(s)

    def _polys(self):
        """``C_eq = n(s) / (a(s) + b(s) e^{-Ls})`` as polynomial coefficient arrays (computed once)."""
        key = (self.model, self.K, self.tau_i, self.beta, self.Tf)
        cached = self.__dict__.get("_polys_cache")
        if cached is not None and cached[0] == key:
            return cached[1]
        m = self.model
        G = m.fast_model()
        if np.isinf(self.tau_i):
            Cn, Cd = np.array([self.K]), np.array([1.0])
        else:
            Cn, Cd = self.K * np.array([self.tau_i, 1.0]), np.array([self.tau_i, 0.0])
        Nr, Dr = np.array([self.beta, 1.0]), np.array([self.Tf, 1.0])
        CnGn = np.polymul(Cn, G.num)
        n = np.polymul(np.polymul(Cn, Nr), G.den)
        a = np.polyadd(np.polymul(np.polymul(Cd, Dr), G.den), np.polymul(CnGn, Dr))
        b = -np.polymul(CnGn, Nr)
        self._polys_cache = (key, (n, a, b))
        return n, a, b

    def characteristic_frequencies(self):
        """Corner frequencies (rad/s) of the design's blocks, for the frequency grid of :func:`deadtime.margins`."""
        times = [self.T0, self.Tf, abs(self.beta), self.tau_i, self.model.T, self.Tr or np.nan]
        return [1.0 / t for t in times if np.isfinite(t) and t > 0]

    def unstable_pole_count(self):
        """Number of poles of ``C_eq`` in the open right half-plane.

        :func:`deadtime.margins` needs it for its Nyquist count. ``C_eq`` is
        ``n(s)/(a(s) + b(s) e^{-Ls})``; the quasi-polynomial denominator has
        finitely many right half-plane zeros (``deg b < deg a``), counted by
        the argument principle along the imaginary axis. In the unstable case
        the zero at ``s = 1/T`` is shared with the numerator and removed.
        """
        n, a, b = self._polys()
        m = self.model
        L = m.L

        def Q(s):
            return np.polyval(a, s) + np.polyval(b, s) * np.exp(-L * s)

        count = _rhp_zero_count(Q, a, b, scale=1.0 / self.T0, delay=L)
        if m.kind == "unstable":
            p = 1.0 / m.T
            if abs(Q(p)) <= 1e-8 * (abs(np.polyval(a, p)) + abs(np.polyval(b, p)) * np.exp(-L * p)):
                count -= 1
        return count

    # -------------------------------------------------------- implementation
    def controller(self, Ts, antiwindup=None, *, limits=None, mapping=None):
        """The discrete FSP of Fig. 3 for :func:`deadtime.simulate` (see :meth:`FilteredSmithPredictor.from_design`).

        The design is redone for the ZOH model of the first-order model, with
        the closed-loop pole at ``e^{-Ts/T0}``.

        Parameters
        ----------
        Ts : float
            Sampling period in seconds, ``> 0`` (small against ``T0`` and ``L``
            for the discrete loop to behave like the continuous design).
        antiwindup : {None, "IA", "ER", "RG"}, optional
            Anti-windup scheme of the primary controller (section 2.3), as in
            :class:`deadtime.FilteredSmithPredictor`.
        limits : Limits, optional
            Limits the controller enforces itself (``u``, ``du``; ``y`` with a mapping).
        mapping : ConstraintMapping or int, optional
            Constraint mapping of the output limits (section 3.2.1); an integer
            ``N`` builds one on the design's model sampled with ``Ts``
            (horizon ``N``).

        Returns
        -------
        FilteredSmithPredictor
            With the design stored as its ``design`` attribute.

        Examples
        --------
        >>> import deadtime as dt
        >>> d = fsp_tuning("exp(-s)/s", T0=1.0)
        >>> fsp = d.controller(0.1, "ER", limits=dt.Limits(u=(-1.0, 1.0), y=(0.0, 1.1)), mapping=9)
        >>> fsp, fsp.mapping
        (FilteredSmithPredictor(d=10, Ts=0.1, antiwindup='ER'), ConstraintMapping(N=9, d=10, Ts=0.1))
        """
        if mapping is not None and not hasattr(mapping, "bounds"):
            mapping = ConstraintMapping(self.model.plant(), mapping, Ts=Ts)
        return FilteredSmithPredictor.from_design(self, Ts, antiwindup=antiwindup, limits=limits, mapping=mapping)

    def __repr__(self):
        ti = "inf" if np.isinf(self.tau_i) else f"{self.tau_i:.4g}"
        tr = "None" if self.Tr is None else f"{self.Tr:.4g}"
        return (f"FSPDesign({self.model.kind}, T0={self.T0:.4g}: K={self.K:.4g}, tau_i={ti}, "
                f"F_r=(1+{self.beta:.4g}s)/(1+{self.Tf:.4g}s) [beta {self.beta_rule}], Tr={tr})")


def fsp_tuning(plant, T0, *, beta="exact", Tr=None):
    """Design a filtered Smith predictor for a first-order model by the T0 rule (section 2.1.3).

    Parameters
    ----------
    plant : DelayedTF, control.TransferFunction or str
        A first-order model with dead time: stable ``K e^{-Ls}/(sT+1)``,
        integrating ``K e^{-Ls}/s`` or unstable ``K e^{-Ls}/(sT-1)``; the
        kind is read from its pole.
    T0 : float
        Desired closed-loop time constant (seconds), > 0. Small is fast and
        fragile, large is slow and robust.
    beta : "exact", "pade" or float, optional
        Numerator time constant of the robustness filter. ``"exact"``
        removes the model's pole from the disturbance response with the
        exact dead time; ``"pade"`` does it with the first-order Padé
        approximant, which gives the ``T_i`` of the PID of
        :func:`deadtime.pid_from_fsp` (the thesis's case study 3.1.2 uses this
        filter, ``F_r = 1/F``); a number sets it by hand.
    Tr : float, optional
        Reference filter zero for the unstable case (eq. 2.11); default ``T0``,
        which makes the nominal reference response ``e^{-Ls}/(1 + s T0)`` in
        all three cases.

    Returns
    -------
    FSPDesign

    Examples
    --------
    >>> d = fsp_tuning("exp(-2.7*s)/(0.62*s + 1)", T0=2.0, beta="pade")
    >>> round(d.K, 3), round(d.tau_i, 3), round(d.beta, 3)      # sec. 3.1.2: 0.31, 0.62
    (0.31, 0.62, 1.758)
    """
    T0 = check_positive("T0", T0)
    m = first_order_model(plant)
    with tuning_arithmetic(m, T0):
        K, tau_i = _primary(m, T0)
    if isinstance(beta, str):
        if beta == "exact":
            with tuning_arithmetic(m, T0):
                b = _beta_exact(m, T0)
        elif beta == "pade":
            with tuning_arithmetic(m, T0):
                b = _beta_pade(m, T0)
            if m.kind == "integrating":
                beta = "exact"  # the two rules coincide: beta = 2 T0 + L
        else:
            raise ValueError(f"beta must be 'exact', 'pade' or a number, got {beta!r}")
        rule = beta
    else:
        b = check_real("beta (or 'exact', 'pade')", beta)
        rule = "manual"
    if m.kind == "unstable" and rule != "exact":
        raise ValueError(
            "an unstable model needs beta='exact': only then do the zeros of 1 - F_r e^{-Ls} cancel the "
            "unstable pole, and without that cancellation the FSP (eq. 2.7) is internally unstable"
        )
    if not (np.isfinite(K) and np.isfinite(b) and (np.isfinite(tau_i) or m.kind == "integrating")):
        raise ValueError(f"the T0 rule gives non-finite parameters for T0 = {T0:g} s (K = {K!r}, tau_i = {tau_i!r}, "
                         f"beta = {b!r}); choose T0 within a few orders of magnitude of the dead time")
    Tf = tau_i if m.kind == "unstable" else T0
    if m.kind == "unstable":
        Tr_v = T0 if Tr is None else check_positive("Tr", Tr)
    else:
        if Tr is not None:
            raise ValueError("Tr (the reference filter of eq. 2.11) is only used for unstable models")
        Tr_v = None
    return FSPDesign(m, T0, K, tau_i, b, Tf, Tr_v, rule)
