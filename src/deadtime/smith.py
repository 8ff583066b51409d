"""Discrete dead-time compensators: the Smith predictor and the filtered Smith predictor.

Both follow Fig. 2 of the thesis: a model ``P_n(z) = G_n(z) z^{-d}`` (ZOH)
predicts the output ``d`` samples ahead, and the primary controller ``C(z)``
acts on ``e = F(z) r - y_p``. With the robustness filter ``F_r(z)`` on the
prediction error,

    y_p = G_n u + F_r (y - G_n z^{-d} u) = S(z) u + F_r(z) y,
    S(z) = G_n(z) [1 - F_r(z) z^{-d}]                               (eq. 2.7)

which is the practical structure of Fig. 3: ``S`` is computed once, with the
poles of ``G_n`` on or outside the unit circle cancelled exactly by the zeros
of ``1 - F_r z^{-d}``, so the predictor is internally stable for integrating
and unstable models. The Smith predictor is the case ``F_r = 1``.

All polynomials here are in powers of ``x = z^{-1}``, lowest power first.
"""

from __future__ import annotations

import numpy as np
from numpy.polynomial import polynomial as npoly

from .antiwindup import AntiWindupLaw, ControlPath
from .controller import DiscreteController, DiscreteFilter, LinearController, PathOutputs
from .discretize import DiscreteModel, as_discrete_model, c2d
from .polynomials import cancel_common_roots, count_zeros_in_unit_disc, evaluate_z, trim, z_fraction
from .validation import check_positive, check_sampling_period

__all__ = ["FilteredSmithPredictor", "SmithPredictor", "fsp_discrete_blocks", "robustness_filter"]

_UNIT = 1e-9  # a pole with |p| >= 1 - _UNIT counts as on or outside the unit circle


# ------------------------------------------------------------------ helpers
def _block(obj, Ts, name, allow_none=False):
    """(num, den) in powers of z^-1 (den[0] = 1); a continuous TF is discretized with Tustin's method."""
    if obj is None:
        if allow_none:
            return None
        raise ValueError(f"{name} is required")
    return z_fraction(obj, Ts, name, continuous="tustin")


def _split_poles(a):
    """A(x) = A_u(x) A_s(x): A_u holds the poles with |p| >= 1 (roots x = 1/p with |x| <= 1)."""
    a = trim(a)
    if a.size == 1:
        return np.ones(1), a, np.zeros(0)
    xr = npoly.polyroots(a)  # roots in x = z^-1: x = 1/p
    bad = np.abs(xr) <= 1 + _UNIT
    Au = np.real(npoly.polyfromroots(xr[bad])) if bad.any() else np.ones(1)
    # normalise A_u(0) = 1 (it is monic in x from polyfromroots: rescale)
    Au = Au / Au[0]
    As = npoly.polydiv(a, Au)[0]
    return Au, trim(As), 1.0 / xr[bad]


def _polyval(p, x):
    return npoly.polyval(x, p)


# ---------------------------------------------------------------- F_r design
def robustness_filter(model, C, Tf, *, cancel=None, order=None):
    """Design the FSP robustness filter ``F_r(z)`` so that chosen model poles leave ``H_yq``.

    The nominal load-disturbance response of the FSP (eq. 3.7, discrete) is
    ``H_yq = P_n [1 - z^{-d} F_r T]`` with ``T = C G_n/(1 + C G_n)`` the
    delay-free closed loop. ``F_r = N(z^{-1})/(1 - e^{-Ts/Tf} z^{-1})^n`` is
    solved (linear equations in the coefficients of ``N``) so that the
    bracket vanishes

    * at every pole of ``G_n`` on or outside the unit circle, and at the poles
      listed in ``cancel``, with their multiplicity (they leave ``H_yq``, and
      ``S`` of eq. 2.7 is stable);
    * once more at ``z = 1`` (zero steady-state error after a load step).

    Parameters
    ----------
    model : DiscreteModel
        ``P_n(z)`` with its dead time ``d``.
    C : number, (num, den) in z^-1, or python-control TF
        The primary controller (a continuous TF is discretized by Tustin).
    Tf : float
        Time constant of the filter's poles (seconds, > 0).
    cancel : sequence of complex, optional
        Stable poles of ``G_n`` (in z) to remove too, e.g. a slow pole.
        Default: none for a model with poles on or outside the unit circle;
        for a stable model, its slowest pole (as the continuous T0 rule does).
    order : int, optional
        Filter order ``n``; default: number of conditions minus one.

    Returns
    -------
    (num, den) : tuple of ndarray
        ``F_r`` in powers of ``z^-1``, with ``F_r(1) = 1``.

    Raises
    ------
    TypeError
        If ``model`` is not a :class:`deadtime.DiscreteModel`.
    ValueError
        If a pole in ``cancel`` is not a pole of the model, the conditions
        are singular, or complex poles are not given in conjugate pairs.

    Examples
    --------
    The IPDT ``e^-s/s`` at ``Ts = 0.1`` s with a P primary controller ``C = 1``:
    the integrator at ``z = 1`` must leave ``H_yq`` twice (once for
    stability, once for zero offset), so ``F_r`` is first order, with its
    pole at ``e^{-Ts/Tf}`` and unit static gain. ``S`` of eq. 2.7 then has no
    pole at ``z = 1``: the integrator of ``G_n`` has been cancelled.

    >>> import numpy as np, deadtime as dt
    >>> model = dt.c2d("exp(-s)/s", 0.1)
    >>> num, den = robustness_filter(model, 1.0, Tf=1.0)
    >>> print(np.round(num, 4), np.round(den, 4), f"{num.sum() / den.sum():.6f}")
    [ 2.9033 -2.8081] [ 1.     -0.9048] 1.000000
    >>> print(np.round(FilteredSmithPredictor(model, 1.0, (num, den)).S[1], 4))
    [ 1.     -0.9048]
    """
    if not isinstance(model, DiscreteModel):
        raise TypeError(f"model must be a DiscreteModel (use c2d), got {type(model).__name__}")
    Ts = model.Ts
    Tf = check_positive("Tf (seconds)", Tf)
    Nc, Dc = _block(C, Ts, "C")
    a = trim(model.a)
    Bx = np.concatenate([[0.0], model.b])  # G_n = x B(x)/A(x)
    Au, As, p_bad = _split_poles(a)
    poles = list(p_bad)
    if cancel is None:
        if not poles and a.size > 1:
            pz = 1.0 / npoly.polyroots(a)
            poles = [pz[np.argmax(np.abs(pz))]]
    else:
        for p in np.atleast_1d(np.asarray(cancel, dtype=complex)):
            zp = 1.0 / npoly.polyroots(a)
            if np.min(np.abs(zp - p)) > 1e-6 * max(1.0, abs(p)):
                raise ValueError(f"cancel: {p} is not a pole of the model (poles: {np.round(zp, 6).tolist()})")
            if not any(abs(p - q) < 1e-9 for q in poles):
                poles.append(complex(zp[np.argmin(np.abs(zp - p))]))
    # conditions: (x_p, derivative order j)
    conds = []
    for p in _unique_with_multiplicity(poles):
        x, mult = 1.0 / p[0], p[1]
        if abs(p[0] - 1) < 1e-9:
            mult += 1  # integrator: one more zero for the steady state
        conds += [(x, j) for j in range(mult)]
    if not any(abs(x - 1) < 1e-9 for x, _ in conds):
        conds.append((1.0 + 0j, 0))
    nN = len(conds)
    n = nN - 1 if order is None else int(order)
    if n < 0:
        raise ValueError("order must be >= 0")
    zf = np.exp(-Ts / float(Tf))
    Dr = np.real(npoly.polypow(np.array([1.0, -zf]), n))
    # T = Tn/Td with Tn = Nc x B, Td = Dc A + Nc x B, after removing the factors that C and G_n
    # cancel between them (a PI zero placed on the model pole): T must be evaluated at that pole.
    Ln, Ld = cancel_common_roots(npoly.polymul(Nc, Bx), npoly.polymul(Dc, a), rtol=1e-7, check_rtol=1e-6)
    Tn = Ln
    Td = npoly.polyadd(Ld, Ln)
    d = model.d
    rhs_poly = npoly.polymul(Dr, Td)
    M = np.zeros((len(conds), nN), dtype=complex)
    rhs = np.zeros(len(conds), dtype=complex)
    for r, (x, j) in enumerate(conds):
        rhs[r] = _polyval(npoly.polyder(rhs_poly, j) if j else rhs_poly, x)
        for i in range(nN):
            basis = npoly.polymul(np.concatenate([np.zeros(d + i), [1.0]]), Tn)
            M[r, i] = _polyval(npoly.polyder(basis, j) if j else basis, x)
    try:
        coef = np.linalg.solve(M, rhs)
    except np.linalg.LinAlgError as exc:
        raise ValueError("the filter conditions are singular (is the primary controller zero?)") from exc
    if np.max(np.abs(coef.imag)) > 1e-8 * max(1.0, np.max(np.abs(coef.real))):
        raise ValueError("complex poles must be cancelled in conjugate pairs")
    return coef.real, Dr


def _unique_with_multiplicity(poles, tol=1e-6):
    out = []
    for p in poles:
        for k, (q, m) in enumerate(out):
            if abs(p - q) < tol * max(1.0, abs(q)):
                out[k] = (q, m + 1)
                break
        else:
            out.append((complex(p), 1))
    return out


# --------------------------------------------------------------- predictors
def fsp_discrete_blocks(design, Ts, model=None):
    """The discrete blocks ``(C, F_r, F)`` of a T0 design of the FSP at ``Ts``, as the predictor runs them.

    The design is redone for the ZOH model ``G_n(z) = b z^{-1}/(1 - p z^{-1})``
    with the closed-loop pole mapped to ``z0 = e^{-Ts/T0}`` (section 2.1.3 in
    discrete time):

    * stable: ``C = K'(1 - p z^{-1})/(1 - z^{-1})``, the PI zero on the model
      pole, ``K' = (1 - z0)/b``;
    * integrating: ``C = K' = (1 - z0)/b``;
    * unstable: a PI ``(q0 + q1 z^{-1})/(1 - z^{-1})`` giving the double pole
      ``z0``, and a reference filter with its pole on the PI zero and its zero
      at ``e^{-Ts/Tr}`` (eq. 2.11).

    A dead time that is not a multiple of ``Ts`` gives ``B`` two coefficients;
    ``b`` is then their sum (stable, integrating: the loop stays second order
    and stable), and the unstable case places a third pole ``c`` as well. With
    ``beta='exact'`` the robustness filter comes from :func:`robustness_filter`
    (the continuous rule's conditions, exact for the sampled model); otherwise
    the continuous ``(1 + beta s)/(1 + T_f s)`` is discretized by Tustin's
    method. :meth:`FilteredSmithPredictor.from_design` builds the predictor
    from these blocks; batch computations (:mod:`deadtime.maps`) call this
    function with a model sampled once for many designs.

    Parameters
    ----------
    design : FSPDesign
        The continuous design (:func:`deadtime.fsp_tuning`).
    Ts : float
        Sampling period in seconds, ``> 0``.
    model : DiscreteModel, optional
        The ZOH model of ``design.model.plant()`` at ``Ts`` (default: computed
        here with :func:`deadtime.c2d`).

    Returns
    -------
    C : float or tuple of ndarray
        The primary controller: a gain (integrating model) or ``(num, den)``
        in powers of ``z^-1``.
    Fr : tuple of ndarray
        The robustness filter ``(num, den)`` in powers of ``z^-1``.
    F : tuple of ndarray or None
        The reference filter (unstable model only).

    Raises
    ------
    ValueError
        In the unstable case with a fractional dead time, if ``T0`` cannot
        be placed with a stable third pole.

    Examples
    --------
    IPDT ``e^-s/s`` with ``T0 = 1`` s at ``Ts = 0.1`` s: a P controller
    ``(1 - e^{-Ts/T0})/b`` with ``b = Ts``, and ``F_r`` with unit static gain:

    >>> import deadtime as dt
    >>> C, Fr, F = dt.fsp_discrete_blocks(dt.fsp_tuning("exp(-s)/s", T0=1.0), 0.1)
    >>> print(f"{C:.4f} {Fr[0].sum() / Fr[1].sum():.4f}", F)
    0.9516 1.0000 None
    """
    Ts = check_sampling_period(Ts, "Ts")
    m = design.model
    model = c2d(m.plant(), Ts) if model is None else model
    b = float(np.sum(model.b))
    z0 = np.exp(-Ts / design.T0)
    F = None
    if m.kind == "stable":
        p = np.exp(-Ts / m.T)
        k = (1 - z0) / b
        C = (k * np.array([1.0, -p]), np.array([1.0, -1.0]))
    elif m.kind == "integrating":
        C = (1 - z0) / b
    else:
        p = np.exp(Ts / m.T)
        b0, b1 = (model.b[0], model.b[1]) if model.b.size > 1 else (model.b[0], 0.0)
        # (1 - x)(1 - p x) + x (b0 + b1 x)(q0 + q1 x) = (1 - z0 x)^2 (1 - c x): linear in q0, q1, c
        M = np.array([[b0, 0.0, 1.0], [b1, b0, -2 * z0], [0.0, b1, z0 ** 2]])
        rhs = np.array([1 + p - 2 * z0, z0 ** 2 - p, 0.0])
        q0, q1, c = np.linalg.solve(M, rhs)
        if abs(c) >= 1:
            raise ValueError(
                f"with a dead time that is not a multiple of Ts, T0 = {design.T0:g} s cannot be placed "
                f"with a stable third pole (c = {c:.3g}); use a larger T0 or a smaller Ts"
            )
        C = (np.array([q0, q1]), np.array([1.0, -1.0]))
        zr = np.exp(-Ts / design.Tr)
        F = ((q0 + q1) / (1 - zr) * np.array([1.0, -zr]), np.array([q0, q1]))
    if design.beta_rule == "exact":
        Fr = robustness_filter(model, C, design.Tf)
    else:
        # Tustin, s = (2/Ts)(1 - z^-1)/(1 + z^-1), on (1 + beta s)/(1 + Tf s)
        w = 2.0 / Ts
        num = np.array([1.0 + w * design.beta, 1.0 - w * design.beta])
        den = np.array([1.0 + w * design.Tf, 1.0 - w * design.Tf])
        Fr = (num / den[0], den / den[0])
    return C, Fr, F


class FilteredSmithPredictor(PathOutputs, DiscreteController):
    """The filtered Smith predictor of Fig. 2, implemented as Fig. 3 (eq. 2.7).

    ``u = C(z) [F(z) r - y_p]``, ``y_p = S(z) u + F_r(z) y``.

    ``y_p(k)`` predicts ``y(k+d)``: in the nominal case the primary
    controller sees the plant without its dead time, and ``F_r`` decides
    how the measured prediction error enters (robustness, noise, and which
    model poles stay in the load response, eq. 3.7). ``S(z)`` is formed once
    with the unstable or integrating poles of ``G_n`` cancelled exactly, so
    integrating and unstable models can be controlled.

    Parameters
    ----------
    model : DiscreteModel, or a continuous plant (then ``Ts`` is required)
        The nominal model ``P_n(z) = G_n(z) z^{-d}``; a continuous model is
        discretized with a ZOH (:func:`deadtime.c2d`).
    C : number, (num, den) in z^-1, or python-control TF
        Primary controller; a continuous TF is discretized with Tustin's method.
    Fr : same types as ``C``
        Robustness filter (unit static gain unless you know why not). For a
        model with poles on or outside the unit circle, ``1 - F_r z^{-d}`` must
        vanish at them (see :func:`robustness_filter`); otherwise a
        ``ValueError`` explains which pole is left.
    F : same types as ``C``, optional
        Reference filter (default 1).
    Ts : float, optional
        Sampling period; taken from the model when it is discrete.

    antiwindup : None, "IA", "ER" or "RG"
        Anti-windup scheme of the primary controller (section 2.3,
        :mod:`deadtime.antiwindup`); RG corrects the reference entering ``F``.
    limits : Limits, optional
        Limits the controller enforces itself (as :class:`deadtime.LinearController`).
    mapping : ConstraintMapping, optional
        Constraint mapping for the output limits in ``limits``
        (:meth:`deadtime.FSPDesign.controller` also takes an integer ``N``).

    Notes
    -----
    ``update(u_applied)`` drives the predictor's model with the control the
    actuator really applied, so the prediction stays right under saturation;
    without ``antiwindup`` the primary controller itself still winds up.

    Examples
    --------
    The FSP of the IPDT ``e^-s/s`` (section 3.1, Fig. 15) with ``C = 1`` and
    the filter of :func:`robustness_filter`: a unit reference step at 1 s,
    then a load step of -0.25 at 20 s; the output comes back to the
    reference, as eq. 3.11 predicts (the Smith predictor would not, see
    :class:`SmithPredictor`).

    >>> import deadtime as dt
    >>> model = dt.c2d("exp(-s)/s", 0.1)
    >>> fsp = dt.FilteredSmithPredictor(model, 1.0, dt.robustness_filter(model, 1.0, Tf=1.0))
    >>> res = dt.simulate("exp(-s)/s", fsp, 40.0, r=dt.step(1.0, 1.0), q=dt.step(-0.25, 20.0))
    >>> print(f"{res.y[190]:.4f} {res.y[-1]:.4f}")
    1.0000 1.0000
    """

    def __init__(self, model, C, Fr, F=None, Ts=None, *, antiwindup=None, limits=None, mapping=None):
        model = as_discrete_model(model, Ts)
        super().__init__(model.Ts)
        self.model = model
        Ts = self.Ts
        self._Cp = _block(C, Ts, "C")
        self._Frp = _block(Fr, Ts, "Fr")
        self._Fp = _block(F, Ts, "F", allow_none=True)
        self._build_S()
        self._Fr = DiscreteFilter(*self._Frp)
        self._S = DiscreteFilter(*self._Sp)
        self.path = ControlPath(AntiWindupLaw(*self._Cp, scheme=antiwindup), self._Fp, limits, mapping)
        self.antiwindup = self.path.scheme
        self.limiter = self.path.limiter
        self.limits = self.limiter.limits
        self.mapping = mapping

    def _build_S(self):
        m = self.model
        Nr, Dr = self._Frp
        a = trim(m.a)
        Bx = np.concatenate([[0.0], m.b])
        Q = npoly.polysub(Dr, np.concatenate([np.zeros(m.d), Nr]))  # Dr - x^d Nr
        Au, As, p_bad = _split_poles(a)
        if Au.size > 1:
            Qr, rem = npoly.polydiv(Q, Au)
            scale = max(np.max(np.abs(Q)), 1.0)
            if rem.size and np.max(np.abs(rem)) > 1e-7 * scale:
                left = [complex(p) for p in p_bad if abs(_polyval(Q, 1.0 / p)) > 1e-7 * scale]
                raise ValueError(
                    "1 - F_r z^-d does not vanish at the model pole(s) "
                    f"{np.round(left, 6).tolist()} on or outside the unit circle: S(z) of eq. (2.7) would be "
                    "unstable and the predictor internally unstable. Design F_r with "
                    "deadtime.robustness_filter (or use a stable model)"
                )
            Q = Qr
        self._Sp = (npoly.polymul(Bx, Q), npoly.polymul(As, Dr))

    @classmethod
    def from_design(cls, design, Ts, **kwargs):
        """Build the discrete FSP of a continuous T0 design (:func:`deadtime.fsp_tuning`, section 2.1.3).

        The design is redone for the ZOH model of ``design.model`` at ``Ts``:
        :func:`fsp_discrete_blocks` gives the primary controller, the
        robustness filter and (unstable case) the reference filter, and says
        by which rules. Keyword arguments (``antiwindup``, ``limits``,
        ``mapping``) go to the constructor.

        Parameters
        ----------
        design : FSPDesign
            The continuous design.
        Ts : float
            Sampling period in seconds, ``> 0``.
        **kwargs
            ``antiwindup``, ``limits``, ``mapping`` of the constructor (here
            ``mapping`` must be a :class:`deadtime.ConstraintMapping`; use
            :meth:`deadtime.FSPDesign.controller` to pass an integer ``N``).

        Returns
        -------
        FilteredSmithPredictor
            With ``design`` stored as its ``design`` attribute.

        Raises
        ------
        ValueError
            In the unstable case with a fractional dead time, if ``T0`` cannot
            be placed with a stable third pole.

        Examples
        --------
        IPDT ``e^-s/s`` with ``T0 = 1`` s at ``Ts = 0.1`` s: the P controller is
        ``K' = (1 - e^{-Ts/T0})/b`` with ``b = Ts``, i.e. 0.9516.

        >>> import deadtime as dt
        >>> d = dt.fsp_tuning("exp(-s)/s", T0=1.0)
        >>> fsp = dt.FilteredSmithPredictor.from_design(d, 0.1, antiwindup="ER")
        >>> fsp, fsp.design is d
        (FilteredSmithPredictor(d=10, Ts=0.1, antiwindup='ER'), True)
        >>> print(f"{fsp.C[0][0]:.4f} {(1 - np.exp(-0.1)) / 0.1:.4f}")
        0.9516 0.9516
        """
        model = c2d(design.model.plant(), Ts)
        C, Fr, F = fsp_discrete_blocks(design, Ts, model)
        fsp = cls(model, C, Fr, F=F, **kwargs)
        fsp.design = design
        return fsp

    # ----------------------------------------------------------- protocol
    def reset(self):
        """Return to the initial state: controller, filters and predictor at rest, ``y_p = 0``."""
        for f in (self.path, self._Fr, self._S):
            f.reset()
        self.y_p = 0.0

    def predict(self, y):
        """The prediction ``y_p(k) = S u + F_r y(k)`` of ``y(k+d)`` (eq. 2.7), after measuring ``y(k)``.

        Pushes ``y(k)`` into ``F_r``; ``S`` has already been advanced with
        ``u(k-1)`` by :meth:`advance`. Also stored as ``y_p``.

        Parameters
        ----------
        y : float
            The measured output ``y(k)``.

        Returns
        -------
        float
        """
        self.y_p = self._S.peek() + self._Fr.step(y)
        return self.y_p

    def advance(self, u_applied):
        """Advance ``S(z)`` with the control the actuator applied at this sample.

        Parameters
        ----------
        u_applied : float
            ``u(k)`` as applied.
        """
        self._S.step(u_applied)

    def compute(self, r, y):
        """The control ``u(k) = C(z)[F(z) r(k) - y_p(k)]`` wanted at this sample.

        Forms the prediction ``y_p(k)`` from ``y(k)`` (:meth:`predict`), then
        runs the reference filter, the primary controller and, if set, the
        anti-windup scheme and the limits. Call :meth:`update` afterwards
        with the control really applied.

        Parameters
        ----------
        r : float
            Reference ``r(k)``.
        y : float
            Measured output ``y(k)``.

        Returns
        -------
        float
            ``u(k)`` (inside the controller's own limits, if any).

        Examples
        --------
        With ``C = 1`` and the plant at rest, the first move is the error, 1.
        After ``u = 0.5`` has been applied the fast model has moved by
        ``b u = 0.1 * 0.5``, so ``y_p = 0.05`` and the next move is 0.95,
        although the output has not moved yet (dead time):

        >>> import deadtime as dt
        >>> model = dt.c2d("exp(-s)/s", 0.1)
        >>> fsp = dt.FilteredSmithPredictor(model, 1.0, dt.robustness_filter(model, 1.0, Tf=1.0))
        >>> print(f"{fsp.compute(1.0, 0.0):.4f}")
        1.0000
        >>> fsp.update(0.5)
        >>> print(f"{fsp.compute(1.0, 0.0):.4f} {fsp.y_p:.4f}")
        0.9500 0.0500
        """
        return self.path.compute(r, self.predict(y), y)

    def update(self, u_applied):
        """Record the control the actuator really applied at this sample.

        Keeps the primary controller's memory (and its anti-windup) and the
        predictor ``S(z)`` consistent with the plant input, so the prediction
        stays right when the actuator saturates.

        Parameters
        ----------
        u_applied : float
            ``u(k)`` as applied to the plant (after the actuator's limits).
        """
        self.path.update(u_applied)
        self.advance(u_applied)

    # ----------------------------------------------------- linear analysis
    def _eq_polys(self):
        Nc, Dc = self._Cp
        Nr, Dr = self._Frp
        Ns, Ds = self._Sp
        # C_eq = C Fr / (1 + C S) = Nc Nr Ds / (Dr (Dc Ds + Nc Ns))
        num = npoly.polymul(npoly.polymul(Nc, Nr), Ds)
        den = npoly.polymul(Dr, npoly.polyadd(npoly.polymul(Dc, Ds), npoly.polymul(Nc, Ns)))
        return num, den

    def feedback_polynomials(self):
        """``C_eq = num/den`` (Fig. 5) in powers of z^-1, for exact stability tests of the sampled loop."""
        return self._eq_polys()

    @property
    def S(self):
        """``S(z)`` of eq. (2.7) as (num, den) in powers of z^-1."""
        return tuple(np.array(p) for p in self._Sp)

    @property
    def C(self):
        """The primary controller ``C(z)`` as (num, den) in powers of z^-1."""
        return tuple(np.array(p) for p in self._Cp)

    @property
    def F(self):
        """The reference filter ``F(z)`` as (num, den) in powers of z^-1 (None when ``F = 1``)."""
        return None if self._Fp is None else tuple(np.array(p) for p in self._Fp)

    @property
    def Fr(self):
        """``F_r(z)`` as (num, den) in powers of z^-1."""
        return tuple(np.array(p) for p in self._Frp)

    def equivalent(self):
        """The equivalent 2DOF controller of Fig. 5: a :class:`deadtime.LinearController` with
        ``C_eq = C F_r / (1 + C S)`` and ``F_eq = F / F_r``."""
        num, den = self._eq_polys()
        Nr, Dr = self._Frp
        Nf, Df = self._Fp if self._Fp is not None else (np.ones(1), np.ones(1))
        return LinearController((num, den), Ts=self.Ts,
                                F=(npoly.polymul(Nf, Dr), npoly.polymul(Df, Nr)))

    def freqresp(self, w):
        """Frequency response of the equivalent controller ``C_eq = C F_r/(1 + C S)`` (Fig. 5) at ``z = e^{jwTs}``.

        :func:`deadtime.margins` uses it to analyse the FSP loop.

        Parameters
        ----------
        w : float or array_like
            Angular frequencies in rad/s (up to the Nyquist frequency ``pi/Ts``).

        Returns
        -------
        complex ndarray

        Examples
        --------
        The FSP of an IPDT has integral action: ``w |C_eq|`` is finite at low frequency.

        >>> import deadtime as dt
        >>> model = dt.c2d("exp(-s)/s", 0.1)
        >>> fsp = dt.FilteredSmithPredictor(model, 1.0, dt.robustness_filter(model, 1.0, Tf=1.0))
        >>> print(f"{1e-3 * abs(fsp.freqresp([1e-3])[0]):.4f}")
        0.2816
        """
        num, den = self._eq_polys()
        return evaluate_z(num, den, w, self.Ts)

    def unstable_pole_count(self):
        """Poles of ``C_eq`` outside the unit circle (for the Nyquist count of :func:`deadtime.margins`).

        The denominator has the degree of the dead time in samples, too high for
        reliable polynomial roots, so its zeros are counted by the argument
        principle on the unit circle, after dividing out the integrator at ``z = 1``.
        """
        _, den = self._eq_polys()
        return count_zeros_in_unit_disc(den)

    def __repr__(self):
        name = type(self).__name__
        aw = "" if self.antiwindup is None else f", antiwindup={self.antiwindup!r}"
        return f"{name}(d={self.model.d}, Ts={self.Ts:g}{aw})"


class SmithPredictor(FilteredSmithPredictor):
    """The Smith predictor (Fig. 1; Fig. 2 with ``F_r = 1``).

    ``u = C(z)[F(z) r - y_p]`` with ``y_p = G_n u + (y - G_n z^{-d} u)``.
    In the nominal case the dead time leaves the characteristic equation
    (eq. 2.2) and ``y_p(k)`` is the output ``d`` samples ahead (eq. 2.5).
    The model must not be unstable: the open-loop poles stay in the load
    disturbance response (eq. 2.6), so an unstable one makes the loop
    internally unstable. An integrating model is accepted (it is implemented
    as Fig. 3 so the predictor itself stays bounded), but a load step then
    leaves a steady-state error (Fig. 15).

    Parameters
    ----------
    model : DiscreteModel, or a continuous plant (then ``Ts`` is required)
        The nominal model ``P_n(z) = G_n(z) z^{-d}``, stable or integrating.
    C : number, (num, den) in z^-1, or python-control TF
        Primary controller, designed for the delay-free ``G_n``; a continuous
        TF is discretized with Tustin's method.
    F : same types as ``C``, optional
        Reference filter (default 1).
    Ts : float, optional
        Sampling period in seconds; taken from the model when it is discrete.
    **kwargs
        ``antiwindup``, ``limits`` and ``mapping``, as in
        :class:`FilteredSmithPredictor`.

    Raises
    ------
    ValueError
        If the model has a pole outside the unit circle.

    Examples
    --------
    The IPDT ``e^-s/s`` with ``C = 1``, a unit reference step at 1 s and a
    load step of -0.25 at 20 s. The reference is tracked, but the load
    leaves an offset: with ``C = K`` the load response of eq. 2.6 has the
    static gain ``(1 + K L)/K = 2`` (``K = 1``, ``L = 1`` s), so the output
    settles at ``1 - 2 * 0.25 = 0.5``.

    >>> import deadtime as dt
    >>> sp = dt.SmithPredictor("exp(-s)/s", 1.0, Ts=0.1)
    >>> res = dt.simulate("exp(-s)/s", sp, 40.0, r=dt.step(1.0, 1.0), q=dt.step(-0.25, 20.0))
    >>> print(f"{res.y[190]:.4f} {res.y[-1]:.4f}")
    1.0000 0.5000
    """

    def __init__(self, model, C, F=None, Ts=None, **kwargs):
        model = as_discrete_model(model, Ts)
        a = trim(model.a)
        if a.size > 1:
            pz = 1.0 / npoly.polyroots(a)
            unstable = pz[np.abs(pz) > 1 + _UNIT]
            if unstable.size:
                raise ValueError(
                    f"the Smith predictor cannot control an unstable model (poles {np.round(unstable, 6).tolist()} "
                    "outside the unit circle appear in H_yq, eq. 2.6); use a FilteredSmithPredictor"
                )
        super().__init__(model, C, 1.0, F=F, **kwargs)
