"""Feedforward of a measured disturbance in the GPC and in the PID from GPC with the governor (issue 17, part 3).

* The GPC's predictions with a disturbance model, ``G du + S y_1 + F u_1 + Fv v_1``,
  equal those of the model ``A~ y = B Δu(k-d-1) + Bv Δv(k-dv-1)`` simulated
  forward here from the same histories (future ``Δv`` zero), on the fast and
  on the exact-arithmetic path, and those of the Diophantine equations.
* The constrained GPC's move with feedforward equals the QP written here from
  those independent predictions and solved directly (quadprog).
* PI/PID + predictor + CSG with feedforward equals the constrained GPC with the
  same disturbance model move by move (1e-9) in closed loop: the case study of
  section 5.4 with active limits, and random first- and second-order plants.
* A zero disturbance, or none given, leaves both controllers exactly as they
  are without a disturbance model; with the load measured, the load response
  of section 5.4 is better (the numbers: ``bench/feedforward_case.py``).

:func:`deadtime.simulate` gives a controller that measures the disturbance
``q_meas(k)`` (default ``q(k)``) through ``set_disturbance`` before each
``compute``. Most loops here use a wrapper written independently of that
(:class:`Measured`, which feeds the load itself), and one test checks that the
two give the same runs to the last bit.
"""

from fractions import Fraction

import numpy as np
import pytest

import deadtime as dt
from deadtime.signals import as_signal_array

MOTOR = dt.DelayedTF([2.0], [1.0, 12.0, 24.0])
TS = 0.02
LIM = dt.Limits(u=(0.0, 14.0), du=(-1.0, 1.0))
CASE = dict(r=dt.step(0.5, 0.5), q=dt.step(5.0, 1.5))


class Measured:
    """Wrap a controller so that it gets the measured load ``q(k)`` (``set_disturbance``) before each ``compute``."""

    def __init__(self, controller, q, t_end, noise=None):
        self.inner = controller
        self.Ts = controller.Ts
        self.limits = getattr(controller, "limits", None)
        t = np.arange(int(np.floor(t_end / self.Ts + 1e-9)) + 1) * self.Ts      # simulate's instants
        self.q = as_signal_array(q, t, "q")
        if noise is not None:                                                  # a noisy measurement of q
            self.q = self.q + noise
        self.k = 0

    def reset(self):
        self.inner.reset()
        self.k = 0

    def compute(self, r, y):
        self.inner.set_disturbance(float(self.q[self.k]))
        self.k += 1
        return self.inner.compute(r, y)

    def update(self, u_applied):
        self.inner.update(u_applied)

    @property
    def u_unconstrained(self):
        return self.inner.u_unconstrained

    @property
    def active_limit(self):
        return self.inner.active_limit


def _run(plant, controller, t_end, measured=True, **kw):
    c = Measured(controller, kw.get("q"), t_end) if measured else controller
    return dt.simulate(plant, c, t_end, **kw)


# ----------------------------------------------------- independent predictions
def _forward(a, b, d, bv, dv, y1, u1, v1, du_future, N):
    """``y(k+d+1) ... y(k+d+N)`` of ``A~ y(k) = B Δu(k-d-1) + Bv Δv(k-dv-1)`` simulated forward.

    Only the given histories are known (a missing one raises KeyError): ``y1 =
    [y(k), ..., y(k-na)]``, ``u1 = [Δu(k-1), ...]``, ``v1 = [Δv(k), ...]``; the
    future ``Δu`` after ``du_future`` and every future ``Δv`` are zero.
    """
    X = lambda v: Fraction(float(v))                    # exact rational arithmetic from the doubles
    a, b, bv = [X(c) for c in a], [X(c) for c in b], [X(c) for c in bv]
    at = [a[0]] + [a[t] - a[t - 1] for t in range(1, len(a))] + [-a[-1]]     # (1 - z^-1) A, exactly
    Y = {-s: X(v) for s, v in enumerate(y1)}
    DU = {-(p + 1): X(v) for p, v in enumerate(u1)}
    DV = {-p: X(v) for p, v in enumerate(v1)}
    for j in range(d + N + 1):
        DU[j] = X(du_future[j]) if j < len(du_future) else Fraction(0)
        DV.setdefault(j, Fraction(0))
    for i in range(1, d + N + 1):
        acc = -sum(at[t] * Y[i - t] for t in range(1, len(at)))
        acc += sum(b[m] * DU[i - d - 1 - m] for m in range(len(b)))
        acc += sum(bv[m] * DV[i - dv - 1 - m] for m in range(len(bv)))
        Y[i] = acc
    return np.array([float(Y[i]) for i in range(d + 1, d + N + 1)])


def _histories(g, rng):
    return (rng.normal(size=g.na + 1), rng.normal(size=g.F.shape[1]), rng.normal(size=g.Fv.shape[1]))


@pytest.mark.parametrize("plant, Ts, dist", [
    (MOTOR, TS, "input"),
    (MOTOR, TS, ([0.3, -0.1, 0.05], 2)),
    ("exp(-0.35*s)/(s+1)", 0.1, ([1.0], 0)),
    ("exp(-0.35*s)/(s+1)", 0.1, ([0.2, 0.4], 5)),
    ("exp(-0.2*s)/(s*(s+2))", 0.1, "input"),
    ("1/(s+1)^8", 0.1, ([0.5, 0.25], 1)),         # the exact-arithmetic path of the GPC (poles near z = 1)
])
def test_predictions_equal_the_model_simulated_forward(plant, Ts, dist):
    N = 60 if "^8" in str(plant) else 12
    g = dt.GPC(plant, N=N, Nu=2, lam=0.5, Ts=Ts, disturbance=dist)
    dm = g.disturbance_model
    assert g.Fv.shape == (N, dm.d + dm.b.size)
    rng = np.random.default_rng(3)
    for _ in range(3):
        y1, u1, v1 = _histories(g, rng)
        du = rng.normal(size=2)
        ref = _forward(g.model.a, g.model.b, g.model.d, dm.b, dm.d, y1, u1, v1, du, N)
        got = g.predict(du, y1, u1, v1)
        scale = max(1.0, float(np.max(np.abs(ref))))
        tol = 1e-9 if g._exact else 1e-11
        assert np.max(np.abs(got - ref)) < tol * scale
        if not g._exact:            # the Diophantine route is in double precision: as lossy as the recursion
            dio = g.free_response_diophantine(y1, u1, v1)
            assert np.max(np.abs(dio - g.free_response(y1, u1, v1))) < tol * scale
    if "^8" in str(plant):
        assert g._exact       # this case does exercise the exact path


@pytest.mark.parametrize("plant, Ts", [(MOTOR, TS), ("1/(s+1)^8", 0.1), ("exp(-0.3*s)/(s+1)", 0.1)])
def test_a_load_at_the_input_acts_like_a_past_move(plant, Ts):
    # disturbance="input": Bv = B, dv = d, so dv(k) weighs like du(k) (G's first column) and
    # dv(k-p) like du(k-p) (F's columns), on the fast and on the exact path
    g = dt.GPC(plant, N=40, Nu=2, lam=0.1, Ts=Ts, disturbance="input")
    assert np.array_equal(g.Fv[:, 0], g.G[:, 0]) or np.allclose(g.Fv[:, 0], g.G[:, 0], rtol=1e-13, atol=0)
    assert np.allclose(g.Fv[:, 1:], g.F, rtol=1e-13, atol=1e-300)
    same = dt.GPC(plant, N=40, Nu=2, lam=0.1, Ts=Ts, disturbance=dt.as_discrete_model(plant, Ts))
    assert np.allclose(same.Fv, g.Fv, rtol=1e-9, atol=0)


def test_the_feedforward_of_an_input_load_is_minus_one_with_lam_zero():
    g = dt.GPC(MOTOR, N=10, Nu=2, lam=0.0, Ts=TS, disturbance="input")
    num, den = g.feedforward()
    assert num[0] == pytest.approx(-1.0, abs=1e-12)            # k1 . G[:, 0] = 1 when lam = 0
    assert num[1] == pytest.approx(g.l_u[0], abs=1e-12)
    assert np.allclose(den, [1.0, -g.l_u[0]])
    assert np.sum(num) / np.sum(den) == pytest.approx(-1.0, abs=1e-12)
    # with lam > 0 it is partial: FF(1) = -k1 . (step response at its end) / (1 - sum l_u), between -1 and 0
    g = dt.GPC(MOTOR, N=10, Nu=2, lam=1e-3, Ts=TS, disturbance="input")
    num, den = g.feedforward()
    assert -1.0 < np.sum(num) / np.sum(den) < 0.0


# ------------------------------------------------------------------ QP
def _qp_move(g, dm, y1, u1, v1, r, u_prev, lim):
    """The first move of the constrained GPC's QP built from the forward simulation and solved with quadprog."""
    import quadprog

    N, Nu = g.N, g.Nu
    args = (g.model.a, g.model.b, g.model.d, dm.b, dm.d, y1, u1, v1)
    f = _forward(*args, np.zeros(Nu), N)
    G = np.column_stack([_forward(*args, np.eye(Nu)[j], N) - f for j in range(Nu)])
    H = 2.0 * (G.T @ G + np.diag(g.lam))
    q = 2.0 * G.T @ (f - r)
    T = np.tril(np.ones((Nu, Nu)))
    C = np.vstack([np.eye(Nu), -np.eye(Nu), T, -T]).T                       # C' x >= b
    bvec = np.concatenate([np.full(Nu, lim.du[0]), np.full(Nu, -lim.du[1]),
                           np.full(Nu, lim.u[0] - u_prev), np.full(Nu, u_prev - lim.u[1])])
    return quadprog.solve_qp(H, -q, C, bvec, 0)[0][0]


@pytest.mark.parametrize("plant, Ts, dist", [
    (MOTOR, TS, "input"),
    ("exp(-0.35*s)/(s+1)", 0.1, ([0.2, 0.4], 5)),
    ("exp(-0.2*s)/(s*(s+2))", 0.1, ([0.05, 0.02], 1)),
])
def test_constrained_move_equals_the_qp_with_independent_predictions(plant, Ts, dist):
    rng = np.random.default_rng(11)
    lim = dt.Limits(u=(-1.0, 1.5), du=(-0.3, 0.3))
    g = dt.GPC(plant, N=12, Nu=2, lam=0.05, Ts=Ts, limits=lim, disturbance=dist)
    dm = g.disturbance_model
    ys, dus, vs = [], [], []
    u_prev, v_prev = 0.0, 0.0
    checked = active = 0
    for k in range(40):                      # random outputs, applied controls and disturbances, fed by hand
        y, v = float(rng.normal(0, 0.5)), float(rng.choice([v_prev, rng.normal(0, 0.5)]))
        g.set_disturbance(v)
        u = g.compute(0.8, y)
        ys.insert(0, y)
        vs.insert(0, v - v_prev)
        y1 = np.array((ys + [0.0] * (g.na + 1))[: g.na + 1])
        u1 = np.array((dus + [0.0] * g.F.shape[1])[: g.F.shape[1]])
        v1 = np.array((vs + [0.0] * g.Fv.shape[1])[: g.Fv.shape[1]])
        want = _qp_move(g, dm, y1, u1, v1, 0.8, u_prev, lim)
        assert u - u_prev == pytest.approx(want, abs=1e-8)
        checked += 1
        active += g.active_limit != ""
        u_applied = float(np.clip(u + rng.normal(0, 0.05), *lim.u))         # the actuator need not obey
        g.update(u_applied)
        dus.insert(0, u_applied - u_prev)
        u_prev, v_prev = u_applied, v
    assert checked == 40 and active >= 5                    # the limits were active at several samples


# ------------------------------------------------ zero disturbance: unchanged
@pytest.mark.parametrize("lim", [None, LIM])
def test_zero_disturbance_leaves_the_gpc_and_the_pid_unchanged_to_the_last_bit(lim):
    kw = dict(r=dt.step(0.5, 0.5) + dt.step(-0.3, 1.2), q=dt.step(5.0, 1.5), noise_var=1e-6, seed=4)
    base = dt.simulate(MOTOR, dt.GPC(MOTOR, 10, Nu=2, lam=0.0, Ts=TS, limits=lim), 2.0, **kw)
    # a zero measurement fed every sample, by the wrapper or by simulate itself (q_meas = 0)
    for measured in (True, False):
        g = dt.GPC(MOTOR, 10, Nu=2, lam=0.0, Ts=TS, limits=lim, disturbance="input")
        other = (dt.simulate(MOTOR, Measured(g, 0.0, 2.0), 2.0, **kw) if measured
                 else dt.simulate(MOTOR, g, 2.0, q_meas=0.0, **kw))
        assert np.array_equal(other.u, base.u) and np.array_equal(other.y, base.y)
    pid0 = dt.simulate(MOTOR, dt.pid_from_gpc(MOTOR, 10, 0.0, Ts=TS).controller(lim), 2.0, **kw)
    for measured in (True, False):
        p = dt.pid_from_gpc(MOTOR, 10, 0.0, Ts=TS, disturbance="input").controller(lim)
        other = (dt.simulate(MOTOR, Measured(p, 0.0, 2.0), 2.0, **kw) if measured
                 else dt.simulate(MOTOR, p, 2.0, q_meas=0.0, **kw))
        assert np.array_equal(other.u, pid0.u) and np.array_equal(other.y, pid0.y)


def test_default_objects_have_no_feedforward():
    g = dt.GPC(MOTOR, 10, Nu=2, lam=0.0, Ts=TS)
    assert g.disturbance_model is None and g.Fv.shape == (10, 0) and g.l_v.size == 0
    assert not g.measures_disturbance and repr(g) == "GPC(N=10, Nu=2, lam=0, d=0, Ts=0.02)"
    assert repr(dt.GPC(MOTOR, 10, Nu=2, lam=0.0, Ts=TS, disturbance="input")).endswith(", feedforward)")
    d = dt.pid_from_gpc(MOTOR, 10, 0.0, Ts=TS)
    assert d.feedforward is None and d.l_v.size == 0 and d.lv_tilde.size == 0
    c = d.controller(LIM)
    assert not c.measures_disturbance and repr(c) == "GPCPIDController(PID, governor='csg', method='exact', Ts=0.02)"
    assert dt.pid_from_gpc(MOTOR, 10, 0.0, Ts=TS, disturbance="input").controller(LIM).measures_disturbance


# --------------------------------------- PID + predictor + CSG = constrained GPC
def test_pid_with_feedforward_equals_the_constrained_gpc_in_the_case_study():
    d = dt.pid_from_gpc(MOTOR, N=10, lam=0.0, Ts=TS, disturbance="input")
    g = dt.GPC(d.gpc.model, 10, 2, 0.0, limits=LIM, disturbance="input")
    a = _run(MOTOR, g, 3.0, **CASE)
    b = _run(MOTOR, d.controller(LIM), 3.0, **CASE)
    assert np.max(np.abs(a.u_applied - b.u_applied)) < 1e-9
    assert np.max(np.abs(a.y - b.y)) < 1e-9
    after = a.t >= 1.5
    assert {"du_min", "u_min"} <= set(b.active[after])            # the limits are active after the load
    assert {"du_max", "u_next"} <= set(b.active[~after])
    k = int(round(1.5 / TS))
    assert np.allclose(np.diff(a.u_applied[k - 1:k + 5]), -1.0, atol=1e-12)     # on du_min from the load's sample
    assert np.all(b.active[k:k + 5] == "du_min")
    # the clipped incremental law (governor "clip", eq. 5.28) is a different loop; feedforward helps it too
    c1 = _run(MOTOR, d.controller(LIM, handling="clip"), 3.0, **CASE)
    c0 = _run(MOTOR, dt.pid_from_gpc(MOTOR, N=10, lam=0.0, Ts=TS).controller(LIM, handling="clip"), 3.0,
              measured=False, **CASE)
    assert np.array_equal(c0.u[:k], c1.u[:k])
    assert c1.u_unconstrained[k] - c0.u_unconstrained[k] == pytest.approx(-5.0, abs=1e-9)   # -v in Δu_UC(k)
    assert c1.u[k + 1] < c0.u[k + 1] - 1.0                # clipped at k (both on du_max), lower from k + 1
    assert _load_metrics(c1)[0] < _load_metrics(c0)[0]


def _load_metrics(res):
    after = res.t >= 1.5 - 1e-9
    err = np.abs(res.r - res.y)[after]
    return 0.5 * float(err.sum()), float(err.max())


def test_feedforward_improves_the_load_response_of_the_case_study():
    out = {}
    for ff in (False, True):
        dist = "input" if ff else None
        for lim in (LIM, None):
            g = dt.GPC(MOTOR, 10, Nu=2, lam=0.0, Ts=TS, limits=lim, disturbance=dist)
            res = _run(MOTOR, g, 3.0, measured=ff, **CASE)
            out[ff, lim is not None] = res
    k = int(round(1.5 / TS))
    assert np.array_equal(out[False, True].y[:k], out[True, True].y[:k])     # the same up to the load
    J0, peak0 = _load_metrics(out[False, True])
    J1, peak1 = _load_metrics(out[True, True])
    assert J1 < 0.6 * J0 and peak1 < 0.7 * peak0                # measured 0.107 against 0.207, 0.0216 against 0.0345
    Jt = {ff: dt.performance_index(out[ff, True], t_r=0.5, t_p=1.5, L=0.0, per_sample=True) for ff in (False, True)}
    assert Jt[True] < Jt[False] and Jt[False] - Jt[True] == pytest.approx(J0 - J1, rel=0.05)
    # without limits the measured load at the input is cancelled exactly (u_ff = -v)
    J_free, peak_free = _load_metrics(out[True, False])
    assert peak_free < 1e-9 and _load_metrics(out[False, False])[1] > 1e-3


@pytest.mark.parametrize("seed", range(8))
def test_pid_with_feedforward_equals_the_constrained_gpc_on_random_plants(seed):
    rng = np.random.default_rng(100 + seed)
    kind = ["stable2", "integrating2", "unstable1", "stable1"][seed % 4]
    a, b = rng.uniform(0.5, 3), rng.uniform(0.5, 3)
    P = {"stable2": dt.DelayedTF([a * b], np.poly([-a, -b])), "integrating2": dt.DelayedTF([a], [1.0, a, 0.0]),
         "unstable1": dt.DelayedTF([a], [1.0, -0.3 * b]), "stable1": dt.DelayedTF([a], [1.0, b])}[kind]
    Ts = 0.1
    N, lam = int(rng.integers(3, 20)), float(rng.choice([0.0, 10 ** rng.uniform(-2, 2)]))
    m = dt.as_discrete_model(P, Ts)
    dists = ["input", (rng.normal(size=m.b.size + 1) * 0.1, int(rng.integers(0, 4)))]
    dist = dists[seed % 2]
    d = dt.pid_from_gpc(P, N=N, lam=lam, Ts=Ts, disturbance=dist)
    lim = dt.Limits(u=(-rng.uniform(0.2, 2), rng.uniform(0.2, 2)), du=(-rng.uniform(0.05, 0.5), rng.uniform(0.05, 0.5)))
    q = dt.step(0.3, 2.0) + dt.step(-0.5, 5.0)
    kw = dict(r=dt.step(1.0, 0.2) + dt.step(-1.5, 3.0), q=q, noise_var=1e-4, seed=seed)
    noise = np.random.default_rng(seed).normal(0, 0.01, 81)                 # the measurement of q is noisy too
    g = dt.GPC(d.gpc.model, N, 2, lam, limits=lim, disturbance=dist)
    ra = dt.simulate(P, Measured(g, q, 8.0, noise), 8.0, limits=lim, **kw)
    rb = dt.simulate(P, Measured(d.controller(lim), q, 8.0, noise), 8.0, **kw)
    scale = max(1.0, float(np.max(np.abs(ra.u_applied))))
    assert np.max(np.abs(ra.u_applied - rb.u_applied)) < 1e-9 * scale
    assert (ra.active != "").any()


# ----------------------------------------------------------------- bad input
def test_bad_input():
    with pytest.raises(ValueError, match="disturbance must be"):
        dt.GPC(MOTOR, 10, Nu=2, Ts=TS, disturbance="output")
    with pytest.raises(ValueError, match="d_v"):
        dt.GPC(MOTOR, 10, Nu=2, Ts=TS, disturbance=([1.0], -1))
    with pytest.raises(TypeError, match="d_v"):
        dt.GPC(MOTOR, 10, Nu=2, Ts=TS, disturbance=([1.0], 1.5))
    with pytest.raises(ValueError, match="b_v"):
        dt.GPC(MOTOR, 10, Nu=2, Ts=TS, disturbance=([np.nan], 0))
    with pytest.raises(ValueError, match="b_v"):
        dt.GPC(MOTOR, 10, Nu=2, Ts=TS, disturbance=([], 0))
    with pytest.raises(ValueError, match="zero"):
        dt.GPC(MOTOR, 10, Nu=2, Ts=TS, disturbance=([0.0, 0.0], 0))
    with pytest.raises(ValueError, match="denominator"):
        dt.GPC(MOTOR, 10, Nu=2, Ts=TS, disturbance="1/(s+1)")
    with pytest.raises(ValueError, match="disturbance"):
        dt.GPC(MOTOR, 10, Nu=2, Ts=TS, disturbance=dt.as_discrete_model(MOTOR, 0.05))      # another Ts
    g = dt.GPC(MOTOR, 10, Nu=2, Ts=TS)
    with pytest.raises(ValueError, match="no disturbance model"):
        g.set_disturbance(1.0)
    with pytest.raises(ValueError, match="no disturbance model"):
        g.feedforward()
    with pytest.raises(ValueError, match="dv_hist needs"):
        g.free_response(np.zeros(3), np.zeros(1), np.zeros(2))
    g = dt.GPC(MOTOR, 10, Nu=2, Ts=TS, disturbance="input")
    with pytest.raises(ValueError, match="finite"):
        g.set_disturbance(np.inf)
    with pytest.raises(ValueError, match="dv_hist must hold 2"):
        g.predict([0.0, 0.0], np.zeros(3), np.zeros(1), np.zeros(3))
    d = dt.pid_from_gpc(MOTOR, 10, 0.0, Ts=TS, disturbance="input")
    for handling in ("bc", None):
        with pytest.raises(ValueError, match="feedforward"):
            d.controller(LIM, handling=handling)
    with pytest.raises(ValueError, match="finite"):
        d.controller(LIM).set_disturbance(float("nan"))
    with pytest.raises(ValueError, match="no feedforward"):
        dt.pid_from_gpc(MOTOR, 10, 0.0, Ts=TS).controller(LIM).set_disturbance(1.0)


def test_simulate_feeds_the_measured_load_itself_as_the_wrapper_does():
    """simulate() calls set_disturbance(q_meas(k)) before compute for a controller that measures the load."""
    d = dt.pid_from_gpc(MOTOR, 10, 0.0, Ts=TS, disturbance="input")
    wrapped = dt.simulate(MOTOR, Measured(d.controller(LIM), CASE["q"], 2.5), 2.5, **CASE)
    native = dt.simulate(MOTOR, d.controller(LIM), 2.5, **CASE)
    assert np.array_equal(native.u, wrapped.u) and np.array_equal(native.y, wrapped.y)
    # a noisy measurement of the load, given as q_meas
    t = np.arange(native.t.size) * TS
    noise = np.random.default_rng(7).normal(0.0, 0.05, t.size)
    wrapped = dt.simulate(MOTOR, Measured(d.controller(LIM), CASE["q"], 2.5, noise), 2.5, **CASE)
    native = dt.simulate(MOTOR, d.controller(LIM), 2.5, q_meas=as_signal_array(CASE["q"], t, "q") + noise, **CASE)
    assert np.array_equal(native.u, wrapped.u)
    # the feedforward acts: the load response is smaller than without it
    plain = dt.simulate(MOTOR, dt.pid_from_gpc(MOTOR, 10, 0.0, Ts=TS).controller(LIM), 2.5, **CASE)
    late = t >= 1.5
    assert np.max(np.abs(native.r - native.y)[late]) < np.max(np.abs(plain.r - plain.y)[late])
