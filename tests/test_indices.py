"""J, Ms, DM, PM, RI against closed forms and brute force."""

import warnings

import control
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import deadtime as dt
from deadtime.indices import nyquist_stable_batch


# ------------------------------------------------------------------ margins
@given(st.floats(1.2, 8.0), st.floats(0.3, 5.0), st.floats(0.05, 2.0))
@settings(max_examples=40, deadline=None)
def test_p_control_of_fopdt_closed_form(Kc, tau, L):
    m = dt.margins(Kc, dt.fopdt(1.0, tau, L))
    wc = np.sqrt(Kc**2 - 1) / tau
    pm_unwrapped = 180 - np.degrees(wc * L + np.arctan(tau * wc))
    pm = (pm_unwrapped + 180) % 360 - 180
    assert m.wc == pytest.approx(wc, rel=1e-8)
    assert m.PM == pytest.approx(pm, abs=1e-6)
    # one crossover, phase falling with w: stable exactly when the unwrapped margin is > 0;
    # an unstable loop has DM = 0
    stable = pm_unwrapped > 0
    assert m.DM == pytest.approx(np.radians(pm_unwrapped) / wc if stable else 0.0, rel=1e-6, abs=1e-9)
    assert m.stable == stable
    assert len(m.crossovers) == 1


@given(st.floats(0.2, 3.0), st.floats(0.5, 10.0), st.floats(0.5, 2.0), st.floats(0.05, 2.0))
@settings(max_examples=40, deadline=None)
def test_pi_control_of_ipdt_closed_form(Kp, Ti, K, L):
    C = control.tf([Kp * Ti, Kp], [Ti, 0.0])
    m = dt.margins(C, dt.ipdt(K, L))
    g = Kp * K
    x = (g**2 * Ti**2 + np.sqrt(g**4 * Ti**4 + 4 * Ti**2 * g**2)) / (2 * Ti**2)  # wc^2
    wc = np.sqrt(x)
    pm_unwrapped = np.degrees(np.arctan(Ti * wc) - wc * L)
    pm = (pm_unwrapped + 180) % 360 - 180
    assert m.wc == pytest.approx(wc, rel=1e-8)
    assert m.PM == pytest.approx(pm, abs=1e-6)
    stable = pm_unwrapped > 0
    assert m.DM == pytest.approx(np.radians(pm_unwrapped) / wc if stable else 0.0, rel=1e-6, abs=1e-9)


def test_several_gain_crossovers():
    # a lightly damped resonance lifts |L| above 1 on a band: two crossovers
    z, wn, K, L = 0.05, 1.0, 0.8, 0.1
    P = dt.DelayedTF([wn**2], [1, 2 * z * wn, wn**2], L)
    m = dt.margins(K, P)
    xs = np.sort(np.sqrt(np.roots([1, 4 * z * z - 2, 1 - K * K]).real))
    assert [wc for wc, _ in m.crossovers] == pytest.approx(list(xs * wn), rel=1e-8)
    pms = []
    for x in xs:
        ph = -np.degrees(np.arctan2(2 * z * x, 1 - x * x)) - np.degrees(x * wn * L)
        pms.append((ph + 360) % 360 - 180)
    assert [pm for _, pm in m.crossovers] == pytest.approx(pms, abs=1e-6)
    dms = [np.radians(pm % 360) / (x * wn) for pm, x in zip(pms, xs)]
    assert m.DM == pytest.approx(min(dms), rel=1e-6)


def test_negative_phase_margin_at_a_stable_crossover_counts_from_360():
    """A stable loop with three crossovers, one with PM < 0 (FSP, T0 = 0.5, IPDT).

    Brute force: the smallest extra delay dL that puts 1 + L e^{-jw dL} through zero.
    """
    P = dt.ipdt(1.0, 1.0)
    d = dt.fsp_tuning(P, 0.5)
    m = dt.margins(d, P)
    assert m.stable is True
    assert min(pm for _, pm in m.crossovers) < 0
    w = np.linspace(0.01, 40, 400_001)
    Lw = d.freqresp(w) * P.freqresp(w)
    near = np.abs(np.abs(Lw) - 1) < 2e-3
    lag = (np.angle(Lw[near]) + np.pi) % (2 * np.pi)   # extra phase lag to reach -180 degrees
    assert m.DM == pytest.approx(np.min(lag / w[near]), rel=2e-3)
    # and a delay just above DM destabilises the loop, just below does not
    for f, expect in ((0.98, True), (1.02, False)):
        Pd = dt.DelayedTF(P.num, P.den, P.delay + f * m.DM)
        assert dt.margins(d, Pd).stable is expect


def test_ms_against_brute_force():
    C = control.tf([2.0, 1.0], [1.0, 0.0])
    P = dt.fopdt(1.0, 1.5, 0.6)
    m = dt.margins(C, P)
    w = np.linspace(1e-3, 20, 2_000_001)
    S = 1 / np.abs(1 + C(1j * w) * P.freqresp(w))
    assert m.Ms == pytest.approx(S.max(), rel=1e-7)
    assert m.w_Ms == pytest.approx(w[np.argmax(S)], rel=1e-4)


def test_discrete_loop_agrees_with_python_control():
    Ts = 0.1
    P = dt.fopdt(1.0, 2.0, 0.7)
    Cd = control.sample_system(control.tf([2.4, 1.2], [2.0, 0.0]), Ts, method="tustin")
    m = dt.margins(Cd, P)
    gm, pm, _, wpc, wc, _ = control.stability_margins(Cd * dt.c2d(P, Ts).to_tf(), returnall=False)
    assert m.PM == pytest.approx(pm, abs=1e-5)
    assert m.wc == pytest.approx(wc, rel=1e-6)
    assert m.GM == pytest.approx(gm, rel=1e-6)
    assert m.wpc == pytest.approx(wpc, rel=1e-6)
    # the LinearController gives the same loop as the TF it wraps
    m2 = dt.margins(dt.LinearController(Cd), P)
    assert m2.PM == pytest.approx(m.PM, abs=1e-9) and m2.Ms == pytest.approx(m.Ms, rel=1e-9)


def test_gain_margin_of_p_control_with_delay():
    # K e^{-Ls}: phase crossover at w = pi/L, GM = 1/K
    m = dt.margins(0.5, dt.DelayedTF([1.0], [1.0], 1.0), w=np.logspace(-2, 1.2, 5000))
    assert m.GM == pytest.approx(2.0, rel=1e-9)
    assert m.wpc == pytest.approx(np.pi, rel=1e-9)


def test_objects_with_freqresp():
    class Gain:
        def freqresp(self, w):
            return np.full(np.shape(w), 3.0, dtype=complex)

    a = dt.margins(Gain(), dt.fopdt(1, 2, 0.5))
    b = dt.margins(3.0, dt.fopdt(1, 2, 0.5))
    assert a.DM == pytest.approx(b.DM) and a.Ms == pytest.approx(b.Ms)


def test_margins_bad_input():
    with pytest.raises(TypeError, match="freqresp"):
        dt.margins("abc", dt.fopdt(1, 1, 1))
    with pytest.raises(ValueError, match="w must"):
        dt.margins(1.0, dt.fopdt(1, 1, 1), w=[1.0, -1.0, 2.0])


# ----------------------------------------------------------------- RI, dP
def test_robustness_index_is_inverse_complementary_sensitivity():
    C = control.tf([1.0, 0.5], [1.0, 0.0])
    P = dt.fopdt(1, 1, 1)
    w = np.logspace(-2, 1, 50)
    Lw = C(1j * w) * P.freqresp(w)
    np.testing.assert_allclose(dt.robustness_index(C, P, w), 1 / np.abs(Lw / (1 + Lw)), rtol=1e-12)


def test_uncertainty_bound_special_cases():
    P = dt.fopdt(2.0, 3.0, 4.0)
    w = np.logspace(-3, 0, 40)
    np.testing.assert_allclose(dt.uncertainty_bound(P, w, gain=0.1), 0.1, rtol=1e-12)
    # delay only: max over |dL| <= 0.05*4 of |e^{-jw dL} - 1| = 2 sin(w dLmax / 2) while w dLmax <= pi
    np.testing.assert_allclose(dt.uncertainty_bound(P, w, delay=0.05), 2 * np.sin(w * 0.2 / 2), rtol=1e-12)
    # time constant only: |(3js+1)/(3(1+e)js+1) - 1| is largest at the interval ends
    tau_b = dt.uncertainty_bound(P, w, tau=0.1)
    ends = [np.abs((3j * w + 1) / (3 * f * 1j * w + 1) - 1) for f in (0.9, 1.1)]
    np.testing.assert_allclose(tau_b, np.maximum(*ends), rtol=1e-9)
    with pytest.raises(ValueError, match="gain"):
        dt.uncertainty_bound(P, w, gain=-0.1)


def test_plot_robustness_returns_axes():
    import matplotlib

    matplotlib.use("Agg")
    P = dt.fopdt(1, 1, 1)
    w = np.logspace(-2, 1, 30)
    ax = dt.plot_robustness([0.5, 1.0], P, w=w, dP=dt.uncertainty_bound(P, w, delay=0.1), labels=["a", "b"])
    assert len(ax.lines) == 3


# ----------------------------------------------------------------------- J
def test_performance_index_closed_form():
    t = np.linspace(0, 100, 1001)
    r = np.where(t >= 1, 1.0, 0.0)
    y = np.zeros_like(t)
    J = dt.performance_index(t=t, r=r, y=y, t_r=1.0, t_p=50.0, L=2.0)
    assert J == pytest.approx(0.5 * ((50 - 3) + (100 - 54)), rel=1e-12)


def test_performance_index_of_a_simulation():
    # with an ideal tracker y = r(t - L) the reference part is zero
    t = np.arange(0, 60.01, 0.01)
    r = np.ones_like(t)
    # the disturbance at t_p = 30 shows at t_p + L = 32; J counts it from t_p + 2L = 34
    y = np.where(t >= 2.0, 1.0, 0.0) + np.where(t >= 32, 0.2 * np.exp(-(t - 32)), 0.0)
    J = dt.performance_index(t=t, r=r, y=y, t_r=0.0, t_p=30.0, L=2.0)
    assert J == pytest.approx(0.5 * 0.2 * (np.exp(-2) - np.exp(-28)), rel=1e-4)


def test_performance_index_checks():
    t = np.linspace(0, 10, 101)
    with pytest.raises(ValueError, match="before t_p"):
        dt.performance_index(t=t, r=t, y=t, t_r=0, t_p=9, L=1)
    with pytest.raises(TypeError):
        dt.performance_index(t_r=0, t_p=1, L=0)


# ------------------------------------------------------ Nyquist stability
def test_stability_limits_in_closed_form():
    # P control of e^{-s}/(s+1): critical gain sqrt(1 + w^2) where atan(w) + w = pi (w = 2.0288)
    assert dt.margins(2.25, dt.fopdt(1, 1, 1)).stable is True
    assert dt.margins(2.28, dt.fopdt(1, 1, 1)).stable is False
    # P control of K e^{-Ls}/s: stable iff K L < pi/2
    assert dt.margins(1.55, dt.ipdt(1, 1)).stable is True
    assert dt.margins(1.59, dt.ipdt(1, 1)).stable is False
    # P control of e^{-0.4s}/(s-1): needs K > 1, and K below sqrt(1+w^2) where atan(w) = 0.4 w
    assert dt.margins(0.95, dt.ufopdt(1, 1, 0.4)).stable is False
    assert dt.margins(2.0, dt.ufopdt(1, 1, 0.4)).stable is True
    assert dt.margins(3.5, dt.ufopdt(1, 1, 0.4)).stable is False


def _pade_closed_loop_max_real(C, P, order=12):
    nd, dd = control.pade(P.delay, order)
    Lr = C * control.tf(P.num, P.den) * control.tf(nd, dd)
    return np.max(control.poles(control.feedback(Lr, 1)).real)


@given(st.floats(0.1, 6.0), st.floats(0.3, 6.0), st.floats(0.3, 4.0), st.floats(0.1, 2.0),
       st.sampled_from(["stable", "integrating", "unstable"]))
@settings(max_examples=60, deadline=None)
def test_stability_agrees_with_pade_closed_loop_poles(Kp, Ti, tau, L, kind):
    from hypothesis import assume

    P = {"stable": dt.fopdt(1.0, tau, L), "integrating": dt.ipdt(1.0 / tau, L),
         "unstable": dt.ufopdt(1.0, tau, min(L, 0.5 * tau))}[kind]
    C = control.tf([Kp * Ti, Kp], [Ti, 0.0])
    worst = _pade_closed_loop_max_real(C, P)
    assume(abs(worst) > 0.02)  # keep away from the stability boundary, where Pade is not decisive
    assert dt.margins(C, P).stable == (worst < 0)


def test_uncertainty_bound_against_brute_force():
    P = dt.fopdt(1.5, 2.0, 3.0)
    w = np.logspace(-2, 1.5, 60)
    bound = dt.uncertainty_bound(P, w, gain=0.1, tau=0.2, delay=0.3, n_grid=21)
    brute = np.zeros_like(w)
    dl = np.linspace(-0.9, 0.9, 2001)[:, None]
    for k in np.linspace(-0.1, 0.1, 9):
        for f in np.linspace(0.8, 1.2, 21):
            Pr = (1 + k) * 1.5 / (2.0 * f * 1j * w + 1) * np.exp(-1j * w * (3.0 + dl))
            brute = np.maximum(brute, np.max(np.abs(Pr / P.freqresp(w) - 1), axis=0))
    assert np.all(bound >= brute - 1e-12)          # never below the sampled truth
    np.testing.assert_allclose(bound, brute, rtol=2e-3)  # and no looser than the sampling of dl
    # at high frequency the dead-time error alone reaches 1 + |ratio|
    assert bound[-1] == pytest.approx(1 + 1.1 * abs((2j * w[-1] + 1) / (1.6j * w[-1] + 1)), rel=1e-9)


@given(st.floats(0.1, 6.0), st.floats(0.3, 6.0), st.floats(0.3, 4.0), st.floats(0.0, 2.0),
       st.sampled_from(["stable", "integrating", "unstable"]), st.sampled_from([0.05, 0.1, 0.2]))
@settings(max_examples=60, deadline=None)
def test_discrete_stability_agrees_with_closed_loop_poles(Kp, Ti, tau, L, kind, Ts):
    # sampled loop: exact, the delay is z^-d, so the closed-loop poles decide
    from hypothesis import assume

    P = {"stable": dt.fopdt(1.0, tau, L), "integrating": dt.ipdt(1.0 / tau, L),
         "unstable": dt.ufopdt(1.0, tau, min(L, 0.5 * tau))}[kind]
    Cd = control.sample_system(control.tf([Kp * Ti, Kp], [Ti, 0.0]), Ts, method="tustin")
    poles = control.poles(control.feedback(Cd * dt.c2d(P, Ts).to_tf(), 1))
    worst = np.max(np.abs(poles))
    assume(abs(worst - 1) > 1e-3)
    assert dt.margins(Cd, P).stable == (worst < 1)


def test_sampled_loop_delay_margin_against_simulation():
    """Fast GPC on e^{-s}/s at Ts = 0.1 s: crossovers up to the Nyquist frequency.

    PM/wc gives 0.067 s; the exact sampled-loop margin is 0.0833 s: a plant with 2 % less extra
    dead time settles, one with 2 % more diverges.
    """
    P, Ts = dt.ipdt(1.0, 1.0), 0.1
    g = dt.GPC(dt.c2d(P, Ts), N=9, Nu=1, lam=5.0)
    estimate = dt.margins(g, P, exact_dm=False).DM
    m = dt.margins(g, P)
    assert estimate == pytest.approx(0.0672, abs=2e-4)
    assert m.DM == pytest.approx(0.0833, abs=3e-4)
    tails = []
    for f in (0.98, 1.02):
        res = dt.simulate(dt.ipdt(1.0, 1.0 + f * m.DM), g, 300.0, r=dt.step(1.0, 1.0))
        tails.append(np.max(np.abs(res.y[-300:] - 1.0)))
    assert tails[0] < 1e-3 < 0.1 < tails[1]


def test_sampled_margin_equals_the_estimate_for_a_slow_loop():
    P = dt.fopdt(1.0, 1.0, 1.0)
    ctrl = dt.LinearController.from_continuous(control.tf([0.5, 0.5], [1, 0]), 0.05)
    a, b = dt.margins(ctrl, P), dt.margins(ctrl, P, exact_dm=False)
    assert a.DM == pytest.approx(b.DM, rel=2e-3)


def test_per_sample_J_reproduces_the_scale_of_case_study_3_1_2():
    """The thesis's J = 21.1 (PID) and 20.2 (FSP) match half the per-sample sum at Ts = 0.1 s.

    Noise realisations differ, so the mean over five seeds is compared with a 10 % tolerance.
    """
    P = dt.DelayedTF([1.0], [1.0, 0.8, 1.0], 2.0)
    Pm = dt.fopdt(1.0, 0.62, 2.7)
    Ts = 0.1
    ctrls = {"PID": dt.pid_from_fsp(Pm, 2.0).controller(Ts), "FSP": dt.fsp_tuning(Pm, 2.0, beta="pade").controller(Ts)}
    for (name, c), printed in zip(ctrls.items(), (21.1, 20.2)):
        Js = []
        for seed in range(5):
            res = dt.simulate(P, c, 100.0, r=dt.step(1.0, 1.0), q=dt.step(-0.2, 50.0), noise_var=0.02, seed=seed)
            J = res.performance_index(t_r=1.0, t_p=50.0, L=2.7, per_sample=True)
            assert J == pytest.approx(res.performance_index(t_r=1.0, t_p=50.0, L=2.7) / Ts)
            Js.append(J)
        assert np.mean(Js) == pytest.approx(printed, rel=0.1), name


def test_sampled_stability_is_exact_near_slow_poles():
    """The fast FSP of eq. 3.17 sampled at 10 ms has closed-loop poles within 1e-7 of z = 1.

    The Nyquist count was inconclusive there; the characteristic polynomial's winding, refined
    near the circle, says stable, and so does a long simulation.
    """
    P = dt.DelayedTF([1.0], [1.0, 0.8, 1.0], 2.0)
    C = control.tf(75.13 * np.array([1.0, 2.03, 1.96]), [1.0, 26.96, 0.0])
    Fr = control.tf(np.array([0.2, 0.2 * 11.16]) / (0.2 * 11.16 / 2.23), [1.0, 2.23])
    fsp = dt.FilteredSmithPredictor(dt.c2d(P, 0.01), C, Fr, Ts=0.01)
    assert dt.margins(fsp, P, exact_dm=False).stable is True
    res = dt.simulate(P, fsp, 40.0, r=dt.step(1.0, 1.0))
    assert abs(res.y[-1] - 1.0) < 1e-6


def test_ideal_fsp_delay_margin_against_simulation():
    """K = 20 FSP on e^{-s}/s at Ts = 5 ms: DM = 2.27 ms; 2.0 ms extra settles, 2.6 ms diverges."""
    P = dt.ipdt(1.0, 1.0)
    fsp = dt.fsp_tuning(P, 0.05).controller(0.005)
    m = dt.margins(fsp, P)
    assert m.DM == pytest.approx(2.27e-3, abs=5e-5)
    tails = [np.max(np.abs(dt.simulate(dt.ipdt(1.0, 1.0 + dL), fsp, 40.0, r=1.0).y[-2000:] - 1.0))
             for dL in (0.0020, 0.0026)]
    assert tails[0] < 1e-3 and tails[1] > 1.0


# ------------------------------------------- loops that do not roll off, and no loop at all
@pytest.mark.parametrize("k, plant, stable", [
    (2.0, "exp(-s)", False),                   # |L| = 2 at every frequency: infinitely many unstable poles
    (2.0, "(s+2)/(s+1)*exp(-s)", False),       # |L(j inf)| = 2 > 1 (neutral type)
    (1.0, "exp(-s)", False),                   # |L(j inf)| = 1: poles on the imaginary axis
    (0.5, "exp(-s)", True),                    # small gain
    (-0.9, "exp(-s)", True),
    (0.5, "(s+2)/(s+1)*exp(-s)", True),
    (0.9, "(s+2)/(s+1)*exp(-s)", False),       # |L(j inf)| < 1 but the crossover is unstable
])
def test_stability_of_biproper_loops_with_a_dead_time(k, plant, stable):
    m = dt.margins(k, plant)
    assert m.stable is stable
    if not stable:
        assert m.DM == 0.0
    # the same verdict from the sampled loop in simulation: bounded or growing
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", dt.SimulationDiverged)
        res = dt.simulate(plant, dt.LinearController(([k], [1.0]), Ts=0.01), 150.0)
    tail = np.abs(res.y[-3000:])
    grows = bool(res.diverged_at is not None or np.nanmax(tail) > 10 * np.nanmax(np.abs(res.y[:3000])) + 1.0)
    if k != 1.0:                                  # (on the boundary the sampled loop may go either way)
        assert grows is (not stable)


@pytest.mark.parametrize("plant, stable", [("exp(-s)/(s+1)", True), ("exp(-s)/s", False), ("1/(s-1)", False)])
def test_margins_of_a_zero_controller(plant, stable):
    m = dt.margins(0.0, plant)                     # no feedback: the closed loop is the plant
    assert m.stable is stable and m.Ms == 1.0 and m.crossovers == [] and np.isinf(m.GM)
    assert m.DM == (np.inf if stable else 0.0)


# ------------------------------------------------------- batch Nyquist count
def test_nyquist_stable_batch_against_margins_and_closed_form():
    """PI control of FOPDT and IPDT plants: the batch count equals margins' verdict and the Padé closed loop."""
    rng = np.random.default_rng(16)
    cases = []
    for _ in range(12):
        Kp, Ti, tau, L = rng.uniform(0.2, 3.0), rng.uniform(0.3, 4.0), rng.uniform(0.3, 3.0), rng.uniform(0.1, 2.0)
        plant = dt.fopdt(1.0, tau, L) if rng.random() < 0.5 else dt.ipdt(1.0, L)
        cases.append((control.tf([Kp * Ti, Kp], [Ti, 0.0]), plant))
    grids = [dt.indices._default_grid(C, P) for C, P in cases]
    funcs = [dt.indices._loop_function(C, P) for C, P in cases]
    n_int = [1 + int(P.den[-1] == 0) for _, P in cases]
    codes = nyquist_stable_batch(lambda k, w: funcs[int(k.flat[0])](w), grids, n_int, 0)
    assert codes.dtype == np.int8 and codes.shape == (12,)
    for code, (C, P) in zip(codes, cases):
        assert code == {True: 1, False: 0, None: -1}[dt.margins(C, P).stable]
        pn, pd = control.pade(P.delay, 10)
        loop = C * control.tf(P.num, P.den) * control.tf(pn, pd)
        poles = control.poles(control.feedback(loop, 1))
        assert code == int(np.all(poles.real < 0))
    assert {0, 1} <= set(codes.tolist())


def test_nyquist_stable_batch_bad_input():
    w = np.logspace(-2, 2, 50)
    loop = lambda k, w: 0.5 * np.exp(-1j * w) / (1j * w)  # noqa: E731
    with pytest.raises(ValueError, match="grids"):
        nyquist_stable_batch(loop, [w[:1]])
    with pytest.raises(ValueError, match="grids"):
        nyquist_stable_batch(loop, [np.r_[0.0, w]])
    with pytest.raises(ValueError, match="one per grid"):
        nyquist_stable_batch(loop, [w, w], integrators=[1, 1, 1])
    with pytest.raises(ValueError, match=">= 0"):
        nyquist_stable_batch(loop, [w], open_loop_unstable=-1)
    # a refinement that cannot converge within max_points is undetermined, not a verdict
    coarse = np.logspace(-2, 2, 10)
    assert nyquist_stable_batch(loop, [coarse], integrators=1).tolist() == [1]
    assert nyquist_stable_batch(loop, [coarse], integrators=1, max_points=80).tolist() == [-1]


# ------------------------------------- FSP of an unstable FOPDT with a long delay
@pytest.mark.parametrize("ratio, n_per_delay", [(4.0, 50), (6.0, 50)])
def test_fsp_of_an_unstable_process_with_a_long_dead_time_is_stable(ratio, n_per_delay):
    """L/tau = 4 and 6, T0 = L: margins used to say unstable (C_eq has hundreds of unstable poles).

    Independent checks: the sampled FSP's exact characteristic polynomial, and a long simulation of it
    (reference step, then a load step) that stays bounded and settles on the reference.
    """
    plant = dt.ufopdt(1.0, 1.0, ratio)
    d = dt.fsp_tuning(plant, ratio)
    m = dt.margins(d, plant)
    assert m.stable is True and 0 < m.DM < 0.01 * ratio
    Ts = ratio / n_per_delay
    ctrl = d.controller(Ts)
    assert dt.margins(ctrl, plant, exact_dm=False).stable is True
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = dt.simulate(plant, ctrl, 200 * ratio, r=dt.step(1.0, at=0.0), q=dt.step(-0.2, at=50 * ratio))
    assert np.all(np.isfinite(res.y)) and np.max(np.abs(res.y)) < 1e3
    assert abs(res.y[res.t < 50 * ratio][-1] - 1.0) < 1e-6
    assert np.max(np.abs(res.y[res.t > 160 * ratio] - 1.0)) < 1e-4


def test_fsp_with_billions_of_unstable_controller_poles_is_left_undetermined():
    """L/tau = 20: |L| stays near 1 up to w L ~ 1e10; margins no longer raises, and says it cannot tell."""
    plant = dt.ufopdt(1.0, 1.0, 20.0)
    d = dt.fsp_tuning(plant, 20.0)
    with pytest.warns(RuntimeWarning, match="too many turns"):
        m = dt.margins(d, plant)
    assert m.stable is None
    assert 0 < m.DM < 1e-8 and len(m.crossovers) > 1000


# ---------------------------------------------------- dense crossovers, w L > 300
def _dense_crossovers(C, plant, step=0.004):
    """Every gain crossover by brute force: sign changes of log|L| on a linear grid of ``step`` rad of w L."""
    L = plant.delay
    wl = np.logspace(-2, 7, 9001) / L
    top = 1.5 * wl[np.flatnonzero(np.abs(dt.loop_response(C, plant, wl)) >= 1)[-1]]
    w = np.concatenate([np.logspace(-7, -2, 3000)[:-1] / L, np.arange(0.01, top * L, step) / L])
    Lw = dt.loop_response(C, plant, w)
    lm = np.log(np.abs(Lw))
    i = np.flatnonzero(np.sign(lm[:-1]) != np.sign(lm[1:]))
    wc = 0.5 * (w[i] + w[i + 1])
    pm = (np.degrees(np.angle(Lw[i])) + 360.0) % 360.0 - 180.0
    return wc, np.radians(pm % 360.0) / wc


@pytest.mark.parametrize("ratio, t0", [(5.0, 1.0), (6.0, 1.0), (5.018276804993071, 4.652009031636505)])
def test_default_grid_finds_every_dense_crossover(ratio, t0):
    """The unstable class's FSP at L/tau ~ 5-6: hundreds of crossovers up to w L of several thousand.

    At L/tau = 5, T0/L = 1 the old default grid found 275 of 681 crossovers (DM 0.00468 s, where the
    loop was also reported unstable); the last point is a corner of the default unstable map.
    """
    plant = dt.ufopdt(1.0, 1.0, ratio)
    d = dt.fsp_tuning(plant, t0 * ratio)
    m = dt.margins(d, plant)
    wc, dms = _dense_crossovers(d, plant)
    assert len(m.crossovers) == wc.size
    found = np.array([c[0] for c in m.crossovers])
    np.testing.assert_allclose(found, wc, atol=0.004 / ratio)
    assert wc.max() * ratio > 300
    assert m.DM == pytest.approx(dms.min(), rel=1e-4)
    assert m.stable is True
