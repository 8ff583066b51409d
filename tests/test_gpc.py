"""GPC: G and H, free responses by two methods and by simulation, the 2DOF/FSP forms, the QP."""

import warnings

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from numpy.polynomial import polynomial as npoly
from scipy.signal import lfilter

import deadtime as dt
from deadtime.gpc import DTCGPC, GPC, QPInfeasible, diophantine


@st.composite
def models(draw):
    """Random DiscreteModel: poles inside, on or just outside the unit circle, 0-8 samples of delay."""
    na = draw(st.integers(1, 3))
    poles = [draw(st.floats(-0.5, 0.97)) for _ in range(na)]
    if draw(st.booleans()):
        poles[0] = draw(st.sampled_from([1.0, 1.05]))
    a = np.real(np.poly(poles))
    nb = draw(st.integers(0, 2))
    b = np.array([draw(st.floats(0.05, 2.0))] + [draw(st.floats(-0.5, 0.5)) for _ in range(nb)])
    d = draw(st.integers(0, 8))
    return dt.DiscreteModel(b=b, a=a, d=d, Ts=0.1)


def _history(model, rng, n=60):
    """A random input, the model's output, and the data a controller has at k = n - 1."""
    u = rng.normal(size=n)
    y = lfilter(model.num, model.a, u)
    return u, y


@given(models(), st.integers(1, 12), st.integers(0, 10_000))
@settings(max_examples=60, deadline=None)
def test_free_response_three_ways(model, N, seed):
    """Matrix recursion = Diophantine (eqs. 2.29-2.32) = simulating the model with du = 0 ahead."""
    g = GPC(model, N=N, Nu=1, lam=1.0)
    rng = np.random.default_rng(seed)
    u, y = _history(model, rng)
    k = u.size - 1
    du = np.diff(np.r_[0.0, u])
    y1 = y[k - np.arange(g.na + 1)]
    u1 = du[k - 1 - np.arange(g.F.shape[1])]
    f = g.free_response(y1, u1)
    scale = 1 + np.max(np.abs(f))
    assert np.max(np.abs(f - g.free_response_diophantine(y1, u1))) < 1e-10 * scale
    ahead = np.r_[u[:k], np.full(model.d + N + 2, u[k - 1])]
    y_sim = lfilter(model.num, model.a, ahead)[k + model.d + 1:k + model.d + 1 + N]
    assert np.max(np.abs(f - y_sim)) < 1e-9 * scale


@given(models(), st.integers(1, 12), st.integers(1, 4), st.integers(0, 10_000))
@settings(max_examples=40, deadline=None)
def test_G_is_the_step_response_and_predictions_are_exact(model, N, Nu, seed):
    Nu = min(Nu, N)
    g = GPC(model, N=N, Nu=Nu, lam=0.3)
    step = model.step_response(model.d + N + 1)[model.d + 1:]
    assert g.G[:, 0] == pytest.approx(step, rel=1e-9, abs=1e-12)
    assert np.allclose(np.triu(g.G, 1)[:Nu, :Nu], 0)
    assert g.H == pytest.approx(2 * (g.G.T @ g.G + 0.3 * np.eye(Nu)))
    rng = np.random.default_rng(seed)
    u, y = _history(model, rng)
    k = u.size - 1
    du = np.diff(np.r_[0.0, u])
    y1, u1 = y[k - np.arange(g.na + 1)], du[k - 1 - np.arange(g.F.shape[1])]
    du_f = rng.normal(size=Nu)
    ahead = np.r_[u[:k], u[k - 1] + np.cumsum(np.r_[du_f, np.zeros(model.d + N + 2 - Nu)])]
    y_sim = lfilter(model.num, model.a, ahead)[k + model.d + 1:k + model.d + 1 + N]
    pred = g.predict(du_f, y1, u1)
    assert np.max(np.abs(pred - y_sim)) < 1e-9 * (1 + np.max(np.abs(y_sim)))


@given(st.lists(st.floats(-0.9, 1.0), min_size=1, max_size=3), st.integers(1, 15))
@settings(max_examples=40, deadline=None)
def test_diophantine_identity(poles, j):
    a = np.real(np.poly(poles))
    E, F = diophantine(a, j)
    at = npoly.polymul(a, [1, -1])
    lhs = npoly.polyadd(npoly.polymul(at, E), np.r_[np.zeros(j), F])
    assert lhs[0] == pytest.approx(1.0)
    assert np.max(np.abs(lhs[1:]), initial=0.0) < 1e-9 * (1 + np.max(np.abs(E)))


PLANTS = [dt.fopdt(1.0, 2.0, 1.0), dt.ipdt(1.0, 1.0), dt.ufopdt(1.0, 2.0, 0.5),
          dt.DelayedTF([1.0, 0.5], [1.0, 1.2, 0.4], 0.3)]


@pytest.mark.parametrize("plant", PLANTS)
def test_unconstrained_gpc_equals_its_2dof_and_fsp_forms_sample_by_sample(plant):
    Ts = 0.1
    g = GPC(dt.c2d(plant, Ts), N=15, Nu=3, lam=2.0)
    real = dt.DelayedTF(1.1 * plant.num, plant.den, plant.delay * 1.04)
    kw = dict(r=dt.step(1.0, 1.0), q=dt.step(0.1, 12.0), noise_var=1e-4, seed=3)
    a = dt.simulate(real, g, 25.0, **kw)
    for other in (g.equivalent(), g.fsp()):
        b = dt.simulate(real, other, 25.0, **kw)
        assert np.max(np.abs(a.u - b.u)) < 1e-8 * (1 + np.max(np.abs(a.u)))
    w = np.array([0.1, 1.0, 5.0])
    assert g.freqresp(w) == pytest.approx(g.fsp().freqresp(w), rel=1e-5)


@pytest.mark.parametrize("plant", PLANTS[:3])
def test_dtc_gpc_with_the_filter_of_eq_2_47_is_the_gpc(plant):
    Ts = 0.1
    m = dt.c2d(plant, Ts)
    g = GPC(m, N=10, Nu=2, lam=1.0)
    dtc = DTCGPC(m, N=10, Nu=2, lam=1.0, Fr=g.fsp().Fr)
    kw = dict(r=dt.step(1.0, 1.0), q=dt.step(0.1, 10.0), noise_var=1e-4, seed=5)
    a, b = dt.simulate(plant, g, 20.0, **kw), dt.simulate(plant, dtc, 20.0, **kw)
    assert np.max(np.abs(a.u - b.u)) < 1e-8 * (1 + np.max(np.abs(a.u)))


def test_dtc_gpc_with_a_slower_filter_keeps_the_reference_response_and_equals_its_fsp():
    P, Ts = dt.ipdt(1.0, 1.0), 0.1
    m = dt.c2d(P, Ts)
    g = GPC(m, N=15, Nu=1, lam=1.0)
    # a second-order filter with unit static gain whose 1 - Fr z^-d vanishes at z = 1 (eq. 3.33's shape)
    Fr = dt.robustness_filter(m, g.fsp().C, 2.0)
    dtc = DTCGPC(m, N=15, Nu=1, lam=1.0, Fr=Fr)
    ra = dt.simulate(P, g, 15.0, r=dt.step(1.0, 1.0))
    rb = dt.simulate(P, dtc, 15.0, r=dt.step(1.0, 1.0))
    assert rb.y == pytest.approx(ra.y, abs=1e-9)       # same nominal set-point response (sec. 2.2.6)
    kw = dict(r=dt.step(1.0, 1.0), q=dt.step(0.2, 8.0), noise_var=1e-3, seed=2)
    x, y_ = dt.simulate(P, dtc, 20.0, **kw), dt.simulate(P, dtc.fsp(), 20.0, **kw)
    assert np.max(np.abs(x.u - y_.u)) < 1e-8
    # the slower filter: less noise in the control and a smaller Ms (the point of Fig. 21)
    noisy = dict(r=1.0, noise_var=1e-3, seed=2)
    du_g = np.diff(dt.simulate(P, g, 40.0, **noisy).u[100:])
    du_d = np.diff(dt.simulate(P, dtc, 40.0, **noisy).u[100:])
    assert np.std(du_d) < 0.85 * np.std(du_g)
    assert dt.margins(dtc, P).Ms < dt.margins(g, P).Ms


# ------------------------------------------------------------------ the QP
@given(st.integers(0, 100_000), st.integers(1, 5), st.booleans())
@settings(max_examples=40, deadline=None)
def test_constrained_move_agrees_across_solvers(seed, Nu, soft):
    rng = np.random.default_rng(seed)
    m = dt.c2d(dt.fopdt(1.0, 2.0, 0.3), 0.1)
    lim = dt.Limits(u=(-0.5, float(rng.uniform(0.2, 1.5))), du=(-float(rng.uniform(0.02, 0.3)), float(rng.uniform(0.02, 0.3))),
                    y=(-0.2, float(rng.uniform(0.6, 1.2))))
    g = GPC(m, N=10, Nu=Nu, lam=float(rng.uniform(0.1, 5)), limits=lim, soft_y=100.0 if soft else None)
    f = rng.uniform(-0.3, 1.5, size=10)
    u_prev = float(rng.uniform(-0.4, 0.2))
    x_d, s_d = g.solve_qp(f, 1.0, u_prev, solver="daqp")
    x_q, s_q = g.solve_qp(f, 1.0, u_prev, solver="quadprog")
    x_c, s_c = g.solve_qp(f, 1.0, u_prev, solver="cvxpy")
    assert s_d == s_q == s_c
    if s_d == "optimal":
        assert x_d == pytest.approx(x_q, abs=1e-6)
        # the interior-point solver: the first move (the one applied) to 1e-6; the later moves can sit
        # in a flat valley of the cost (seen: 4e-6 on the fifth move for a cost difference of 3e-10)
        assert x_d[0] == pytest.approx(x_c[0], abs=1e-6)
        assert x_d == pytest.approx(x_c, abs=1e-4)


def test_without_active_constraints_the_qp_gives_the_linear_law():
    m = dt.c2d(dt.fopdt(1.0, 2.0, 0.3), 0.1)
    g = GPC(m, N=10, Nu=3, lam=1.0, limits=dt.Limits(u=(-100, 100)))
    f = np.linspace(0, 0.5, 10)
    x, status = g.solve_qp(f, 1.0, 0.0)
    assert status == "optimal"
    assert x == pytest.approx(g.K @ (1.0 - f), abs=1e-9)


def test_constrained_gpc_respects_its_limits_in_closed_loop():
    P, Ts = dt.ipdt(1.0, 1.0), 0.1
    lim = dt.Limits(u=(-0.1, 0.6), du=(-0.1, 0.1), y=(0.0, 1.1))    # section 3.2.2
    g = GPC(dt.c2d(P, Ts), N=9, Nu=1, lam=5.0, limits=lim)
    res = dt.simulate(P, g, 30.0, r=dt.step(1.0, 1.0), q=dt.step(-0.05, 15.0), limits=lim)
    assert not np.any(res.saturated)                      # the GPC itself keeps u and du inside
    assert np.max(res.y) <= 1.1 + 1e-6
    assert np.max(res.u) <= 0.6 + 1e-9 and np.max(np.abs(np.diff(res.u))) <= 0.1 + 1e-9
    assert g.infeasible == 0
    assert res.y[-1] == pytest.approx(1.0, abs=1e-3)


def test_infeasible_output_limits_warn_and_fall_back():
    P, Ts = dt.ipdt(1.0, 1.0), 0.1
    lim = dt.Limits(u=(-0.1, 0.6), du=(-0.1, 0.1), y=(0.0, 1.02))
    g = GPC(dt.c2d(P, Ts), N=9, Nu=1, lam=5.0, limits=lim)
    # a load the controller cannot hold below 1.02 within the u limits
    with pytest.warns(QPInfeasible, match="Retune"):
        res = dt.simulate(dt.ipdt(1.3, 1.2), g, 40.0, r=dt.step(1.0, 1.0), q=dt.step(0.4, 15.0), limits=lim)
    assert g.infeasible > 0 and np.all(np.isfinite(res.u))
    assert np.max(res.u) <= 0.6 + 1e-9
    # with soft output limits the same run has no infeasible sample and no warning
    g_soft = GPC(dt.c2d(P, Ts), N=9, Nu=1, lam=5.0, limits=lim, soft_y=1e3)
    with warnings.catch_warnings():
        warnings.simplefilter("error", QPInfeasible)
        dt.simulate(dt.ipdt(1.3, 1.2), g_soft, 40.0, r=dt.step(1.0, 1.0), q=dt.step(0.4, 15.0), limits=lim)
    assert g_soft.infeasible == 0


def test_cvxpy_problem_is_the_same_qp():
    m = dt.c2d(dt.fopdt(1.0, 2.0, 0.3), 0.1)
    g = GPC(m, N=8, Nu=2, lam=0.5, limits=dt.Limits(u=(0, 0.5), du=(-0.05, 0.05), y=(-1, 0.9)))
    f = np.full(8, 0.2)
    prob, du = g.qp_problem(f, 1.0, 0.3)
    prob.solve()
    H, q, *_ = g.qp_data(f, 1.0, 0.3)
    x = du.value
    # cvxpy's objective is J of eq. 2.35 = 1/2 x'Hx + q'x + f0
    f0 = np.sum((f - 1.0) ** 2)
    assert prob.value == pytest.approx(0.5 * x @ H @ x + q @ x + f0, rel=1e-6)


# ----------------------------------------------------------- bad tunings
@pytest.mark.parametrize("kwargs, exc, match", [
    ({"N": 0}, ValueError, "N must be"),
    ({"N": 5, "Nu": 6}, ValueError, "Nu must be"),
    ({"N": 5, "lam": -1.0}, ValueError, "lam"),
    ({"N": 5, "delta": 0.0}, ValueError, "delta"),
    ({"N": 2.5}, TypeError, "N must be an integer"),
    ({"N": 5, "solver": "gurobi"}, ValueError, "solver"),
    ({"N": 5, "soft_y": 0.0}, ValueError, "soft_y"),
    ({"N": 5, "lam": [1.0, 2.0]}, ValueError, "lam"),
])
def test_bad_tunings_are_refused(kwargs, exc, match):
    with pytest.raises(exc, match=match):
        GPC(dt.c2d(dt.fopdt(1, 1, 0.5), 0.1), **kwargs)


def test_continuous_model_needs_Ts():
    with pytest.raises(ValueError, match="Ts"):
        GPC(dt.fopdt(1, 1, 0.5), N=5)
    assert GPC(dt.fopdt(1, 1, 0.5), N=5, Ts=0.1).model.d == 5


# ------------------------------------------------------- thesis, sec. 3.2.2
def test_robust_gpc_of_section_3_2_2():
    """N = 30, Nu = 1, lambda = 1250 on e^{-s}/s at Ts = 0.1 s: Ms = 1.9 and DM = 0.93 s."""
    P = dt.ipdt(1.0, 1.0)
    m = dt.margins(GPC(dt.c2d(P, 0.1), N=30, Nu=1, lam=1250.0), P)
    assert m.stable is True
    assert round(m.Ms, 1) == 1.9
    assert round(m.DM, 2) == 0.93


def test_appendix_a_as_printed_and_corrected():
    """Eq. (A.3) with s_0j = 1 (as printed) gets the second column wrong; s_0j = [j == 1] fixes it.

    A = 1 - 0.9 z^-1, d = 0: y(k+2) = 2.71 y(k) - 1.71 y(k-1).
    """
    model = dt.DiscreteModel(b=[0.1, 0.05], a=[1.0, -0.9], d=0, Ts=1.0)
    g = GPC(model, N=4)
    at = g.a_tilde
    na = g.na

    def recursion(s0):
        S = [None, -at[1:]]                       # row 1: s_1j = -a~_j
        for i in range(2, 5):
            row = np.zeros(na + 1)
            for k in range(1, na + 2):
                prev = S[i - k] if i - k >= 1 else s0(i - k)
                row += S[1][k - 1] * prev
            S.append(row)
        return np.array(S[1:])

    printed = recursion(lambda m: np.ones(na + 1))
    corrected = recursion(lambda m: np.eye(na + 1)[-m])   # y(k - m) is the unit vector e_m
    assert g.S[:, 0] == pytest.approx(corrected[:, 0]) and g.S == pytest.approx(corrected)
    assert g.S[1] == pytest.approx([2.71, -1.71])
    assert printed[1] == pytest.approx([2.71, -2.61])     # the printed boundary condition
    # (A.2): the first row of F multiplies du(k-1), so it holds b_1, not b_0 as printed
    assert g.F[0] == pytest.approx([0.05])


def test_huge_dead_times_and_horizons_are_refused_up_front():
    m = dt.DiscreteModel([0.1], [1.0, -0.9], 100_000, 0.1)
    with pytest.raises(ValueError, match=r"d = 100000 .* GiB"):
        dt.GPC(m, 10)
    with pytest.raises(ValueError, match=r"N must be an integer in 1 \.\. 100000"):
        dt.GPC(dt.DiscreteModel([0.1], [1.0, -0.9], 0, 0.1), 10**7)
    # the DTC-GPC predicts through the FSP, whose size is linear in the dead time
    g = dt.DTCGPC(m, 10, Fr=1.0)
    assert g.G.shape == (10, 1)


def test_only_laws_double_precision_cannot_hold_are_reported():
    # eight poles near z = 1 at Ts = 0.1 s, N = 200: coefficients of 7e9 with alternating signs, which the
    # double recursion lost (sum(l_y) = -sum(v) was off by 1e4) and the exact path gets right: no warning
    with warnings.catch_warnings():
        warnings.simplefilter("error", dt.IllConditionedModel)
        g = dt.GPC(dt.c2d("exp(-s)/(s+1)^8", 0.1), 200, 1, 10.0)
    assert np.max(np.abs(g.l_y)) > 5e9
    assert abs(g.l_y.sum() + g.v.sum()) < 1e-5 * abs(g.v.sum())
    # eight poles at z = 0.98, N = 200: sum |l_y| = 2.4e12 against sum(v) = 7.7e-3. The coefficients are right,
    # but doubles hold the identity only to 3 % of sum(v): the linear forms lose the zero offset
    m = dt.DiscreteModel([1e-10], np.poly([0.98] * 8), 0, 1.0)
    with pytest.warns(dt.IllConditionedModel, match=r"double precision holds them only to 0\.03"):
        g = dt.GPC(m, 200, 1, 1.0)
    eps = np.finfo(float).eps
    assert abs(g.l_y.sum() + g.v.sum()) <= 10 * eps * np.sum(np.abs(g.l_y))     # right to rounding
    assert 1e-3 < 2**-53 * np.sum(np.abs(g.l_y)) / abs(g.v.sum()) < 0.1


def test_predictions_beyond_double_range_are_refused():
    # an unstable pole at z = 2 over 1100 samples: the predictions reach 2^1100
    with pytest.raises(ValueError, match="beyond the range of double precision"):
        dt.GPC(dt.DiscreteModel([0.1], [1.0, -2.0], 0, 0.1), 1100)


class _Replay(dt.DiscreteController):
    """Applies a given input sequence, whatever the output."""

    def __init__(self, u, Ts):
        super().__init__(Ts)
        self.u, self.k = list(u), 0

    def reset(self):
        self.k = 0

    def compute(self, r, y):
        self.k += 1
        return self.u[min(self.k - 1, len(self.u) - 1)]


@settings(max_examples=25, deadline=None)
@given(order=st.integers(1, 8), Ts=st.floats(0.05, 0.5), N=st.integers(5, 300), lam=st.floats(0.1, 100.0),
       seed=st.integers(0, 2**16))
def test_gpc_predictions_are_right_or_it_says_they_are_not(order, Ts, N, lam, seed):
    # orders 1-8, horizons up to 300: the free response equals the exact plant's future with the input held
    plant = dt.DelayedTF([1.0], np.poly([-1.0] * order), 1.0)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", dt.IllConditionedModel)
        g = dt.GPC(dt.c2d(plant, Ts), N, 1, lam)
    if any(issubclass(w.category, dt.IllConditionedModel) for w in caught):
        return
    assert abs(g.l_y.sum() + g.v.sum()) <= 1e-6 * abs(g.v.sum())
    d, k0 = g.model.d, 30
    rng = np.random.default_rng(seed)
    u = np.concatenate([rng.normal(0.0, 1.0, k0), np.zeros(d + N + 2)])
    u[k0:] = u[k0 - 1]                                   # du = 0 from k0 on: the free response
    res = dt.simulate(plant, _Replay(u, Ts), (k0 + d + N + 1) * Ts)
    du = np.diff(np.concatenate([[0.0], res.u_applied]))
    y1 = np.array([res.y[k0 - i] if k0 - i >= 0 else 0.0 for i in range(g.na + 1)])
    u1 = np.array([du[k0 - 1 - i] if k0 - 1 - i >= 0 else 0.0 for i in range(g.F.shape[1])])
    f = g.free_response(y1, u1)
    future = res.y[k0 + d + 1:k0 + d + N + 1]
    np.testing.assert_allclose(f, future, rtol=0, atol=1e-6 * max(1.0, np.max(np.abs(res.y))))


def test_qp_data_rebuilds_its_cached_rows_for_each_set_of_limits():
    """qp_data keeps the sample-independent rows per set of limits: alternating sets must not mix them."""
    g = dt.GPC("exp(-s)/s", N=9, Nu=2, lam=5.0, Ts=0.1, limits=dt.Limits(du=(-0.1, 0.1)))
    other = dt.Limits(u=(-0.1, 0.6), y=(0.0, 1.1))
    f = np.linspace(0.0, 0.5, 9)
    for _ in range(2):
        H, q, A, lo, hi, ns = g.qp_data(f, 1.0, 0.2)
        assert A.shape == (2, 2) and np.allclose(lo, -0.1) and np.allclose(hi, 0.1)
        H2, q2, A2, lo2, hi2, _ = g.qp_data(f, 1.0, 0.2, limits=other)
        # two magnitude rows (u(k), u(k+1) = u(k-1) + cumsum) and nine output rows G du + f
        assert A2.shape == (11, 2) and np.allclose(A2[:2], [[1, 0], [1, 1]]) and np.allclose(A2[2:], g.G)
        assert np.allclose(lo2[:2], -0.3) and np.allclose(hi2[:2], 0.4)
        assert np.allclose(lo2[2:], -f) and np.allclose(hi2[2:], 1.1 - f)
        assert np.allclose(q, q2) and np.allclose(q, 2 * (f - 1.0) @ g.G)
        A[0, 0] = 99.0          # the caller's copy: the cache is not touched
