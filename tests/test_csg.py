"""The control signal governor (chapter 5) against QP solvers, Algorithm 7 written out, and the constrained GPC."""

import daqp
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import deadtime as dt
from plant_cases import random_plant
from deadtime.csg import CSG, csg_constants

MOTOR = dt.DelayedTF([2.0], [1.0, 12.0, 24.0])          # eq. 5.52
TS = 0.02


def _qp(H, xuc, up, du, ul):
    """First move of min 1/2 (x - xuc)' H (x - xuc) s.t. the limits of eq. 2.41, by DAQP."""
    dlo, dhi = du if du is not None else (-1e30, 1e30)
    ulo, uhi = ul if ul is not None else (-1e30, 1e30)
    A = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 0.0], [1.0, 1.0]])
    lo = np.array([dlo, dlo, ulo - up, ulo - up])
    hi = np.array([dhi, dhi, uhi - up, uhi - up])
    x, _, flag, _ = daqp.solve(np.ascontiguousarray(H), np.ascontiguousarray(-H @ xuc), A, hi, lo,
                               np.zeros(4, dtype=np.int32), primal_tol=1e-12)
    assert flag >= 1
    return np.asarray(x)


def _random_hessians(rng, n):
    """Hessians of GPCs with Nu = 2 on random stable, integrating, unstable and underdamped plants (some
    non-minimum phase), N and lambda (0 included)."""
    out = []
    while len(out) < n:
        kind = rng.integers(4)
        P = random_plant(rng, kind)
        lam = 0.0 if rng.random() < 0.25 else 10 ** rng.uniform(-3, 3)
        try:
            g = dt.GPC(P, int(rng.integers(2, 30)), 2, lam, Ts=float(rng.choice([0.02, 0.1, 0.5])))
        except ValueError:
            continue
        out.append(g.H)
    return out


def _instances(seed, n, per_H=50, du=True, u=True):
    rng = np.random.default_rng(seed)
    Hs = _random_hessians(rng, n // per_H)
    for i in range(n):
        H = Hs[i // per_H]
        dlim = (-rng.uniform(0.01, 1.0), rng.uniform(0.01, 1.0)) if du else None
        ulim = tuple(np.sort(rng.uniform(-2, 2, 2)) + [0.0, 1e-3]) if u else None
        up = rng.uniform(*ulim) if u else rng.uniform(-1, 1)
        xuc = rng.normal(0.0, 10 ** rng.uniform(-2, 3), 2)          # unconstrained optima, small to very large
        yield H, dlim, ulim, float(up), xuc


def test_constants_of_the_case_study_eqs_5_55_to_5_57():
    g = dt.GPC(MOTOR, 10, 2, 0.0, Ts=TS)
    k = csg_constants(g.H)
    assert np.allclose(k["v1"], [1.0, 0.819], atol=5e-4)
    assert np.allclose(k["v2"] / k["v2"][0] * 4.884, [4.884, 3.884], atol=5e-4)
    # eq. 5.56 prints +1.2210 and +1.2575; the slopes are negative (K_du = -gamma1 > 0, errata)
    assert k["gamma1"] == pytest.approx(-1.2210, abs=5e-5) and k["gamma2"] == pytest.approx(-1.2575, abs=5e-5)
    assert k["K_du"] == pytest.approx(1.221, abs=5e-4) and k["K_u"] == pytest.approx(0.2575, abs=5e-5)


def _brute_force(h, xuc, up, dlim, ulim):
    """First move by enumerating every active set (none, each of the 8 constraint lines, each pair of
    them), vectorized over instances: the cheapest candidate that satisfies all constraints."""
    h11, h12, h22 = h
    x1u, x2u = xuc[:, 0], xuc[:, 1]
    dlo, dhi = dlim[:, 0], dlim[:, 1]
    c, e = ulim[:, 0] - up, ulim[:, 1] - up
    # constraint lines a . x = b, a in {(1,0), (0,1), (1,1)}
    lines = [((1, 0), dlo), ((1, 0), dhi), ((0, 1), dlo), ((0, 1), dhi), ((1, 0), c), ((1, 0), e),
             ((1, 1), c), ((1, 1), e)]
    det = h11 * h22 - h12 * h12
    cands = [(x1u, x2u)]
    for (a1, a2), b in lines:                       # H-projection of xuc on the line
        # x = xuc + t H^-1 a with a . x = b
        g1 = (h22 * a1 - h12 * a2) / det
        g2 = (-h12 * a1 + h11 * a2) / det
        t = (b - (a1 * x1u + a2 * x2u)) / (a1 * g1 + a2 * g2)
        cands.append((x1u + t * g1, x2u + t * g2))
    for i in range(len(lines)):
        for j in range(i + 1, len(lines)):
            (a, b), (c_, d_) = lines[i], lines[j]
            D = a[0] * c_[1] - a[1] * c_[0]
            if D == 0:
                continue
            cands.append(((b * c_[1] - a[1] * d_) / D, (a[0] * d_ - c_[0] * b) / D))
    best = np.full(x1u.shape, np.inf)
    out = np.full(x1u.shape, np.nan)
    for p1, p2 in cands:
        tol = 1e-12 * (1 + np.abs(p1) + np.abs(p2))
        ok = ((p1 >= np.maximum(dlo, c) - tol) & (p1 <= np.minimum(dhi, e) + tol) & (p2 >= dlo - tol)
              & (p2 <= dhi + tol) & (p1 + p2 >= c - tol) & (p1 + p2 <= e + tol))
        d1, d2 = p1 - x1u, p2 - x2u
        J = h11 * d1 * d1 + 2 * h12 * d1 * d2 + h22 * d2 * d2
        take = ok & (J < best)
        out = np.where(take, p1, out)
        best = np.where(take, J, best)
    return out


def _as_arrays(instances):
    Hs, dl, ul, up, xu = zip(*instances)
    h = tuple(np.array([H[i, j] for H in Hs]) for i, j in ((0, 0), (0, 1), (1, 1)))
    return Hs, h, np.array(dl, dtype=float), np.array(ul, dtype=float), np.array(up), np.array(xu)


def test_exact_method_equals_the_qp_on_100000_random_instances():
    """Against a brute-force enumeration of all active sets (100,000 instances), and DAQP where H is
    well conditioned (with lambda = 0 and long horizons cond(H) reaches 1e11, beyond a solver's tolerance)."""
    inst = list(_instances(1, 100_000))
    Hs, h, dl, ul, up, xu = _as_arrays(inst)
    ref = _brute_force(h, xu, up, dl, ul)
    assert not np.isnan(ref).any()
    got = np.empty(len(inst))
    last = None
    for k, (H, dlim, ulim, u_prev, xuc) in enumerate(inst):
        if last is None or last[0] is not H or last[1] != dlim or last[2] != ulim:
            last = (H, dlim, ulim, CSG(H, dlim, ulim))
        got[k] = last[3].step(xuc[0], xuc[1], u_prev)
    err = np.abs(got - ref) / np.maximum(1.0, np.abs(ref))
    assert err.max() < 1e-8
    moved = np.abs(ref - xu[:, 0]) > 1e-9
    assert moved.mean() > 0.5                          # most instances are constrained
    conds = np.array([np.linalg.cond(H) for H in Hs])
    well = np.flatnonzero(conds < 1e7)[::20]
    assert well.size > 1000
    for k in well:
        H, dlim, ulim, u_prev, xuc = inst[k]
        assert abs(_qp(H, xuc, u_prev, dlim, ulim)[0] - got[k]) < 1e-7 * max(1.0, abs(got[k]))


def test_the_brute_force_reference_agrees_with_cvxpy_and_daqp():
    import cvxpy as cp

    inst = [i for i in _instances(2, 2000, per_H=20) if np.linalg.cond(i[0]) < 1e7][:200]
    assert len(inst) == 200
    _, h, dl, ul, ups, xu = _as_arrays(inst)
    ref = _brute_force(h, xu, ups, dl, ul)
    for (H, dlim, ulim, up, xuc), r in zip(inst, ref):
        x = cp.Variable(2)
        cons = [x >= dlim[0], x <= dlim[1], up + x[0] >= ulim[0], up + x[0] <= ulim[1],
                up + x[0] + x[1] >= ulim[0], up + x[0] + x[1] <= ulim[1]]
        Hn = H / np.linalg.norm(H)                  # same optimum; a scale that suits the solver's tolerances
        cp.Problem(cp.Minimize(cp.quad_form(x - xuc, cp.psd_wrap(Hn))), cons).solve(
            solver=cp.CLARABEL, tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10)
        scale = max(1.0, float(np.max(np.abs(xuc))))
        assert x.value[0] == pytest.approx(r, abs=1e-5 * scale)      # an interior-point solver: about 1e-6
        assert _qp(H, xuc, up, dlim, ulim)[0] == pytest.approx(r, abs=1e-8 * scale)


@pytest.mark.parametrize("du, u", [(True, False), (False, True)])
def test_algorithms_5_and_6_are_exact_with_one_kind_of_limit(du, u):
    inst = list(_instances(3, 20_000, du=du, u=u))
    big = (-1e30, 1e30)
    inst_full = [(H, dlim or big, ulim or big, up, xuc) for H, dlim, ulim, up, xuc in inst]
    _, h, dl, ul, ups, xu = _as_arrays(inst_full)
    refs = _brute_force(h, xu, ups, dl, ul)
    worst = 0.0
    for (H, dlim, ulim, up, xuc), ref in zip(inst, refs):
        got = CSG(H, dlim, ulim, method="thesis").step(xuc[0], xuc[1], up)
        worst = max(worst, abs(got - ref) / max(1.0, abs(ref)))
    assert worst < 1e-8


def _algorithm_7(H, dlim, ulim, xuc, up):
    """Algorithm 7 transcribed line by line (eqs. 5.23, 5.29, 5.31-5.35)."""
    k = csg_constants(H)
    K_du, K_u = -k["gamma1"], -k["gamma2"] - 1
    du_min, du_max = dlim
    u_min, u_max = ulim
    x0, x1 = xuc
    sat = lambda m, lo, hi: lo if m <= lo else (hi if m >= hi else m)   # eq. 5.1
    Uf_min = max(du_min, u_min - up - x0)
    Uf_max = min(du_max, u_max - up - x0)
    Ug_min = max(du_min, u_min - up)
    Ug_max = min(du_max, u_max - up)
    if x1 > Uf_max:
        Kf = K_du if du_max < u_max - up - x0 else K_u
        dx = (x1 - sat(x1, Uf_min, Uf_max)) / Kf
    elif x1 < Uf_min:
        Kf = K_du if du_min > u_min - up - x0 else K_u
        dx = (x1 - sat(x1, Uf_min, Uf_max)) / Kf
    else:
        dx = 0.0
    return sat(x0 + dx, Ug_min, Ug_max)


def test_thesis_method_is_algorithm_7_and_fails_only_where_both_limits_of_the_second_move_are_violated():
    """The printed algorithm picks one line for Δu(k+1); the optimum can sit where the two meet, or beyond."""
    fails = both = 0
    n = 20_000
    inst = list(_instances(4, n))
    _, h, dl, ul, ups, xu = _as_arrays(inst)
    refs = _brute_force(h, xu, ups, dl, ul)
    for (H, dlim, ulim, up, xuc), ref in zip(inst, refs):
        th = CSG(H, dlim, ulim, method="thesis").step(xuc[0], xuc[1], up)
        assert th == pytest.approx(_algorithm_7(H, dlim, ulim, xuc, up), abs=1e-12)
        if abs(th - ref) > 1e-8 * max(1.0, abs(ref)):
            fails += 1
            c, e = ulim[0] - up, ulim[1] - up
            inc = not dlim[0] <= xuc[1] <= dlim[1]
            mag = not c <= xuc.sum() <= e
            both += inc and mag
    assert 0.01 * n < fails < 0.15 * n                    # a few per cent of these instances (about 8 %)
    assert both == fails


def test_batch_equals_step_for_both_methods_and_all_limit_kinds():
    rng = np.random.default_rng(5)
    H = dt.GPC(MOTOR, 10, 2, 0.0, Ts=TS).H
    X = rng.normal(0, 3, (5000, 2))
    U = rng.uniform(0, 14, 5000)
    for dlim, ulim in (((-1, 1), (0, 14)), ((-1, 1), None), (None, (0, 14)), (None, None)):
        for method in ("exact", "thesis"):
            c = CSG(H, dlim, ulim, method=method)
            ref = np.array([c.step(a, b, u) for (a, b), u in zip(X, U)])
            assert np.array_equal(c.batch(X, U), ref), (dlim, ulim, method)


def test_bad_input_is_refused_clearly():
    H = dt.GPC(MOTOR, 10, 2, 0.0, Ts=TS).H
    with pytest.raises(ValueError, match="Nu = 2 or Nu = 3"):
        CSG(dt.GPC(MOTOR, 10, 4, 0.0, Ts=TS).H)         # Nu = 3 is tests/test_csg3.py's
    with pytest.raises(ValueError, match="positive definite"):
        CSG([[1.0, 2.0], [2.0, 1.0]])
    with pytest.raises(ValueError, match="symmetric"):
        CSG([[1.0, 0.5], [0.2, 1.0]])
    with pytest.raises(ValueError, match="low < high"):
        CSG(H, du_limits=(1.0, -1.0))
    with pytest.raises(ValueError, match="contain 0"):
        CSG(H, du_limits=(0.1, 1.0))
    with pytest.raises(ValueError, match="method"):
        CSG(H, method="fast")
    c = CSG(H, (-1, 1), (0, 14))
    with pytest.raises(ValueError, match="u_prev"):
        c.batch(np.zeros((3, 2)), np.array([1.0, 15.0, 2.0]))
    with pytest.raises(ValueError, match="shape"):
        c.batch(np.zeros(3), 0.0)


# ---------------------------------------------------------------- PI/PID from GPC
def test_pid_from_gpc_reproduces_eq_5_54_and_its_gains_reproduce_the_law():
    d = dt.pid_from_gpc(MOTOR, N=10, lam=0.0, Ts=TS)
    num, den = d.C
    assert num[0] == pytest.approx(4085, abs=0.5)
    assert np.allclose(num / num[0], [1, -1.256, 0.419], atol=5e-4)
    assert np.allclose(np.polynomial.polynomial.polydiv(den, [1.0, -1.0])[0], [1, 0.742], atol=5e-4)
    assert d.F[0][0] / d.F[1][0] == pytest.approx(0.1633, abs=5e-5)      # F = 0.1633/(1 - 1.256 z^-1 + 0.419 z^-2)
    pn, pd = d.pid_polynomials()                          # eq. 5.47 with the gains of eq. 5.48
    assert np.allclose(pn, num, rtol=1e-10) and np.allclose(pd, den, rtol=1e-10)
    assert d.kind == "PID" and d.alpha < 0                # the derivative filter pole is l_u1 = -0.742
    assert (d.K_du, d.K_u) == (pytest.approx(1.2210, abs=5e-5), pytest.approx(0.2575, abs=5e-5))


def test_the_predictor_of_eq_5_49_is_the_second_move_of_the_least_squares_problem():
    """Checked against lstsq; the printed eq. 5.58 (v~ = -190.09, l~_y = 1257 - 1410 z^-1 + 343.2 z^-2,
    l~_u1 = 0.2656) does not reproduce (errata)."""
    from scipy.signal import lfilter

    m = dt.c2d(MOTOR, TS)
    d = dt.pid_from_gpc(m, N=10, lam=0.0)
    rng = np.random.default_rng(1)
    num = np.concatenate([[0.0], m.b])
    for _ in range(5):
        u = rng.normal(size=30)
        y = lfilter(num, m.a, u)
        k = 29
        yf = lfilter(num, m.a, np.concatenate([u[:k], np.full(15, u[k - 1])]))
        du = np.linalg.lstsq(d.gpc.G, 1.0 - yf[k + 1:k + 11], rcond=None)[0]
        y1, du_prev = y[k::-1][:3], u[k - 1] - u[k - 2]
        assert d.ly_tilde @ y1 + d.lu1_tilde * du_prev + d.v_tilde == pytest.approx(du[1], rel=1e-8)
        assert d.l_y @ y1 + d.l_u[0] * du_prev + d.v_sum == pytest.approx(du[0], rel=1e-8)
    assert d.v_tilde == pytest.approx(-722.27, abs=0.01) and d.lu1_tilde == pytest.approx(0.2684, abs=1e-4)
    assert np.allclose(d.ly_tilde, [2791.47, -2688.03, 618.84], atol=0.01)


def test_first_order_model_gives_a_pi_with_eq_5_45():
    d = dt.pid_from_gpc(dt.fopdt(1.0, 2.0, 0.0), N=15, lam=0.5, Ts=0.1)
    assert d.kind == "PI" and d.Kd == 0.0 and d.lu1_tilde == 0.0
    pn, pd = d.pid_polynomials()
    assert np.allclose(pn, d.C[0], rtol=1e-10) and np.allclose(pd, d.C[1], rtol=1e-10)


def test_pid_from_gpc_refuses_what_it_cannot_represent():
    with pytest.raises(ValueError, match="Nu must be 2"):
        dt.pid_from_gpc(MOTOR, 10, 0.0, Nu=3, Ts=TS)
    with pytest.raises(ValueError, match="dead time"):
        dt.pid_from_gpc(dt.fopdt(1, 1, 0.5), 10, 1.0, Ts=0.1)
    with pytest.raises(ValueError, match="second-order"):
        dt.pid_from_gpc(dt.DelayedTF([1.0], np.poly([-1, -2, -3])), 10, 1.0, Ts=0.1)
    with pytest.raises(ValueError, match="output limits"):
        dt.pid_from_gpc(MOTOR, 10, 0.0, Ts=TS).controller(dt.Limits(y=(0, 1)))


CASE = dict(r=dt.step(0.5, 0.5), q=dt.step(5.0, 1.5))
LIM = dt.Limits(u=(0.0, 14.0), du=(-1.0, 1.0))


def test_closed_loop_pid_predictor_csg_equals_the_constrained_gpc_in_the_case_study():
    d = dt.pid_from_gpc(MOTOR, N=10, lam=0.0, Ts=TS)
    gpc = dt.simulate(MOTOR, dt.GPC(d.gpc.model, 10, 2, 0.0, limits=LIM), 3.0, **CASE)
    c = d.controller(LIM)
    res = dt.simulate(MOTOR, c, 3.0, **CASE)
    assert res.limits == LIM
    assert np.max(np.abs(res.u_applied - gpc.u_applied)) < 1e-8
    assert np.max(np.abs(res.y - gpc.y)) < 1e-10
    assert (res.active == "u_next").any()        # the governor moved u(k) for the sake of u(k+1)
    J = {h: dt.simulate(MOTOR, d.controller(LIM, handling=h), 3.0, **CASE) for h in (None, "clip", "bc")}
    iae = lambda r: float(np.sum(np.abs(r.r - r.y)) * TS)
    assert all(iae(res) < iae(other) for other in J.values())          # Fig. 38: the CSG is the best


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 10_000), kind=st.sampled_from(["stable2", "integrating2", "unstable1", "stable1"]))
def test_closed_loop_equals_the_constrained_gpc_on_random_plants(seed, kind):
    rng = np.random.default_rng(seed)
    a, b = rng.uniform(0.5, 3), rng.uniform(0.5, 3)
    P = {"stable2": dt.DelayedTF([a * b], np.poly([-a, -b])), "integrating2": dt.DelayedTF([a], [1.0, a, 0.0]),
         "unstable1": dt.DelayedTF([a], [1.0, -0.3 * b]), "stable1": dt.DelayedTF([a], [1.0, b])}[kind]
    Ts = 0.1
    N, lam = int(rng.integers(3, 20)), float(rng.choice([0.0, 10 ** rng.uniform(-2, 2)]))
    try:
        d = dt.pid_from_gpc(P, N=N, lam=lam, Ts=Ts)
    except ValueError:
        return
    lim = dt.Limits(u=(-rng.uniform(0.2, 2), rng.uniform(0.2, 2)), du=(-rng.uniform(0.05, 0.5), rng.uniform(0.05, 0.5)))
    kw = dict(r=dt.step(1.0, 0.2) + dt.step(-1.5, 3.0), q=dt.step(0.3, 6.0), noise_var=1e-4, seed=seed)
    gpc = dt.simulate(P, dt.GPC(d.gpc.model, N, 2, lam, limits=lim), 8.0, limits=lim, **kw)
    res = dt.simulate(P, d.controller(lim), 8.0, **kw)
    assert np.max(np.abs(res.u_applied - gpc.u_applied)) < 1e-8 * max(1.0, np.max(np.abs(gpc.u_applied)))
