"""Anti-windup schemes (thesis section 2.3) against independent implementations of their algorithms."""

import warnings

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import deadtime as dt
from deadtime.antiwindup import AntiWindupLaw, BackCalculationPID, IncrementalWithoutIntegrator

TS = 0.1
P13 = dt.parse_plant("0.9*exp(-1*s)/(0.9491*s+1)")      # eq. 2.65: 0.09 z^-10/(z - 0.9) at Ts = 0.1
PID13 = dt.pid_from_fsp(P13, 0.507)                      # the closest to eq. 2.66 (errata page)


def _drive(ctrl, r, y, lo, hi, du=None):
    """Feed a controller given (r, y) sequences through a saturating actuator; returns the applied controls."""
    ctrl.reset()
    out, up = [], 0.0
    for rk, yk in zip(r, y):
        u = ctrl.compute(rk, yk)
        if du is not None:
            u = min(max(u, up + du[0]), up + du[1])
        u = min(max(u, lo), hi)
        ctrl.update(u)
        out.append(u)
        up = u
    return np.array(out)


def _er_algorithm2(b, a, r, y, lo, hi):
    """Algorithm 2 written out with arrays, as printed (magnitude limits)."""
    q, s = len(b) - 1, len(a) - 1
    e = np.zeros(len(r) + q)
    u = np.zeros(len(r) + s)
    out = []
    for k in range(len(r)):
        ke, ku = k + q, k + s
        e[ke] = r[k] - y[k]
        uk = sum(b[i] * e[ke - i] for i in range(q + 1)) - sum(a[i] * u[ku - i] for i in range(1, s + 1))
        if uk <= lo or uk >= hi:
            uk = hi if uk > hi else (lo if uk < lo else uk)
            aux1 = uk + sum(a[i] * u[ku - i] for i in range(1, s + 1))
            aux2 = sum(b[i] * e[ke - i] for i in range(1, q + 1))
            e[ke] = (aux1 - aux2) / b[0]
        u[ku] = uk
        out.append(uk)
    return np.array(out)


def _rg_algorithm3(b, a, r, y, lo, hi):
    """Algorithm 3 written out with arrays: the reference, not the error, is stored and recalculated."""
    q, s = len(b) - 1, len(a) - 1
    rr = np.zeros(len(r) + q)
    yy = np.zeros(len(r) + q)
    u = np.zeros(len(r) + s)
    out = []
    for k in range(len(r)):
        ke, ku = k + q, k + s
        rr[ke], yy[ke] = r[k], y[k]
        uk = sum(b[i] * (rr[ke - i] - yy[ke - i]) for i in range(q + 1)) \
            - sum(a[i] * u[ku - i] for i in range(1, s + 1))
        if uk <= lo or uk >= hi:
            uk = hi if uk > hi else (lo if uk < lo else uk)
            aux1 = sum(b[i] * (rr[ke - i] - yy[ke - i]) for i in range(1, q + 1))
            aux2 = -sum(a[i] * u[ku - i] for i in range(1, s + 1))
            rr[ke] = yy[ke] + (uk - (aux1 + aux2)) / b[0]           # eq. 2.73
        u[ku] = uk
        out.append(uk)
    return np.array(out)


def _random_run(seed, n=300):
    rng = np.random.default_rng(seed)
    r = np.repeat(rng.uniform(-1.5, 1.5, n // 20), 20)
    y = np.cumsum(rng.normal(0, 0.05, n)) + 0.3 * rng.normal(size=n)
    return r, y


PID_COEFFS = [list(map(float, PID13.controller(TS).C.num[0][0])), list(map(float, PID13.controller(TS).C.den[0][0]))]


def test_er_matches_algorithm_2_sample_by_sample():
    b, a = PID_COEFFS
    for seed in range(5):
        r, y = _random_run(seed)
        ctrl = dt.LinearController((b, a), Ts=TS, antiwindup="ER")
        got = _drive(ctrl, r, y, -0.4, 0.5)
        ref = _er_algorithm2(b, a, r, y, -0.4, 0.5)
        assert np.max(np.abs(got - ref)) < 1e-10
        assert np.mean((ref == 0.5) | (ref == -0.4)) > 0.2      # the run really saturates


def test_rg_matches_algorithm_3_and_equals_er_without_reference_filter():
    b, a = PID_COEFFS
    for seed in range(5):
        r, y = _random_run(seed)
        rg = _drive(dt.LinearController((b, a), Ts=TS, antiwindup="RG"), r, y, -0.4, 0.5)
        assert np.max(np.abs(rg - _rg_algorithm3(b, a, r, y, -0.4, 0.5))) < 1e-10
        er = _drive(dt.LinearController((b, a), Ts=TS, antiwindup="ER"), r, y, -0.4, 0.5)
        assert np.max(np.abs(rg - er)) < 1e-10


def test_rg_with_reference_filter_is_the_linear_loop_driven_by_the_governed_reference():
    """RG corrects the reference entering F: replaying r* through the plain controller gives the same u."""
    c = PID13.controller(TS, antiwindup="RG")
    r, y = _random_run(7)
    c.reset()
    applied, governed = [], []
    for rk, yk in zip(r, y):
        u = min(max(c.compute(rk, yk), -0.4), 0.5)
        c.update(u)
        applied.append(u)
        governed.append(c.path.r_governed)
    plain = PID13.controller(TS)
    replay = [plain.compute(rs, yk) for rs, yk in zip(governed, y)]
    assert np.max(np.abs(np.array(replay) - applied)) < 1e-9
    er = _drive(PID13.controller(TS, antiwindup="ER"), r, y, -0.4, 0.5)
    assert np.max(np.abs(er - applied)) > 1e-3        # with a filter, RG and ER differ


def test_er_is_the_linear_law_driven_by_the_recalculated_errors():
    law = AntiWindupLaw(*PID_COEFFS, scheme="ER")
    plain = AntiWindupLaw(*PID_COEFFS)
    rng = np.random.default_rng(3)
    for _ in range(400):
        e = rng.normal()
        u = law.compute(e)
        ua = min(max(u, -0.3), 0.3)
        corr = law.correct(ua)
        assert abs(plain.compute(e + corr) - ua) < 1e-10     # the stored e* reproduces the applied u


def test_ia_velocity_form_for_a_pi_and_eq_2_49_as_printed_without_integrator():
    """The PI's increments come from e (velocity form); a law without integrator runs eq. 2.49 as printed."""
    # PI: du = b0 e(k) + b1 e(k-1), u = sat(u(k-1) + du)  (the integrator outside the law)
    b0, b1 = 1.2, -1.0
    law = AntiWindupLaw([b0, b1], [1.0, -1.0], scheme="IA")
    rng = np.random.default_rng(0)
    e_prev, u_prev = 0.0, 0.0
    for _ in range(500):
        e = rng.normal()
        u = law.compute(e)
        assert abs(u - (u_prev + b0 * e + b1 * e_prev)) < 1e-12
        ua = min(max(u, -0.5), 0.5)
        law.correct(ua)
        e_prev, u_prev = e, ua
    # a lead-lag without integrator: allowed with a warning (eq. 2.49 with the increments of e, as printed);
    # ia_as_printed=True asks for the same recursion on purpose, silently
    b, a = [2.0, -1.5], [1.0, -0.6]
    with pytest.warns(IncrementalWithoutIntegrator, match="lost for good"):
        warned = AntiWindupLaw(b, a, scheme="IA")
    with pytest.warns(IncrementalWithoutIntegrator):
        dt.fsp_tuning(dt.ipdt(1.0, 1.0), 1.0).controller(TS, antiwindup="IA")      # a P primary controller
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        law = AntiWindupLaw(b, a, scheme="IA", ia_as_printed=True)
    de_prev, du_prev, e_prev, u_prev = 0.0, 0.0, 0.0, 0.0
    for _ in range(500):
        e = rng.normal()
        de = e - e_prev
        du = b[0] * de + b[1] * de_prev - a[1] * du_prev            # eq. 2.49
        u = law.compute(e)
        assert abs(u - (u_prev + du)) < 1e-12                       # eq. 2.50
        assert warned.compute(e) == u
        ua = min(max(u, -0.5), 0.5)
        law.correct(ua)
        warned.correct(ua)
        du_prev = ua - u_prev                                       # eq. 2.51
        de_prev, e_prev, u_prev = de, e, ua


def test_ia_on_a_pure_gain_is_the_running_sum_of_clipped_increments_and_leaves_an_offset():
    """IA on u = K e (no integral action): u_r(k) = sat(u_r(k-1) + K [e(k) - e(k-1)]), written out by hand.

    Closed loop on the integrator 1/s (ZOH: y(k+1) = y(k) + Ts u_r(k)) behind |u| <= 0.3, |du| <= 0.05: the
    clipped parts of the increments are never made up, so the loop settles with r - y = (sum of the clipped
    parts)/K instead of r - y = 0 (which the plain clipped gain reaches).
    """
    K, Ts, lo, hi, dmax, n = 0.8, 0.1, -0.3, 0.3, 0.05, 400
    r = np.where(np.arange(n) * Ts >= 1.0, 1.0, 0.0)
    # by hand
    y, ur_prev, e_prev, lost = 0.0, 0.0, 0.0, 0.0
    ys, us = [], []
    for k in range(n):
        e = r[k] - y
        u = ur_prev + K * (e - e_prev)                              # eqs. 2.49-2.50 for B_c/A_c = K
        ur = min(max(u, ur_prev - dmax, lo), ur_prev + dmax, hi)
        lost += u - ur
        ys.append(y)
        us.append(ur)
        y += Ts * ur
        ur_prev, e_prev = ur, e
    ys, us = np.array(ys), np.array(us)
    assert lost > 0.1                                               # the limits bind
    assert 1.0 - ys[-1] == pytest.approx(lost / K, rel=1e-6)        # the offset is what was lost, over K
    # the library: a LinearController with antiwindup="IA" (warned), the actuator clips the same way
    lim = dt.Limits(u=(lo, hi), du=(-dmax, dmax))
    with pytest.warns(IncrementalWithoutIntegrator):
        c = dt.LinearController(([K], [1.0]), Ts=Ts, antiwindup="IA", limits=lim)
    res = dt.simulate(dt.DelayedTF([1.0], [1.0, 0.0]), c, (n - 1) * Ts, r=dt.step(1.0, 1.0), limits=lim)
    np.testing.assert_allclose(res.y[:n], ys, atol=1e-9)
    np.testing.assert_allclose(res.u_applied[:n], us, atol=1e-12)
    plain = dt.simulate(dt.DelayedTF([1.0], [1.0, 0.0]), dt.LinearController(([K], [1.0]), Ts=Ts),
                        (n - 1) * Ts, r=dt.step(1.0, 1.0), limits=lim)
    assert abs(1.0 - plain.y[-1]) < 1e-3 < 0.5 * (1.0 - res.y[-1])


def test_eq_2_49_as_printed_leaves_an_offset_after_saturation_and_the_velocity_form_does_not():
    """The integrator kept inside the recursion of the increments integrates every clipped increment."""
    C = PID13.controller(TS).C
    b, a = C.num[0][0], C.den[0][0]
    lim = dt.Limits(u=(0.0, 0.6))
    ends = {}
    for printed in (False, True):
        c = dt.LinearController((b, a), Ts=TS, antiwindup="IA")
        c.path.law = AntiWindupLaw(b, a, "IA", ia_as_printed=printed)
        res = dt.simulate(P13, c, 60.0, r=dt.step(0.5, 1.0), limits=lim)
        ends[printed] = abs(0.5 - np.mean(res.y[res.t > 50]))
    assert ends[False] < 1e-3
    assert ends[True] > 0.05


def _bc_eqs_2_53_2_58(Kp, Ki, Kd, alpha, Tt, Ts, e_seq, lo, hi):
    """Algorithm 1 with eqs. 2.54-2.57 (backward differences), written out."""
    ui_prev = ud_prev = e_prev = 0.0
    out = []
    for e in e_seq:
        up = Kp * e
        ui = ui_prev + Ki * Ts * e
        ud = (Kd * (e - e_prev) + alpha * ud_prev) / (alpha + Ts)
        u = up + ui + ud
        ur = min(max(u, lo), hi)
        if u != ur:
            ui = ui_prev + (Ki * e + (ur - u) / Tt) * Ts            # eq. 2.57
            u = up + ui + ud                                       # eq. 2.58
        out.append(min(max(u, lo), hi))
        ui_prev, ud_prev, e_prev = ui, ud, e
    return np.array(out)


def test_back_calculation_matches_algorithm_1_with_eqs_2_54_to_2_57():
    g = PID13.parallel()
    law = BackCalculationPID(**g, Ts=TS, Tt=0.68, method="backward")
    rng = np.random.default_rng(11)
    e_seq = np.repeat(rng.normal(0, 1, 30), 10) + 0.1 * rng.normal(size=300)
    got = []
    for e in e_seq:
        u = law.compute(e)
        ua = min(max(u, -0.5), 0.8)
        law.correct(ua)
        got.append(ua)
    ref = _bc_eqs_2_53_2_58(g["Kp"], g["Ki"], g["Kd"], g["Tf"], 0.68, TS, e_seq, -0.5, 0.8)
    assert np.max(np.abs(np.array(got) - ref)) < 1e-12


def test_parallel_form_and_tustin_back_calculation_law_equal_the_series_pid():
    s = 1j * np.logspace(-2, 2, 50)
    g = PID13.parallel()
    par = g["Kp"] + g["Ki"] / s + g["Kd"] * s / (g["Tf"] * s + 1)
    assert np.max(np.abs(par - PID13(s))) < 1e-9 * np.max(np.abs(par))
    num, den = BackCalculationPID(**g, Ts=TS, Tt=1.0).polynomials()
    C = PID13.controller(TS)
    zi = np.exp(-1j * np.logspace(-2, 1.4, 40) * TS)
    mine = np.polyval(num[::-1], zi) / np.polyval(den[::-1], zi)
    assert np.max(np.abs(mine - C.freqresp(np.logspace(-2, 1.4, 40)))) < 1e-9


def test_default_tracking_time_is_astrom_hagglund():
    c = PID13.controller(TS, antiwindup="BC")
    assert c.law.Tt == pytest.approx(np.sqrt(PID13.Ti * PID13.Td))
    assert c.law.Tt == pytest.approx(0.68, abs=0.02)          # the value section 2.3.3 prints
    pi = dt.SeriesPID(1.0, 2.0, 0.0, 0.1)
    assert pi.controller(TS, antiwindup="BC").law.Tt == pytest.approx(2.0)
    assert pi.controller(TS, antiwindup="BC", Tt=0.7).law.Tt == 0.7


SCHEMES = ["IA", "BC", "ER", "RG"]


@settings(max_examples=25, deadline=None)
@given(T0=st.floats(0.4, 3.0), L=st.floats(0.2, 2.0), T=st.floats(0.3, 5.0), K=st.floats(0.3, 3.0),
       kind=st.sampled_from(["stable", "integrating"]))
def test_bumpless_every_scheme_leaves_an_unsaturated_response_unchanged(T0, L, T, K, kind):
    P = dt.fopdt(K, T, L) if kind == "stable" else dt.ipdt(K, L)
    try:
        pid = dt.pid_from_fsp(P, T0)
    except ValueError:
        return
    q = dt.step(-0.2, 15.0)
    base = dt.simulate(P, pid.controller(TS), 30.0, q=q, noise_var=1e-4, seed=1)
    big = dt.Limits(u=(-1e6, 1e6), du=(-1e6, 1e6))
    for aw in SCHEMES:
        res = dt.simulate(P, pid.controller(TS, antiwindup=aw, limits=big), 30.0, q=q, noise_var=1e-4, seed=1)
        assert np.max(np.abs(res.u - base.u)) < 1e-9 * max(1.0, np.max(np.abs(base.u)))
        assert not res.constrained.any()


@pytest.mark.parametrize("aw", SCHEMES)
def test_each_scheme_reduces_overshoot_and_respects_magnitude_and_rate_limits(aw):
    P = dt.fopdt(1.0, 2.0, 1.0)
    pid = dt.pid_from_fsp(P, 1.0)
    lim = dt.Limits(u=(-0.2, 1.15), du=(-0.05, 0.05))
    wound = dt.simulate(P, pid.controller(TS), 60.0, r=dt.step(1.0, 1.0), limits=lim)
    c = pid.controller(TS, antiwindup=aw, limits=lim)
    res = dt.simulate(P, c, 60.0, r=dt.step(1.0, 1.0))          # the actuator takes the controller's limits
    assert res.limits == lim
    assert not res.saturated.any()                               # the controller itself stays inside ...
    assert res.u.max() <= 1.15 + 1e-12 and res.u.min() >= -0.2 - 1e-12
    assert np.max(np.abs(np.diff(np.concatenate([[0.0], res.u])))) <= 0.05 + 1e-12
    assert res.constrained.any()                                 # ... and the limits did bind
    over_wound = wound.y.max() - 1.0
    assert over_wound > 0.1
    assert res.y.max() - 1.0 < 0.5 * over_wound
    assert abs(res.y[-1] - 1.0) < 0.02


def test_active_limit_codes_name_the_limit_that_set_the_control():
    P = dt.fopdt(1.0, 2.0, 1.0)
    lim = dt.Limits(u=(-0.2, 1.15), du=(-0.05, 0.05))
    r = dt.step(1.0, 1.0) + dt.step(-1.2, 30.0)
    res = dt.simulate(P, dt.pid_from_fsp(P, 1.0).controller(TS), 60.0, r=r, limits=lim)
    ua, up = res.u_applied, np.concatenate([[0.0], res.u_applied[:-1]])
    for code, expect in (("u_max", np.full_like(ua, 1.15)), ("u_min", np.full_like(ua, -0.2)),
                         ("du_max", up + 0.05), ("du_min", up - 0.05)):
        m = res.active == code
        assert m.any(), code
        assert np.allclose(ua[m], expect[m])
    assert set(res.active_fraction()) == {"u_max", "u_min", "du_max", "du_min"}
    free = res.active == ""
    assert np.allclose(res.u[free], ua[free])


@pytest.mark.parametrize("aw", ["IA", "ER", "RG"])
def test_fsp_primary_controller_with_antiwindup(aw):
    P = dt.fopdt(1.0, 2.0, 3.0)
    design = dt.fsp_tuning(P, 1.0)
    lim = dt.Limits(u=(-0.2, 1.1))
    wound = dt.simulate(P, design.controller(TS), 60.0, r=dt.step(1.0, 1.0), limits=lim)
    res = dt.simulate(P, design.controller(TS, antiwindup=aw), 60.0, r=dt.step(1.0, 1.0), limits=lim)
    assert res.y.max() - 1.0 < 0.5 * (wound.y.max() - 1.0)
    assert abs(res.y[-1] - 1.0) < 0.01
    free = dt.simulate(P, design.controller(TS, antiwindup=aw), 30.0, q=dt.step(0.1, 5.0))
    base = dt.simulate(P, design.controller(TS), 30.0, q=dt.step(0.1, 5.0))
    assert np.max(np.abs(free.u - base.u)) < 1e-12


def test_noise_study_of_fig_13_ranks_er_below_bc_below_ia():
    """Mean steady-state error over seeds, r = 0.9 near u_max = 1 with noise variance 0.05 (section 2.3.3)."""
    lim = dt.Limits(u=(0.0, 1.0))
    err = {}
    for aw in ("IA", "BC", "ER"):
        vals = []
        for seed in range(6):
            c = PID13.controller(TS, antiwindup=aw, **({"Tt": 0.68} if aw == "BC" else {}))
            res = dt.simulate(P13, c, 60.0, r=dt.step(0.9, 12.0), limits=lim, noise_var=0.05, seed=seed)
            m = res.t > 30
            vals.append(np.mean(res.r[m] - res.y[m]))
        err[aw] = np.mean(vals)
    assert err["ER"] < err["BC"] < err["IA"]
    assert err["ER"] == pytest.approx(0.13, abs=0.03)


def test_bad_input_is_refused_with_clear_messages():
    with pytest.raises(ValueError, match="BC"):
        dt.LinearController(([1.0, -0.5], [1.0, -1.0]), Ts=TS, antiwindup="BC")
    with pytest.raises(ValueError, match="b_c0"):
        dt.LinearController(([0.0, 1.0], [1.0, -1.0]), Ts=TS, antiwindup="ER")
    with pytest.raises(ValueError, match="antiwindup"):
        dt.LinearController(([1.0], [1.0]), Ts=TS, antiwindup="windup")
    with pytest.raises(ValueError, match="f_0"):
        dt.LinearController(([1.0, -0.5], [1.0, -1.0]), Ts=TS, F=([0.0, 1.0], [1.0]), antiwindup="RG")
    with pytest.raises(ValueError, match="output limits"):
        dt.LinearController(([1.0], [1.0]), Ts=TS, limits=dt.Limits(u=(0, 1)),
                            mapping=dt.ConstraintMapping(dt.ipdt(1, 1), 5, Ts=TS))
    with pytest.raises(TypeError, match="Limits"):
        dt.LinearController(([1.0], [1.0]), Ts=TS, limits=(0, 1))
    for bad in (-1.0, 0.5 * TS, None):
        with pytest.raises(ValueError, match="Tt"):
            BackCalculationPID(1.0, 1.0, 0.0, 0.0, TS, Tt=bad)
    with pytest.raises(ValueError, match="Tt"):
        PID13.controller(TS, antiwindup="BC", Tt=0.05)
    with pytest.raises(ValueError, match="mapping=N"):
        dt.SeriesPID(1.0, 1.0, 0.0, 0.1).controller(TS, limits=dt.Limits(y=(0, 1)), mapping=5)


@pytest.mark.parametrize("aw", ["ER", "RG"])
def test_er_and_rg_under_rate_limits_store_what_reproduces_the_applied_control(aw):
    """Algorithms 2-3 extended to increment limits: the stored e* (or r*) gives exactly u_r(k)."""
    b, a = PID_COEFFS
    r, y = _random_run(4)
    c = dt.LinearController((b, a), Ts=TS, antiwindup=aw)
    applied = _drive(c, r, y, -0.4, 0.5, du=(-0.05, 0.08))
    steps = np.diff(np.concatenate([[0.0], applied]))
    assert np.isclose(steps.max(), 0.08) and np.isclose(steps.min(), -0.05)   # the rate limits bind
    c.reset()
    stored = []
    up = 0.0
    for rk, yk in zip(r, y):
        u = c.compute(rk, yk)
        u = min(max(min(max(u, up - 0.05), up + 0.08), -0.4), 0.5)
        c.update(u)
        stored.append(c.path.law._e[0])
        up = u
    plain = AntiWindupLaw(b, a)
    replay = [plain.compute(e) for e in stored]
    assert np.max(np.abs(np.array(replay) - applied)) < 1e-9


def test_default_tracking_time_is_at_least_one_sample():
    # a short dead time gives sqrt(Ti Td) < Ts; the default must not then refuse to build the controller
    pid = dt.pid_from_fsp(dt.fopdt(1.0, 0.3125, 0.05), 0.5)
    assert np.sqrt(pid.Ti * pid.Td) < TS
    assert pid.controller(TS, antiwindup="BC").law.Tt == TS
