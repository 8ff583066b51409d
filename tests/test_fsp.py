"""The T0 design of the FSP (section 2.1.3): blocks, equivalent controller, delay margins."""

import control
import numpy as np
import pytest
from hypothesis import assume, given, settings, strategies as st

import deadtime as dt

from test_pid import assert_printed


def test_the_plant_kind_is_read_from_the_model():
    assert dt.first_order_model(dt.fopdt(2, 3, 1)) == dt.FirstOrderModel("stable", 2.0, 3.0, 1.0)
    assert dt.first_order_model("0.5*exp(-2*s)/s").kind == "integrating"
    m = dt.first_order_model(control.tf([2.0], [4.0, -1.0]))
    assert (m.kind, m.K, m.T, m.L) == ("unstable", 2.0, 4.0, 0.0)
    with pytest.raises(ValueError, match="first-order"):
        dt.first_order_model(dt.DelayedTF([1], [1, 1, 1], 1))


@pytest.mark.parametrize("plant", [dt.fopdt(2, 3, 1), dt.ipdt(0.5, 2), dt.ufopdt(1.5, 2, 0.5)])
@given(T0=st.floats(0.1, 5.0))
@settings(max_examples=25, deadline=None)
def test_primary_controller_places_the_delay_free_poles_at_minus_one_over_T0(plant, T0):
    d = dt.fsp_tuning(plant, T0)
    G = control.tf(plant.num, plant.den)
    C = d.K if np.isinf(d.tau_i) else control.tf([d.K * d.tau_i, d.K], [d.tau_i, 0])
    cl = control.feedback(C * G, 1)
    poles = np.sort_complex(control.minreal(cl, verbose=False).poles())
    assert np.allclose(poles, -1.0 / T0, atol=1e-5 * max(1, 1 / T0))


@pytest.mark.parametrize("plant", [dt.fopdt(1, 1, 1), dt.ufopdt(1, 1, 1), dt.fopdt(2, 0.5, 3)])
@given(T0=st.floats(0.2, 3.0))
@settings(max_examples=25, deadline=None)
def test_exact_beta_removes_the_model_pole_from_H_yq(plant, T0):
    """H_yq = P_n [1 - C P_n F_r/(1 + C G_n)] (eq. 3.7) has a finite value at s = p.

    (T0 = T is excluded: the delay-free closed-loop pole then sits on the model pole, and a
    first-order filter cannot remove the double pole.)
    """
    T = 1 / abs(plant.poles()[0])
    assume(abs(T0 - T) > 0.05 * T)
    d = dt.fsp_tuning(plant, T0)
    G = dt.DelayedTF(plant.num, plant.den, 0.0)
    p = plant.poles()[0]

    def bracket(s):
        C = d.primary(s)
        return 1 - C * plant(s) * d.robustness_filter(s) / (1 + C * G(s))

    h = 1e-5 * max(1, abs(p))
    # bracket(p) = 0, so P_n * bracket stays finite: it does not grow like 1/h as s -> p
    values = [plant(p + e) * bracket(p + e) for e in (h, h / 10, -h)]
    assert abs(values[0] - values[1]) < 1e-3 * max(1.0, abs(values[0]))
    assert abs(values[0] - values[2]) < 1e-3 * max(1.0, abs(values[0]))
    # and with the Padé beta instead (stable case) it does grow
    if plant.poles()[0] < 0 and abs(d.beta - dt.fsp_tuning(plant, T0, beta="pade").beta) > 1e-2:
        dp = dt.fsp_tuning(plant, T0, beta="pade")
        bp = lambda s: 1 - dp.primary(s) * plant(s) * dp.robustness_filter(s) / (1 + dp.primary(s) * G(s))  # noqa
        assert abs(plant(p + h / 10) * bp(p + h / 10)) > 5 * abs(plant(p + h) * bp(p + h))


def test_integrating_design_rejects_a_load_step_without_offset():
    """H_yq(0) = 0 needs beta = 2 T0 + L (the double zero of the bracket at s = 0)."""
    P = dt.ipdt(1.0, 1.0)
    d = dt.fsp_tuning(P, 0.5)
    assert d.beta == pytest.approx(2 * 0.5 + 1.0)
    s = 1e-5
    G = 1 / s
    C = d.primary(s)
    Hyq = P(s) * (1 - C * P(s) * d.robustness_filter(s) / (1 + C * G))
    assert abs(Hyq) < 1e-3


@pytest.mark.parametrize("plant, T0", [(dt.fopdt(1, 1, 1), 0.7), (dt.ipdt(2, 1), 0.5), (dt.ufopdt(1, 2, 1), 1.5)])
def test_equivalent_controller_is_eq_2_12(plant, T0):
    d = dt.fsp_tuning(plant, T0)
    w = np.logspace(-2, 2, 50)
    s = 1j * w
    G = dt.DelayedTF(plant.num, plant.den, 0.0)
    C, Fr = d.primary(s), d.robustness_filter(s)
    direct = C * Fr / (1 + C * G(s) * (1 - np.exp(-plant.delay * s) * Fr))
    assert d.freqresp(w) == pytest.approx(direct, rel=1e-9)


def test_printed_eq_2_14_agrees_and_eq_2_13_is_a_misprint():
    K, L, T0 = 1.0, 1.0, 0.6
    d = dt.fsp_tuning(dt.ipdt(K, L), T0)
    s = 1j * np.logspace(-2, 1, 30)
    Kc, b = d.K, d.beta
    eq_2_14 = Kc * (1 + b * s) * s / (s * (1 + s * T0) + Kc * K * (1 + s * T0 - np.exp(-L * s) * (1 + b * s)))
    assert d.equivalent(s) == pytest.approx(eq_2_14, rel=1e-10)
    # stable case: the printed eq. 2.13 has (1 + sT) and (1 + s tau_i) where F_r of eq. 2.9 gives (1 + s T0)
    T = 2.0
    d = dt.fsp_tuning(dt.fopdt(K, T, L), T0)
    Kc, ti, b = d.K, d.tau_i, d.beta
    printed = Kc * (1 + b * s) * (1 + s * T) / (s * ti * (1 + s * T)
                                                + Kc * K * (1 + s * ti - np.exp(-L * s) * (1 + b * s)))
    corrected = Kc * (1 + b * s) * (1 + s * T) / (s * ti * (1 + s * T0)
                                                  + Kc * K * (1 + s * T0 - np.exp(-L * s) * (1 + b * s)))
    assert d.equivalent(s) == pytest.approx(corrected, rel=1e-10)
    assert np.max(np.abs(d.equivalent(s) / printed - 1)) > 0.1


def test_pade_beta_is_the_pid_integral_time():
    for P in (dt.fopdt(1, 1, 0.5), dt.ipdt(1, 1)):
        for T0 in (0.3, 1.0, 2.0):
            assert dt.fsp_tuning(P, T0, beta="pade").beta == pytest.approx(dt.pid_from_fsp(P, T0).Ti)


@pytest.mark.parametrize("plant, T0, beta, printed", [
    (dt.fopdt(1, 1, 0.2), 0.15, "pade", "0.06"),
    (dt.fopdt(1, 1, 5.0), 3.0, "pade", "9.23"),
    (dt.fopdt(1, 1, 5.0), 1.0, "pade", "1.49"),
    (dt.ipdt(1, 1), 0.5, "exact", "0.142"),
    (dt.ufopdt(1, 1, 1), 2.0, "exact", "0.18"),
    (dt.ufopdt(1, 1, 1), 1.2, "exact", "0.12"),
])
def test_fsp_delay_margins_of_section_3_1_1(plant, T0, beta, printed):
    m = dt.margins(dt.fsp_tuning(plant, T0, beta=beta), plant)
    assert m.stable is True
    assert_printed(m.DM, printed)


def test_fsp_delay_margins_that_do_not_reproduce():
    """Printed 0.281 (SLD, T0 = 0.3) and 0.48 (IPDT, T0 = 1); see the errata page."""
    assert dt.margins(dt.fsp_tuning(dt.fopdt(1, 1, 0.2), 0.3, beta="pade"), dt.fopdt(1, 1, 0.2)).DM \
        == pytest.approx(0.2825, abs=5e-4)
    assert dt.margins(dt.fsp_tuning(dt.ipdt(1, 1), 1.0), dt.ipdt(1, 1)).DM == pytest.approx(0.4412, abs=5e-4)


def test_case_study_3_1_2_fsp_delay_margin_and_ms():
    model = dt.fopdt(1.0, 0.62, 2.7)
    d = dt.fsp_tuning(model, 2.0, beta="pade")
    m = dt.margins(d, model)
    assert_printed(m.DM, "5.66")


@pytest.mark.parametrize("plant, T0", [
    (dt.fopdt(1, 1, 1), 0.5), (dt.fopdt(1, 1, 5), 1.0), (dt.ipdt(1, 1), 1.0), (dt.ipdt(1, 1), 0.5),
    (dt.ufopdt(1, 1, 1), 1.2), (dt.ufopdt(1, 1, 1), 2.0), (dt.ufopdt(1, 2, 0.5), 1.0),
])
def test_unstable_pole_count_of_the_equivalent_controller_against_pade(plant, T0):
    """Fast designs have an unstable C_eq (the loop is still stable); count it with a 12th-order Padé."""
    d = dt.fsp_tuning(plant, T0)
    n, a, b = d._polys()
    pn, pd = control.pade(plant.delay, 12)
    Q = np.polyadd(np.polymul(a, pd), np.polymul(b, pn))
    r = np.roots(Q)
    r = r[np.abs(r) * plant.delay < 8]   # where the approximant is accurate
    if d.model.kind == "unstable":
        r = r[np.abs(r - 1 / d.model.T) > 1e-3]   # the root shared with the numerator
    assert d.unstable_pole_count() == int(np.sum(r.real > 1e-9))
    assert dt.margins(d, plant).stable is True


def test_rhp_zero_count_against_polynomial_roots():
    """Without delay the quasi-polynomial is a polynomial: count its roots directly."""
    from deadtime.fsp import _rhp_zero_count

    rng = np.random.default_rng(3)
    for _ in range(30):
        roots = rng.normal(size=4) + 1j * np.r_[rng.normal(size=2), 0, 0]
        roots = np.r_[roots[:2], roots[:2].conj()] if rng.random() < 0.5 else roots.real
        a = np.real(np.poly(roots))
        b = np.zeros(1)
        n_true = int(np.sum(np.real(roots) > 0))
        assert _rhp_zero_count(lambda s: np.polyval(a, s), a, b, scale=1.0) == n_true


@pytest.mark.parametrize("kwargs, match", [
    ({"T0": 0.0}, "T0"),
    ({"T0": 1.0, "beta": "fast"}, "beta"),
    ({"T0": 1.0, "beta": float("inf")}, "beta"),
    ({"T0": 1.0, "Tr": 1.0}, "Tr"),
])
def test_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        dt.fsp_tuning(dt.fopdt(1, 1, 1), **kwargs)


def test_unstable_model_needs_the_exact_filter():
    with pytest.raises(ValueError, match="exact"):
        dt.fsp_tuning(dt.ufopdt(1, 1, 0.5), 1.0, beta="pade")


@pytest.mark.parametrize("plant, T0, match", [
    ("exp(-s)/(s+1)", 1e300, "T0 = 1e\\+300"),
    ("exp(-0.5*s)/(s-1)", 1e200, "T0 within a few orders"),
    ("exp(-800*s)/(s-1)", 1.0, "beyond floating point"),
])
def test_tuning_rules_refuse_numbers_that_overflow(plant, T0, match):
    with pytest.raises(ValueError, match=match):
        dt.fsp_tuning(plant, T0)
    if "800" not in plant:
        with pytest.raises(ValueError, match=match):
            dt.pid_from_fsp(plant, T0)


@pytest.mark.parametrize("alpha_L", [0.5, 1.5, 1.6, 4.0, 7.8, 7.9, 30.0, 1e6])
def test_rhp_zero_count_of_a_retarded_equation_in_closed_form(alpha_L):
    """``s + alpha e^{-Ls}``: a pair of roots crosses into Re s > 0 each time ``alpha L`` passes pi/2 + 2 pi k."""
    from deadtime.fsp import _rhp_zero_count

    L, alpha = 2.0, alpha_L / 2.0
    a, b = np.array([1.0, 0.0]), np.array([alpha])
    n_true = 2 * int(np.sum(np.pi / 2 + 2 * np.pi * np.arange(10 ** 6) < alpha_L))
    count = _rhp_zero_count(lambda s: s + alpha * np.exp(-L * s), a, b, scale=alpha, delay=L)
    assert count == n_true
    with pytest.raises(TypeError, match="delay"):
        _rhp_zero_count(lambda s: s + alpha * np.exp(-L * s), a, b, scale=alpha)


def _dense_unwrap_count(d):
    """RHP poles of C_eq by brute force: unwrap arg Q(jw) on a linear grid of 0.05 rad of e^{-jwL} per step.

    The grid runs to 30 times the last frequency where |b| > |a| (found on a coarse log scan); beyond it
    the phase of Q follows that of a(jw) to within |b/a| < 1/30 rad. The zero at s = 1/T that C_eq's
    numerator shares is removed, as unstable_pole_count does.
    """
    n, a, b = d._polys()
    L = d.model.L
    ws = np.logspace(-3, 8, 2201)
    big = np.flatnonzero(np.abs(np.polyval(b, 1j * ws)) > np.abs(np.polyval(a, 1j * ws)))
    w_top = 30 * ws[big[-1] + 1]
    w = np.concatenate([np.logspace(-9, -2, 5000)[:-1], np.arange(0.01, w_top, 0.05 / L)])
    Q = np.polyval(a, 1j * w) + np.polyval(b, 1j * w) * np.exp(-1j * L * w)
    ph = np.unwrap(np.angle(Q))
    q = lambda w0: abs(np.polyval(a, 1j * w0) + np.polyval(b, 1j * w0) * np.exp(-1j * L * w0))  # noqa: E731
    k = int(round(np.log10(q(1e-8) / q(1e-9))))
    deg = a.size - 1
    end = (deg - k) * np.pi / 2 + np.angle(a[0])
    tail = (end - (ph[-1] - k * np.pi / 2) + np.pi) % (2 * np.pi) - np.pi
    n_r = ((deg - k) - 2 * (ph[-1] - ph[0] + tail) / np.pi) / 2
    assert abs(n_r - round(n_r)) < 0.05
    return int(round(n_r)) - (1 if d.model.kind == "unstable" else 0)


@pytest.mark.parametrize("ratio, t0", [(3.0, 0.3), (4.0, 1.0), (5.0, 1.0), (6.0, 1.0)])
def test_unstable_pole_count_at_long_dead_times_against_a_dense_unwrap(ratio, t0):
    """Unstable FOPDT, L/tau up to 6: C_eq has hundreds of RHP poles (the old log-grid count lost turns)."""
    d = dt.fsp_tuning(dt.ufopdt(1.0, 1.0, ratio), t0 * ratio)
    assert d.unstable_pole_count() == _dense_unwrap_count(d)


@pytest.mark.parametrize("ratio, t0", [(10.0, 1.0), (20.0, 0.3), (20.0, 1.0), (20.0, 3.0)])
def test_unstable_pole_count_where_no_grid_can_reach(ratio, t0):
    """L/tau = 20: |b| > |a| up to w L ~ 1e10, so C_eq has ~3e9 RHP poles (it used to raise RuntimeError).

    Where |b(jw)| > |a(jw)| the zeros of a + b e^{-Ls} form a chain in Re s > 0 with imaginary parts
    2 pi / L apart, so their number is w_c L / pi up to a few, w_c the last frequency where |a| = |b|
    (found here by brentq on a log scan).
    """
    from scipy.optimize import brentq

    d = dt.fsp_tuning(dt.ufopdt(1.0, 1.0, ratio), t0 * ratio)
    n, a, b = d._polys()
    f = lambda w: np.log(abs(np.polyval(a, 1j * w))) - np.log(abs(np.polyval(b, 1j * w)))  # noqa: E731
    ws = np.logspace(-3, 12, 1501)
    v = np.array([f(w) for w in ws])
    i = np.flatnonzero(np.sign(v[:-1]) != np.sign(v[1:]))[-1]
    w_c = brentq(f, ws[i], ws[i + 1], rtol=1e-15)
    count = d.unstable_pole_count()
    assert count > 1e4
    assert abs(count - w_c * ratio / np.pi) <= 2
