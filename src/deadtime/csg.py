"""The control signal governor (thesis chapter 5): the constrained GPC move for ``Nu = 2`` without an optimizer.

With a control horizon of two, the GPC's QP (eq. 2.44) has two unknowns,
``x = (Δu(k), Δu(k+1))``, and its cost is ``1/2 (x - x_UC)' H (x - x_UC)``
plus a constant, where ``x_UC`` is the unconstrained optimum (eq. 2.38). The
increment limits ``Δu_min <= x_i <= Δu_max`` and the magnitude limits
``u_min <= u(k-1) + x_1 <= u_max``, ``u_min <= u(k-1) + x_1 + x_2 <= u_max``
(eq. 2.41) make a polygon in the plane (Fig. 29); the level sets of the cost
are ellipses centred at ``x_UC`` (Fig. 30), and the constrained optimum is
the point of the polygon nearest to ``x_UC`` in the metric of ``H``
(circles after the change of coordinates ``H^(1/2)``, Fig. 31, eqs. 5.2-5.7).

:class:`CSG` computes the first move ``Δu*(k)`` in two ways:

``method="thesis"``
    Algorithm 7 as printed (eqs. 5.26-5.35): the unconstrained optimum is
    moved along the direction that is H-conjugate to the constraint that
    ``Δu_UC(k+1)`` violates (the lines ``l_2`` of Figs. 32-35, slopes
    ``γ_1``, ``γ_2`` of eq. 5.31, gains ``K_Δu = -γ_1`` and ``K_u = -γ_2 - 1``
    of eq. 5.34), then saturated with eq. 5.1. It assumes that the optimum
    lies on the line of the *main* active constraint of ``Δu(k+1)``, or that
    clipping ``Δu(k)`` is enough when only ``Δu(k)`` violates; when another
    constraint is active at the optimum (a vertex, or a second line reached
    after the correction) its answer is not the QP's.
``method="exact"``
    the QP's first move everywhere, still in closed form. If ``x_UC`` is
    feasible it is the answer. Otherwise the optimum lies on the line of at
    least one constraint that ``x_UC`` violates (if both constraints active
    at the optimum were satisfied by ``x_UC``, the KKT conditions would give
    ``(x* - x_UC)' H (x* - x_UC) <= 0``). On each such line the cost is a
    one-dimensional convex parabola, minimised by the H-orthogonal
    projection of ``x_UC`` (eq. 5.7) clamped to the segment of the line
    inside the polygon. ``x_UC`` may violate more than three constraints
    (both bounds of one side of ``Δu(k)``, the increment and the magnitude
    one, can be broken at once), but a looser violated line lies outside
    the polygon, so only the tightest violated bound of each of the three
    orientations (``Δu(k)``, ``Δu(k+1)``, ``Δu(k) + Δu(k+1)``) is a
    candidate: the answer is the best of at most three clamped projections.

Everything that depends only on ``H`` and the limits is computed once, at
construction; :meth:`CSG.step` is then a few dozen float operations.
"""

from __future__ import annotations

import numpy as np

from .validation import check_pair

__all__ = ["CSG", "csg_constants"]

_INF = float("inf")
_BLOCK = 4096


def _clip(x, lo, hi):
    return np.minimum(np.maximum(x, lo), hi)


def _limits(value, name, must_contain_zero):
    pair = check_pair(name, value)
    if pair is None:
        return -_INF, _INF
    lo, hi = pair
    if must_contain_zero and not lo <= 0.0 <= hi:
        raise ValueError(f"{name} must contain 0 (holding the control must be allowed), got ({lo}, {hi})")
    return lo, hi


def _hessian(H):
    try:
        H = np.asarray(H, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"H must be a 2x2 array of numbers, got {type(H).__name__}") from exc
    if H.shape != (2, 2):
        raise ValueError(
            f"H must be the 2x2 Hessian of a GPC with Nu = 2 (the CSG exists for a control horizon of two); "
            f"got shape {H.shape}"
        )
    if not np.all(np.isfinite(H)):
        raise ValueError("H must be finite")
    if abs(H[0, 1] - H[1, 0]) > 1e-10 * max(1.0, np.max(np.abs(H))):
        raise ValueError(f"H must be symmetric, got H[0,1] = {H[0, 1]!r} and H[1,0] = {H[1, 0]!r}")
    H = 0.5 * (H + H.T)
    if H[0, 0] <= 0 or np.linalg.det(H) <= 1e-14 * H[0, 0] * H[1, 1]:
        raise ValueError(f"H must be positive definite (the cost must have a unique minimum), got {H.tolist()}")
    return H


def csg_constants(H):
    """The constants of the control signal governor (eqs. 5.8, 5.31 and 5.34) for a 2x2 Hessian ``H``.

    ``v1`` and ``v2`` are the directions along which the unconstrained
    optimum is projected onto an increment line (``Δu(k+1) = const``) and
    onto a magnitude line (``Δu(k) + Δu(k+1) = const``); ``gamma1`` and
    ``gamma2`` are the slopes of the lines ``l_2`` (Figs. 32-35), and the
    gains ``K_du``, ``K_u`` turn a violation of ``Δu_UC(k+1)`` into the
    correction of ``Δu(k)`` (eq. 5.32). They depend on ``H`` only, so they
    are computed once, offline.

    Parameters
    ----------
    H : array_like (2, 2)
        Symmetric positive definite Hessian of the GPC's cost for ``Nu = 2``
        (``GPC.H``, eq. 2.37); any positive multiple gives the same constants.

    Returns
    -------
    dict
        ``v1``, ``v2`` (first rows of ``V`` of eq. 5.8 for the constraint
        rows ``i = 2``, ``a = [0, 1]``, and ``i = 6``, ``a = [1, 1]``),
        ``gamma1``, ``gamma2`` (eq. 5.31), ``K_du = -gamma1`` and
        ``K_u = -gamma2 - 1`` (eq. 5.34). A slope is infinite (and its gain
        then too) when the corresponding direction is vertical.

    Raises
    ------
    ValueError
        If ``H`` is not 2x2, finite, symmetric and positive definite.

    Examples
    --------
    The GPC of section 5.4 (``N = 10``, ``Nu = 2``, ``lambda = 0``) gives
    ``v1 = [1, 0.819]``, ``v2 = [4.884, 3.884]`` (eq. 5.55) and
    ``K_du = 1.221``, ``K_u = 0.2575`` (eq. 5.57). The slopes are negative;
    eq. 5.56 prints them without their sign (see the errata page):

    >>> import deadtime as dt
    >>> g = dt.GPC(dt.DelayedTF([2.0], [1, 12, 24]), 10, Nu=2, lam=0.0, Ts=0.02)
    >>> k = csg_constants(g.H)
    >>> k["v1"].round(3).tolist(), k["v2"].round(3).tolist()
    ([1.0, 0.819], [4.884, 3.884])
    >>> print(f"{k['gamma1']:.4f} {k['gamma2']:.4f} {k['K_du']:.3f} {k['K_u']:.4f}")
    -1.2210 -1.2575 1.221 0.2575
    """
    H = _hessian(H)
    Hi = np.linalg.inv(H)
    out = {}
    for key, a in (("1", np.array([[0.0, 1.0]])), ("2", np.array([[1.0, 1.0]]))):
        V = np.eye(2) - Hi @ a.T @ a / float((a @ Hi @ a.T)[0, 0])
        v = V[0]
        out["v" + key] = v.copy()
        out["gamma" + key] = -v[0] / v[1] if v[1] != 0 else (-np.sign(v[0]) * _INF)
    out["K_du"] = -out["gamma1"]
    out["K_u"] = -out["gamma2"] - 1.0
    return out


class CSG:
    """The constrained GPC move for ``Nu = 2`` from the unconstrained one (thesis section 5.2).

    Parameters
    ----------
    H : array (2, 2)
        Hessian of the GPC's cost in ``Δu = (Δu(k), Δu(k+1))`` (``GPC.H``,
        eq. 2.37); any positive multiple gives the same moves.
    du_limits : (Δu_min, Δu_max) or None
        Limits of both increments; must contain 0. None: no increment limit
        (Algorithm 6).
    u_limits : (u_min, u_max) or None
        Limits of ``u(k)`` and ``u(k+1)``. None: no magnitude limit
        (Algorithm 5).
    method : {"exact", "thesis"}
        ``"exact"``: the QP's first move; ``"thesis"``: Algorithm 7 as printed
        (see the module docstring).

    Notes
    -----
    ``step`` does not validate its arguments, to stay fast. Pass Python
    floats: numpy scalars (``x[0]`` of an array) make its arithmetic about
    three times slower; ``array.tolist()`` converts a whole history at once. ``u_prev`` must
    lie inside ``u_limits`` (the control applied at the previous sample
    always does when the actuator has the same limits); otherwise the
    polygon can be empty and the result is meaningless. :meth:`batch`
    validates its arrays and raises ``ValueError`` instead.

    Attributes
    ----------
    H, du_limits, u_limits, method
    K_du, K_u : float
        Gains of eq. 5.34 (``K_Δu`` and ``K_u``).
    gamma1, gamma2 : float
        Slopes of eq. 5.31.

    Examples
    --------
    With ``H = [[2, 1], [1, 2]]`` and increments limited to ``±1``: if only
    ``Δu_UC(k) = 2`` is too large, the move is that value clipped; if only
    ``Δu_UC(k+1) = 2`` is, the optimum on the line ``Δu(k+1) = 1`` is
    ``Δu(k) = 0.5 - (h12/h11)(1 - 2) = 1``, so the governor changes a first
    move that was inside its limits (section 5.2.1):

    >>> import deadtime as dt
    >>> csg = dt.CSG([[2.0, 1.0], [1.0, 2.0]], du_limits=(-1.0, 1.0))
    >>> csg.step(2.0, 0.0, 0.0), csg.step(0.5, 2.0, 0.0), csg.step(0.5, 0.5, 0.0)
    (1.0, 1.0, 0.5)
    >>> csg.K_du, csg.K_u
    (2.0, -2.0)
    """

    def __init__(self, H, du_limits=None, u_limits=None, method="exact"):
        H = _hessian(H)
        if method not in ("exact", "thesis"):
            raise ValueError(f"method must be 'exact' or 'thesis', got {method!r}")
        self.H = H
        self.method = method
        self._dlo, self._dhi = _limits(du_limits, "du_limits", True)
        self._ulo, self._uhi = _limits(u_limits, "u_limits", False)
        self.du_limits = None if du_limits is None else (self._dlo, self._dhi)
        self.u_limits = None if u_limits is None else (self._ulo, self._uhi)
        k = csg_constants(H)
        self.gamma1, self.gamma2 = float(k["gamma1"]), float(k["gamma2"])
        self.K_du, self.K_u = float(k["K_du"]), float(k["K_u"])
        h11, h12, h22 = float(H[0, 0]), float(H[0, 1]), float(H[1, 1])
        Hi = np.linalg.inv(H)
        self._h = (h11, h12, h22)
        self._r1 = h12 / h11                    # on x2 = const: x1 = x1_uc - r1 (x2 - x2_uc)
        self._r2 = h12 / h22                    # on x1 = const: x2 = x2_uc - r2 (x1 - x1_uc)
        self._w = float((Hi[0, 0] + Hi[0, 1]) / Hi.sum())   # on x1 + x2 = const: x1 = x1_uc + w (s - s_uc)
        step = self._make_step_exact() if method == "exact" else self._make_step_thesis()
        step.__doc__ = CSG.step.__doc__
        self.step = step

    def __repr__(self):
        return (f"CSG(method={self.method!r}, du_limits={self.du_limits}, u_limits={self.u_limits}, "
                f"K_du={self.K_du:.4g}, K_u={self.K_u:.4g})")

    # ------------------------------------------------------------ one move
    def step(self, du_uc0, du_uc1, u_prev):  # replaced per instance by the chosen method
        """Constrained first move ``Δu*(k)`` from the unconstrained ``(Δu_UC(k), Δu_UC(k+1))`` and ``u(k-1)``.

        With ``method="thesis"`` this is Algorithm 7 (eq. 5.35); with
        ``"exact"``, the first move of the QP of eq. 2.44. Arguments are not
        validated (see the class Notes).

        Parameters
        ----------
        du_uc0 : float
            ``Δu_UC(k)``, the unconstrained first increment (eq. 2.38 or 5.38).
        du_uc1 : float
            ``Δu_UC(k+1)``, the unconstrained second increment (eq. 5.49).
        u_prev : float
            ``u(k-1)``, the control applied at the previous sample; it must
            lie inside ``u_limits``.

        Returns
        -------
        float
            ``Δu*(k)``; the control to apply is ``u_prev + Δu*(k)``.

        Examples
        --------
        Magnitude limits ``[0, 1.5]`` at ``u(k-1) = 1``: the unconstrained
        pair ``(0.5, 2)`` would take ``u(k+1)`` to 3.5; the constrained
        optimum is ``(-0.5, 1)``:

        >>> import deadtime as dt
        >>> csg = dt.CSG([[2.0, 1.0], [1.0, 2.0]], du_limits=(-1.0, 1.0), u_limits=(0.0, 1.5))
        >>> round(csg.step(0.5, 2.0, 1.0), 6)
        -0.5
        """
        raise NotImplementedError  # pragma: no cover

    def _make_step_exact(self):
        # A closure over local constants: attribute look-ups would cost as much as the arithmetic.
        dlo, dhi, ulo, uhi = self._dlo, self._dhi, self._ulo, self._uhi
        h11, h12, h22 = self._h
        h12x2 = 2.0 * h12
        r1, r2, w = self._r1, self._r2, self._w
        inf = _INF

        def step(du_uc0, du_uc1, u_prev):
            c = ulo - u_prev
            e = uhi - u_prev
            s = du_uc0 + du_uc1
            if dlo <= du_uc1 <= dhi and c <= s <= e and dlo <= du_uc0 <= dhi and c <= du_uc0 <= e:
                return du_uc0                   # the unconstrained optimum is feasible
            a1 = dlo if dlo > c else c
            b1 = dhi if dhi < e else e
            # On each violated line: the H-projection of x_UC. If it lies inside the polygon it is the
            # optimum; otherwise clamp it to the line's segment: that point is a vertex, and if its
            # KKT multipliers are >= 0 it is the optimum too. Otherwise keep the cheapest such point.
            # (The three blocks are written out rather than looped: this is the hot path.)
            best_x, best_j = du_uc0, inf
            if du_uc0 > b1 or du_uc0 < a1:      # the line x1 = b1 (or a1)
                x1 = b1 if du_uc0 > b1 else a1
                x2 = du_uc1 - r2 * (x1 - du_uc0)
                lo = c - x1
                if dlo > lo:
                    lo = dlo
                hi = e - x1
                if dhi < hi:
                    hi = dhi
                if lo <= x2 <= hi:
                    return x1
                if x2 < lo:
                    x2, by_rate = lo, lo == dlo
                else:
                    x2, by_rate = hi, hi == dhi
                d1 = x1 - du_uc0
                d2 = x2 - du_uc1
                # KKT at this vertex: the multiplier of the x1 bound must be >= 0 (that of the second
                # constraint is, since x2 is optimal along the line); then the vertex is the optimum.
                g1 = h11 * d1 + h12 * d2
                m1 = -g1 if by_rate else h12 * d1 + h22 * d2 - g1
                if (m1 >= 0.0) if du_uc0 > b1 else (m1 <= 0.0):
                    return x1
                best_x, best_j = x1, d1 * (h11 * d1 + h12x2 * d2) + h22 * d2 * d2
            if du_uc1 > dhi or du_uc1 < dlo:    # the line x2 = dhi (or dlo)
                x2 = dhi if du_uc1 > dhi else dlo
                lo = c - x2
                if a1 > lo:
                    lo = a1
                hi = e - x2
                if b1 < hi:
                    hi = b1
                if lo <= hi:
                    x1 = du_uc0 - r1 * (x2 - du_uc1)
                    if lo <= x1 <= hi:
                        return x1
                    if x1 < lo:
                        x1, by_x1 = lo, lo == a1
                    else:
                        x1, by_x1 = hi, hi == b1
                    d1 = x1 - du_uc0
                    d2 = x2 - du_uc1
                    g2 = h12 * d1 + h22 * d2
                    m2 = -g2 if by_x1 else h11 * d1 + h12 * d2 - g2      # KKT multiplier of the x2 bound
                    if (m2 >= 0.0) if du_uc1 > dhi else (m2 <= 0.0):
                        return x1
                    j = d1 * (h11 * d1 + h12x2 * d2) + h22 * d2 * d2
                    if j < best_j:
                        best_x, best_j = x1, j
            if s > e or s < c:                  # the line x1 + x2 = e (or c)
                t = e if s > e else c
                lo = t - dhi
                if a1 > lo:
                    lo = a1
                hi = t - dlo
                if b1 < hi:
                    hi = b1
                if lo <= hi:
                    x1 = du_uc0 + w * (t - s)
                    if lo <= x1 <= hi:
                        return x1
                    if x1 < lo:
                        x1, by_x1 = lo, lo == a1
                    else:
                        x1, by_x1 = hi, hi == b1
                    d1 = x1 - du_uc0
                    d2 = t - x1 - du_uc1
                    # KKT multiplier of the sum bound: from the component the other constraint leaves free
                    m3 = -(h12 * d1 + h22 * d2) if by_x1 else -(h11 * d1 + h12 * d2)
                    if (m3 >= 0.0) if s > e else (m3 <= 0.0):
                        return x1
                    if d1 * (h11 * d1 + h12x2 * d2) + h22 * d2 * d2 < best_j:
                        best_x = x1
            return best_x

        return step

    def _make_step_thesis(self):
        """Algorithm 7, line by line (eqs. 5.23, 5.29, 5.32-5.35)."""
        dlo, dhi, ulo, uhi = self._dlo, self._dhi, self._ulo, self._uhi
        K_du, K_u = self.K_du, self.K_u

        def step(du_uc0, du_uc1, u_prev):
            u1max = uhi - u_prev - du_uc0                      # eq. 5.23
            u1min = ulo - u_prev - du_uc0
            uf_min = dlo if dlo > u1min else u1min             # eq. 5.33
            uf_max = dhi if dhi < u1max else u1max
            ug_min = ulo - u_prev                              # eq. 5.29
            if dlo > ug_min:
                ug_min = dlo
            ug_max = uhi - u_prev
            if dhi < ug_max:
                ug_max = dhi
            if du_uc1 > uf_max:                                # lines 8-13
                kf = K_du if dhi < u1max else K_u
            elif du_uc1 < uf_min:                              # lines 14-19
                kf = K_du if dlo > u1min else K_u
            else:
                kf = 0.0                                       # line 21: dx = 0
            x = du_uc0
            if kf:
                # eq. 5.32 with the saturation of eq. 5.1, whose lower limit is tested first (it matters
                # when the interval [Uf_min, Uf_max] is empty, which happens for a large Δu_UC(k))
                sat = uf_min if du_uc1 <= uf_min else (uf_max if du_uc1 >= uf_max else du_uc1)
                x += (du_uc1 - sat) / kf
            return ug_min if x <= ug_min else (ug_max if x >= ug_max else x)   # eq. 5.35

        return step

    # ------------------------------------------------------------- arrays
    def batch(self, du_uc, u_prev):
        """:meth:`step` for many instances at once: ``du_uc`` (n, 2), ``u_prev`` (n,) -> ``Δu*(k)`` (n,).

        Vectorised with numpy (in blocks that stay in the cache); the same
        moves as :meth:`step`, but the arrays are validated.

        Parameters
        ----------
        du_uc : array_like (n, 2)
            Rows ``(Δu_UC(k), Δu_UC(k+1))``, finite.
        u_prev : float or array_like (n,)
            ``u(k-1)`` of each row (a scalar is broadcast), finite and inside
            ``u_limits``.

        Returns
        -------
        numpy.ndarray (n,)
            The constrained first moves ``Δu*(k)``.

        Raises
        ------
        ValueError
            For a wrong shape, non-finite values or ``u_prev`` outside ``u_limits``.

        Examples
        --------
        >>> import deadtime as dt
        >>> csg = dt.CSG([[2.0, 1.0], [1.0, 2.0]], du_limits=(-1.0, 1.0))
        >>> csg.batch([[2.0, 0.0], [0.5, 2.0], [0.5, 0.5]], 0.0).tolist()
        [1.0, 1.0, 0.5]
        """
        du_uc = np.asarray(du_uc, dtype=float)
        u_prev = np.asarray(u_prev, dtype=float)
        if du_uc.ndim != 2 or du_uc.shape[1] != 2:
            raise ValueError(f"du_uc must have shape (n, 2), got {du_uc.shape}")
        u_prev = np.broadcast_to(u_prev, du_uc.shape[:1])
        if not (np.all(np.isfinite(du_uc)) and np.all(np.isfinite(u_prev))):
            raise ValueError("du_uc and u_prev must be finite")
        if self.u_limits is not None and (np.any(u_prev < self._ulo) or np.any(u_prev > self._uhi)):
            raise ValueError(f"u_prev must lie inside u_limits {self.u_limits}")
        kernel = self._batch_thesis if self.method == "thesis" else self._batch_exact
        n = du_uc.shape[0]
        out = np.empty(n)
        x1, x2 = np.ascontiguousarray(du_uc[:, 0]), np.ascontiguousarray(du_uc[:, 1])
        # blocks that stay in the processor's cache: the kernels make a few dozen temporaries
        for i in range(0, n, _BLOCK):
            out[i:i + _BLOCK] = kernel(x1[i:i + _BLOCK], x2[i:i + _BLOCK], u_prev[i:i + _BLOCK])
        return out

    def _batch_exact(self, x1u, x2u, up):
        # Branch-free form of the same rule: one candidate per pair of parallel lines, each a point of
        # the polygon (its coordinate on the line clipped into the polygon, the other one optimal on
        # the segment). The optimum is one of them (the one on a violated line, or x_UC itself when
        # it is feasible: then the first candidate is x_UC), so the cheapest candidate is the answer.
        dlo, dhi = self._dlo, self._dhi
        h11, h12, h22 = self._h
        c = self._ulo - up
        e = self._uhi - up
        a1 = np.maximum(dlo, c)
        b1 = np.minimum(dhi, e)
        s = x1u + x2u

        def cost(x1, x2):
            d1 = x1 - x1u
            d2 = x2 - x2u
            return d1 * (h11 * d1 + 2.0 * h12 * d2) + h22 * d2 * d2

        # x1 on [a1, b1], x2 optimal on its segment
        p1 = _clip(x1u, a1, b1)
        q1 = _clip(x2u - self._r2 * (p1 - x1u), np.maximum(dlo, c - p1), np.minimum(dhi, e - p1))
        best = cost(p1, q1)
        out = p1
        # x2 clipped to [dlo, dhi], x1 optimal on its segment
        q2 = _clip(x2u, dlo, dhi)
        lo, hi = np.maximum(a1, c - q2), np.minimum(b1, e - q2)
        p2 = _clip(x1u - self._r1 * (q2 - x2u), lo, hi)
        j2 = np.where(lo <= hi, cost(p2, q2), _INF)
        take = j2 < best
        out = np.where(take, p2, out)
        best = np.where(take, j2, best)
        # x1 + x2 clipped to [c, e], x1 optimal on its segment
        t = _clip(s, c, e)
        lo, hi = np.maximum(a1, t - dhi), np.minimum(b1, t - dlo)
        p3 = _clip(x1u + self._w * (t - s), lo, hi)
        j3 = np.where(lo <= hi, cost(p3, t - p3), _INF)
        return np.where(j3 < best, p3, out)

    def _batch_thesis(self, x1u, x2u, up):
        dlo, dhi = self._dlo, self._dhi
        u1max = self._uhi - up - x1u
        u1min = self._ulo - up - x1u
        uf_min, uf_max = np.maximum(dlo, u1min), np.minimum(dhi, u1max)
        ug_min, ug_max = np.maximum(dlo, self._ulo - up), np.minimum(dhi, self._uhi - up)
        kf = np.where(x2u > uf_max, np.where(dhi < u1max, self.K_du, self.K_u),
                      np.where(x2u < uf_min, np.where(dlo > u1min, self.K_du, self.K_u), _INF))
        sat = np.where(x2u <= uf_min, uf_min, np.where(x2u >= uf_max, uf_max, x2u))     # eq. 5.1
        with np.errstate(invalid="ignore", divide="ignore"):
            dx = (x2u - sat) / kf
        dx = np.where(np.isfinite(dx), dx, 0.0)
        return _clip(x1u + dx, ug_min, ug_max)

