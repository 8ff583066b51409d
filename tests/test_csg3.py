"""The exact control signal governor for Nu = 3 against an enumeration of all active sets and DAQP.

Tolerance (stated once): the governor's move and the reference agree to
``|Δu - Δu_ref| <= max(1e-9, 1e-15 cond(H)) * max(1, ||x_UC||_inf)``, i.e. 1e-9
relative to the size of the unconstrained moves while ``cond(H) <= 1e6``, and
the rounding floor of the problem beyond (with lambda = 0 the GPC's ``H``
reaches ``cond(H) ~ 1e9``, and any method loses ``cond(H)`` ulps).
"""

import itertools

import daqp
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import deadtime as dt
from plant_cases import random_plant
from deadtime.csg import CSG

MOTOR = dt.DelayedTF([2.0], [1.0, 12.0, 24.0])          # eq. 5.52
TS = 0.02
A12 = np.vstack([np.eye(3), np.tril(np.ones((3, 3)))])   # rows: du(k..k+2), then u(k..k+2) - u(k-1)


def _tol(H, xuc):
    return max(1e-9, 1e-15 * np.linalg.cond(H)) * max(1.0, float(np.max(np.abs(xuc))))


def _random_hessians(rng, n):
    """3x3 Hessians of GPCs (Nu = 3) on stable, integrating, unstable and underdamped plants (some with a
    right-half-plane zero), random N, Ts and lambda (a quarter with lambda = 0), and random SPD matrices."""
    out, kinds = [], []
    while len(out) < n:
        kind = int(rng.integers(5))
        if kind == 4:
            B = rng.normal(size=(3, 3))
            out.append(B @ B.T + 10 ** rng.uniform(-3, 0) * np.eye(3))
            kinds.append(kind)
            continue
        P = random_plant(rng, kind)
        lam = 0.0 if rng.random() < 0.25 else 10 ** rng.uniform(-3, 3)
        try:
            g = dt.GPC(P, int(rng.integers(3, 30)), 3, lam, Ts=float(rng.choice([0.02, 0.1, 0.5])))
        except ValueError:
            continue
        if np.linalg.cond(g.H) > 1e9:       # beyond, not even the enumeration can decide in doubles
            continue
        out.append(g.H)
        kinds.append(kind)
    return out, kinds


def _groups(seed, n_groups, per, per_H=10):
    """(H, du_limits, u_limits, xuc (per, 3), u_prev (per,)) with every kind of limit: both, only du, only u,
    zero-width increments (du_min = 0 or du_max = 0), u_prev inside and ON a limit; per_H limit sets per H."""
    rng = np.random.default_rng(seed)
    Hs, kinds = _random_hessians(rng, -(-n_groups // per_H))
    out = []
    for g in range(n_groups):
        H = Hs[g // per_H]
        kind = rng.random()
        dlim = (-rng.uniform(0.01, 1.0), rng.uniform(0.01, 1.0))
        if rng.random() < 0.15:
            dlim = (0.0, dlim[1]) if rng.random() < 0.5 else (dlim[0], 0.0)
        ulim = tuple(np.sort(rng.uniform(-2, 2, 2)) + [0.0, 1e-3])
        if kind < 0.15:
            dlim = None
        elif kind < 0.3:
            ulim = None
        xuc = rng.normal(0.0, 1.0, (per, 3)) * 10 ** rng.uniform(-2, 3, (per, 1))
        if ulim is None:
            up = rng.uniform(-1, 1, per)
        else:
            up = rng.uniform(*ulim, per)
            on = rng.random(per) < 0.25
            up[on] = np.where(rng.random(on.sum()) < 0.5, ulim[0], ulim[1])
        out.append((H, dlim, ulim, xuc, up))
    return out, Hs, kinds


def _stack(groups):
    big = (-1e30, 1e30)
    per = len(groups[0][3])
    H = np.repeat(np.array([g[0] for g in groups]), per, 0)
    dl = np.repeat(np.array([g[1] or big for g in groups], dtype=float), per, 0)
    ul = np.repeat(np.array([g[2] or big for g in groups], dtype=float), per, 0)
    return H, dl, ul, np.vstack([g[3] for g in groups]), np.concatenate([g[4] for g in groups])


def brute_force(H, xuc, up, dlim, ulim):
    """First move by enumerating every active set of the 12 half-spaces: none, or 1 to 3 of them with
    linearly independent rows (at most one bound per row; du(k) and u(k) are kept apart), each bound
    lower or upper: 173 sets. Each equality-constrained QP is solved in closed form (multipliers
    mu = (A H^-1 A')^-1 (A x_UC - b)); the answer is the KKT point (primal and dual feasible to a
    relative max(1e-9, 1e-15 cond(H))), or, if rounding hides it, the cheapest primal-feasible candidate. Vectorised
    over instances (each with its own H and limits), column by column."""
    Hi = np.linalg.inv(H)
    dlo, dhi = dlim[:, 0], dlim[:, 1]
    c, e = ulim[:, 0] - up, ulim[:, 1] - up
    lo = [dlo, dlo, dlo, c, c, c]
    hi = [dhi, dhi, dhi, e, e, e]
    fin = lambda v: np.where(np.abs(v) < 1e29, np.abs(v), 0.0)
    size = 1.0 + np.abs(xuc).max(1) + np.maximum.reduce([fin(v) for v in lo + hi])
    ptol = (1e-9 + 1e-15 * np.linalg.cond(H)) * size
    x0, x1, x2 = (np.ascontiguousarray(xuc[:, k]) for k in range(3))
    r = [x0, x1, x2, x0, x0 + x1, x0 + x1 + x2]

    def primal(y0, y1, y2):
        s2 = y0 + y1
        s3 = s2 + y2
        lo_x, hi_x = np.minimum(np.minimum(y0, y1), y2), np.maximum(np.maximum(y0, y1), y2)
        lo_s, hi_s = np.minimum(np.minimum(y0, s2), s3), np.maximum(np.maximum(y0, s2), s3)
        return (lo_x >= dlo - ptol) & (hi_x <= dhi + ptol) & (lo_s >= c - ptol) & (hi_s <= e + ptol)

    feasible0 = primal(x0, x1, x2)
    kkt = np.where(feasible0, 0.0, np.inf)
    out_kkt = np.where(feasible0, x0, np.nan)
    cheap = kkt.copy()
    out_cheap = out_kkt.copy()
    nsets = 1
    for m in (1, 2, 3):
        for rows in itertools.combinations(range(6), m):
            As = A12[list(rows)]
            if np.linalg.matrix_rank(As) < m:
                continue
            HiA = Hi @ As.T                                   # (n, 3, m)
            Minv = np.linalg.inv(As @ HiA)                    # (n, m, m)
            G = [[np.ascontiguousarray(HiA[:, q, a]) for a in range(m)] for q in range(3)]
            W = [[np.ascontiguousarray(Minv[:, a, b]) for b in range(m)] for a in range(m)]
            for sides in itertools.product((0, 1), repeat=m):
                nsets += 1
                res = [r[k] - (hi[k] if sd else lo[k]) for k, sd in zip(rows, sides)]
                mu = [sum(W[a][b] * res[b] for b in range(m)) for a in range(m)]
                y = [xuc_q - sum(G[q][a] * mu[a] for a in range(m)) for q, xuc_q in enumerate((x0, x1, x2))]
                ok_p = primal(*y)
                big = np.maximum.reduce([np.abs(v) for v in mu])
                ok_d = np.ones_like(ok_p)
                for a, sd in enumerate(sides):
                    ok_d &= (mu[a] if sd else -mu[a]) >= -1e-9 * big
                J = sum(mu[a] * res[a] for a in range(m))     # (x - x_UC)' H (x - x_UC)
                take = ok_p & ok_d & (J < kkt)
                out_kkt = np.where(take, y[0], out_kkt)
                kkt = np.where(take, J, kkt)
                take = ok_p & (J < cheap)
                out_cheap = np.where(take, y[0], out_cheap)
                cheap = np.where(take, J, cheap)
    assert nsets == 173
    return np.where(np.isnan(out_kkt), out_cheap, out_kkt)


def _daqp(H, xuc, up, dlim, ulim):
    dlo, dhi = dlim if dlim is not None else (-1e30, 1e30)
    ulo, uhi = ulim if ulim is not None else (-1e30, 1e30)
    lo = np.array([dlo] * 3 + [ulo - up] * 3)
    hi = np.array([dhi] * 3 + [uhi - up] * 3)
    x, _, flag, _ = daqp.solve(np.ascontiguousarray(H), np.ascontiguousarray(-H @ xuc), A12, hi, lo,
                               np.zeros(6, dtype=np.int32), primal_tol=1e-12)
    return float(x[0]) if flag >= 1 else None


@pytest.fixture(scope="module")
def cases():
    groups, Hs, kinds = _groups(17, 2000, 50)           # 100,000 instances on 200 Hessians
    H, dl, ul, xuc, up = _stack(groups)
    ref = brute_force(H, xuc, up, dl, ul)
    return groups, ref, Hs, kinds


def test_exact_nu3_equals_the_enumeration_of_all_active_sets_on_100000_instances(cases):
    groups, ref, _, _ = cases
    assert not np.isnan(ref).any()
    per = len(groups[0][3])
    n_moved = 0
    for g, (H, dlim, ulim, xuc, up) in enumerate(groups):
        csg = CSG(H, dlim, ulim)
        r = ref[g * per:(g + 1) * per]
        got_batch = csg.batch(xuc, up)
        got_step = np.array([csg.step(a, b, c, u) for (a, b, c), u in zip(xuc.tolist(), up.tolist())])
        tol = _tol(H, xuc)
        assert np.max(np.abs(got_batch - r)) <= tol, (g, H.tolist(), dlim, ulim)
        assert np.max(np.abs(got_step - r)) <= tol, (g, H.tolist(), dlim, ulim)
        n_moved += int(np.sum(np.abs(r - xuc[:, 0]) > 1e-9 * np.maximum(1, np.abs(xuc).max(1))))
    assert n_moved > 0.5 * len(ref)                     # most instances are constrained


def test_exact_nu3_equals_daqp_on_100000_instances(cases):
    """DAQP on every instance whose H is not too ill-conditioned for a solver's tolerances (cond < 1e8):
    those of the enumeration's set (where the enumeration is compared too), then more drawn the same way
    until 100,000 instances have been compared."""
    groups, ref, _, _ = cases
    per = len(groups[0][3])
    checked = degenerate = 0
    extra, _, _ = _groups(23, 2000, 50)
    for g, (H, dlim, ulim, xuc, up) in enumerate(groups + extra):
        if checked >= 100_000:
            break
        if np.linalg.cond(H) > 1e8:
            continue
        csg = CSG(H, dlim, ulim)
        tol = _tol(H, xuc)
        enumerated = g < len(groups)
        for k in range(per):
            want = _daqp(H, xuc[k], up[k], dlim, ulim)
            got = csg.step(*xuc[k].tolist(), float(up[k]))
            if want is None:
                # DAQP reports "infeasible" when the polytope is a single point: u(k-1) on a limit with
                # the increment limit on that side 0 (then x = 0 is the only feasible point)
                lo, hi = dlim if dlim is not None else (-np.inf, np.inf)
                assert (up[k] == ulim[0] and hi == 0.0) or (up[k] == ulim[1] and lo == 0.0)
                assert abs(got) <= tol and (not enumerated or abs(ref[g * per + k]) <= tol)
                degenerate += 1
                continue
            assert abs(got - want) <= tol
            if enumerated:
                assert abs(ref[g * per + k] - want) <= tol      # the enumeration too
            checked += 1
    assert checked >= 100_000 and degenerate < 0.01 * checked


def test_every_plant_kind_and_lambda_zero_are_covered(cases):
    groups, _, Hs, kinds = cases
    assert len(Hs) == 200 and sum(len(g[3]) for g in groups) == 100_000
    assert set(kinds) == {0, 1, 2, 3, 4} and min(np.bincount(kinds)) > 20
    conds = np.array([np.linalg.cond(H) for H in Hs])
    assert conds.max() > 1e6 and np.sum(conds > 1e4) > 20  # ill-conditioned ones (lambda = 0) are in


def test_case_study_gpc_with_nu3_equals_the_library_constrained_gpc():
    """GPC.solve_qp (the QP of eq. 2.44 built by the library, DAQP) against CSG.step on the unconstrained move."""
    lim = dt.Limits(u=(0.0, 14.0), du=(-1.0, 1.0))
    gpc = dt.GPC(dt.c2d(MOTOR, TS), 10, 3, 0.0, limits=lim)
    csg = CSG(gpc.H, lim.du, lim.u)
    Gp = np.linalg.pinv(gpc.G)
    rng = np.random.default_rng(3)
    for _ in range(300):
        f = rng.normal(0.0, 10 ** rng.uniform(-3, 1), gpc.N)
        up = float(rng.choice([0.0, 14.0, rng.uniform(0, 14)]))
        xuc = Gp @ (1.0 - f)                               # the unconstrained moves (eq. 2.38)
        du, status = gpc.solve_qp(f, 1.0, up)
        assert status == "optimal"
        assert csg.step(*xuc.tolist(), up) == pytest.approx(du[0], abs=1e-7 * max(1.0, np.abs(xuc).max()))


def test_batch_and_step_agree_and_nu2_is_unchanged():
    rng = np.random.default_rng(5)
    H = dt.GPC(MOTOR, 10, 3, 0.0, Ts=TS).H
    X = rng.normal(0, 3, (5000, 3))
    U = rng.uniform(0, 14, 5000)
    for dlim, ulim in (((-1, 1), (0, 14)), ((-1, 1), None), (None, (0, 14)), (None, None), ((0, 1), (0, 14))):
        c = CSG(H, dlim, ulim)
        ref = np.array([c.step(a, b, d, u) for (a, b, d), u in zip(X.tolist(), U.tolist())])
        assert np.allclose(c.batch(X, U), ref, rtol=0, atol=1e-9), (dlim, ulim)
    assert np.array_equal(CSG(H).batch(X, U), X[:, 0])     # no limits: the unconstrained move
    H2 = dt.GPC(MOTOR, 10, 2, 0.0, Ts=TS).H
    c2 = CSG(H2, (-1, 1), (0, 14))
    assert c2.Nu == 2 and c2.K_du == pytest.approx(1.221, abs=5e-4)
    assert CSG([[2.0, 1.0], [1.0, 2.0]], (-1.0, 1.0), (0.0, 1.5)).step(0.5, 2.0, 1.0) == pytest.approx(-0.5)


def test_bad_input_is_refused_clearly_for_nu3():
    H = dt.GPC(MOTOR, 10, 3, 0.0, Ts=TS).H
    with pytest.raises(ValueError, match="thesis.*Nu = 2"):
        CSG(H, method="thesis")
    with pytest.raises(ValueError, match="positive definite"):
        CSG(np.diag([1.0, -1.0, 1.0]))
    with pytest.raises(ValueError, match="positive definite"):
        CSG(np.ones((3, 3)))
    with pytest.raises(ValueError, match="symmetric"):
        CSG([[1.0, 0.5, 0.0], [0.2, 1.0, 0.0], [0.0, 0.0, 1.0]])
    with pytest.raises(ValueError, match="shape"):
        CSG(np.eye(4))
    with pytest.raises(ValueError, match="shape"):
        CSG(np.ones((3, 2)))
    with pytest.raises(ValueError, match="finite"):
        CSG(np.diag([1.0, np.inf, 1.0]))
    with pytest.raises(ValueError, match="contain 0"):
        CSG(H, du_limits=(0.1, 1.0))
    with pytest.raises(ValueError, match="low < high"):
        CSG(H, u_limits=(1.0, 1.0))
    with pytest.raises(ValueError, match="csg_constants|Nu = 2"):
        dt.csg_constants(H)
    c = CSG(H, (-1, 1), (0, 14))
    with pytest.raises(ValueError, match=r"shape \(n, 3\)"):
        c.batch(np.zeros((3, 2)), 1.0)
    with pytest.raises(ValueError, match="u_prev"):
        c.batch(np.zeros((3, 3)), np.array([1.0, 15.0, 2.0]))


# ------------------------------------------------------------------ properties
_H3 = dt.GPC(MOTOR, 10, 3, 0.1, Ts=TS).H
_moves = st.floats(-50, 50, allow_nan=False, allow_infinity=False)
_limit = st.floats(0.0, 2.0, allow_nan=False)


@settings(max_examples=300, deadline=None, derandomize=True)
@given(x=st.tuples(_moves, _moves, _moves), dmin=_limit, dmax=_limit, umax=st.floats(0.01, 5.0), frac=st.floats(0, 1))
def test_property_feasible_first_move_and_optimality(x, dmin, dmax, umax, frac):
    """The move keeps u(k) and du(k) inside their limits, is x_UC's first move when x_UC is feasible (exactly),
    and is DAQP's first move (limits from zero-width to wide, u(k-1) anywhere in [0, u_max], ends included)."""
    dlim, ulim = (-dmin, dmax), (0.0, umax)
    up = frac * umax
    csg = CSG(_H3, dlim if dmin + dmax > 0 else None, ulim)
    dlim = dlim if dmin + dmax > 0 else None
    got = csg.step(*x, up)
    xuc = np.array(x)
    lo, hi = (dlim if dlim else (-np.inf, np.inf))
    assert max(lo, -up) - 1e-12 <= got <= min(hi, umax - up) + 1e-12
    z = A12 @ xuc
    lo6 = np.array([lo] * 3 + [-up] * 3)
    hi6 = np.array([hi] * 3 + [umax - up] * 3)
    if np.all((z >= lo6) & (z <= hi6)):
        assert got == x[0]
    want = _daqp(_H3, xuc, up, dlim, ulim)
    if want is not None:                                 # None: the polytope is the single point x = 0
        assert got == pytest.approx(want, abs=_tol(_H3, xuc))


@settings(max_examples=200, deadline=None, derandomize=True)
@given(x=st.tuples(_moves, _moves, _moves), scale=st.floats(1e-6, 1e6), shift=st.floats(-10, 10),
       frac=st.floats(0, 1))
def test_property_scale_of_h_and_shift_of_u_do_not_change_the_move(x, scale, shift, frac):
    up = 2.0 * frac
    a = CSG(_H3, (-0.5, 0.3), (0.0, 2.0)).step(*x, up)
    b = CSG(scale * _H3, (-0.5, 0.3), (0.0, 2.0)).step(*x, up)
    c = CSG(_H3, (-0.5, 0.3), (shift, 2.0 + shift)).step(*x, up + shift)
    tol = 1e-9 * max(1.0, max(abs(v) for v in x))
    assert b == pytest.approx(a, abs=tol) and c == pytest.approx(a, abs=tol)
