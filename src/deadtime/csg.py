"""The control signal governor (thesis chapter 5): the constrained GPC move for ``Nu = 2`` or 3 without an optimizer.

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

**Three moves** (``Nu = 3``, a 3x3 ``H``; beyond the thesis, issue 17).
The unknowns are ``x = (Δu(k), Δu(k+1), Δu(k+2))`` and the 12 half-spaces
``Δu_min <= x_i <= Δu_max``, ``u_min <= u(k-1) + x_1 + ... + x_i <= u_max``
(``i = 1, 2, 3``) have six orientations. The increment and the magnitude
limit of ``Δu(k)`` are parallel, so the tighter of each pair is the only one
that matters: five orientations remain, ``a_1 = x_1``, ``a_2 = x_2``,
``a_3 = x_3``, ``a_4 = x_1 + x_2`` and ``a_5 = x_1 + x_2 + x_3``, each with an
interval (``[max(Δu_min, u_min - u(k-1)), min(Δu_max, u_max - u(k-1))]`` for
``a_1``). An active set has at most three of them, at most one bound of
each, with independent rows; of the ten triples two are dependent
(``{x_1, x_2, x_1 + x_2}`` and ``{x_3, x_1 + x_2, x_1 + x_2 + x_3}``), so there
are ``1 + 5*2 + 10*4 + 8*8 = 115`` active sets (173 if the two limits of
``Δu(k)`` are kept apart). The rule below looks at far fewer:

1. *A violated constraint is active.* As for two moves: at the optimum
   ``x*``, ``H (x* - x_UC) = -A_S' mu`` over an independent active set ``S``
   with multipliers of the right signs; if ``x_UC`` satisfied every
   constraint of ``S``, ``(x* - x_UC)' H (x* - x_UC) = -sum mu_i a_i'(x* - x_UC)``
   would be ``<= 0``, i.e. ``x* = x_UC``. So ``x*`` lies on the plane of a
   bound that ``x_UC`` violates (at most one per orientation: five planes),
   and it minimises the cost over the face of the polytope on that plane.
2. *On such a plane the problem is the two-move one.* Let ``p`` be the
   H-projection of ``x_UC`` on the plane; on the plane the cost is
   ``J(p)`` plus the squared H-distance to ``p``. If ``p`` is feasible it is
   the optimum (one active constraint, multiplier of the right sign: the
   KKT conditions hold). Otherwise, by the argument of step 1 inside the
   plane, the face's minimum lies on the line where the plane meets a
   bound that ``p`` violates, and on that line the cost is a parabola in
   the position ``t``: its minimum is the H-projection of ``x_UC`` on the
   line clamped to the segment inside the polytope (the other three
   orientations bound ``t``; an orientation dependent with the two is
   constant on the line, and the segment is empty unless it holds).
3. The optimum is the cheapest of these clamped points. The cost of each
   is a sum of squares of residuals times constants (``J = d_i^2 w_i +
   d_j^2 w_{j|i} + t^2``, with the line's direction of unit H-norm), so
   the online work is projections, comparisons and a few products.

At most five plane projections and ``5 * 4 = 20`` clamped segments are
examined (worst case, ``x_UC`` violating all five orientations), instead of
the 115 active sets. :meth:`CSG.step` also stops at the first point where
the KKT conditions are seen to hold (a feasible plane projection; an
unclamped line point whose plane multiplier,
``mu_i = d_i w_i - nu_j a_i' H^-1 a_j / a_i' H^-1 a_i``, has the right sign; a
vertex whose three multipliers ``(A_S H^-1 A_S')^-1 (A_S x_UC - b_S)`` do):
on the benchmark's instances (the case study's loop and random optima,
``bench/bench_csg.py``) it projects on about 1.3 planes and 2.3 segments
per infeasible ``x_UC``. :meth:`CSG.batch` evaluates every candidate and
keeps the cheapest. The same recursion works for any ``Nu`` (``2 Nu - 1``
orientations, projections nested ``Nu - 1`` deep), but its worst case grows
like ``(2 Nu - 1)! / Nu!``: 241 projections for ``Nu = 4``, 2937 for
``Nu = 5`` (the benchmark counts them); there an active-set solver wins.

**Output limits** (``Nu = 2``; beyond the thesis, issue 17). Limits
``y_min <= y_hat <= y_max`` on the predictions ``y_hat = f + G x``
(eqs. 2.34, 2.43) add ``N`` rows ``g_i' x`` (the rows of the GPC's ``G``),
each with the interval ``[y_min - f_i, y_max - f_i]`` that moves with the
free response ``f``. The feasible set is still a convex polygon, now with up
to ``2 N`` more edges, and the argument above does not use the number of
edges: if ``x_UC`` is feasible it is the answer; otherwise the optimum lies
on the line of a constraint that ``x_UC`` violates, and on that line the
cost is ``J_j + t^2`` (``t``: the position along the line, scaled to unit
H-norm, from the H-projection ``p_j`` of ``x_UC``), so the best point of the
line is ``p_j`` clamped to the segment that the other rows leave (each row
bounds ``t`` from one side or the other; a parallel row is constant on the
line and either holds or empties the segment). The optimum is the cheapest
of these clamped projections. :meth:`CSG.step_y` visits the violated lines
farthest first (the optimal cost is at least ``J_j`` for every violated
``j``, so the farthest line is the likeliest to hold the optimum) and stops
at the first point where the KKT conditions are seen to hold: a projection
that needs no clamping (one active constraint, its multiplier of the right
sign), or a clamped point, a vertex of two lines, whose two multipliers
(from ``H (x - x_UC) + m_j a_j + m_k a_k = 0``) have the right signs. What
depends only on ``H`` and ``G`` (projection vectors, directions, the
``a_k' d_j`` of every pair of rows, parallel pairs set to exact zeros) is
computed at construction; a row of ``G`` with norm below ``1e-12`` times
the largest is taken as zero (its prediction is ``f_i`` whatever the moves).
Per sample the rule costs ``O(N)`` to test ``x_UC`` and ``O(N)`` per line
visited: ``O(N^2)`` in the worst case (every row violated, no early stop,
e.g. when the limits cannot be met), ``O(N)`` when the first line visited
holds the optimum. ``bench/bench_csg_output.py`` counts the lines visited
(about 2 per infeasible ``x_UC`` in the case study's loop with ``N = 10``)
and times the rule against DAQP: in pure Python it is about as fast as
DAQP's compiled solver called from Python on the case study's loop
(``N = 10``), about half as fast on random instances with ``N = 10`` and
about six times slower with ``N = 30``; its merit is a bounded,
iteration-free sequence of float operations (no solver to embed). If the polygon is empty (the
output limits cannot be met with the moves allowed) no line has a non-empty
segment, and the governor follows the hard-limit rule of :class:`deadtime.GPC`:
it drops the output limits for that sample (the move of the QP with the
increment and magnitude limits only, i.e. :meth:`CSG.step`) and says so in
``last_status = "y dropped"``. Soft output limits (a slack weighted by
``soft_y``) add a third unknown and are not reproduced. For ``Nu = 3`` output
limits are refused (ValueError): the nested rule would have ``N + 5``
planes, ``(N + 5)(N + 4)`` lines and ``O(N^3)`` work per sample in its worst
case, and an active-set solver is the better tool there.
:class:`GovernedGPC` wraps an unconstrained GPC (``Nu = 2``) and this
governor into a controller that reproduces the constrained GPC.

Everything that depends only on ``H`` and the limits is computed once, at
construction; :meth:`CSG.step` is then a few dozen float operations
(a few hundred for ``Nu = 3``).
"""

from __future__ import annotations

import warnings

import numpy as np


from .controller import DiscreteController
from .gpc import GPC, QPInfeasible
from .limits import Limits
from .validation import check_pair

__all__ = ["CSG", "GovernedGPC", "csg_constants"]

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


def _hessian(H, sizes=(2,)):
    try:
        H = np.asarray(H, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"H must be a 2x2 or 3x3 array of numbers, got {type(H).__name__}") from exc
    if H.ndim != 2 or H.shape[0] != H.shape[1] or H.shape[0] not in sizes:
        what = " or ".join(f"{n}x{n}" for n in sizes)
        nus = " or ".join(f"Nu = {n}" for n in sizes)
        raise ValueError(
            f"H must be the {what} Hessian of a GPC with {nus} (the CSG exists for control horizons of "
            f"{' and '.join(str(n) for n in sizes)}); got shape {H.shape}"
        )
    if not np.all(np.isfinite(H)):
        raise ValueError("H must be finite")
    asym = np.max(np.abs(H - H.T))
    if asym > 1e-10 * max(1.0, np.max(np.abs(H))):
        i, j = np.unravel_index(np.argmax(np.abs(H - H.T)), H.shape)
        raise ValueError(f"H must be symmetric, got H[{i},{j}] = {float(H[i, j])!r} and "
                         f"H[{j},{i}] = {float(H[j, i])!r}")
    H = 0.5 * (H + H.T)
    if H.shape == (2, 2):
        pd = H[0, 0] > 0 and np.linalg.det(H) > 1e-14 * H[0, 0] * H[1, 1]
    else:
        d = np.diag(H)
        pd = np.all(d > 0) and np.linalg.eigvalsh(H)[0] > 1e-14 * np.max(d)
    if not pd:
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
    H = _hessian(H, (2,))
    Hi = np.linalg.inv(H)
    out = {}
    for key, a in (("1", np.array([[0.0, 1.0]])), ("2", np.array([[1.0, 1.0]]))):
        V = np.eye(2) - Hi @ a.T @ a / float((a @ Hi @ a.T)[0, 0])
        v = V[0]
        out["v" + key] = v.copy()
        with np.errstate(over="ignore"):                # a nearly vertical direction: an infinite slope
            out["gamma" + key] = -v[0] / v[1] if v[1] != 0 else (-np.sign(v[0]) * _INF)
    out["K_du"] = -out["gamma1"]
    out["K_u"] = -out["gamma2"] - 1.0
    return out


# The five constraint orientations for Nu = 3 (rows a_i of A x): Δu(k), Δu(k+1), Δu(k+2),
# u(k+1) - u(k-1) = Δu(k) + Δu(k+1) and u(k+2) - u(k-1) = Δu(k) + Δu(k+1) + Δu(k+2). The magnitude limit
# of u(k) has the orientation of Δu(k): the two are merged into one interval.
_A3 = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 1.0, 0.0], [1.0, 1.0, 1.0]])
# the two dependent triples of orientations: {Δu(k), Δu(k+1), u(k+1)} and {Δu(k+2), u(k+1), u(k+2)}
_DEPENDENT3 = ({0, 1, 3}, {2, 3, 4})


def _tables3(H):
    """Everything the Nu = 3 rule needs that depends on H only (see the module docstring).

    In the values ``z = A x`` of the five orientations: ``K[i]`` moves ``z`` from ``x_UC`` to its
    H-projection on plane ``i`` per unit of the plane's residual, ``w[i]`` turns the squared residual
    into the cost; ``KL[i][j]``, ``WL[i][j]`` do the same from the projection on plane ``i`` to the
    line of planes ``i`` and ``j``, ``CL[i][j]`` corrects the multiplier of plane ``i`` there;
    ``DL[i][j]`` is the line's direction (in ``z``, scaled to unit H-norm: the cost grows by
    ``t**2``), ``WV[i, j, k]`` the matrix that gives the three multipliers at a vertex.
    """
    A = _A3
    Hi = np.linalg.inv(H)
    M = A @ Hi @ A.T                                  # a_i' H^-1 a_j
    n = np.diag(M).copy()
    K = [(A @ (Hi @ A[i]) / n[i]).tolist() for i in range(5)]
    w = (1.0 / n).tolist()
    KL = [[None] * 5 for _ in range(5)]
    WL = [[0.0] * 5 for _ in range(5)]
    CL = [[0.0] * 5 for _ in range(5)]
    DL = [[None] * 5 for _ in range(5)]
    for i in range(5):
        gi = Hi @ A[i] / n[i]
        for j in range(5):
            if i == j:
                continue
            u = Hi @ A[j] - gi * M[i, j]              # H^-1 a_j made H-orthogonal to plane i's normal
            den = float(A[j] @ u)
            k = A @ u / den
            k[i], k[j] = 0.0, 1.0
            KL[i][j] = k.tolist()
            WL[i][j] = 1.0 / den
            CL[i][j] = float(M[i, j] / n[i])
            d = np.cross(A[i], A[j])                  # integer direction: exact zeros where dependent
            DL[i][j] = ((A @ d) / np.sqrt(d @ H @ d)).tolist()
    WV = {}
    for i in range(5):
        for j in range(5):
            for k in range(5):
                if len({i, j, k}) == 3 and {i, j, k} not in _DEPENDENT3:
                    WV[i, j, k] = np.linalg.inv(M[np.ix_([i, j, k], [i, j, k])]).tolist()
    return K, w, KL, WL, CL, DL, WV


def _output_rows(G, y_limits, nu, method):
    """Validate ``G`` and ``y_limits`` of :class:`CSG`; return them as ``(float array or None, pair or None)``."""
    if G is None and y_limits is None:
        return None, None
    if G is None or y_limits is None:
        raise ValueError("G and y_limits go together: the output limits act on the moves through G "
                         f"(got G={'None' if G is None else 'an array'}, y_limits={y_limits!r})")
    if nu != 2:
        raise ValueError(f"y_limits are supported for Nu = 2 only (a 2x2 H), got Nu = {nu}: with three moves "
                         "the exact rule would need O(N^3) work per sample; use GPC.solve_qp")
    if method != "exact":
        raise ValueError(f"y_limits need method='exact' (Algorithm 7 has no output limits), got {method!r}")
    pair = check_pair("y_limits", y_limits)
    try:
        G = np.array(G, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"G must be an (N, 2) array of numbers, got {type(G).__name__}") from exc
    if G.ndim != 2 or G.shape[1] != 2 or G.shape[0] < 1:
        raise ValueError(f"G must have shape (N, 2) with N >= 1 (the GPC's G for Nu = 2), got {G.shape}")
    if not np.all(np.isfinite(G)):
        raise ValueError("G must be finite")
    return G, pair


class CSG:
    """The constrained GPC move for ``Nu = 2`` (thesis section 5.2) or ``Nu = 3`` from the unconstrained one.

    Parameters
    ----------
    H : array (2, 2) or (3, 3)
        Hessian of the GPC's cost in ``Δu = (Δu(k), Δu(k+1))`` (``GPC.H``,
        eq. 2.37), or in ``(Δu(k), Δu(k+1), Δu(k+2))`` for a control horizon
        of three; any positive multiple gives the same moves.
    du_limits : (Δu_min, Δu_max) or None
        Limits of both increments; must contain 0. None: no increment limit
        (Algorithm 6).
    u_limits : (u_min, u_max) or None
        Limits of ``u(k)`` and ``u(k+1)``. None: no magnitude limit
        (Algorithm 5).
    method : {"exact", "thesis"}
        ``"exact"``: the QP's first move; ``"thesis"``: Algorithm 7 as printed
        (see the module docstring; ``Nu = 2`` only).
    G : array (N, 2), optional
        The GPC's step-response matrix (``GPC.G``, eq. 2.33), needed with
        ``y_limits``: the predictions are ``y_hat = f + G x``.
    y_limits : (y_min, y_max) or None
        Limits of the predicted outputs ``y_hat(k+d+1) ... y_hat(k+d+N)``
        (eq. 2.43; one side may be infinite), applied by :meth:`step_y`
        (``Nu = 2`` and ``method="exact"`` only). :meth:`step` and
        :meth:`batch` ignore them and stay as fast as without.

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
    Nu : int
        Control horizon, 2 or 3 (from the shape of ``H``).
    K_du, K_u : float or None
        Gains of eq. 5.34 (``K_Δu`` and ``K_u``); None for ``Nu = 3``.
    gamma1, gamma2 : float or None
        Slopes of eq. 5.31; None for ``Nu = 3``.
    G, y_limits : ndarray or None, tuple or None
        As given (``G`` as a float array).
    last_status : str
        After :meth:`step_y`: ``"ok"`` (the output limits were met: the move
        is the QP's) or ``"y dropped"`` (they could not be met at that
        sample and were left out, as :class:`deadtime.GPC` does with hard
        output limits). ``""`` before the first call.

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

    With three moves (the GPC of section 5.4 with ``Nu = 3``, ``|Δu| <= 1``,
    ``0 <= u <= 14``), an unconstrained third move of -3 makes the governor
    raise the first one from 0.8 to its limit:

    >>> g3 = dt.GPC(dt.DelayedTF([2.0], [1, 12, 24]), 10, Nu=3, lam=0.0, Ts=0.02)
    >>> csg3 = dt.CSG(g3.H, du_limits=(-1.0, 1.0), u_limits=(0.0, 14.0))
    >>> csg3.Nu, round(csg3.step(0.8, 0.9, -3.0, 1.0), 6), csg3.step(0.8, 0.9, -0.5, 1.0)
    (3, 1.0, 0.8)
    """

    def __init__(self, H, du_limits=None, u_limits=None, method="exact", *, G=None, y_limits=None):
        H = _hessian(H, (2, 3))
        if method not in ("exact", "thesis"):
            raise ValueError(f"method must be 'exact' or 'thesis', got {method!r}")
        self.Nu = H.shape[0]
        self.last_status = ""
        self.G, self.y_limits = _output_rows(G, y_limits, self.Nu, method)
        if self.Nu == 3 and method == "thesis":
            raise ValueError("method='thesis' (Algorithm 7) exists for Nu = 2 only (a 2x2 H); "
                             "use method='exact' with a 3x3 H")
        self.H = H
        self.method = method
        self._dlo, self._dhi = _limits(du_limits, "du_limits", True)
        self._ulo, self._uhi = _limits(u_limits, "u_limits", False)
        self.du_limits = None if du_limits is None else (self._dlo, self._dhi)
        self.u_limits = None if u_limits is None else (self._ulo, self._uhi)
        if self.Nu == 3:
            self.gamma1 = self.gamma2 = self.K_du = self.K_u = None
            self._t3 = _tables3(H)
            step = self._make_step_exact3()
            step.__doc__ = CSG.step.__doc__
            self.step = step
            return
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
        if self.y_limits is not None:
            step_y = self._make_step_y(step)
            step_y.__doc__ = CSG.step_y.__doc__
            self.step_y = step_y

    def __repr__(self):
        if self.Nu == 3:
            return f"CSG(Nu=3, method={self.method!r}, du_limits={self.du_limits}, u_limits={self.u_limits})"
        return (f"CSG(method={self.method!r}, du_limits={self.du_limits}, u_limits={self.u_limits}, "
                f"K_du={self.K_du:.4g}, K_u={self.K_u:.4g})")

    # ------------------------------------------------------------ one move
    def step(self, du_uc0, du_uc1, *args):  # replaced per instance by the chosen method
        """Constrained first move ``Δu*(k)`` from the unconstrained moves and ``u(k-1)``.

        ``step(du_uc0, du_uc1, u_prev)`` for ``Nu = 2`` and
        ``step(du_uc0, du_uc1, du_uc2, u_prev)`` for ``Nu = 3`` (a 3x3 ``H``).
        With ``method="thesis"`` this is Algorithm 7 (eq. 5.35); with
        ``"exact"``, the first move of the QP of eq. 2.44. Arguments are not
        validated (see the class Notes).

        Parameters
        ----------
        du_uc0 : float
            ``Δu_UC(k)``, the unconstrained first increment (eq. 2.38 or 5.38).
        du_uc1 : float
            ``Δu_UC(k+1)``, the unconstrained second increment (eq. 5.49).
        *args : float
            ``u_prev`` for ``Nu = 2``; ``du_uc2, u_prev`` for ``Nu = 3``.
            ``du_uc2`` is ``Δu_UC(k+2)``, the unconstrained third increment;
            ``u_prev`` is ``u(k-1)``, the control applied at the previous
            sample, and must lie inside ``u_limits``.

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

        With ``Nu = 3`` and ``H = 2 I`` (the cost is then the squared
        distance), increments within ``±1`` and ``u`` within ``[0, 2]`` at
        ``u(k-1) = 0``: the unconstrained moves ``(1.5, 0, 0)`` break only the
        first increment limit (answer 1); ``(1, 1, 1)`` would take ``u(k+2)``
        to 3, and the nearest feasible moves are its projection on
        ``u(k+2) = 2``, ``(2/3, 2/3, 2/3)``; ``(1, 1, -1.5)`` breaks only the
        third increment limit, which this diagonal ``H`` corrects without
        touching ``Δu(k)``:

        >>> csg3 = dt.CSG(2.0 * np.eye(3), du_limits=(-1.0, 1.0), u_limits=(0.0, 2.0))
        >>> [round(csg3.step(*x, 0.0), 6) for x in ((1.5, 0.0, 0.0), (1.0, 1.0, 1.0), (1.0, 1.0, -1.5))]
        [1.0, 0.666667, 1.0]
        """
        raise NotImplementedError  # pragma: no cover

    def step_y(self, du_uc0, du_uc1, u_prev, f):  # replaced per instance when y_limits are given
        """Constrained first move ``Δu*(k)`` with the output limits (``Nu = 2``; the CSG built with ``y_limits``).

        The first move of the QP of eq. 2.44 with the increment, magnitude and
        output limits (eqs. 2.41-2.43), by the rule of the module docstring.
        When no moves meet the output limits, they are dropped for this
        sample (the move of :meth:`step`) and ``last_status`` says
        ``"y dropped"``; otherwise it says ``"ok"``. Arguments are not
        validated (see the class Notes).

        Parameters
        ----------
        du_uc0 : float
            ``Δu_UC(k)``, the unconstrained first increment (eq. 2.38).
        du_uc1 : float
            ``Δu_UC(k+1)``, the unconstrained second increment.
        u_prev : float
            ``u(k-1)``, inside ``u_limits``.
        f : sequence of N floats
            The free response ``f`` (``GPC.free_response``, eq. 2.34); a list
            is fastest, a numpy array is converted.

        Returns
        -------
        float
            ``Δu*(k)``.

        Raises
        ------
        ValueError
            If the CSG was built without ``y_limits``.

        Examples
        --------
        ``H = 2 I`` (the cost is the squared distance), one prediction
        ``y_hat = f + x_1 + x_2`` limited to ``y_max = 1``: from ``f = 0``,
        the unconstrained moves ``(1, 1)`` predict 2, and the nearest moves
        on ``x_1 + x_2 = 1`` are ``(0.5, 0.5)``. With ``f = 3.5`` and
        ``|Δu| <= 1`` the limit cannot be met (``x_1 + x_2 >= -2``), so it is
        dropped:

        >>> import deadtime as dt
        >>> csg = dt.CSG(2.0 * np.eye(2), du_limits=(-1.0, 1.0), G=[[1.0, 1.0]], y_limits=(-5.0, 1.0))
        >>> csg.step_y(1.0, 1.0, 0.0, [0.0]), csg.last_status
        (0.5, 'ok')
        >>> csg.step_y(1.0, 1.0, 0.0, [3.5]), csg.last_status
        (1.0, 'y dropped')
        """
        raise ValueError("step_y needs a CSG built with y_limits (and G); this one has none: use step")

    def _make_step_y(self, box_step, count=None):
        # The rule for output limits (module docstring): candidates on the violated lines, clamped.
        # ``count``: a list [calls with x_UC infeasible, lines projected on] that the step increments
        # (for the benchmark; None in the hot path).
        Hm = self.H
        Gm = self.G
        rn = np.linalg.norm(Gm, axis=1)
        zero = rn <= 1e-12 * np.max(rn)                       # (all rows when G = 0)
        zero_rows = np.flatnonzero(zero).tolist()           # rows that do not depend on x: f alone decides
        yrows = np.flatnonzero(~zero).tolist()
        A = np.vstack([[[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]], Gm[~zero]])
        M = A.shape[0]
        Hi = np.linalg.inv(Hm)
        HiA = A @ Hi                                          # rows H^-1 a_j
        n = np.einsum("ij,ij->i", HiA, A)                     # a_j' H^-1 a_j
        P = HiA / n[:, None]                                  # p_j = x_UC - P_j (a_j' x_UC - b_j)
        Dx = np.column_stack([-A[:, 1], A[:, 0]])             # directions of the lines
        Dx = Dx / np.sqrt(np.einsum("ij,jk,ik->i", Dx, Hm, Dx))[:, None]   # unit H-norm: the cost grows by t^2
        DK = A @ Dx.T                                         # DK[k, j] = a_k' d_j
        norms = np.linalg.norm(A, axis=1)
        DK[np.abs(DK) <= 1e-13 * norms[:, None] * np.linalg.norm(Dx, axis=1)[None, :]] = 0.0   # parallel rows
        A0, A1 = A[:, 0].tolist(), A[:, 1].tolist()
        P0, P1 = P[:, 0].tolist(), P[:, 1].tolist()
        D0, D1 = Dx[:, 0].tolist(), Dx[:, 1].tolist()
        W = (1.0 / n).tolist()
        KP = A @ P.T                                          # KP[k, j] = a_k' P_j: z_k at p_j = r_k - KP[k, j] d_j
        cols = [[(k, float(DK[k, j]), float(KP[k, j])) for k in range(M) if k != j] for j in range(M)]
        cols_d = [[float(DK[k, j]) for k in range(M)] for j in range(M)]
        G0, G1 = A0[3:], A1[3:]
        dlo, dhi, ulo, uhi = self._dlo, self._dhi, self._ulo, self._uhi
        ylo, yhi = self.y_limits
        inf = _INF
        me = self
        rng = range(M)

        h11, h12, h22 = float(Hm[0, 0]), float(Hm[0, 1]), float(Hm[1, 1])

        def step_y(du_uc0, du_uc1, u_prev, f):
            if type(f) is not list:
                f = f.tolist() if hasattr(f, "tolist") else list(f)
            for i in zero_rows:
                if not ylo <= f[i] <= yhi:
                    me.last_status = "y dropped"
                    return box_step(du_uc0, du_uc1, u_prev)
            c = ulo - u_prev
            e = uhi - u_prev
            fy = [f[i] for i in yrows]
            lo = [dlo if dlo > c else c, dlo, c] + [ylo - fi for fi in fy]
            hi = [dhi if dhi < e else e, dhi, e] + [yhi - fi for fi in fy]
            r = [du_uc0, du_uc1, du_uc0 + du_uc1] + [g0 * du_uc0 + g1 * du_uc1 for g0, g1 in zip(G0, G1)]
            me.last_status = "ok"
            viol = []
            for j in rng:
                rj = r[j]
                if rj > hi[j]:
                    dj = rj - hi[j]
                elif rj < lo[j]:
                    dj = rj - lo[j]
                else:
                    continue
                viol.append((dj * dj * W[j], j, dj))
            if not viol:
                return du_uc0                                 # the unconstrained optimum is feasible
            if len(viol) > 1:
                viol.sort(reverse=True)                       # J* >= J_j for each: the farthest line first
            best_x = du_uc0
            best_j = inf
            if count is not None:
                count[0] += 1
            for Jj, j, dj in viol:
                if count is not None:
                    count[1] += 1
                p0 = du_uc0 - P0[j] * dj                      # the H-projection of x_UC on the line
                p1 = du_uc1 - P1[j] * dj
                tmin = -inf
                tmax = inf
                kmin = kmax = -1
                for k, Dk, Kk in cols[j]:                     # the segment of the line inside the polygon
                    zk = r[k] - Kk * dj
                    if Dk > 0.0:
                        t1 = (lo[k] - zk) / Dk
                        t2 = (hi[k] - zk) / Dk
                    elif Dk < 0.0:
                        t1 = (hi[k] - zk) / Dk
                        t2 = (lo[k] - zk) / Dk
                    else:                                     # parallel: constant on the line
                        tol = 1e-12 * (1.0 + abs(zk))
                        if zk < lo[k] - tol or zk > hi[k] + tol:
                            tmin = inf
                            tmax = -inf
                            break
                        continue
                    if t1 > tmin:
                        tmin = t1
                        kmin = k
                    if t2 < tmax:
                        tmax = t2
                        kmax = k
                if tmin > tmax:                               # empty, or one point up to rounding
                    if not tmin - tmax <= 1e-12 * (1.0 + abs(tmin) + abs(tmax)):
                        continue
                    t = 0.5 * (tmin + tmax)
                elif tmin > 0.0 or tmax < 0.0:                # clamped: the vertex of lines j and k
                    if tmin > 0.0:
                        t, k = tmin, kmin
                        upper_k = cols_d[j][k] < 0.0
                    else:
                        t, k = tmax, kmax
                        upper_k = cols_d[j][k] > 0.0
                    x0 = p0 + t * D0[j]
                    e0 = x0 - du_uc0
                    e1 = p1 + t * D1[j] - du_uc1
                    g0 = h11 * e0 + h12 * e1                  # the cost's gradient H (x - x_UC)
                    g1 = h12 * e0 + h22 * e1
                    aj0, aj1, ak0, ak1 = A0[j], A1[j], A0[k], A1[k]
                    det = aj0 * ak1 - ak0 * aj1
                    mj = (ak0 * g1 - g0 * ak1) / det          # g + m_j a_j + m_k a_k = 0
                    mk = (aj1 * g0 - aj0 * g1) / det
                    if (mj >= 0.0 if dj > 0.0 else mj <= 0.0) and (mk >= 0.0 if upper_k else mk <= 0.0):
                        return x0                             # KKT holds at the vertex: the optimum
                else:
                    return p0                                 # unclamped: KKT holds, the optimum
                J = Jj + t * t
                if J < best_j:
                    best_j = J
                    best_x = p0 + t * D0[j]
            if best_j == inf:                                 # no line meets the polygon: it is empty
                me.last_status = "y dropped"
                return box_step(du_uc0, du_uc1, u_prev)
            return best_x

        return step_y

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

    def _make_step_exact3(self):
        # The rule of the module docstring for Nu = 3, early exits certified by the KKT conditions.
        K, w, KL, WL, CL, DL, WV = self._t3
        dlo, dhi, ulo, uhi = self._dlo, self._dhi, self._ulo, self._uhi
        inf = _INF
        others = [tuple(k for k in range(5) if k != i) for i in range(5)]
        thirds = [[tuple(k for k in range(5) if k != i and k != j) for j in range(5)] for i in range(5)]

        def step(du_uc0, du_uc1, du_uc2, u_prev):
            c = ulo - u_prev
            e = uhi - u_prev
            s2 = du_uc0 + du_uc1
            s3 = s2 + du_uc2
            a1 = dlo if dlo > c else c
            b1 = dhi if dhi < e else e
            if (a1 <= du_uc0 <= b1 and dlo <= du_uc1 <= dhi and dlo <= du_uc2 <= dhi
                    and c <= s2 <= e and c <= s3 <= e):
                return du_uc0                   # the unconstrained optimum is feasible
            r = (du_uc0, du_uc1, du_uc2, s2, s3)
            lo = (a1, dlo, dlo, c, c)
            hi = (b1, dhi, dhi, e, e)
            best_x = du_uc0
            best_j = inf
            for i in range(5):                  # planes of the constraints x_UC violates
                ri = r[i]
                if ri > hi[i]:
                    bi = hi[i]
                elif ri < lo[i]:
                    bi = lo[i]
                else:
                    continue
                di = ri - bi
                Ki = K[i]
                p = [r[0] - Ki[0] * di, r[1] - Ki[1] * di, r[2] - Ki[2] * di, r[3] - Ki[3] * di,
                     r[4] - Ki[4] * di]         # the H-projection of x_UC on the plane
                p[i] = bi
                viol = []
                for k in others[i]:
                    pk = p[k]
                    if pk > hi[k]:
                        viol.append((k, hi[k]))
                    elif pk < lo[k]:
                        viol.append((k, lo[k]))
                if not viol:
                    return p[0]                 # feasible, one active constraint: the optimum
                mi = di * w[i]
                Ji = di * mi
                Ci = CL[i]
                for j, bj in viol:              # lines in the plane that the projection violates
                    dj = p[j] - bj
                    nj = dj * WL[i][j]
                    Kj = KL[i][j]
                    z = [p[0] - Kj[0] * dj, p[1] - Kj[1] * dj, p[2] - Kj[2] * dj, p[3] - Kj[3] * dj,
                         p[4] - Kj[4] * dj]     # the H-projection of x_UC on the line
                    z[i] = bi
                    z[j] = bj
                    D = DL[i][j]
                    tmin = -inf
                    tmax = inf
                    kmin = kmax = -1
                    for k in thirds[i][j]:      # the segment of the line inside the polytope
                        Dk = D[k]
                        zk = z[k]
                        if Dk > 0.0:
                            t1 = (lo[k] - zk) / Dk
                            t2 = (hi[k] - zk) / Dk
                        elif Dk < 0.0:
                            t1 = (hi[k] - zk) / Dk
                            t2 = (lo[k] - zk) / Dk
                        else:                   # constant on the line (a dependent triple)
                            tol = 1e-12 * (1.0 + abs(zk))
                            if zk < lo[k] - tol or zk > hi[k] + tol:
                                tmin = inf
                                tmax = -inf
                                break
                            continue
                        if t1 > tmin:
                            tmin = t1
                            kmin = k
                        if t2 < tmax:
                            tmax = t2
                            kmax = k
                    if tmin > tmax:             # empty, or a single point up to rounding
                        if not tmin - tmax <= 1e-12 * (1.0 + abs(tmin) + abs(tmax)):
                            continue
                        t = 0.5 * (tmin + tmax)
                    elif tmin > 0.0 or tmax < 0.0:
                        if tmin > 0.0:          # clamped: the vertex of planes i, j, k
                            t = tmin
                            k = kmin
                            bk = lo[k] if D[k] > 0.0 else hi[k]
                        else:
                            t = tmax
                            k = kmax
                            bk = hi[k] if D[k] > 0.0 else lo[k]
                        W = WV[i, j, k]
                        dj0 = r[j] - bj
                        dk = r[k] - bk
                        m0 = W[0][0] * di + W[0][1] * dj0 + W[0][2] * dk
                        m1 = W[1][0] * di + W[1][1] * dj0 + W[1][2] * dk
                        m2 = W[2][0] * di + W[2][1] * dj0 + W[2][2] * dk
                        if (m0 * di >= 0.0 and (m1 >= 0.0 if bj == hi[j] else m1 <= 0.0)
                                and (m2 >= 0.0 if bk == hi[k] else m2 <= 0.0)):
                            return z[0] + t * D[0]  # KKT holds at the vertex: the optimum
                    else:
                        if (mi - nj * Ci[j]) * di >= 0.0:
                            return z[0]         # KKT holds on the line: the optimum
                        t = 0.0
                    J = Ji + dj * nj + t * t
                    if J < best_j:
                        best_j = J
                        best_x = z[0] + t * D[0]
            return best_x

        return step

    def _batch_exact3(self, X, up):
        # Every candidate of the rule at once; the cheapest feasible one is the optimum.
        K, w, KL, WL, CL, DL, WV = self._t3
        dlo, dhi = self._dlo, self._dhi
        c = self._ulo - up
        e = self._uhi - up
        x0 = X[:, 0]
        s2 = x0 + X[:, 1]
        r = [x0, X[:, 1], X[:, 2], s2, s2 + X[:, 2]]
        lo = [np.maximum(dlo, c), np.full_like(x0, dlo), np.full_like(x0, dlo), c, c]
        hi = [np.minimum(dhi, e), np.full_like(x0, dhi), np.full_like(x0, dhi), e, e]
        inside = [(r[k] >= lo[k]) & (r[k] <= hi[k]) for k in range(5)]
        ok0 = inside[0] & inside[1] & inside[2] & inside[3] & inside[4]
        best = np.where(ok0, 0.0, _INF)
        out = x0.copy()
        for i in range(5):
            vi = ~inside[i]
            if not vi.any():
                continue
            bi = np.where(r[i] > hi[i], hi[i], lo[i])
            di = np.where(vi, r[i] - bi, 0.0)
            p = [r[k] - K[i][k] * di for k in range(5)]
            p[i] = np.where(vi, bi, r[i])
            pin = [(p[k] >= lo[k]) & (p[k] <= hi[k]) for k in range(5)]
            pin[i] = np.ones_like(vi)
            Ji = di * di * w[i]
            take = vi & pin[0] & pin[1] & pin[2] & pin[3] & pin[4] & (Ji < best)
            out = np.where(take, p[0], out)
            best = np.where(take, Ji, best)
            for j in range(5):
                if j == i:
                    continue
                vj = vi & ~pin[j]
                if not vj.any():
                    continue
                bj = np.where(p[j] > hi[j], hi[j], lo[j])
                dj = np.where(vj, p[j] - bj, 0.0)
                z = [p[k] - KL[i][j][k] * dj for k in range(5)]
                D = DL[i][j]
                tmin = np.full_like(x0, -_INF)
                tmax = np.full_like(x0, _INF)
                ok = vj.copy()
                for k in range(5):
                    if k == i or k == j:
                        continue
                    if D[k] == 0.0:
                        tol = 1e-12 * (1.0 + np.abs(z[k]))
                        ok &= (z[k] >= lo[k] - tol) & (z[k] <= hi[k] + tol)
                        continue
                    t1 = (lo[k] - z[k]) / D[k]
                    t2 = (hi[k] - z[k]) / D[k]
                    if D[k] < 0.0:
                        t1, t2 = t2, t1
                    tmin = np.maximum(tmin, t1)
                    tmax = np.minimum(tmax, t2)
                ok &= tmin - tmax <= 1e-12 * (1.0 + np.abs(tmin) + np.abs(tmax))
                t = np.minimum(np.maximum(0.0, tmin), np.maximum(tmin, tmax))
                J = Ji + dj * dj * WL[i][j] + t * t
                take = ok & (J < best)
                out = np.where(take, z[0] + t * D[0], out)
                best = np.where(take, J, best)
        return out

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
        """:meth:`step` for many instances at once: ``du_uc`` (n, Nu), ``u_prev`` (n,) -> ``Δu*(k)`` (n,).

        Vectorised with numpy (in blocks that stay in the cache); the same
        moves as :meth:`step` (for ``Nu = 3`` equal to rounding: the branch-free
        form compares every candidate's cost instead of stopping early), but
        the arrays are validated.

        Parameters
        ----------
        du_uc : array_like (n, Nu)
            Rows ``(Δu_UC(k), Δu_UC(k+1))`` for ``Nu = 2``,
            ``(Δu_UC(k), Δu_UC(k+1), Δu_UC(k+2))`` for ``Nu = 3``; finite.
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
        >>> csg3 = dt.CSG(2.0 * np.eye(3), du_limits=(-1.0, 1.0), u_limits=(0.0, 2.0))
        >>> csg3.batch([[1.5, 0.0, 0.0], [1.0, 1.0, 1.0]], 0.0).round(6).tolist()
        [1.0, 0.666667]
        """
        du_uc = np.asarray(du_uc, dtype=float)
        u_prev = np.asarray(u_prev, dtype=float)
        nu = self.Nu
        if du_uc.ndim != 2 or du_uc.shape[1] != nu:
            raise ValueError(f"du_uc must have shape (n, {nu}) for Nu = {nu}, got {du_uc.shape}")
        u_prev = np.broadcast_to(u_prev, du_uc.shape[:1])
        if not (np.all(np.isfinite(du_uc)) and np.all(np.isfinite(u_prev))):
            raise ValueError("du_uc and u_prev must be finite")
        if self.u_limits is not None and (np.any(u_prev < self._ulo) or np.any(u_prev > self._uhi)):
            raise ValueError(f"u_prev must lie inside u_limits {self.u_limits}")
        n = du_uc.shape[0]
        out = np.empty(n)
        if nu == 3:
            X = np.ascontiguousarray(du_uc)
            with np.errstate(invalid="ignore", over="ignore"):
                for i in range(0, n, _BLOCK):
                    out[i:i + _BLOCK] = self._batch_exact3(X[i:i + _BLOCK], u_prev[i:i + _BLOCK])
            return out
        kernel = self._batch_thesis if self.method == "thesis" else self._batch_exact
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



class GovernedGPC(DiscreteController):
    """The constrained GPC with ``Nu = 2`` as an unconstrained GPC plus the governor: no optimizer online.

    At each sample it forms the free response ``f`` and the unconstrained
    moves ``K (r - f)`` (eq. 2.38) with the public API of an unconstrained
    :class:`deadtime.GPC`, and lets :class:`CSG` (with ``G`` and the output
    limits when ``limits.y`` is given) turn them into the constrained first
    move. Its control equals that of ``GPC(..., Nu=2, limits=limits)``
    (DAQP) to rounding, including the samples where hard output limits
    cannot be met: both then drop the output limits for that sample (and
    warn once per run with :class:`deadtime.QPInfeasible`).

    Parameters
    ----------
    model : DiscreteModel, or a continuous plant (then ``Ts`` is required)
        As for :class:`deadtime.GPC`.
    N : int
        Prediction horizon (``N >= 2``).
    lam : float or sequence of 2 floats
        Weight of the control increments (``>= 0``).
    delta : float or sequence of N floats
        Weight of the tracking errors (``> 0``).
    limits : Limits, optional
        ``du``, ``u`` and ``y`` (predicted output) limits, as for the GPC.
    Ts : float, optional
        Sampling period (taken from a discrete model).

    Attributes
    ----------
    gpc : GPC
        The unconstrained GPC whose predictions are used.
    csg : CSG
        The governor.
    limits : Limits
        As given (:func:`deadtime.simulate` applies its ``u``/``du`` to the actuator).
    last_status : str
        ``"unconstrained"`` (no limits), ``"ok"`` or ``"y dropped"`` (see :meth:`CSG.step_y`).
    infeasible : int
        Samples of the last run at which the output limits were dropped.
    u_unconstrained : float
        ``u(k-1) + Δu_UC(k)`` at the last sample.

    Examples
    --------
    The motor of section 5.4 with an output limit of 0.52 on a 0.5 step
    gives the same control as the GPC with DAQP; at 11 samples no moves
    within the increment and magnitude limits keep the predictions below
    0.52, and both drop the output limit there:

    >>> import warnings
    >>> import numpy as np, deadtime as dt
    >>> from deadtime.csg import GovernedGPC
    >>> motor = dt.DelayedTF([2.0], [1.0, 12.0, 24.0])
    >>> lim = dt.Limits(du=(-1.0, 1.0), u=(0.0, 14.0), y=(-np.inf, 0.52))
    >>> g = dt.GPC(motor, 10, Nu=2, lam=0.0, Ts=0.02, limits=lim)
    >>> c = GovernedGPC(motor, 10, lam=0.0, Ts=0.02, limits=lim)
    >>> with warnings.catch_warnings():
    ...     warnings.simplefilter("ignore", dt.QPInfeasible)
    ...     a = dt.simulate(motor, g, 1.0, r=0.5)
    ...     b = dt.simulate(motor, c, 1.0, r=0.5)
    >>> bool(np.max(np.abs(a.u - b.u)) < 1e-9), g.infeasible, c.infeasible
    (True, 11, 11)
    """

    def __init__(self, model, N, lam=1.0, delta=1.0, *, limits=None, Ts=None):
        self.gpc = GPC(model, N, 2, lam, delta, Ts=Ts)
        super().__init__(self.gpc.Ts)
        self.limits = Limits.coerce(limits)
        lim = self.limits
        if lim.y is not None:
            self.csg = CSG(self.gpc.H, lim.du, lim.u, G=self.gpc.G, y_limits=lim.y)
            self._move = self.csg.step_y
        else:
            self.csg = CSG(self.gpc.H, lim.du, lim.u)
            self._move = None
        self._K0 = self.gpc.K[0].copy()
        self._K1 = self.gpc.K[1].copy()
        self.reset()

    def reset(self):
        """Return to the initial state (the GPC's histories cleared, ``u(k-1) = 0``, counters cleared)."""
        self.gpc.reset()
        self.infeasible = 0
        self._warned = False
        self.last_status = "unconstrained"
        self.u_unconstrained = 0.0
        self._k = 0

    def compute(self, r, y):
        """The control ``u(k)``: the governor's first move from the GPC's unconstrained moves.

        Parameters
        ----------
        r : float
            Reference, constant over the horizon.
        y : float
            Measured output ``y(k)``.

        Returns
        -------
        float
            ``u(k) = u(k-1) + Δu*(k)``.

        Examples
        --------
        >>> import deadtime as dt
        >>> from deadtime.csg import GovernedGPC
        >>> c = GovernedGPC(dt.DelayedTF([2.0], [1.0, 12.0, 24.0]), 10, lam=0.0, Ts=0.02,
        ...                 limits=dt.Limits(du=(-1.0, 1.0), u=(0.0, 14.0)))
        >>> c.compute(0.5, 0.0)
        1.0
        """
        g = self.gpc
        y1, u1 = g.push_output(float(y))
        f = g.free_response(y1, u1)
        e = float(r) - f
        x0 = float(self._K0 @ e)
        x1 = float(self._K1 @ e)
        up = g.u_prev
        self.u_unconstrained = up + x0
        lim = self.limits
        if self._move is not None:
            du = self._move(x0, x1, up, f)
            self.last_status = self.csg.last_status
            if self.last_status == "y dropped":
                self.infeasible += 1
                if not self._warned:
                    warnings.warn(f"GovernedGPC: the output limits cannot be met at sample {self._k} "
                                  f"(t = {self._k * self.Ts:g} s); they are dropped where this happens",
                                  QPInfeasible, stacklevel=2)
                    self._warned = True
        elif lim.du is not None or lim.u is not None:
            du = self.csg.step(x0, x1, up)
            self.last_status = "ok"
        else:
            du = x0
        self._k += 1
        return up + du

    def update(self, u_applied):
        """Record the control really applied (passed on to the GPC's history).

        Parameters
        ----------
        u_applied : float
            ``u(k)`` as applied to the plant.

        Examples
        --------
        >>> import deadtime as dt
        >>> from deadtime.csg import GovernedGPC
        >>> c = GovernedGPC(dt.DelayedTF([2.0], [1.0, 12.0, 24.0]), 10, lam=0.0, Ts=0.02)
        >>> c.update(0.25); c.gpc.u_prev
        0.25
        """
        self.gpc.update(u_applied)
