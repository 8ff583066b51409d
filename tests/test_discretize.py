"""c2d: exact ZOH with (fractional) dead time, against the thesis and analytic step responses."""

import warnings

import control
import numpy as np
import pytest
from hypothesis import assume, given, settings, strategies as st

import deadtime as dt


def test_ipdt_thesis_eq_3_30():
    # e^{-s}/s at Ts = 0.1  ->  0.1 z^-10 / (z - 1)   (eq. 3.30)
    G = dt.c2d(dt.ipdt(1.0, 1.0), 0.1)
    assert G.d == 10
    np.testing.assert_allclose(G.b, [0.1], rtol=1e-12)
    np.testing.assert_allclose(G.a, [1.0, -1.0], rtol=1e-12)
    tf = G.to_tf()
    assert tf.dt == 0.1
    np.testing.assert_allclose(tf.num[0][0], [0.1], rtol=1e-12)
    den = np.asarray(tf.den[0][0])
    assert den.size == 12 and den[0] == 1 and den[1] == -1 and not np.any(den[2:])


def test_shower_model_eq_3_35():
    # 18.7 e^{-8s}/(13.7 s + 1), Ts = 1: the thesis prints 1.316 z^-8/(z - 0.923).
    # The gain 1.316 reproduces; the pole is exp(-1/13.7) = 0.9296 (see the errata page).
    G = dt.c2d(dt.fopdt(18.7, 13.7, 8.0), 1.0)
    assert G.d == 8
    assert G.b[0] == pytest.approx(1.316, abs=5e-4)
    assert G.a[1] == pytest.approx(-np.exp(-1 / 13.7), rel=1e-12)
    assert G.dcgain() == pytest.approx(18.7, rel=1e-12)


def test_dc_motor_eq_5_53():
    # 2/(s^2 + 12 s + 24), Ts = 0.02  ->  0.00037 (z + 0.9231) / (z^2 - 1.778 z + 0.786)
    G = dt.c2d(dt.DelayedTF([2.0], [1.0, 12.0, 24.0]), 0.02)
    assert G.d == 0
    assert G.b[0] == pytest.approx(0.00037, abs=5e-6)
    assert G.b[1] / G.b[0] == pytest.approx(0.9231, abs=5e-5)
    np.testing.assert_allclose(G.a[1:], [-1.778, 0.786], atol=1e-3)


def test_matches_python_control_without_delay():
    P = dt.DelayedTF([1.0, 3.0], [2.0, 3.0, 1.0, 0.5])
    G = dt.c2d(P, 0.3)
    ref = control.c2d(P.to_tf(), 0.3, method="zoh")
    w = np.linspace(0.1, np.pi / 0.3 * 0.95, 7)
    np.testing.assert_allclose(G.freqresp(w), ref(np.exp(1j * w * 0.3)), rtol=1e-9)


def test_integer_delay_snapping():
    # 0.3 / 0.1 is 2.9999999999999996 in floating point: still 3 whole samples
    G = dt.c2d(dt.fopdt(1.0, 1.0, 0.3), 0.1)
    assert G.d == 3 and G.b.size == 1


def test_fractional_delay_adds_one_b_coefficient():
    G = dt.c2d(dt.fopdt(2.0, 3.0, 1.05), 0.1)
    assert G.d == 10 and G.b.size == 2
    # weights of u(k-11) and u(k-12): each sample's share of the delayed input
    a = np.exp(-0.1 / 3)
    np.testing.assert_allclose(G.b, [2 * (1 - np.exp(-0.05 / 3)), 2 * np.exp(-0.05 / 3) * (1 - np.exp(-0.05 / 3))],
                               rtol=1e-12)
    assert G.a[1] == pytest.approx(-a)


def test_biproper_needs_a_delay():
    with pytest.raises(ValueError, match="feedthrough"):
        dt.c2d(dt.DelayedTF([1.0, 1.0], [1.0, 2.0]), 0.1)
    G = dt.c2d(dt.DelayedTF([1.0, 1.0], [1.0, 2.0], 0.2), 0.1)  # delay of 2 whole samples
    assert G.d == 1 and G.b[0] == pytest.approx(1.0)


def test_discrete_model_roundtrip_through_control():
    G = dt.c2d(dt.fopdt(1.5, 2.0, 0.75), 0.2)
    H = dt.DiscreteModel.from_tf(G.to_tf())
    assert H.d == G.d
    np.testing.assert_allclose(H.b, G.b, rtol=1e-12)
    np.testing.assert_allclose(H.a, G.a, rtol=1e-12)


@pytest.mark.parametrize("Ts", [0, -1, float("nan"), "0.1"])
def test_bad_sampling_period(Ts):
    with pytest.raises(ValueError, match="Ts"):
        dt.c2d(dt.fopdt(1, 1, 1), Ts)


def test_bad_discrete_model():
    with pytest.raises(ValueError, match="d must be"):
        dt.DiscreteModel(b=[1.0], a=[1.0, -0.5], d=-1, Ts=0.1)


# ----------------------------------------------------- property: step response
def _analytic_step(K, zeros, poles, L, t):
    """Step response of K prod(s - z)/prod(s - p) e^{-Ls} by residues (distinct non-zero poles)."""
    zeros = np.asarray(zeros, dtype=complex)
    poles = np.asarray(poles, dtype=complex)
    G0 = K * np.prod(-zeros) / np.prod(-poles)
    tau = t - L
    y = np.full(t.shape, G0, dtype=complex)
    for i, p in enumerate(poles):
        others = np.delete(poles, i)
        R = K * np.prod(p - zeros) / (p * np.prod(p - others))
        y = y + R * np.exp(p * np.clip(tau, 0, None))
    y = np.where(tau >= 0, y, 0.0)
    return y.real


@st.composite
def factored_plants(draw):
    n_real = draw(st.integers(0, 2))  # order <= 4: beyond, the polynomial form itself loses digits
    n_pair = draw(st.integers(0 if n_real else 1, 1))
    poles = []
    for _ in range(n_real):
        p = draw(st.floats(-4.0, 1.0).filter(lambda v: abs(v) > 0.1))
        poles.append(p)
    for _ in range(n_pair):
        re = draw(st.floats(-2.0, -0.1))
        im = draw(st.floats(0.3, 3.0))
        poles += [complex(re, im), complex(re, -im)]
    poles = np.array(poles, dtype=complex)
    # keep poles well separated so that the residue formula is well conditioned
    gaps = np.abs(poles[:, None] - poles[None, :]) + np.eye(poles.size) * 10
    assume(np.min(gaps) >= 0.2)
    n_zeros = draw(st.integers(0, min(2, poles.size - 1)))
    zeros = [draw(st.floats(-5.0, 5.0).filter(lambda v: abs(v) > 0.05)) for _ in range(n_zeros)]
    # no (near) pole-zero cancellation: a cancelled unstable pole still grows from rounding errors
    assume(all(abs(z - p) > 0.2 for z in zeros for p in poles))
    K = draw(st.floats(0.2, 5.0)) * draw(st.sampled_from([-1.0, 1.0]))
    L = draw(st.floats(0.0, 6.0))
    # Ts >= 0.1: with many poles and a tiny Ts the poles z = e^(p Ts) crowd near 1 and the
    # polynomial form A(z^-1), B(z^-1) itself loses digits (the state space used by simulate
    # does not; test_simulate.py checks it down to Ts = 0.02)
    Ts = draw(st.floats(0.1, 1.0)) if draw(st.booleans()) or poles.size > 2 else draw(st.floats(0.02, 0.1))
    return K, np.array(zeros), poles, L, Ts


@given(factored_plants())
@settings(max_examples=150, deadline=None)
def test_step_response_matches_continuous_at_samples(case):
    K, zeros, poles, L, Ts = case
    num = K * np.real(np.poly(zeros)) if zeros.size else np.array([K])
    den = np.real(np.poly(poles))
    P = dt.DelayedTF(num, den, L)
    G = dt.c2d(P, Ts)
    # horizon: long enough to see the dynamics, short enough that unstable modes grow at most e^10
    # (the recursion of a high-order polynomial model loses digits as fast growing modes pile up;
    # the state-space simulation in test_simulate.py is checked over the same family without it)
    pmax = max(np.max(poles.real), 0.0)
    t_max = L + min(25.0, 10.0 / pmax if pmax > 0 else 25.0)
    n = int(t_max / Ts) + 1
    t = np.arange(n) * Ts
    y_c = _analytic_step(K, zeros, poles, L, t)
    y_d = G.step_response(n)
    np.testing.assert_allclose(y_d, y_c, rtol=1e-9, atol=1e-9 * max(1.0, np.max(np.abs(y_c))))


@given(st.floats(0.1, 5.0), st.floats(0.0, 4.0), st.floats(0.05, 1.0))
@settings(max_examples=60, deadline=None)
def test_ipdt_step_response_is_a_ramp(K, L, Ts):
    G = dt.c2d(dt.ipdt(K, L), Ts)
    n = 40
    t = np.arange(n) * Ts
    np.testing.assert_allclose(G.step_response(n), K * np.clip(t - L, 0, None), rtol=1e-9, atol=1e-9)


@given(st.floats(0.2, 3.0), st.floats(0.3, 5.0), st.floats(0.0, 5.0), st.floats(0.05, 1.0))
@settings(max_examples=60, deadline=None)
def test_static_gain_is_kept(K, tau, L, Ts):
    G = dt.c2d(dt.fopdt(K, tau, L), Ts)
    assert G.dcgain() == pytest.approx(K, rel=1e-9)
    assert G.d == int(np.floor(L / Ts + 1e-9))


def test_from_tf_accepts_a_sampling_period_of_one_second():
    # dt = 1.0 compares equal to True; it is a real sampling period (the shower of section 3.2.3 uses Ts = 1 s)
    m = dt.DiscreteModel.from_tf(control.tf([0.1], [1.0, -0.9], 1.0))
    assert m.Ts == 1.0 and m.d == 0 and m.b.tolist() == [0.1] and m.a.tolist() == [1.0, -0.9]
    with pytest.raises(ValueError, match="sampling period"):
        dt.DiscreteModel.from_tf(control.tf([0.1], [1.0, -0.9], True))


# ------------------------------------------------ the polynomial form's limits
@pytest.mark.parametrize("plant, Ts", [("1/(s+1)^8", 0.01), ("1/(s+1)^4", 0.001)])
def test_c2d_says_when_the_polynomial_form_cannot_hold_the_model(plant, Ts):
    with pytest.warns(dt.IllConditionedModel, match=r"off by .* at w ="):
        dt.c2d(plant, Ts)


@pytest.mark.parametrize("plant, Ts", [("exp(-s)/(s+1)", 0.001), ("exp(-1.05*s)/s", 0.005), ("1/(s+1)^8", 0.1),
                                       ("2/(s^2+12*s+24)", 0.02), ("exp(-0.5*s)/(s-1)", 0.05),
                                       ("(s+2)/(s+1)*exp(-s)", 0.01), ("1/(s^2+0.1*s+100)", 0.001)])
def test_well_conditioned_models_are_silent_and_right(plant, Ts):
    with warnings.catch_warnings():
        warnings.simplefilter("error", dt.IllConditionedModel)
        G = dt.c2d(plant, Ts)
    P = dt.parse_plant(plant)
    if np.isfinite(P.dcgain()):
        assert G.dcgain() == pytest.approx(P.dcgain(), rel=1e-6)     # the ZOH keeps the static gain (to the promised digits)
    else:
        assert np.isinf(G.dcgain())


def test_dcgain_of_a_slow_sampled_plant_is_finite():
    # A(1) = (1 - e^-0.001)^4 ~ 1e-12 is small but not zero: the static gain is 1 (to the form's accuracy)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", dt.IllConditionedModel)
        G = dt.c2d("1/(s+1)^4", 0.001)
    assert G.dcgain() == pytest.approx(1.0, rel=1e-2)


class _UnitStep(dt.DiscreteController):
    """u(k) = 1 at every sample: the open-loop step through simulate's state-space propagation."""

    def compute(self, r, y):
        return 1.0


@settings(max_examples=80, deadline=None)
@given(order=st.integers(1, 8), log_ts=st.floats(-3.0, 1.0), delay_samples=st.integers(0, 500),
       frac=st.floats(0.0, 0.99), tau=st.floats(0.2, 5.0), K=st.floats(0.1, 10.0))
def test_c2d_is_right_or_says_it_is_not(order, log_ts, delay_samples, frac, tau, K):
    # orders 1-8, Ts over four decades, dead times of 0-500 samples: the polynomial model either holds the
    # exact sampled step response (state space, independent of A and B) to 1e-6, or c2d warns
    Ts = 10.0 ** log_ts
    assume(tau / Ts < 1e4)                                  # at most 10^4 samples per time constant
    plant = dt.DelayedTF([K], np.poly([-1.0 / tau] * order) * tau ** order, (delay_samples + frac) * Ts)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", dt.IllConditionedModel)
        G = dt.c2d(plant, Ts)
    if any(issubclass(w.category, dt.IllConditionedModel) for w in caught):
        return
    n = G.d + 2 + int(min(20 * order * tau / Ts, 4000))
    t_end = (n - 1) * Ts
    exact = dt.simulate(plant, _UnitStep(Ts), t_end).y
    np.testing.assert_allclose(G.step_response(exact.size), exact, rtol=1e-6, atol=1e-6 * K)
