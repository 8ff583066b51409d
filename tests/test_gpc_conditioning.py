"""GPC on ill-conditioned models: the law is the exact CARIMA law to double precision, and it works.

High-order models sampled fast, with long horizons, have free-response
matrices ``S`` and law coefficients ``l_y`` of 1e9 and more with
alternating signs. Computed in double precision they lose their digits;
the GPC computes them exactly and rounds once. The references here are
independent of the library: the CARIMA recursion ``A~ y = z^-d B du`` run
forward in mpmath with as many digits as the size of ``S`` requires, and
the plant's exact ZOH in state space (``scipy.signal.cont2discrete``).
"""

import math
import warnings
from unittest import mock

import mpmath as mp
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.signal import cont2discrete, tf2ss

import deadtime as dt
import deadtime.gpc as gpc_module

U = 2.0 ** -53           # unit roundoff of double precision
BAD = "exp(-s)/(s+1)^8"  # eight poles near z = 1 at Ts = 0.1 s: coefficients of 7e9


# ------------------------------------------------------------------ helpers
@st.composite
def lag_plants(draw):
    """(taus, Ts, d, N): a product of 1..8 first-order lags, Ts over four decades around them, d, N."""
    order = draw(st.integers(1, 8))
    taus = [draw(st.floats(0.5, 5.0)) for _ in range(order)]
    Ts = min(taus) * 10.0 ** draw(st.floats(-2.5, 1.5))
    big = draw(st.integers(0, 7)) == 0                   # one example in eight: a long dead time
    d = draw(st.sampled_from([120, 300, 500])) if big else draw(st.integers(0, 50))
    N = draw(st.integers(1, 300))
    return taus, Ts, d, N


def _plant(taus, Ts, d):
    """Unit-gain product of lags with a dead time of d samples, and its model by dt.c2d (warnings off)."""
    den = np.poly(-1.0 / np.asarray(taus))
    plant = dt.DelayedTF([float(np.prod(1.0 / np.asarray(taus)))], den, d * Ts)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", dt.IllConditionedModel)
        model = dt.c2d(plant, Ts)
    assert model.d == d
    return plant, model


def _gpc(model, N, Nu=1, lam=1.0):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", dt.IllConditionedModel)
        return dt.GPC(model, N, Nu, lam)


def _zoh_run(plant, Ts, d, u):
    """The plant's exact ZOH in state space (scipy, independent of the library), input delayed d samples."""
    A, B, C, D = tf2ss(plant.num, plant.den)
    Phi, Gam, C, _, _ = cont2discrete((A, B, C, D), Ts, method="zoh")
    x = np.zeros(A.shape[0])
    y = np.empty(u.size)
    for k in range(u.size):
        y[k] = (C @ x).item()
        x = Phi @ x + Gam[:, 0] * (u[k - d] if k >= d else 0.0)
    return y


def _carima_future(model, y1, u1, du_future, N, dps):
    """``y(k+d+1) ... y(k+d+N)`` of ``A~ y = z^-d B du`` run forward exactly (mpmath) from the data.

    ``y1 = [y(k), ..., y(k-na)]``, ``u1 = [du(k-1), ..., du(k-d-nb)]`` (newest
    first); future increments ``du(k), du(k+1), ...`` are ``du_future`` then
    zero. ``A~ = (1 - z^-1) A`` is formed exactly from the double coefficients.
    """
    with mp.workdps(dps):
        a = [mp.mpf(float(x)) for x in model.a]
        b = [mp.mpf(float(x)) for x in model.b]
        at = [a[0]] + [a[t] - a[t - 1] for t in range(1, len(a))] + [-a[-1]]
        ys = {-j: mp.mpf(float(v)) for j, v in enumerate(y1)}                  # ys[t] = y(k + t)
        du = {-(p + 1): mp.mpf(float(v)) for p, v in enumerate(u1)}            # du[t] = du(k + t)
        du.update({t: mp.mpf(float(v)) for t, v in enumerate(du_future)})
        zero = mp.mpf(0)
        for t in range(1, model.d + N + 1):
            acc = -mp.fsum(at[i] * ys[t - i] for i in range(1, len(at)))
            ys[t] = acc + mp.fsum(b[m] * du.get(t - model.d - 1 - m, zero) for m in range(len(b)))
        return np.array([float(ys[t]) for t in range(model.d + 1, model.d + N + 1)])


def _random_past(rng, k0, extra):
    """A random input for k < k0, then held for ``extra`` samples: u and its increments."""
    u = np.concatenate([rng.normal(size=k0), np.zeros(extra)])
    u[k0:] = u[k0 - 1]
    du = np.diff(np.concatenate([[0.0], u]))
    return u, du


# ------------------------------------------------- free response, property
@given(lag_plants(), st.integers(1, 3), st.integers(0, 2**32 - 1))
@settings(max_examples=200, deadline=None)
def test_free_response_is_the_exact_future_of_the_model_and_of_the_plant(case, Nu, seed):
    taus, Ts, d, N = case
    Nu = min(Nu, N)
    plant, model = _plant(taus, Ts, d)
    g = _gpc(model, N, Nu)
    rng = np.random.default_rng(seed)
    k0 = 40 + g.na
    u, du = _random_past(rng, k0, d + N + 2)
    y = _zoh_run(plant, Ts, d, u)
    y1 = y[k0 - np.arange(g.na + 1)]
    u1 = du[k0 - 1 - np.arange(g.F.shape[1])]

    # 1. the exact continuation of the model from these data, with Nu future moves (G as well)
    du_f = rng.normal(size=Nu)
    pred = g.predict(du_f, y1, u1)
    dps = 40 + 2 * math.ceil(math.log10(max(10.0, float(np.max(np.abs(g.S))))))
    exact = _carima_future(model, y1, u1, du_f, N, dps)
    n_terms = g.na + 1 + g.F.shape[1] + Nu + 4
    # rounding of correct S, F, G and of the products: relative to the terms' sizes, row by row
    # (S multiplies y_1 - y(k) when S was computed exactly, see GPC.free_response)
    ys = np.abs(y1 - y1[0]) if g._exact else np.abs(y1)
    terms = np.abs(g.S) @ ys + np.abs(g.F) @ np.abs(u1) + np.abs(g.G) @ np.abs(du_f) + abs(y1[0])
    # the double recursion is used only while its error bound is below 1e-12 of the largest entry
    fast = 0.0 if g._exact else 2e-12 * (np.max(np.abs(g.S)) * np.sum(np.abs(y1)) + np.max(np.abs(g.G))
                                         * np.sum(np.abs(du_f)) + np.max(np.abs(g.F), initial=0.0) * np.sum(np.abs(u1)))
    tol = n_terms * U * terms + fast
    err = np.abs(pred - exact)
    assert np.all(err <= tol), f"worst: {np.max(err / tol):.3g} x the tolerance (exact path: {g._exact})"

    # 2. the plant's own future with the input held (state space): the data are doubles, and the
    # output-history form amplifies their rounding by the row sums of |S| (huge when ill-conditioned)
    # (the plants have unit static gain, so the size of the signals is that of y or of u)
    f = g.free_response(y1, u1)
    future = y[k0 + d + 1:k0 + d + N + 1]
    size_y, size_du = np.max(np.abs(y)), np.max(np.abs(du))
    s_inf = np.max(np.sum(np.abs(g.S), axis=1))
    f_inf = np.max(np.sum(np.abs(g.F), axis=1), initial=0.0)
    tol_plant = 1e-12 * max(size_y, np.max(np.abs(u))) + U * (s_inf * size_y + f_inf * size_du) + fast
    assert np.max(np.abs(f - future)) <= tol_plant


@given(lag_plants(), st.integers(1, 3), st.floats(0.01, 100.0))
@settings(max_examples=200, deadline=None)
def test_zero_offset_identity_holds_to_rounding(case, Nu, lam):
    """sum(l_y) = -sum(v): a constant output at the reference gives du = 0 (integral action)."""
    taus, Ts, d, N = case
    _, model = _plant(taus, Ts, d)
    g = _gpc(model, N, min(Nu, N), lam)
    residual = abs(np.sum(g.l_y) + np.sum(g.v))
    ny = g.na + 1
    if g._exact:
        # l_y rounded once from the exact -k1 S: only the rounding of l_y and of the two sums
        allowed = U * ((ny + 2) * np.sum(np.abs(g.l_y)) + (N + 2) * np.sum(np.abs(g.v)))
    else:
        # l_y = -k1 S in double precision (GPC recomputes exactly a law whose identity is off by more)
        allowed = (N + ny + 3) * U * (np.sum(np.abs(g.K[0]) @ np.abs(g.S)) + np.sum(np.abs(g.v)))
    assert residual <= allowed


@given(st.integers(1, 3), st.floats(0.05, 2.0), st.integers(0, 20), st.integers(1, 60), st.integers(1, 3))
@settings(max_examples=60, deadline=None)
def test_the_double_recursion_and_the_exact_path_give_the_same_law(order, Ts, d, N, Nu):
    """Where the double recursion is used, forcing the exact path changes nothing beyond its bound."""
    Nu = min(Nu, N)
    _, model = _plant([1.0 + 0.5 * i for i in range(order)], Ts, d)
    fast = _gpc(model, N, Nu)
    with mock.patch.object(gpc_module, "_FAST_RTOL", -1.0):
        exact = _gpc(model, N, Nu)
    assert exact._exact
    for name in ("S", "F", "G", "K", "l_y", "l_u", "v"):
        x, y = getattr(fast, name), getattr(exact, name)
        assert np.max(np.abs(x - y), initial=0.0) <= 1e-11 * max(1.0, np.max(np.abs(y), initial=0.0)), name


def test_ordinary_course_models_keep_the_double_recursion():
    """The course's FOPDT/IPDT examples stay on the fast path; the ill-conditioned case does not."""
    assert not dt.GPC("exp(-s)/s", N=9, Nu=1, lam=5.0, Ts=0.1)._exact
    assert not dt.GPC(dt.fopdt(1.0, 2.0, 1.0), N=15, Nu=3, lam=2.0, Ts=0.1)._exact
    assert not dt.GPC(dt.DelayedTF([2.0], [1.0, 12.0, 24.0]), N=10, Nu=2, lam=1e-4, Ts=0.02)._exact
    assert dt.GPC(dt.c2d(BAD, 0.1), 200, 1, 10.0)._exact


# ------------------------------------------------------------ the bad case
def _mp_law(model, N, lam, dps=50):
    """S, F, step response and the Nu = 1 law by the prediction recursion (Appendix A) in mpmath."""
    with mp.workdps(dps):
        a = [mp.mpf(float(x)) for x in model.a]
        b = [mp.mpf(float(x)) for x in model.b]
        at = [a[0]] + [a[t] - a[t - 1] for t in range(1, len(a))] + [-a[-1]]
        na, d = len(a) - 1, model.d
        ny, nu, n = na + 1, d + len(b) - 1, d + N
        S = [[mp.mpf(int(r == na - c)) for c in range(ny)] for r in range(ny)]   # y(k - c) = e_c
        F = [[mp.mpf(0)] * nu for _ in range(ny)]
        for i in range(1, n + 1):
            S.append([-mp.fsum(at[t] * S[-t][c] for t in range(1, na + 2)) for c in range(ny)])
            row = [-mp.fsum(at[t] * F[-t][c] for t in range(1, na + 2)) for c in range(nu)]
            for m_, bm in enumerate(b):
                p = d + 1 + m_ - i                                                # du(k - p), p >= 1: past
                if 1 <= p <= nu:
                    row[p - 1] += bm
            F.append(row)
        S, F = S[ny + d:], F[ny + d:]
        step, y = [], [mp.mpf(0)] * (na + 1)                                      # unit step from rest
        for i in range(n):
            y.append(-mp.fsum(at[t] * y[-t] for t in range(1, na + 2)) + (b[i - d] if 0 <= i - d < len(b) else 0))
            if i >= d:
                step.append(y[-1])
        k1 = [s / (mp.fsum(x * x for x in step) + lam) for s in step]
        l_y = [-mp.fsum(k1[i] * S[i][c] for i in range(N)) for c in range(ny)]
        to = lambda rows: np.array([[float(x) for x in r] for r in rows])         # noqa: E731
        return to(S), to(F), np.array([float(x) for x in step]), np.array([float(x) for x in l_y])


def test_bad_case_law_is_the_true_law_to_double_precision():
    model = dt.c2d(BAD, 0.1)
    with warnings.catch_warnings():
        warnings.simplefilter("error", dt.IllConditionedModel)     # right coefficients: nothing to warn about
        g = dt.GPC(model, 200, 1, 10.0)
    S, F, step, l_y = _mp_law(model, 200, 10.0)
    # the true law really has coefficients of 1e9 with alternating signs ...
    assert 5e9 < np.max(np.abs(g.l_y)) < 1e10
    assert np.all(np.sign(g.l_y[1:]) == -np.sign(g.l_y[:-1]))
    # ... and the GPC has them to the last bits (the double recursion had them to 1e-5)
    assert np.max(np.abs(g.S - S) / np.max(np.abs(S), axis=1, keepdims=True)) <= 2 * U
    assert np.max(np.abs(g.F - F)) <= 2 * U * np.max(np.abs(F))
    assert np.max(np.abs(g.G[:, 0] - step)) <= 2 * U * np.max(np.abs(step))
    assert np.max(np.abs(g.l_y - l_y) / np.abs(l_y)) <= 1e-14
    ident = abs(np.sum(g.l_y) + np.sum(g.v))
    assert ident <= 11 * U * np.sum(np.abs(g.l_y))            # was 1.2e4, now ~1e-6 (sum |l_y| = 2.5e10)


@pytest.mark.parametrize("Ts, N", [(0.1, 200), (0.2, 100)])
def test_bad_case_nominal_loop_is_stable_and_reaches_the_reference(Ts, N):
    """Unstable at Ts = 0.1 and an 11 % steady-state error at 0.2 with the double recursion; now exact."""
    g = dt.GPC(dt.c2d(BAD, Ts), N, 1, 10.0)
    res = dt.simulate(BAD, g, 300.0, r=1.0, q=dt.step(0.1, 150.0))
    assert res.diverged_at is None
    for t0, t1 in ((120.0, 150.0), (270.0, 300.0)):             # settled before and after the load step
        window = (res.t >= t0) & (res.t <= t1)
        assert np.max(np.abs(res.y[window] - 1.0)) <= 1e-6
    assert 1.0 < np.max(res.y[res.t > 150.0]) < 1.2             # the load really moved the output
    # the linear 2DOF form of the same law now works too, and the DTC-GPC built on it
    res_eq = dt.simulate(BAD, g.equivalent(), 300.0, r=1.0, q=dt.step(0.1, 150.0))
    assert res_eq.diverged_at is None and abs(res_eq.y[-1] - 1.0) <= 1e-5
    dtc = dt.DTCGPC(dt.c2d(BAD, Ts), N, 1, 10.0, Fr=1.0)
    res_dtc = dt.simulate(BAD, dtc, 300.0, r=1.0, q=dt.step(0.1, 150.0))
    assert res_dtc.diverged_at is None and abs(res_dtc.y[-1] - 1.0) <= 1e-6
