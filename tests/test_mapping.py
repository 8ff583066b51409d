"""Constraint mapping (section 3.2.1): predictions, bounds on u(k), and the PID+ER+CM loops of the thesis."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.signal import lfilter

import deadtime as dt

MODELS = {
    "fopdt": dt.c2d(dt.fopdt(1.3, 2.0, 0.8), 0.2),
    "ipdt": dt.c2d(dt.ipdt(1.0, 1.0), 0.1),
    "fractional": dt.c2d(dt.fopdt(0.7, 1.5, 0.55), 0.2),
    "third order": dt.c2d(dt.DelayedTF([2.0], np.poly([-1.0, -2.0, -0.5]), 0.6), 0.2),
    "unstable": dt.c2d(dt.ufopdt(1.0, 4.0, 0.4), 0.1),
}


def _model_output(model, u):
    """y(k) of A y = z^-d B u(k-1), from rest, by lfilter (an independent simulation)."""
    num = np.concatenate([np.zeros(model.d + 1), model.b])
    return lfilter(num, model.a, u)


@pytest.mark.parametrize("name", list(MODELS))
def test_predictions_equal_simulation_of_the_model_with_the_control_held(name):
    model = MODELS[name]
    N = 12
    cm = dt.ConstraintMapping(model, N)
    rng = np.random.default_rng(5)
    k = 40
    u_past = np.repeat(rng.normal(0, 1, 8), 5)[:k]
    for u_now in (u_past[-1], u_past[-1] + 0.7):
        u_all = np.concatenate([u_past, [u_now], np.full(model.d + N + 1, u_now)])
        y = _model_output(model, u_all)
        cm.reset()
        for t in range(k):
            cm.free_response(y[t])
            cm.update(u_all[t])
        cm.free_response(y[k])
        pred = cm.predict(u_now, u_all[k - 1])
        assert np.max(np.abs(pred - y[k + model.d + 1: k + model.d + 1 + N])) < 1e-9 * max(1, np.max(np.abs(y)))


def test_first_order_closed_form_of_eqs_3_23_3_24_with_corrected_signs():
    """For (1 + a z^-1) y = b z^-d u(k-1): s_0 = (1, 0), s_-1 = (0, 1) and g_j = b sum_i (-a)^i.

    Eq. 3.24 prints g_j = (a^(j-1) + ... + 1) b and s_j0 = s_0i = 1; with the sign convention of
    eq. 3.19 both are wrong (errata page)."""
    model = MODELS["fopdt"]
    assert model.b.size == 1 and model.a.size == 2
    a, b, d = model.a[1], model.b[0], model.d
    N = 10
    s = {-1: (0.0, 1.0), 0: (1.0, 0.0)}
    for j in range(1, N + 1):
        s[j] = tuple((1 - a) * s[j - 1][i] + a * s[j - 2][i] for i in range(2))
    g = np.array([b * sum((-a) ** i for i in range(j)) for j in range(1, N + 1)])
    cm = dt.ConstraintMapping(model, N)
    assert np.max(np.abs(cm.g - g)) < 1e-12
    printed = np.array([b * sum(a ** i for i in range(j)) for j in range(1, N + 1)])
    assert np.max(np.abs(cm.g - printed)) > 0.1 * abs(b)
    # the free response from y(k+d) and y(k+d-1), predicted with the control held
    rng = np.random.default_rng(2)
    u = np.concatenate([rng.normal(0, 1, 30), np.full(d + N + 2, 0.0)])
    u[30:] = u[29]
    y = _model_output(model, u)
    cm.reset()
    for t in range(30):
        cm.free_response(y[t])
        cm.update(u[t])
    f = cm.free_response(y[30])
    closed = np.array([s[j][0] * y[30 + d] + s[j][1] * y[30 + d - 1] for j in range(1, N + 1)])
    assert np.max(np.abs(f - closed)) < 1e-9


@settings(max_examples=200, deadline=None)
@given(seed=st.integers(0, 10_000), ylo=st.floats(-2, 0), width=st.floats(0.1, 3), up=st.floats(-1, 1),
       neg=st.booleans())
def test_output_bounds_equal_a_brute_force_search(seed, ylo, width, up, neg):
    rng = np.random.default_rng(seed)
    g = rng.uniform(0.05, 2.0, 8) * (-1 if neg else 1)
    g[rng.integers(0, 8)] = 0.0                                  # one sample the control cannot move
    f = rng.uniform(ylo - 0.5, ylo + width + 0.5, 8)
    f[g == 0] = ylo + 0.5 * width                                # ... and that is inside the limits
    lo, hi = dt.output_bounds(f, g, up, (ylo, ylo + width))
    grid = np.linspace(-60, 60, 240_001)
    pred = f[None, :] + g[None, :] * (grid[:, None] - up)
    ok = np.all((pred >= ylo) & (pred <= ylo + width), axis=1)
    step = grid[1] - grid[0]
    if not ok.any():
        assert lo > hi - step
        return
    assert grid[ok].min() == pytest.approx(lo, abs=step)
    assert grid[ok].max() == pytest.approx(hi, abs=step)


def test_control_interval_combines_limits_as_eq_3_29_and_hard_limits_win():
    lim = dt.Limits(u=(-0.1, 0.6), du=(-0.1, 0.1))
    A = pytest.approx
    assert dt.control_interval(0.55, lim) == (A(0.45), 0.6, "du_min", "u_max", True)
    assert dt.control_interval(0.2, lim, (0.15, 0.25)) == (0.15, 0.25, "y_min", "y_max", True)
    assert dt.control_interval(0.2, lim, (0.4, 0.5)) == (A(0.3), A(0.3), "du_max", "du_max", False)
    assert dt.control_interval(0.2, lim, (-0.5, -0.3)) == (A(0.1), A(0.1), "du_min", "du_min", False)
    lo, hi, clo, chi, ok = dt.control_interval(0.2, lim, (0.26, 0.14))   # empty: its midpoint
    assert (lo, hi, ok) == (pytest.approx(0.2), pytest.approx(0.2), False)


IPDT = dt.ipdt(1.0, 1.0)
LIM_322 = dt.Limits(u=(-0.1, 0.6), du=(-0.1, 0.1), y=(0.0, 1.1))


def _case_322(controller, **kw):
    return dt.simulate(IPDT, controller, 100.0, r=dt.step(1.0, 1.0), q=dt.step(-0.2, 50.0), limits=LIM_322, **kw)


def test_pid_er_cm_keeps_the_output_inside_its_limits_on_the_nominal_ipdt_of_section_3_2_2():
    pid = dt.pid_from_fsp(IPDT, 0.72)
    er = _case_322(pid.controller(0.1, antiwindup="ER"))
    cm_ctrl = pid.controller(0.1, antiwindup="ER", limits=LIM_322, mapping=9)
    cm = _case_322(cm_ctrl)
    assert er.y.max() > 1.15                       # without mapping the output limit is broken
    assert cm.y.max() <= 1.1 + 1e-9 and cm.y.min() >= -1e-9
    assert cm_ctrl.limiter.infeasible == 0
    assert (cm.active == "y_max").any()
    J = {k: v.performance_index(t_r=1, t_p=50, L=1, per_sample=True) for k, v in (("er", er), ("cm", cm))}
    assert J["cm"] < J["er"]
    assert J["cm"] == pytest.approx(8.62, abs=0.05)     # the thesis prints 9.8 (errata page)


def test_gpc_of_section_3_2_2_and_its_active_limits():
    g = dt.GPC(IPDT, 9, 1, 5.0, limits=LIM_322, Ts=0.1)
    res = _case_322(g)
    assert res.y.max() <= 1.1 + 1e-6
    J = res.performance_index(t_r=1, t_p=50, L=1, per_sample=True)
    assert J == pytest.approx(6.81, abs=0.05)           # printed 7.7; the ratio to the PID's J reproduces
    assert {"u_max", "du_max", "y_max"} <= set(res.active_fraction())
    m = res.active == "u_max"
    assert np.allclose(res.u_applied[m], 0.6)
    assert np.all(res.u_unconstrained[m] > 0.6 - 1e-9)
    assert not (res.active[res.t < 1.0] != "").any()    # at rest, on the output limit y = 0, nothing binds


@pytest.mark.parametrize("T0", [0.72, 1.78])
def test_mapping_on_a_stable_and_an_integrating_model_keeps_nominal_outputs_in(T0):
    for P, ylim in ((IPDT, (0.0, 1.05)), (dt.fopdt(1.0, 2.0, 1.0), (-0.05, 1.02))):
        pid = dt.pid_from_fsp(P, T0)
        lim = dt.Limits(u=(-0.5, 1.5), du=(-0.2, 0.2), y=ylim)
        res = dt.simulate(P, pid.controller(0.1, antiwindup="ER", limits=lim, mapping=10), 60.0,
                          r=dt.step(1.0, 1.0), q=dt.step(-0.1, 30.0))
        assert res.y.max() <= ylim[1] + 1e-9 and res.y.min() >= ylim[0] - 1e-9


def test_boiler_case_of_section_4_2():
    """Model 2e^{-6.5s}/s, plant of eq. 4.2, T0 = 4 min, N = 6 (Fig. 26)."""
    plant = dt.parse_plant("2*exp(-5*s)/(s*(s+1)*(0.5*s+1)*(0.1*s+1))")
    model = dt.ipdt(2.0, 6.5)
    pid = dt.pid_from_fsp(model, 4.0)
    m = dt.margins(pid, model)
    assert m.Ms == pytest.approx(4.6, abs=0.05) and m.DM == pytest.approx(1.87, abs=0.005)
    lim = dt.Limits(u=(-0.05, 0.05), du=(-0.01, 0.01), y=(0.0, 1.1))
    J = {}
    for name, kw in (("none", {}), ("er", {"antiwindup": "ER"}), ("cm", {"antiwindup": "ER", "limits": lim, "mapping": 6})):
        res = dt.simulate(plant, pid.controller(0.5, **kw), 250.0, r=dt.step(1.0, 1.0), q=dt.step(-0.04, 100.0),
                          limits=lim)
        J[name] = res.performance_index(t_r=1, t_p=100, L=6.5, per_sample=True)
        if name == "cm":
            assert res.y.max() <= 1.1
    assert J["cm"] < J["er"] < J["none"]                 # the thesis's order (32.65 > 26.65 > 24.42)
    assert J["none"] == pytest.approx(29.0, abs=0.1)


def test_mapping_validates_its_inputs():
    with pytest.raises(ValueError, match="N"):
        dt.ConstraintMapping(IPDT, 0, Ts=0.1)
    with pytest.raises(ValueError, match="Ts"):
        dt.ConstraintMapping(IPDT, 5)
    with pytest.raises(TypeError, match="ConstraintMapping"):
        dt.LinearController(([1.0], [1.0]), Ts=0.1, limits=LIM_322, mapping="9")


@settings(max_examples=50, deadline=None)
@given(seed=st.integers(0, 1000), name=st.sampled_from(list(MODELS)), up=st.floats(-1, 1),
       ylo=st.sampled_from([-np.inf, -0.5, 0.0]), yhi=st.sampled_from([np.inf, 0.8, 1.5]))
def test_the_mapping_fast_path_equals_output_bounds(seed, name, up, ylo, yhi):
    cm = dt.ConstraintMapping(MODELS[name], 10)
    rng = np.random.default_rng(seed)
    for _ in range(5):
        cm.free_response(rng.normal())
        cm.update(rng.normal())
    lo, hi = cm.bounds(rng.normal(), up, (ylo, yhi))
    ref = dt.output_bounds(cm.f, cm.g, up, (ylo, yhi))
    assert lo == pytest.approx(ref[0], rel=1e-12, abs=1e-12) and hi == pytest.approx(ref[1], rel=1e-12, abs=1e-12)


Z_R, P_R = 0.977, 0.944
C_R = (1 - P_R) ** 2 / (1 - Z_R)
FR_333 = ([0.0, C_R, -C_R * Z_R], [1.0, -2 * P_R, P_R ** 2])      # eq. 3.33 rescaled to unit gain (errata)


def test_filtered_predictor_gives_the_same_bounds_on_a_nominal_loop_without_disturbance():
    """Both predictors are exact then; with a load they differ (the GPC's extrapolates the load's slope)."""
    pid = dt.pid_from_fsp(IPDT, 0.72)
    raw = dt.ConstraintMapping(IPDT, 9, Ts=0.1)
    filt = dt.ConstraintMapping(IPDT, 9, Ts=0.1, Fr=FR_333)
    res = dt.simulate(IPDT, pid.controller(0.1, antiwindup="ER", limits=LIM_322, mapping=9), 40.0,
                      r=dt.step(1.0, 1.0) + dt.step(-0.5, 20.0))
    for m in (raw, filt):
        m.reset()
    for yk, uk in zip(res.y, res.u_applied):
        a = raw.bounds(yk, 0.0, (0.0, 1.1))
        b = filt.bounds(yk, 0.0, (0.0, 1.1))
        assert np.allclose(raw.f, filt.f, atol=1e-9)
        assert np.allclose(a, b, atol=1e-8)
        raw.update(uk)
        filt.update(uk)


def test_filtered_predictor_keeps_mapping_useful_under_noise_and_model_error():
    """Second part of section 3.2.2: plant 1.2 e^{-1.2 s}/s, noise variance 0.02 (Fig. 21)."""
    plant = dt.ipdt(1.2, 1.2)
    lim = dt.Limits(u=(-0.1, 0.3), du=(-0.02, 0.02), y=(0.0, 1.1))
    pid = dt.pid_from_fsp(IPDT, 1.78)
    J, infeasible = {}, {}
    for name, mapping in (("raw", 9), ("filtered", dt.ConstraintMapping(IPDT, 9, Ts=0.1, Fr=FR_333))):
        c = pid.controller(0.1, antiwindup="ER", limits=lim, mapping=mapping)
        res = dt.simulate(plant, c, 100.0, r=dt.step(1.0, 1.0), q=dt.step(-0.2, 50.0), noise_var=0.02, seed=1)
        J[name] = res.performance_index(t_r=1, t_p=50, L=1, per_sample=True)
        infeasible[name] = c.limiter.infeasible
    assert infeasible["raw"] > 500 and infeasible["filtered"] < 0.5 * infeasible["raw"]
    assert J["filtered"] < 0.4 * J["raw"]


LIM_21 = dt.Limits(u=(-0.1, 0.3), du=(-0.02, 0.02), y=(0.0, 1.1))


def test_drop_rule_drops_exactly_the_samples_that_control_interval_calls_infeasible():
    """Replayed on the measured history of a noisy loop: a mapping with the default rule gives the bounds,
    control_interval (independent arithmetic) says which samples are infeasible, and only those are dropped."""
    pid = dt.pid_from_fsp(IPDT, 1.78)
    drop = dt.ConstraintMapping(IPDT, 9, Ts=0.1, infeasible="drop", limits=LIM_21)
    c = pid.controller(0.1, antiwindup="ER", limits=LIM_21, mapping=drop)
    res = dt.simulate(dt.ipdt(1.2, 1.2), c, 60.0, r=dt.step(1.0, 1.0), q=dt.step(-0.2, 30.0),
                      noise_var=0.02 ** 2, seed=4, limits=LIM_21)
    assert c.limiter.infeasible == 0 < drop.dropped
    hard = dt.ConstraintMapping(IPDT, 9, Ts=0.1)
    replay = dt.ConstraintMapping(IPDT, 9, Ts=0.1, infeasible="drop", limits=LIM_21)
    u_prev, n_drop = 0.0, 0
    for k in range(res.t.size):
        lo, hi = hard.bounds(res.y_meas[k], u_prev, LIM_21.y)
        ok = dt.control_interval(u_prev, LIM_21, (lo, hi))[4]
        got = replay.bounds(res.y_meas[k], u_prev, LIM_21.y)
        if ok:
            assert got == (lo, hi)
        else:
            n_drop += 1
            assert got == (-np.inf, np.inf)
            # only the hard limits clip the law's control at a dropped sample
            h_lo, h_hi = max(-0.1, u_prev - 0.02), min(0.3, u_prev + 0.02)
            assert res.u_applied[k] == pytest.approx(min(max(res.u_unconstrained[k], h_lo), h_hi), abs=1e-12)
        hard.update(res.u_applied[k])
        replay.update(res.u_applied[k])
        u_prev = res.u_applied[k]
    assert n_drop == drop.dropped == replay.dropped


def test_drop_rule_validates_its_inputs():
    with pytest.raises(ValueError, match="infeasible"):
        dt.ConstraintMapping(IPDT, 9, Ts=0.1, infeasible="soft")
    with pytest.raises(TypeError, match="limits"):
        dt.ConstraintMapping(IPDT, 9, Ts=0.1, infeasible="drop")
    with pytest.raises(ValueError, match="du"):
        dt.ConstraintMapping(IPDT, 9, Ts=0.1, infeasible="drop", limits=dt.Limits(y=(0.0, 1.1)))
    cm = dt.ConstraintMapping(IPDT, 9, Ts=0.1, limits=LIM_21)      # ignored by the default rule
    assert cm.infeasible_rule == "hard" and cm.limits is None


def _fig21_pid_J(noise_var, infeasible, seeds=(1, 2, 3)):
    pid = dt.pid_from_fsp(IPDT, 1.78)
    out = []
    for s in seeds:
        kw = {"infeasible": "drop", "limits": LIM_21} if infeasible == "drop" else {}
        c = pid.controller(0.1, antiwindup="ER", limits=LIM_21, mapping=dt.ConstraintMapping(IPDT, 9, Ts=0.1, **kw))
        res = dt.simulate(dt.ipdt(1.2, 1.2), c, 100.0, r=dt.step(1.0, 1.0), q=dt.step(-0.2, 50.0),
                          noise_var=noise_var, seed=s, limits=LIM_21)
        out.append(res.performance_index(t_r=1, t_p=50, L=1, per_sample=True))
    return float(np.mean(out))


def test_fig_21_pid_reproduces_with_a_noise_std_of_0_02_and_the_output_constraint_dropped_when_out_of_reach():
    """Section 3.2.2, Fig. 21: the printed J_PID = 24.1 (errata page). Tolerances: 0.1 on our own mean over
    seeds 1-3 (it is deterministic; the margin covers solver-free floating-point drift), 0.5 to the print."""
    J = _fig21_pid_J(0.02 ** 2, "drop")
    assert J == pytest.approx(24.2, abs=0.1)
    assert abs(J - 24.1) < 0.5
    assert _fig21_pid_J(0.02 ** 2, "hard") > 30.0        # hard limits winning: 32.1
    assert _fig21_pid_J(0.02, "drop") > 45.0             # the printed level as a variance: 51.7


def test_no_window_reading_of_eq_2_75_gives_the_printed_indices_of_fig_20():
    """Errata row "Section 3.2.2, performance indices of Fig. 20": every start of the two windows of eq. 2.75
    (sample by sample from t_r to t_r + 2L and from t_p to t_p + 3L), as a sum over the samples or by
    trapezoids, misses the printed pair (9.8, 7.7) by more than 0.1; shifts move both J by about the same."""
    pid = dt.pid_from_fsp(IPDT, 0.72)
    runs = [_case_322(pid.controller(0.1, antiwindup="ER", limits=LIM_322, mapping=9)),
            _case_322(dt.GPC(IPDT, 9, 1, 5.0, limits=LIM_322, Ts=0.1))]
    errs = [np.abs(r.r - r.y) for r in runs]
    t = runs[0].t

    def J(e, a, c, rule):
        out = 0.0
        for lo, hi in ((a, 50.0), (c, 100.0)):
            m = (t >= lo - 1e-9) & (t <= hi + 1e-9)
            out += e[m].sum() if rule == "sum" else np.trapezoid(e[m], t[m]) / 0.1
        return 0.5 * out

    assert J(errs[0], 2.0, 52.0, "trap") == pytest.approx(8.62, abs=0.01)        # the library's reading
    best = min(max(abs(J(errs[0], a, c, rule) - 9.8), abs(J(errs[1], a, c, rule) - 7.7))
               for a in np.arange(10, 31) / 10 for c in np.arange(500, 531) / 10 for rule in ("sum", "trap"))
    assert 0.1 < best < 0.2                                                       # 0.15
    shift = [J(e, 1.0, 52.0, "trap") - J(e, 2.0, 52.0, "trap") for e in errs]   # the first dead time after the step
    assert shift == pytest.approx([5.0, 5.0], abs=1e-9)
