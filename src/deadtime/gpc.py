"""Generalized predictive control with CARIMA models (thesis section 2.2.5) and DTC-GPC (2.2.6).

The model is the :class:`~deadtime.DiscreteModel`
``A(z^-1) y(k) = z^-d B(z^-1) u(k-1)`` with the CARIMA noise ``xi/Delta``
(eq. 2.27, ``I = 1``). The controller predicts ``y(k+d+1) ... y(k+d+N)``:

    y_hat = G du + f                                              (eq. 2.34)

``G`` (``N x Nu``) holds the step response of ``B/A``; the free response
``f = S y_1 + F u_1`` is linear in the last ``na + 1`` outputs
``y_1 = [y(k), ..., y(k-na)]`` and the last ``d + nb`` increments
``u_1 = [du(k-1), ..., du(k-d-nb)]`` (eq. 5.36 extended to a dead time).
``S`` and ``F`` are computed by the prediction recursion of the model
(Appendix A, corrected) and, independently, by the Diophantine equations
(eqs. 2.29-2.32); tests check one against the other. When the recursion
would lose digits in double precision (high order, poles crowding near
``z = 1``, long horizons: see :class:`GPC`), the same matrices come from the
coefficients of ``1/A~`` (the ``E_j`` of eq. 2.29) in exact integer
arithmetic, rounded once.

The cost (eq. 2.26) is ``sum delta (y_hat - r)^2 + sum lam du^2``; its QP
form has ``H = 2 (G' Q_delta G + Q_lam)`` (eq. 2.37). Without constraints the
first move is linear (eqs. 2.38, 5.37-5.41):

    du(k) = l_y . y_1 + l_u . u_1 + (sum v) r(k)

which is a 2DOF controller and also a filtered Smith predictor (eqs.
2.45-2.47, :meth:`GPC.fsp`). :class:`DTCGPC` keeps the GPC's primary
controller and reference filter and lets the designer choose the predictor
filter ``F_r`` (eq. 3.33 is an example). With ``limits`` both solve the QP of
eqs. 2.40-2.44 at every sample with a dense active-set solver (DAQP by
default; quadprog and cvxpy for comparison).

Feedforward (issue 17; the thesis lists it as future work, chapter 6): with
``disturbance=`` the model gains a measured disturbance ``v``,
``A y(k) = z^-d B u(k-1) + z^-dv Bv v(k-1)``, and the free response the term
``Fv v_1`` of its increments measured up to this sample (the future ones
taken as zero). The loop gives ``v(k)`` to :meth:`GPC.set_disturbance`
before :meth:`GPC.compute`; both the unconstrained law (``l_v``) and the QP
use the augmented free response.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
from numpy.polynomial import polynomial as npoly

from .controller import DiscreteController, LinearController
from .discretize import DiscreteModel, IllConditionedModel, as_discrete_model
from .limits import Limits, limit_code
from .polynomials import count_zeros_in_unit_disc, evaluate_z
from .smith import FilteredSmithPredictor
from .validation import check_integer, check_positive

__all__ = ["GPC", "DTCGPC", "diophantine", "QPInfeasible"]

_SOLVERS = ("daqp", "quadprog", "cvxpy")
_MAX_HORIZON = 100_000          # samples: far beyond any practical prediction horizon
_MAX_ENTRIES = 25_000_000       # floats in the free-response matrices (200 MiB)
_UNIT = 2.0 ** -53              # unit roundoff of double precision
_FAST_RTOL = 1e-12              # the double-precision recursion is used while its error bound stays below this
_GUARD_BITS = 64                # bits the exact path keeps beyond the growth of the recursion
_APPLY_RTOL = 1e-3              # GPC warns above this 2^-53 sum|l_y| / |sum v|: doubles cannot hold the zero offset


class QPInfeasible(RuntimeWarning):
    """Warning: the constrained GPC problem (eq. 2.44) had no solution at some sample (see :class:`GPC`).

    Hard output limits can be impossible to meet, e.g. when the dead time,
    the increment limits or a modelling error leave no sequence of moves
    that keeps every predicted output inside them. The controller then
    warns once per run, counts the samples in ``infeasible`` and applies the
    move of the same QP without the output limits. The usual remedies are a
    longer horizon, a larger ``lam`` or soft output limits (``soft_y``).

    Parameters
    ----------
    *args : object
        As for any warning: the message, which names the sample and its time.
    **kwargs
        None are accepted (the constructor is the built-in warning's).

    Examples
    --------
    From rest, the output of ``e^-s/s`` cannot be at 0.5 one sample after the
    dead time with increments of at most 0.1 (that would need ``du >= 5``):

    >>> import warnings, deadtime as dt
    >>> g = dt.GPC("exp(-s)/s", N=9, lam=5.0, Ts=0.1, limits=dt.Limits(du=(-0.1, 0.1), y=(0.5, 1.0)))
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     u = g.compute(1.0, 0.0)
    >>> caught[0].category is QPInfeasible, g.infeasible, g.last_status
    (True, 1, 'infeasible')
    >>> print(f"{u:.4f}")      # the move without the output limits: on du_max
    0.1000
    """


# -------------------------------------------------------------- polynomials
def _weights(name, value, n, allow_zero):
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise ValueError(f"{name} must be a number or a sequence of {n} numbers, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)) or np.any(arr < 0) or (not allow_zero and np.any(arr == 0)):
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be finite and {bound}, got {value!r}")
    return arr


def _disturbance_model(disturbance, model):
    """The measured disturbance's path ``z^-dv Bv / A`` as a DiscreteModel on the plant's ``A`` (None: no model)."""
    if disturbance is None:
        return None
    if isinstance(disturbance, str) and disturbance.strip() == "input":
        return DiscreteModel(model.b, model.a, model.d, model.Ts)
    if isinstance(disturbance, tuple) and len(disturbance) == 2 and not isinstance(disturbance[0], str):
        bv, dv = disturbance
        dv = check_integer("disturbance dead time d_v", dv, low=0, high=_MAX_HORIZON)
        bv = np.atleast_1d(np.asarray(bv, dtype=float))
        if bv.ndim != 1 or bv.size == 0 or not np.all(np.isfinite(bv)):
            raise ValueError(f"disturbance numerator b_v must be a non-empty sequence of finite numbers, got {bv!r}")
        if not np.any(bv):
            raise ValueError("disturbance numerator b_v is zero: the disturbance would not reach the output")
        return DiscreteModel(bv, model.a, dv, model.Ts)
    try:
        dm = as_discrete_model(disturbance, model.Ts)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"disturbance must be None, 'input', (b_v, d_v) or a model of the disturbance path "
                         f"(DiscreteModel or continuous plant), got {disturbance!r}: {exc}") from exc
    a = model.a
    if dm.a.size != a.size or not np.allclose(dm.a, a, rtol=1e-9, atol=1e-12):
        raise ValueError(
            "disturbance: its model must share the plant model's denominator A(z^-1) (the CARIMA model "
            f"A y = z^-d B u(k-1) + z^-dv Bv v(k-1)); got A_v = {np.round(dm.a, 6).tolist()} against "
            f"A = {np.round(a, 6).tolist()}")
    return DiscreteModel(dm.b, a, dm.d, model.Ts)


def diophantine(a, j):
    """Solve the Diophantine equation ``1 = A~ E_j + z^-j F_j`` with ``A~ = Delta A`` (eq. 2.29).

    ``E_j`` is the quotient and ``z^-j F_j`` the remainder of the long
    division of 1 by ``A~(z^-1) = (1 - z^-1) A(z^-1)``, stopped after ``j``
    terms. In the GPC they split the ``j``-step-ahead prediction (eqs.
    2.30-2.32): ``F_j`` weighs the measured outputs ``y(k), y(k-1), ...``
    and ``G_j = E_j B`` the increments of the control.

    Parameters
    ----------
    a : array_like
        Coefficients ``1, a_1, ..., a_na`` of ``A(z^-1)`` (``a[0] = 1``).
    j : int
        Prediction step, ``j >= 1``.

    Returns
    -------
    E_j : ndarray
        ``j`` coefficients (degree ``j - 1``), ascending powers of ``z^-1``:
        the first ``j`` terms of ``1/A~``.
    F_j : ndarray
        ``na + 1`` coefficients (degree ``na``), ascending powers of ``z^-1``.

    Examples
    --------
    With ``A = 1 - 0.9 z^-1``, ``A~ = 1 - 1.9 z^-1 + 0.9 z^-2``, and
    ``(1 + 1.9 z^-1) A~ = 1 - 2.71 z^-2 + 1.71 z^-3``, so that
    ``y_hat(k+2) = 2.71 y(k) - 1.71 y(k-1) + ...``:

    >>> E, F = diophantine([1.0, -0.9], 2)       # A = 1 - 0.9 z^-1
    >>> E.round(6).tolist(), F.round(6).tolist()
    ([1.0, 1.9], [2.71, -1.71])
    """
    j = check_integer("j", j, low=1)
    a = np.asarray(a, dtype=float)
    at = npoly.polymul(a, [1.0, -1.0])
    E = np.zeros(j)
    rem = np.zeros(j + at.size)
    rem[0] = 1.0
    for i in range(j):  # long division of 1 by A~, one term at a time
        E[i] = rem[i] / at[0]
        rem[i:i + at.size] -= E[i] * at
    F = rem[j:j + at.size - 1]
    return E, F.copy()


# ---------------------------------------------------------------------- GPC
class GPC(DiscreteController):
    """Generalized predictive controller (GPC) for a model with dead time (section 2.2.5).

    At each sample the controller predicts ``y(k+d+1) ... y(k+d+N)`` with
    the CARIMA model (eq. 2.27), ``y_hat = G du + f`` (eq. 2.34), chooses the
    ``Nu`` future increments that minimise the cost of eq. 2.26 and applies
    only the first (receding horizon, eq. 2.39). Without limits this is a
    fixed linear law (eq. 2.38); with ``limits`` a QP (eq. 2.44) is solved at
    every sample. Because the increments are weighted and the model has the
    ``Delta`` of the noise, the law has integral action.

    Parameters
    ----------
    model : DiscreteModel, or a continuous plant (then ``Ts`` is required)
        ``A y(k) = z^-d B u(k-1)``; a continuous plant is discretized with a ZOH.
    N : int
        Prediction horizon: the cost covers ``y(k+d+1) ... y(k+d+N)`` (``N1 = d+1``,
        ``N2 = d+N``, section 2.2.4).
    Nu : int
        Control horizon, ``1 <= Nu <= N``.
    lam : float or sequence of Nu floats
        Weight of the control increments (``lambda >= 0``).
    delta : float or sequence of N floats
        Weight of the tracking errors (``> 0``; default 1).
    limits : Limits, optional
        Constraints of eq. 2.40: ``u`` (magnitude), ``du`` (increment), ``y``
        (predicted output). Without limits the control law is the linear one.
    soft_y : float, optional
        Make the output limits soft: a slack ``eps >= 0`` widens them at a
        cost ``soft_y * eps^2``. Use it when noise or modelling error can make
        hard output limits impossible to meet.
    solver : {"daqp", "quadprog", "cvxpy"}
        QP solver for the constrained move (DAQP: a dense active-set solver
        made for small QPs solved many times).
    Ts : float, optional
        Sampling period (taken from a discrete model).
    disturbance : None, "input", (b_v, d_v) or a model, optional
        A measured disturbance ``v`` and its path to the output, for
        feedforward: the model becomes
        ``A y(k) = z^-d B u(k-1) + z^-dv Bv v(k-1)`` (+ the CARIMA noise), as
        in the GPC with measurable disturbances of Camacho & Bordons (2013) and
        Normey-Rico & Camacho (2007). ``"input"`` is a load added to the
        control at the plant input (``Bv = B``, ``dv = d``: how
        :func:`deadtime.simulate`'s ``q`` enters); ``(b_v, d_v)`` gives the
        coefficients of ``Bv(z^-1)`` and the dead time ``dv`` in samples; a
        :class:`~deadtime.DiscreteModel` or a continuous path (sampled with a
        ZOH at ``Ts``) must have the plant's ``A``. The loop gives the
        measured ``v(k)`` to :meth:`set_disturbance` before each
        :meth:`compute`; the increments already measured,
        ``Δv(k), Δv(k-1), ...``, enter the free response through ``Fv`` and the
        future ones are taken as zero (the disturbance is expected to stay
        where it was last measured). Default None: no disturbance model, the
        GPC of the thesis.

    Attributes
    ----------
    G : ndarray (N, Nu)
        Step-response (dynamic) matrix of eq. 2.33.
    H : ndarray (Nu, Nu)
        ``2 (G' Q_delta G + Q_lambda)`` (eq. 2.37).
    S, F : ndarray
        Free response ``f = S y_1 + F u_1`` (``N x (na+1)`` and ``N x (d+nb)``).
    K : ndarray (Nu, N)
        Unconstrained gain: ``du = K (r - f)`` (eq. 2.38).
    l_y, l_u, v : ndarray
        Coefficients of the incremental law (eqs. 5.38-5.39).
    disturbance_model : DiscreteModel or None
        The disturbance path ``z^-dv Bv / A`` (None without ``disturbance``).
    Fv : ndarray (N, dv + nbv + 1)
        The disturbance's part of the free response, ``f = S y_1 + F u_1 + Fv v_1``
        with ``v_1 = [Δv(k), ..., Δv(k-dv-nbv)]``; ``N x 0`` without a model.
    l_v : ndarray
        Feedforward coefficients of the law, ``Δu(k) = ... + l_v . v_1``
        (``l_v = -k_1 Fv``, the first row of eq. 5.37 applied to ``Fv``).
    disturbance : float
        The measured disturbance last given to :meth:`set_disturbance`.
    infeasible : int
        Samples of the last run at which the hard-constrained QP had no
        solution. At such a sample the controller warns (:class:`QPInfeasible`,
        once per run: "retune", as CSPS says) and applies the move of the same
        QP without the output limits; if that also fails (it cannot when
        ``u(k-1)`` is inside the magnitude limits), the unconstrained move
        clipped to the increment and magnitude limits.

    Raises
    ------
    ValueError
        For a dead time and horizon whose free-response matrices would exceed
        200 MiB (they grow like ``d^2``), or ``N`` above 100,000; and for
        predictions beyond the range of double precision (an unstable model
        over a very long horizon).

    Warns
    -----
    IllConditionedModel
        When the law's coefficients are too large for double precision to
        hold its zero-offset identity ``sum(l_y) = -sum(v)`` to 1e-3 of
        ``sum(v)`` (``2^-53 sum|l_y| > 1e-3 |sum(v)|``, e.g. order 8 with
        poles at ``z = 0.98`` and ``N = 200``): the linear forms
        (:meth:`two_dof`, :meth:`equivalent`, :meth:`fsp`, :meth:`freqresp`)
        then lose the zero offset by up to that much. Also (a safeguard) when
        the computed identity is off by more than the rounding of correct
        coefficients allows.

    Notes
    -----
    The free response in terms of past outputs is ill-conditioned for
    high-order models with poles crowding near ``z = 1`` (small ``Ts``) and
    long horizons: ``1/(s+1)^8`` at ``Ts = 0.1`` s with ``N = 200`` has
    ``S`` and ``l_y`` entries of 7e9 with alternating signs, which sum to
    ``O(1)``. The double-precision recursion amplifies its rounding errors
    by ``sum |h|`` (``h``: the coefficients of ``1/A~``) and would lose ten
    digits there. ``S``, ``F``, ``G`` are therefore computed by that
    recursion only while its error bound ``(na + 2) 2^-53 sum|h| sum|a~|``
    stays below 1e-12; beyond it, in exact integer arithmetic from the
    double coefficients of the model, and rounded once (``l_y`` too). The
    law is then the exact CARIMA law of the model to double precision, and
    with such coefficients the free response is formed as
    ``y(k) + S (y_1 - y(k)) + F u_1`` (the same in exact arithmetic), so that
    a constant output at the reference gives ``du = 0`` exactly.

    Examples
    --------
    The fast GPC of section 3.2.2 for ``e^-s/s`` at 0.1 s (eq. 3.30):
    ``N = 9``, ``Nu = 1``, ``lambda = 5``. The step response of the model is
    ``g_i = 0.1 i``, so from rest the first move for a unit reference is
    ``sum g_i / (sum g_i^2 + lambda) = 4.5/7.85`` (eq. 2.38):

    >>> import deadtime as dt
    >>> g = dt.GPC("exp(-s)/s", N=9, Nu=1, lam=5.0, Ts=0.1)
    >>> g
    GPC(N=9, Nu=1, lam=5, d=10, Ts=0.1)
    >>> g.G[:, 0].round(3).tolist()
    [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9]
    >>> print(f"{g.compute(1.0, 0.0):.4f} {4.5 / 7.85:.4f}")
    0.5732 0.5732

    With an increment limit of 0.1 the QP puts the first move on it:

    >>> g = dt.GPC("exp(-s)/s", N=9, lam=5.0, Ts=0.1, limits=dt.Limits(du=(-0.1, 0.1)))
    >>> print(f"{g.compute(1.0, 0.0):.4f}", g.active_limit)
    0.1000 du_max

    Feedforward of a load measured at the plant input: its step of 0.2
    enters the free response as ``0.2 g_i`` before the output has moved, and
    the first move answers it, ``-0.2 sum g_i^2/(sum g_i^2 + lambda)
    = -0.2 * 2.85/7.85`` (without ``disturbance`` it would be 0 here):

    >>> g = dt.GPC("exp(-s)/s", N=9, Nu=1, lam=5.0, Ts=0.1, disturbance="input")
    >>> g.set_disturbance(0.2)
    >>> print(f"{g.compute(0.0, 0.0):.4f} {-0.2 * 2.85 / 7.85:.4f}")
    -0.0726 -0.0726
    """

    def __init__(self, model, N, Nu=1, lam=1.0, delta=1.0, *, limits=None, soft_y=None, solver="daqp", Ts=None,
                 disturbance=None):
        model = as_discrete_model(model, Ts)
        super().__init__(model.Ts)
        self.model = model
        self.N = check_integer("N", N, low=1, high=_MAX_HORIZON)
        self.Nu = check_integer("Nu", Nu, low=1, high=self.N)
        self.lam = _weights("lam", lam, self.Nu, allow_zero=True)
        self.delta = _weights("delta", delta, self.N, allow_zero=False)
        self.limits = Limits.coerce(limits)
        if soft_y is not None:
            soft_y = check_positive("soft_y (weight of the output-limit slack)", soft_y)
        self.soft_y = soft_y
        if solver not in _SOLVERS:
            raise ValueError(f"solver must be one of {_SOLVERS}, got {solver!r}")
        self.solver = solver
        self._design()
        self._disturbance_design(disturbance)
        self.reset()

    # ------------------------------------------------------------ design
    def _design(self):
        m = self.model
        a, b, d = m.a, m.b, m.d
        self.na, self.nb = a.size - 1, b.size - 1
        N, Nu = self.N, self.Nu
        entries = (d + N + self.na + 1) * (d + self.nb)     # the prediction recursion of F, every row kept
        if entries > _MAX_ENTRIES:
            raise ValueError(
                f"GPC: a dead time of d = {d} samples with N = {N} needs free-response matrices of about "
                f"{8 * entries / 2**30:.3g} GiB (the free response weighs every past increment inside the dead "
                f"time, so the size grows like d^2); at most {8 * _MAX_ENTRIES / 2**20:.0f} MiB are allowed. "
                "Sample more slowly (a larger Ts gives fewer samples of dead time), or use a DTCGPC, whose "
                "predictor is linear in the dead time")
        self.a_tilde = npoly.polymul(a, [1.0, -1.0])
        # The double-precision recursion while its error bound is small; otherwise (poles crowding near
        # z = 1, long horizons) the same predictions in exact arithmetic, rounded once (_ExactPrediction).
        growth, l1 = _recursion_growth(self.a_tilde, d + N)
        if not math.isfinite(l1):
            raise ValueError(self._beyond_double())
        exact = not growth <= _FAST_RTOL
        while True:
            if exact:
                pred = _ExactPrediction(a, b, d, N, l1)
                self.S, self.F, s = pred.matrices()
            else:
                s = _series(b, self.a_tilde, N)           # step response of B/A: coefficients of B / A~
                self.S, self.F = self._free_matrices(d + N)
                self.S, self.F = self.S[d:], self.F[d:]
            if exact and not (np.isfinite(self.S).all() and np.isfinite(self.F).all() and np.isfinite(s).all()):
                raise ValueError(self._beyond_double())
            G = np.zeros((N, Nu))
            for l in range(Nu):                    # G[i, l] = s[i - l]: the step response, shifted
                G[l:, l] = s[:N - l]
            self.G = G
            Qd, Ql = np.diag(self.delta), np.diag(self.lam)
            M = G.T @ Qd @ G + Ql
            if np.linalg.cond(M) > 1e12:
                raise ValueError("G' Q_delta G + Q_lambda is singular: use lam > 0 (or a model with b[0] != 0)")
            self.H = 2.0 * M
            self.K = np.linalg.solve(M, G.T @ Qd)
            k1 = self.K[0]
            self.l_y = pred.law(k1) if exact else -k1 @ self.S
            self.l_u = -k1 @ self.F
            self.v = k1.copy()
            residual, allowed, budget = self._law_accuracy()
            if exact or residual <= allowed:
                break
            exact = True                       # off by more than rounding allows (bound near 1e-12): redo exactly
        self._exact = exact
        self._exact_pred = pred if exact else None     # its 1/A~ also gives the disturbance matrix exactly
        if not residual <= allowed:
            warnings.warn(
                f"GPC: the law's coefficients reach {np.max(np.abs(self.l_y)):.2g} and have lost their accuracy: "
                f"sum(l_y) = -sum(v) is off by {residual:.2g}, more than the {allowed:.2g} that rounding them "
                f"to double precision allows (order-{self.na} model at Ts = {m.Ts:g} s, N = {N}). The loop will "
                "not behave as designed; sample more slowly or reduce the model's order",
                IllConditionedModel, stacklevel=3)
        elif budget > _APPLY_RTOL:
            warnings.warn(
                f"GPC: the law's coefficients reach {np.max(np.abs(self.l_y)):.2g} (sum |l_y| = "
                f"{np.sum(np.abs(self.l_y)):.2g} against sum(v) = {np.sum(self.v):.2g}): they are computed right, "
                f"but double precision holds them only to {budget:.2g} of the law's integral action. Its linear "
                "forms (two_dof, equivalent, fsp, freqresp, margins) lose the zero offset by that much, and the "
                "rounding of the measured output alone moves du by up to that fraction of sum(v) |y|: the CARIMA "
                f"predictor in terms of past outputs is ill-conditioned for this order-{self.na} model at "
                f"Ts = {m.Ts:g} s with N = {N} (poles crowding near z = 1, or an unstable model over a long "
                "horizon). Sample more slowly, shorten the horizon or reduce the model's order",
                IllConditionedModel, stacklevel=3)

    def _beyond_double(self):
        return (f"GPC: the predictions of this order-{self.na} model over d + N = {self.model.d + self.N} samples "
                "grow beyond the range of double precision (an unstable model over a long horizon, or poles "
                "crowding near z = 1): shorten the horizon or sample more slowly")

    def _law_accuracy(self):
        """How well the unconstrained law holds its zero-offset identity ``sum(l_y) = -sum(v)``.

        With integral action a constant output equal to the reference gives
        ``du = 0``, so the identity holds exactly for the exact law. Returns
        ``(residual, allowed, budget)``: the residual of the computed law; the
        most that rounding correct coefficients to doubles, forming
        ``l_y = -k1 S`` in double precision and summing can explain,
        ``(N + na + 3) u (sum_ij |k1_i| |S_ij| + sum |v|)`` (``u = 2^-53``);
        and ``budget = u sum |l_y| / |sum v|``, how well doubles can hold the
        identity at all (the rounding of correct coefficients).
        """
        abs_k1 = np.abs(self.K[0])
        scale = float(abs_k1 @ np.abs(self.S).sum(axis=1))
        v_sum = float(self.v.sum())
        residual = abs(float(self.l_y.sum()) + v_sum)
        allowed = (self.N + self.na + 3) * _UNIT * (scale + float(abs_k1.sum()))
        return residual, allowed, _UNIT * float(np.abs(self.l_y).sum()) / max(abs(v_sum), 1e-300)

    def _free_matrices(self, n):
        """Rows 1..n of the prediction recursion (future increments set to zero).

        ``y(k+i) = -sum_t a~_t y(k+i-t) + sum_m b_m du(k+i-d-1-m)``; each
        prediction is a linear map of ``y_1`` (rows of ``S``) and of ``u_1``
        (rows of ``F``); a past output ``y(k-s)`` is the unit vector ``e_s``.
        """
        m = self.model
        at, b, d = self.a_tilde, m.b, m.d
        ny, nu = self.na + 1, d + self.nb
        X = np.zeros((n + ny, ny + nu))   # [S | F]; row index i + na  <->  prediction of y(k+i)
        for s_ in range(ny):              # y(k - s_) = e_{s_}
            X[self.na - s_, s_] = 1.0
        for i in range(1, n + 1):
            r = i + self.na
            for t in range(1, at.size):
                X[r] -= at[t] * X[r - t]
            for mm in range(b.size):
                p = d + 1 + mm - i        # du(k - p); p >= 1 is a past increment
                if 1 <= p <= nu:
                    X[r, ny + p - 1] += b[mm]
        return X[ny:, :ny].copy(), X[ny:, ny:].copy()     # contiguous, as the products with them expect

    def _disturbance_design(self, disturbance):
        """The measured-disturbance model and its matrix ``Fv`` in the free response (``None``: no model).

        ``A y(k) = z^-d B u(k-1) + z^-dv Bv v(k-1)``; ``Fv`` (``N x (dv + nbv + 1)``)
        maps ``v_1 = [Δv(k), Δv(k-1), ..., Δv(k-dv-nbv)]`` to the predictions, with
        the future increments ``Δv(k+j)``, ``j >= 1``, taken as zero.
        """
        m = self.model
        pred = self.__dict__.pop("_exact_pred", None)     # needed only here: do not keep its big integers
        self.disturbance_model = dm = _disturbance_model(disturbance, m)
        if dm is None:
            self.Fv = np.zeros((self.N, 0))
            self.l_v = np.zeros(0)
            return
        cols = dm.d + dm.b.size
        if self.N * cols > _MAX_ENTRIES:
            raise ValueError(
                f"disturbance: a dead time of {dm.d} samples on the disturbance path with N = {self.N} needs a "
                f"free-response matrix of {self.N} x {cols}, more than the {8 * _MAX_ENTRIES / 2**20:.0f} MiB "
                "allowed; sample more slowly")
        if pred is not None:
            self.Fv = pred.disturbance_matrix(dm.b, dm.d)
        else:
            self.Fv = self._disturbance_matrix(dm.b, dm.d)
        if not np.isfinite(self.Fv).all():
            raise ValueError(self._beyond_double())
        self.l_v = -self.K[0] @ self.Fv

    def _disturbance_matrix(self, bv, dv):
        """Rows ``d+1 .. d+N`` of the prediction recursion driven by the disturbance increments alone.

        ``y(k+i) = -sum_t a~_t y(k+i-t) + sum_m bv_m Δv(k+i-dv-1-m)`` with every
        past output zero; column ``p`` is the response to ``Δv(k-p) = 1``
        (``p = 0`` is the increment measured at this sample). Increments at or
        before ``k`` that act at or before ``k`` are already in the measured
        outputs, so only their effect after ``k`` is added.
        """
        at, d, N = self.a_tilde, self.model.d, self.N
        n, na = d + N, self.na
        ncol = dv + bv.size
        X = np.zeros((n + na + 1, ncol))            # row i + na <-> prediction of y(k+i); rows < na + 1: zero
        for i in range(1, n + 1):
            r = i + na
            for t in range(1, at.size):
                X[r] -= at[t] * X[r - t]
            for mm in range(bv.size):
                p = dv + 1 + mm - i                  # Δv(k - p); 0 <= p: known at sample k
                if 0 <= p < ncol:
                    X[r, p] += bv[mm]
        return X[na + 1 + d:, :].copy()

    # ------------------------------------------------------- predictions
    def free_response(self, y_hist, du_hist, dv_hist=None):
        """The free response ``f = S y_1 + F u_1`` (eqs. 2.34 and 5.36): the predictions if the control is held.

        ``f`` holds ``y_hat(k+d+1) ... y_hat(k+d+N)`` with all future increments
        zero (section 2.2.3), from the measured outputs and the past increments.
        When ``S`` was computed in exact arithmetic (large coefficients, see
        the Notes of :class:`GPC`), ``f`` is evaluated as
        ``y(k) + S (y_1 - y(k)) + F u_1``: the same in exact arithmetic, since
        every row of ``S`` sums to 1, but rounded in proportion to the changes
        of the output rather than to its level.

        Parameters
        ----------
        y_hist : array_like, length ``na + 1``
            ``y_1 = [y(k), ..., y(k-na)]``, newest first.
        du_hist : array_like, length ``d + nb``
            ``u_1 = [du(k-1), ..., du(k-d-nb)]``, newest first.
        dv_hist : array_like, length ``dv + nbv + 1``, optional
            With a disturbance model: ``v_1 = [Δv(k), ..., Δv(k-dv-nbv)]``
            (newest first, ``Δv(k)`` measured at this sample); ``Fv v_1`` is
            added. Default: no disturbance term.

        Returns
        -------
        ndarray, length ``N``

        Examples
        --------
        For ``e^-s/s`` the free response extrapolates the measured slope (here
        0.1 per sample) and adds the effect of the past increment
        ``du(k-1) = 0.1``, which reaches the output at ``k + 10``:
        ``y_hat(k+11) = 1 + 11 * 0.1 + 2 * 0.01 = 2.12``.

        >>> import numpy as np, deadtime as dt
        >>> g = dt.GPC("exp(-s)/s", N=9, lam=5.0, Ts=0.1)
        >>> u1 = np.zeros(10); u1[0] = 0.1
        >>> g.free_response([1.0, 0.9], u1).round(4).tolist()[:3]
        [2.12, 2.23, 2.34]
        """
        f = self._free(np.asarray(y_hist, dtype=float), np.asarray(du_hist, dtype=float))
        if dv_hist is None:
            return f
        return f + self.Fv @ self._check_dv_hist(dv_hist)

    def _check_dv_hist(self, dv_hist):
        if self.disturbance_model is None:
            raise ValueError("dv_hist needs a disturbance model (GPC(..., disturbance=...))")
        dv = np.asarray(dv_hist, dtype=float)
        if dv.shape != (self.Fv.shape[1],):
            raise ValueError(f"dv_hist must hold {self.Fv.shape[1]} increments [dv(k), ..., dv(k-dv-nbv)], "
                             f"got shape {dv.shape}")
        return dv

    def _free(self, y1, u1):
        """``S y_1 + F u_1``; with the exact path's large coefficients, as ``y(k) + S (y_1 - y(k)) + F u_1``.

        Both are the same in exact arithmetic (every row of ``S`` sums to 1: a
        constant output predicts itself). The second form rounds in proportion
        to the changes of the output instead of its level, so that a constant
        output at the reference gives ``du = 0`` exactly whatever the size of
        the coefficients.
        """
        if self._exact:
            y0 = y1[0]
            f = self.S @ (y1 - y0) + y0
        else:
            f = self.S @ y1
        return f + self.F @ u1 if u1.size else f

    def free_response_diophantine(self, y_hist, du_hist, dv_hist=None):
        """The free response ``f`` computed from the Diophantine equations (eqs. 2.29-2.32), to check :meth:`free_response`.

        For each ``j = d + i`` it forms ``F_j y(k)`` plus the part of
        ``G_j = E_j B`` that multiplies past increments (the ``G'`` of eq. 2.33).

        Parameters
        ----------
        y_hist : array_like, length ``na + 1``
            ``[y(k), ..., y(k-na)]``, newest first.
        du_hist : array_like, length ``d + nb``
            ``[du(k-1), ..., du(k-d-nb)]``, newest first.
        dv_hist : array_like, length ``dv + nbv + 1``, optional
            ``[Δv(k), ..., Δv(k-dv-nbv)]`` with a disturbance model: adds the
            known part of ``E_j Bv`` applied to them.

        Returns
        -------
        ndarray, length ``N``
            Equal to :meth:`free_response` up to rounding.

        Examples
        --------
        >>> import numpy as np, deadtime as dt
        >>> g = dt.GPC("exp(-s)/s", N=9, lam=5.0, Ts=0.1)
        >>> u1 = np.zeros(10); u1[0] = 0.1
        >>> bool(np.allclose(g.free_response_diophantine([1.0, 0.9], u1), g.free_response([1.0, 0.9], u1)))
        True
        """
        m = self.model
        y_hist = np.asarray(y_hist, dtype=float)
        du_hist = np.asarray(du_hist, dtype=float)
        dv = None if dv_hist is None else self._check_dv_hist(dv_hist)
        f = np.zeros(self.N)
        for i in range(1, self.N + 1):
            j = m.d + i
            E, Fj = diophantine(m.a, j)
            Gj = npoly.polymul(E, m.b)
            acc = float(Fj @ y_hist[: Fj.size])
            for mm in range(i, Gj.size):       # G_j du(k+i-1-m): past increments for m >= i
                p = mm - i + 1
                acc += Gj[mm] * du_hist[p - 1]
            if dv is not None:                 # E_j Bv dv(k+j-dv-1-m): known for m >= j - dv - 1
                dm = self.disturbance_model
                Gv = npoly.polymul(E, dm.b)
                for mm in range(max(0, j - dm.d - 1), Gv.size):
                    p = mm - (j - dm.d - 1)
                    if p < dv.size:
                        acc += Gv[mm] * dv[p]
            f[i - 1] = acc
        return f

    def predict(self, du_future, y_hist, du_hist, dv_hist=None):
        """The predicted outputs ``y_hat = G du + f`` (eq. 2.34): forced plus free response.

        Parameters
        ----------
        du_future : array_like, length ``Nu``
            The future increments ``du(k), ..., du(k+Nu-1)``; later ones are zero.
        y_hist : array_like, length ``na + 1``
            ``[y(k), ..., y(k-na)]``, newest first.
        du_hist : array_like, length ``d + nb``
            ``[du(k-1), ..., du(k-d-nb)]``, newest first.
        dv_hist : array_like, length ``dv + nbv + 1``, optional
            ``[Δv(k), ..., Δv(k-dv-nbv)]`` with a disturbance model
            (:meth:`free_response`); future ``Δv`` are taken as zero.

        Returns
        -------
        ndarray, length ``N``
            ``y_hat(k+d+1), ..., y_hat(k+d+N)``.

        Examples
        --------
        From rest, two increments of 0.1 on ``e^-s/s`` (``Nu = 2``): the output
        ramps with slope 0.01, then 0.02 per sample.

        >>> import numpy as np, deadtime as dt
        >>> g = dt.GPC("exp(-s)/s", N=9, Nu=2, lam=5.0, Ts=0.1)
        >>> g.predict([0.1, 0.1], [0.0, 0.0], np.zeros(10)).round(4).tolist()[:4]
        [0.01, 0.03, 0.05, 0.07]
        """
        return self.G @ np.asarray(du_future, dtype=float) + self.free_response(y_hist, du_hist, dv_hist)

    # ---------------------------------------------------------------- QP
    def qp_data(self, f, r, u_prev, limits=None):
        """The QP of eq. 2.44 for the current sample: ``(H, q, A, lower, upper, n_slack)``.

        ``min 1/2 x' H x + q' x  s.t.  lower <= A x <= upper``, ``x = [du; eps]``
        (``eps`` only with ``soft_y``). ``H`` and ``q`` are those of eq. 2.37
        (the constant ``f_0`` is dropped); the rows of ``A`` are the
        increment, magnitude and output constraints of eqs. 2.41-2.43,
        written two-sided. Rows of ``A`` with both bounds infinite are
        left out. ``limits`` replaces the controller's own for this call.

        Parameters
        ----------
        f : ndarray, length ``N``
            Free response (:meth:`free_response`).
        r : float or array_like of length ``N``
            Reference over the horizon (a number: constant).
        u_prev : float
            The control applied at the last sample, ``u(k-1)``.
        limits : Limits, optional
            Constraints for this call; default the controller's own.

        Returns
        -------
        H : ndarray
            Hessian, ``(Nu + n_slack)`` square.
        q : ndarray
            Linear term.
        A : ndarray
            Constraint matrix.
        lower, upper : ndarray
            Bounds of ``A x`` (``±inf`` allowed).
        n_slack : int
            1 when the output limits are soft (``soft_y``), else 0.

        Examples
        --------
        For ``e^-s/s`` from rest with ``N = 9``, ``lambda = 5``:
        ``H = 2 (sum g_i^2 + lambda) = 15.7`` and ``q = -2 sum g_i = -9``:

        >>> import numpy as np, deadtime as dt
        >>> g = dt.GPC("exp(-s)/s", N=9, lam=5.0, Ts=0.1, limits=dt.Limits(du=(-0.1, 0.1)))
        >>> H, q, A, lo, hi, ns = g.qp_data(np.zeros(9), 1.0, 0.0)
        >>> print(np.round(H, 4), np.round(q, 4), A, lo, hi, ns)
        [[15.7]] [-9.] [[1.]] [-0.1] [0.1] 0
        """
        N = self.N
        rvec = np.full(N, float(r)) if np.ndim(r) == 0 else np.asarray(r, dtype=float)
        lim = self.limits if limits is None else limits
        H, qG, A, keep, pieces, ns = self._qp_structure(lim)
        q = (np.asarray(f, dtype=float) - rvec) @ qG
        if ns:
            q = np.concatenate([q, [0.0]])
        if not pieces:
            return H.copy(), q, A.copy(), np.zeros(0), np.zeros(0), ns
        lo, hi = [], []
        for kind, a, b in pieces:        # each block of rows: its bounds at this sample
            if kind == "const":
                lo.append(a)
                hi.append(b)
            elif kind == "u":
                lo.append(a - u_prev)
                hi.append(b - u_prev)
            else:                         # "y": bounds minus the free response (a or b may be +-inf)
                lo.append(a - f)
                hi.append(b - f)
        lower, upper = np.concatenate(lo)[keep], np.concatenate(hi)[keep]
        return H.copy(), q, A.copy(), lower, upper, ns

    def _qp_structure(self, lim):
        """What :meth:`qp_data` needs that does not change from sample to sample, cached per set of limits.

        ``(H, qG, A, keep, pieces, n_slack)``: the Hessian (with the slack's
        entry), ``2 diag(delta) G`` (so that ``q = (f - r) @ qG``), the
        constraint rows that have a finite bound, the mask that picks them, and
        per block of rows how its bounds follow from ``u(k-1)`` and ``f``.
        """
        key = (id(self.G), id(self.H), id(self.delta), self.soft_y, lim.du, lim.u, lim.y)
        cache = self.__dict__.setdefault("_qp_cache", {})
        hit = cache.get(key)
        if hit is not None:
            return hit
        N, Nu, G = self.N, self.Nu, self.G
        H = np.array(self.H, dtype=float)
        qG = 2.0 * self.delta[:, None] * G
        ns = 1 if (self.soft_y is not None and lim.y is not None) else 0
        pad = np.zeros((Nu, ns))
        rows, pieces = [], []
        inf = np.full(N, np.inf)
        if lim.du is not None:
            rows.append(np.hstack([np.eye(Nu), pad]))
            pieces.append(("const", np.full(Nu, float(lim.du[0])), np.full(Nu, float(lim.du[1]))))
        if lim.u is not None:
            rows.append(np.hstack([np.tril(np.ones((Nu, Nu))), pad]))
            pieces.append(("u", np.full(Nu, float(lim.u[0])), np.full(Nu, float(lim.u[1]))))
        if lim.y is not None:
            ylo, yhi = float(lim.y[0]), float(lim.y[1])
            if ns:
                # ylo - eps <= G du + f <= yhi + eps, as two one-sided rows, and eps >= 0
                rows.append(np.hstack([G, -np.ones((N, 1))]))
                pieces.append(("y", -inf, np.full(N, yhi)))
                rows.append(np.hstack([G, np.ones((N, 1))]))
                pieces.append(("y", np.full(N, ylo), inf))
                rows.append(np.hstack([np.zeros((1, Nu)), np.ones((1, 1))]))
                pieces.append(("const", np.zeros(1), np.full(1, np.inf)))
                H = np.block([[H, np.zeros((Nu, 1))], [np.zeros((1, Nu)), np.full((1, 1), 2.0 * self.soft_y)]])
            else:
                rows.append(G)
                pieces.append(("y", np.full(N, ylo), np.full(N, yhi)))
        if rows:
            A = np.vstack(rows)
            lo = np.concatenate([a for _, a, _ in pieces])
            hi = np.concatenate([b for _, _, b in pieces])
            keep = np.isfinite(lo) | np.isfinite(hi)      # f and u(k-1) are finite: which rows bind never changes
            A = A[keep]
        else:
            A, keep = np.zeros((0, Nu + ns)), np.zeros(0, dtype=bool)
        if len(cache) > 8:
            cache.clear()
        cache[key] = out = (H, qG, A, keep, pieces, ns)
        return out

    def qp_problem(self, f, r, u_prev, limits=None):
        """The QP of eq. 2.44 as a cvxpy problem, written the way the lesson reads it; returns ``(problem, du)``.

        The cost is eq. 2.26 with ``y_hat = G du + f`` (eq. 2.34) and the
        constraints are those of eq. 2.40, on ``du``, on
        ``u = u(k-1) + cumsum(du)`` and on ``y_hat`` (softened by a slack with
        ``soft_y``). Slower than :meth:`qp_data` with DAQP; for teaching and
        cross-checks.

        Parameters
        ----------
        f : ndarray, length ``N``
            Free response.
        r : float or array_like of length ``N``
            Reference over the horizon.
        u_prev : float
            ``u(k-1)``.
        limits : Limits, optional
            Constraints for this call; default the controller's own.

        Returns
        -------
        problem : cvxpy.Problem
            Not yet solved.
        du : cvxpy.Variable
            The ``Nu`` increments (``du.value`` after ``problem.solve()``).
        """
        import cvxpy as cp

        N, Nu = self.N, self.Nu
        du = cp.Variable(Nu, name="du")
        rvec = np.full(N, float(r)) if np.ndim(r) == 0 else np.asarray(r, dtype=float)
        y_hat = self.G @ du + f                                   # eq. 2.34
        cost = cp.sum(cp.multiply(self.delta, cp.square(y_hat - rvec))) + cp.sum(cp.multiply(self.lam, cp.square(du)))
        cons = []
        lim = self.limits if limits is None else limits
        u = u_prev + cp.cumsum(du)                                # u(k+j) = u(k-1) + du(k) + ... + du(k+j)
        if lim.du is not None:
            cons += _cvx_bounds(du, lim.du)
        if lim.u is not None:
            cons += _cvx_bounds(u, lim.u)
        if lim.y is not None:
            if self.soft_y is not None:
                eps = cp.Variable(nonneg=True, name="eps")
                cost = cost + self.soft_y * cp.square(eps)
                cons += _cvx_bounds(y_hat, (lim.y[0], lim.y[1]), slack=eps)
            else:
                cons += _cvx_bounds(y_hat, lim.y)
        return cp.Problem(cp.Minimize(cost), cons), du

    def solve_qp(self, f, r, u_prev, solver=None, limits=None):
        """Solve the QP of eq. 2.44: the constrained moves ``du`` (length ``Nu``) and a status string.

        Parameters
        ----------
        f : ndarray, length ``N``
            Free response.
        r : float or array_like of length ``N``
            Reference over the horizon.
        u_prev : float
            ``u(k-1)``.
        solver : {"daqp", "quadprog", "cvxpy"}, optional
            Default: the controller's ``solver``.
        limits : Limits, optional
            Constraints for this call; default the controller's own.

        Returns
        -------
        du : ndarray or None
            The optimal increments ``du(k), ..., du(k+Nu-1)``; None when infeasible.
        status : {"optimal", "infeasible"}

        Examples
        --------
        The unconstrained optimum 0.5732 is clipped to the limit 0.1 (one
        variable, so the constrained optimum is the projection):

        >>> import numpy as np, deadtime as dt
        >>> g = dt.GPC("exp(-s)/s", N=9, lam=5.0, Ts=0.1, limits=dt.Limits(du=(-0.1, 0.1)))
        >>> du, status = g.solve_qp(np.zeros(9), 1.0, 0.0)
        >>> print(np.round(du, 6), status)
        [0.1] optimal
        """
        solver = self.solver if solver is None else solver
        H, q, A, lower, upper, ns = self.qp_data(f, r, u_prev, limits)
        if solver == "daqp":
            import daqp

            x, _, flag, _ = daqp.solve(np.ascontiguousarray(H), np.ascontiguousarray(q), np.ascontiguousarray(A),
                                       np.ascontiguousarray(upper), np.ascontiguousarray(lower),
                                       np.zeros(upper.size, dtype=np.int32), primal_tol=1e-10)
            if flag < 1:
                return None, "infeasible"
            return np.asarray(x)[: self.Nu], "optimal"
        if solver == "quadprog":
            import quadprog

            C, bvec = [], []
            for row, lo_, hi_ in zip(A, lower, upper):
                if np.isfinite(lo_):
                    C.append(row)
                    bvec.append(lo_)
                if np.isfinite(hi_):
                    C.append(-row)
                    bvec.append(-hi_)
            C = np.array(C).T if C else np.zeros((H.shape[0], 0))
            try:
                x = quadprog.solve_qp(H, -q, C, np.array(bvec, dtype=float), 0)[0]
            except ValueError:
                return None, "infeasible"
            return x[: self.Nu], "optimal"
        import cvxpy as cp

        prob, du = self.qp_problem(f, r, u_prev, limits)
        prob.solve(solver=cp.CLARABEL, tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10)
        if prob.status not in ("optimal", "optimal_inaccurate"):
            return None, "infeasible"
        return np.asarray(du.value, dtype=float), "optimal"

    # ----------------------------------------------------------- protocol
    def reset(self):
        """Return to the initial state: zero output and increment histories, ``u(k-1) = 0``, counters cleared."""
        self._yh = np.zeros(self.na + 1)
        self._duh = np.zeros(self.F.shape[1])
        self.u_prev = 0.0
        self.infeasible = 0
        self._warned = False
        self.last_status = "unconstrained"
        self._k = 0
        self._last_x = None
        self.u_unconstrained = 0.0
        self.active_limit = ""
        self.disturbance = 0.0
        self._v_last = 0.0
        self._dvh = np.zeros(self.Fv.shape[1])

    @property
    def measures_disturbance(self):
        """True when the GPC has a measured-disturbance model (``disturbance=``) and takes :meth:`set_disturbance`."""
        return self.disturbance_model is not None

    def set_disturbance(self, v):
        """Give the measured disturbance ``v(k)`` for the next :meth:`compute` (feedforward).

        The loop calls it once per sample, before :meth:`compute`, with the
        value measured at this sample; the value is held (``Δv = 0``) at the
        samples where it is not called. :meth:`compute` forms
        ``Δv(k) = v(k) - v(k-1)`` from it and adds ``Fv v_1`` to the free
        response (the later increments are taken as zero).

        Parameters
        ----------
        v : float
            The measured disturbance ``v(k)``, in the units of the disturbance
            model (for ``disturbance="input"``: the load added to ``u``).

        Raises
        ------
        ValueError
            If the GPC has no disturbance model, or ``v`` is not finite.

        Examples
        --------
        >>> import deadtime as dt
        >>> g = dt.GPC("2/(s^2+12*s+24)", N=10, Nu=2, lam=0.0, Ts=0.02, disturbance="input")
        >>> g.set_disturbance(5.0)
        >>> print(f"{g.compute(0.0, 0.0):.4f}")      # the whole load is cancelled at once (no limits)
        -5.0000
        """
        if self.disturbance_model is None:
            raise ValueError(f"{type(self).__name__} has no disturbance model: build it with disturbance='input', "
                             "(b_v, d_v) or a model of the disturbance path to feed a measured disturbance")
        v = float(v)
        if not math.isfinite(v):
            raise ValueError(f"the measured disturbance v must be finite, got {v!r}")
        self.disturbance = v

    def _push_disturbance(self):
        """Shift ``Δv(k) = v(k) - v(k-1)`` into ``v_1`` (one call per sample); return ``v_1``."""
        dvh = self._dvh
        dvh[1:] = dvh[:-1]
        dvh[0] = self.disturbance - self._v_last
        self._v_last = self.disturbance
        return dvh

    def push_output(self, y):
        """Push the measured ``y(k)`` into the output history; return ``(y_1, u_1)`` for :meth:`free_response`.

        ``y_1 = [y(k), ..., y(k-na)]`` and ``u_1 = [du(k-1), ..., du(k-d-nb)]``
        (the applied increments, recorded by :meth:`update`). :meth:`compute`
        calls it once per sample; so does :class:`deadtime.ConstraintMapping`,
        which uses a GPC only for its predictions.

        Parameters
        ----------
        y : float
            The measured output ``y(k)``.

        Returns
        -------
        (ndarray, ndarray)
            Views of the controller's own histories (do not modify them).
        """
        yh = self._yh
        yh[1:] = yh[:-1]
        yh[0] = y
        return yh, self._duh

    def _constrained(self):
        lim = self.limits
        return lim.u is not None or lim.du is not None or lim.y is not None

    def compute(self, r, y):
        """The GPC control ``u(k) = u(k-1) + du(k)`` wanted at this sample (eqs. 2.38-2.39, or the QP of eq. 2.44).

        Pushes ``y(k)`` into the history, forms the free response, and takes
        the first move of the unconstrained law ``du = K (r - f)`` or, with
        limits, of the QP. Also sets ``u_unconstrained``, ``last_status`` and
        ``active_limit``. Call :meth:`update` afterwards.

        Parameters
        ----------
        r : float
            Reference, taken constant over the horizon.
        y : float
            Measured output ``y(k)``.

        Returns
        -------
        float
            ``u(k)``.

        Examples
        --------
        >>> import deadtime as dt
        >>> g = dt.GPC("exp(-s)/s", N=9, lam=5.0, Ts=0.1)
        >>> print(f"{g.compute(1.0, 0.0):.4f}")
        0.5732
        """
        y1, u1 = self.push_output(float(y))
        f = self._free(y1, u1)
        if self._dvh.size:                       # feedforward: the measured disturbance's effect
            dvh = self._push_disturbance()
            if dvh.any():
                f = f + self.Fv @ dvh
        du_uc = float(self.K[0] @ (r - f))
        self.u_unconstrained = self.u_prev + du_uc
        if not self._constrained():
            du = du_uc
            self.last_status = "unconstrained"
            self.active_limit = ""
        else:
            du = self._constrained_move(f, r)
            moved = abs(du - du_uc) > 1e-9 * max(1.0, abs(du_uc))
            self.active_limit = self._active(du, f) if moved else ""
        self._k += 1
        return self.u_prev + du

    def _active(self, du, f):
        """The limit the first move sits on ("" if none): magnitude, then rate, then predicted output."""
        lim = self.limits
        code = limit_code(self.u_prev + du, du, lim, tol=1e-7)
        if code:
            return code
        if lim.y is not None and self._last_x is not None:
            y_hat = self.G @ self._last_x + f
            if np.max(y_hat) >= lim.y[1] - 1e-6 * max(1.0, abs(lim.y[1])):
                return "y_max"
            if np.min(y_hat) <= lim.y[0] + 1e-6 * max(1.0, abs(lim.y[0])):
                return "y_min"
        return ""

    def _constrained_move(self, f, r):
        x, status = self.solve_qp(f, r, self.u_prev)
        self._last_x = x
        if x is not None:
            self.last_status = status
            return float(x[0])
        self.infeasible += 1
        if not self._warned:
            warnings.warn(
                f"GPC: the constrained problem has no solution at sample {self._k} (t = {self._k * self.Ts:g} s); "
                "the move ignores the output limits where this happens. Retune: a larger N or lam, or soft output "
                "limits (soft_y=...)", QPInfeasible, stacklevel=3)
            self._warned = True
        self.last_status = "infeasible"
        x = None
        if self.limits.u is not None or self.limits.du is not None:
            x, _ = self.solve_qp(f, r, self.u_prev, limits=Limits(u=self.limits.u, du=self.limits.du))
        if x is not None:
            return float(x[0])
        du = float(self.K[0] @ (r - f))
        if self.limits.du is not None:
            du = min(max(du, self.limits.du[0]), self.limits.du[1])
        if self.limits.u is not None:
            du = min(max(self.u_prev + du, self.limits.u[0]), self.limits.u[1]) - self.u_prev
        return du

    def update(self, u_applied):
        """Record the control really applied at this sample, as the increment ``u_applied - u(k-1)``.

        The prediction uses the applied increments, so the free response
        stays right when the actuator clips the control.

        Parameters
        ----------
        u_applied : float
            ``u(k)`` as applied to the plant.

        Examples
        --------
        After ``u = 0.3`` the free response contains its effect, and the next
        move is smaller: ``u(1) = 0.3 + (4.5 - 0.99)/7.85``.

        >>> import deadtime as dt
        >>> g = dt.GPC("exp(-s)/s", N=9, lam=5.0, Ts=0.1)
        >>> u0 = g.compute(1.0, 0.0)
        >>> g.update(0.3)
        >>> print(f"{g.compute(1.0, 0.0):.4f} {0.3 + 3.51 / 7.85:.4f}")
        0.7471 0.7471
        """
        du = float(u_applied) - self.u_prev
        if self._duh.size:
            self._duh[1:] = self._duh[:-1]
            self._duh[0] = du
        self.u_prev = float(u_applied)

    # ------------------------------------------------------ linear forms
    def two_dof(self):
        """The unconstrained law as ``u = C(z)[F(z) r - y]`` (eqs. 5.40-5.41): ``(C, F)`` as (num, den) in z^-1."""
        Ly = self.l_y
        den = npoly.polymul([1.0, -1.0], np.concatenate([[1.0], -self.l_u]))
        return (-Ly, den), (np.array([-self.v.sum()]), Ly)

    def feedforward(self):
        """The unconstrained law's feedforward from the measured disturbance, ``u_ff = FF(z) v``, as (num, den) in z^-1.

        The first row of the law gains the terms ``l_v . v_1``
        (``l_v = -k_1 Fv``), so that ``u = C(z)[F(z) r - y] + FF(z) v`` with
        ``FF = (l_v0 + l_v1 z^-1 + ...)/(1 - l_u1 z^-1 - ...)``: the numerator
        acts on ``v`` itself because the law's ``Δ`` cancels against the
        ``Δv`` of the predictions. :meth:`two_dof` is unchanged by it.

        Returns
        -------
        (ndarray, ndarray)
            Numerator ``l_v`` and denominator ``[1, -l_u1, -l_u2, ...]``.

        Raises
        ------
        ValueError
            If the GPC has no disturbance model.

        Examples
        --------
        For a load at the input of the DC motor of section 5.4 (``lam = 0``)
        the feedforward cancels the load in steady state, ``FF(1) = -1``:

        >>> import deadtime as dt
        >>> g = dt.GPC("2/(s^2+12*s+24)", N=10, Nu=2, lam=0.0, Ts=0.02, disturbance="input")
        >>> num, den = g.feedforward()
        >>> print(f"{num.sum() / den.sum():.6f}")
        -1.000000
        """
        if self.disturbance_model is None:
            raise ValueError(f"{type(self).__name__} has no disturbance model (disturbance=None): no feedforward")
        return self.l_v.copy(), np.concatenate([[1.0], -self.l_u])

    def equivalent(self):
        """The unconstrained GPC as a :class:`deadtime.LinearController` (2DOF, eqs. 5.40-5.41)."""
        C, F = self.two_dof()
        return LinearController(C, Ts=self.Ts, F=F)

    def freqresp(self, w):
        """Frequency response of the feedback part ``C_GPC(e^{jwTs})`` of the unconstrained law (eq. 5.41).

        :func:`deadtime.margins` uses it to analyse the GPC loop.

        Parameters
        ----------
        w : float or array_like
            Angular frequencies in rad/s (up to the Nyquist frequency ``pi/Ts``).

        Returns
        -------
        complex ndarray

        Examples
        --------
        The law has integral action (``w |C|`` finite at low frequency):

        >>> import numpy as np, deadtime as dt
        >>> g = dt.GPC("exp(-s)/s", N=9, lam=5.0, Ts=0.1)
        >>> print(f"{1e-3 * abs(g.freqresp([1e-3])[0]):.4f}")
        0.7365
        """
        (num, den), _ = self.two_dof()
        return evaluate_z(num, den, w, self.Ts)

    def feedback_polynomials(self):
        """The feedback part of the unconstrained law as (num, den) in powers of z^-1."""
        return self.two_dof()[0]

    def unstable_pole_count(self):
        """Number of poles of the feedback part outside the unit circle (integrators do not count)."""
        (_, den), _ = self.two_dof()
        return count_zeros_in_unit_disc(den)

    def fsp(self):
        """The unconstrained GPC as a filtered Smith predictor (eqs. 2.45-2.47).

        Primary controller and reference filter come from the GPC of the
        delay-free model ``B/A`` (same ``N``, ``Nu``, weights); the predictor
        filter ``F_r = sum_t l_yt F_{d+1-t} / sum_t l_yt z^{-(t-1)}`` uses the
        Diophantine ``F_j`` of the model with its dead time (``F_0 = 1``,
        ``F_{-m} = z^{-m}``).
        """
        C, F, Ly0 = self._primary()
        d = self.model.d
        num = np.zeros(1)
        for t in range(1, self.na + 2):
            j = d + 1 - t
            if j >= 1:
                Fj = diophantine(self.model.a, j)[1]
            else:
                Fj = np.zeros(1 - j)
                Fj[-j] = 1.0
            num = npoly.polyadd(num, Ly0[t - 1] * Fj)
        return FilteredSmithPredictor(self.model, C, (num, Ly0), F=F)

    def _delay_free(self):
        """The unconstrained GPC of ``B/A`` without the dead time (same horizons and weights), built once."""
        g0 = self.__dict__.get("_g0")
        if g0 is None:
            m = self.model
            g0 = GPC(DiscreteModel(m.b, m.a, 0, m.Ts), self.N, self.Nu, self.lam, self.delta)
            self._g0 = g0
        return g0

    def _primary(self):
        """(C_FSP, F, L_y0) of eqs. 2.45-2.46 from the GPC of the delay-free model."""
        g0 = self._delay_free()
        C, F = g0.two_dof()
        return C, F, g0.l_y

    def __repr__(self):
        lim = "" if not self._constrained() else f", limits={self.limits}"
        ff = ", feedforward" if self.disturbance_model is not None else ""
        return (f"{type(self).__name__}(N={self.N}, Nu={self.Nu}, lam={_fmt(self.lam)}, d={self.model.d}, "
                f"Ts={self.Ts:g}{lim}{ff})")


def _fmt(arr):
    return f"{arr[0]:g}" if np.all(arr == arr[0]) else "[" + ", ".join(f"{v:g}" for v in arr) + "]"


def _series(num, den, n):
    """First ``n`` coefficients of the power series ``num(x)/den(x)``."""
    out = np.zeros(n)
    rem = np.zeros(n + den.size + num.size)
    rem[: num.size] = num
    for i in range(n):
        out[i] = rem[i] / den[0]
        rem[i:i + den.size] -= out[i] * den
    return out


def _recursion_growth(a_tilde, n):
    """A bound on the relative error of the double-precision prediction recursion over ``n`` steps, and ``sum |h|``.

    Every step of the recursion ``x(i) = -sum_t a~_t x(i-t) + ...`` rounds with a
    relative error of at most ``(na + 2) u`` of ``sum_t |a~_t| |x(i-t)|``; an error
    made at one step reaches the later ones through ``1/A~``, whose impulse
    response ``h`` is computed here. The accumulated error is therefore at most
    ``(na + 2) u sum|h| sum|a~|`` times the largest entry: this is the bound.
    With poles crowding near ``z = 1`` (high order, small ``Ts``) ``sum |h|``
    is huge and the recursion loses that many digits.
    """
    at = [float(c) for c in a_tilde]
    taps = at[1:]
    h = [0.0] * n
    h[0] = 1.0 / at[0]
    for m in range(1, n):
        acc = 0.0
        for t, c in enumerate(taps[:m], 1):
            acc += c * h[m - t]
        h[m] = -acc / at[0]
    l1 = sum(map(abs, h))
    return len(at) * _UNIT * l1 * sum(map(abs, at)), l1       # len(at) = na + 2


def _dyadic(values):
    """Integers ``X`` and ``q >= 0`` with ``values = X / 2**q`` exactly (every double is a dyadic rational)."""
    pairs = [float(v).as_integer_ratio() for v in values]
    q = max(den.bit_length() - 1 for _, den in pairs)
    return [num << (q - den.bit_length() + 1) for num, den in pairs], q


def _to_float(ints, shift):
    """``ints / 2**shift`` rounded once to doubles (Python's integer true division is correctly rounded)."""
    den = 1 << shift
    out = np.empty(len(ints))
    for i, x in enumerate(ints):
        try:
            out[i] = int(x) / den
        except OverflowError:                  # beyond the range of a double
            out[i] = np.inf if x > 0 else -np.inf
    return out


class _ExactPrediction:
    """The prediction sequences of the CARIMA model in exact-rounded form: ``S``, ``F`` and the step response.

    All of them come from ``h``, the coefficients of ``1/A~`` (its first ``j``
    terms are the ``E_j`` of eq. 2.29), and from ``s = B h`` (the step
    response; its terms give the ``G_j = E_j B`` of eq. 2.32): with
    ``i = d + 1 + r`` the row of the prediction of ``y(k+i)``,

    * ``S[r, j] = -sum_{t > j} a~_t h(i + j - t)``  (the Diophantine ``F_i``),
    * ``F[r, p-1] = s(r + p)`` for ``p <= d``, and
      ``F[r, d+k-1] = sum_{m >= k} b_m h(d + k + r - m)`` for the last ``nb`` columns,
    * ``G[i, l] = s(i - l)``.

    ``A~ = (1 - z^-1) A`` is formed exactly from the double coefficients of
    ``A`` (so that ``A~(1) = 0`` holds exactly and every row of ``S`` sums to
    1). ``h`` is computed in fixed point with Python integers, ``P`` bits
    after the point: a rounding error of at most ``2^-P / 2`` per step grows
    at most by ``sum |h|``, so ``P`` is that growth plus ``_GUARD_BITS``. The
    sums above are exact integer arithmetic, and each entry is rounded to a
    double once at the end: the matrices are those of the exact recursion
    to the last bit (up to ``2^-64`` of their scale). The cost is a few
    milliseconds even for order 8 and ``N = 200``.
    """

    def __init__(self, a, b, d, N, l1):
        A, qa = _dyadic(a)
        if A[0] != 1 << qa:
            raise ValueError("the model must have a[0] = 1")
        na, nb = len(A) - 1, len(b) - 1
        at = [A[0]] + [A[t] - A[t - 1] for t in range(1, na + 1)] + [-A[na]]     # A~, exact, scale 2**qa
        self.B, self.qb = _dyadic(b)
        self.at, self.qa, self.na, self.nb, self.d, self.N = at, qa, na, nb, d, N
        n = d + N
        bits_at = (sum(abs(c) for c in at) * (na + 3)).bit_length() - qa      # log2(sum|a~| (na + 3)), rounded up
        # log2(sum |h|) from the double estimate (1024 if it overflowed), then measured on the exact h
        l1_bits = math.ceil(math.log2(l1)) if math.isfinite(l1) and l1 > 1.0 else (0 if math.isfinite(l1) else 1024)
        P = None
        for _ in range(4):
            need = _GUARD_BITS + max(bits_at, 0) + max(l1_bits, 0)
            if P is not None and need <= P:
                break
            P = need + 8
            H = self._impulse(P, n)
            l1_bits = sum(abs(x) for x in H).bit_length() - P
        self.P = P
        self.off = off = max(na, nb) + 2
        self.Hp = np.zeros(n + off, dtype=object)   # Hp[off + m] = h(m) * 2**P, zero for m < 0
        self.Hp[off:] = H

    def _impulse(self, P, n):
        """``h(0) ... h(n-1)`` of ``1/A~`` times ``2**P``, rounded to integers at every step."""
        at, qa = self.at, self.qa
        half = (1 << qa) >> 1
        H = [0] * n
        H[0] = 1 << P
        taps = at[1:]
        for m in range(1, n):
            acc = 0
            for t, c in enumerate(taps[:m], 1):
                acc += c * H[m - t]
            H[m] = (half - acc) >> qa
        return H

    def matrices(self):
        """``S`` (``N x (na+1)``, integers at scale ``2**(P+qa)`` and rounded), ``F`` and ``s`` (rounded)."""
        na, nb, d, N, off, Hp, at, B = self.na, self.nb, self.d, self.N, self.off, self.Hp, self.at, self.B
        r = np.arange(N)
        n = d + N
        S_int = np.zeros((N, na + 1), dtype=object)
        for j in range(na + 1):
            for t in range(j + 1, na + 2):
                S_int[:, j] -= at[t] * Hp[off + d + 1 + r + j - t]
        q = np.arange(n)
        s_int = np.zeros(n, dtype=object)
        for m in range(nb + 1):
            s_int += B[m] * Hp[off + q - m]
        s = _to_float(s_int, self.P + self.qb)
        F = np.zeros((N, d + nb))
        if d:
            F[:, :d] = s[r[:, None] + np.arange(1, d + 1)[None, :]]
        for k in range(1, nb + 1):
            col = np.zeros(N, dtype=object)
            for m in range(k, nb + 1):
                col += B[m] * Hp[off + d + k + r - m]
            F[:, d + k - 1] = _to_float(col, self.P + self.qb)
        self.S_int = S_int
        S = _to_float(S_int.ravel(), self.P + self.qa).reshape(S_int.shape)
        return S, F, s[:N]

    def disturbance_matrix(self, bv, dv):
        """``Fv[r, p] = sum_{m >= p - dv} bv_m h(d + r + p - dv - m)`` exactly, rounded once (see ``GPC.Fv``)."""
        Bv, qv = _dyadic(bv)
        N, d, P, off, Hp = self.N, self.d, self.P, self.off, self.Hp
        ncol = dv + len(Bv)
        Fv = np.zeros((N, ncol))
        for p in range(ncol):
            col = np.zeros(N, dtype=object)
            for m in range(max(0, p - dv), len(Bv)):
                shift = d + p - dv - m             # h(shift + r); h(n) = 0 for n < 0
                r0 = max(0, -shift)
                if r0 < N:
                    col[r0:] += Bv[m] * Hp[off + shift + r0: off + shift + N]
            Fv[:, p] = _to_float(col, P + qv)
        return Fv

    def law(self, k1):
        """``-k1 @ S`` computed exactly from the integer ``S`` and rounded once (the ``l_y`` of eq. 5.38)."""
        K1, qk = _dyadic(k1)
        return -_to_float(np.array(K1, dtype=object) @ self.S_int, self.P + self.qa + qk)


def _cvx_bounds(expr, bounds, slack=None):
    lo, hi = bounds
    cons = []
    if np.isfinite(lo):
        cons.append(expr >= lo - (slack if slack is not None else 0))
    if np.isfinite(hi):
        cons.append(expr <= hi + (slack if slack is not None else 0))
    return cons


class DTCGPC(GPC):
    """DTC-GPC: the GPC's primary controller and reference filter with a designer-chosen predictor filter.

    The output predictions are those of the delay-free model driven by the
    FSP prediction ``y_p = S u + F_r y`` (Fig. 3, eq. 2.7): ``y_p(k)``
    estimates ``y(k+d)``, and the free response is that of the GPC for
    ``B/A`` without dead time, started from ``y_p(k), ..., y_p(k-na)``. With
    ``F_r`` of eq. 2.47 (:meth:`GPC.fsp`) the unconstrained law is the GPC's;
    a slower ``F_r`` buys robustness and noise rejection, as in section 3.2.2
    (eq. 3.33). Constraints are handled by the same QP.

    Parameters
    ----------
    model : DiscreteModel, or a continuous plant (then ``Ts`` is required)
        ``A y(k) = z^-d B u(k-1)``; a continuous plant is discretized with a ZOH.
    N : int
        Prediction horizon after the dead time (``N >= 1``).
    Nu : int
        Control horizon, ``1 <= Nu <= N``.
    lam : float or sequence of Nu floats
        Weight of the control increments (``>= 0``).
    delta : float or sequence of N floats
        Weight of the tracking errors (``> 0``; default 1).
    Fr : (num, den) in z^-1, number or python-control TF
        The predictor filter (required, keyword only); a continuous TF is
        discretized by Tustin's method. It must satisfy the conditions of
        :class:`deadtime.FilteredSmithPredictor` (unit static gain, and the
        cancellation of the model's poles on or outside the unit circle).
    limits : Limits, optional
        Constraints of eq. 2.40, handled by the QP as in :class:`GPC`.
    soft_y : float, optional
        Weight of the slack of soft output limits, as in :class:`GPC`.
    solver : {"daqp", "quadprog", "cvxpy"}
        QP solver for the constrained move.
    Ts : float, optional
        Sampling period in seconds (taken from a discrete model).

    Examples
    --------
    The DTC-GPC of section 3.2.2 for ``e^-s/s`` at 0.1 s: ``N = 15``, ``Nu = 1``,
    ``lambda = 1`` and the filter of eq. 3.33, rescaled to unit static gain
    (as printed its gain is 1.093, which the predictor of an integrating
    model cannot accept). From rest both controllers make the same first
    move, ``sum g_i/(sum g_i^2 + lambda) = 12/13.4``; at the Nyquist frequency
    the DTC-GPC's feedback gain is about nine times lower, which is what
    makes it robust and quiet under measurement noise.

    >>> import numpy as np, deadtime as dt
    >>> c = (1 - 0.944) ** 2 / (1 - 0.977)
    >>> Fr = ([0.0, c, -c * 0.977], [1.0, -2 * 0.944, 0.944 ** 2])   # c (z - 0.977)/(z - 0.944)^2
    >>> dtc = dt.DTCGPC("exp(-s)/s", N=15, Nu=1, lam=1.0, Fr=Fr, Ts=0.1)
    >>> gpc = dt.GPC("exp(-s)/s", N=15, Nu=1, lam=1.0, Ts=0.1)
    >>> print(f"{dtc.compute(1.0, 0.0):.4f} {gpc.compute(1.0, 0.0):.4f} {12 / 13.4:.4f}")
    0.8955 0.8955 0.8955
    >>> w_nyq = [np.pi / 0.1]
    >>> print(f"{abs(gpc.freqresp(w_nyq)[0]):.2f} {abs(dtc.freqresp(w_nyq)[0]):.2f}")
    12.89 1.44

    With the predictor filter of eq. 2.47 (:meth:`GPC.fsp`) the DTC-GPC is the GPC:

    >>> same = dt.DTCGPC("exp(-s)/s", N=15, Nu=1, lam=1.0, Fr=gpc.fsp().Fr, Ts=0.1)
    >>> w = np.array([0.1, 1.0, 10.0])
    >>> bool(np.allclose(same.freqresp(w), gpc.freqresp(w)))
    True
    """

    def __init__(self, model, N, Nu=1, lam=1.0, delta=1.0, *, Fr, limits=None, soft_y=None, solver="daqp", Ts=None):
        model = as_discrete_model(model, Ts)
        self._pred = FilteredSmithPredictor(model, 1.0, Fr)  # only its S and F_r are used
        super().__init__(model, N, Nu, lam, delta, limits=limits, soft_y=soft_y, solver=solver)

    def _design(self):
        # the predictions are those of the delay-free model started from y_p: its G (the same as
        # with the dead time), free-response matrices and gains
        g0 = self._delay_free()
        for name in ("na", "nb", "a_tilde", "G", "H", "S", "F", "K", "l_y", "l_u", "v", "_exact"):
            setattr(self, name, getattr(g0, name))

    @property
    def Fr(self):
        """The predictor filter ``F_r(z)`` as (num, den) in powers of z^-1."""
        return self._pred.Fr

    def reset(self):
        """Return to the initial state: the GPC's histories and the FSP predictor at rest, ``y_p = 0``."""
        super().reset()
        self._pred.reset()
        self.y_p = 0.0

    def push_output(self, y):
        """:meth:`GPC.push_output` with the FSP prediction ``y_p(k)`` of ``y(k+d)`` in place of ``y(k)``.

        Parameters
        ----------
        y : float
            The measured output ``y(k)``; ``y_p(k) = S u + F_r y`` is formed from it.
        """
        self.y_p = self._pred.predict(y)
        return super().push_output(self.y_p)

    def update(self, u_applied):
        """Record the control really applied: advances the predictor ``S(z)`` and the GPC's increment history.

        Parameters
        ----------
        u_applied : float
            ``u(k)`` as applied to the plant.

        Examples
        --------
        After ``u = 0.5`` the delay-free model has moved by ``0.1 * 0.5``, so
        the prediction of ``y(k+d)`` is 0.05 while the output has not moved:

        >>> import deadtime as dt
        >>> dtc = dt.DTCGPC("exp(-s)/s", N=15, lam=1.0, Fr=dt.GPC("exp(-s)/s", N=15, lam=1.0, Ts=0.1).fsp().Fr, Ts=0.1)
        >>> u0 = dtc.compute(1.0, 0.0)
        >>> dtc.update(0.5)
        >>> u1 = dtc.compute(1.0, 0.0)
        >>> print(f"{dtc.y_p:.4f}")
        0.0500
        """
        self._pred.advance(float(u_applied))
        super().update(u_applied)

    def fsp(self):
        """The unconstrained DTC-GPC as a :class:`deadtime.FilteredSmithPredictor` (same F_r)."""
        C, F, _ = self._primary()
        return FilteredSmithPredictor(self.model, C, self.Fr, F=F)

    def two_dof(self):
        """The unconstrained law as a 2DOF controller (``C_eq``, ``F_eq`` of the FSP form), computed once."""
        cached = self.__dict__.get("_two_dof")
        if cached is None:
            eq = self.fsp()
            Nr, Dr = eq.Fr
            Nf, Df = eq.F
            cached = self._two_dof = (eq.feedback_polynomials(), (npoly.polymul(Nf, Dr), npoly.polymul(Df, Nr)))
        return cached
