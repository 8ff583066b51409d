"""DelayedTF: construction, frequency response with the exact delay, python-control interop."""

import control
import numpy as np
import pytest

import deadtime as dt


def test_first_order_constructors():
    assert dt.fopdt(2.0, 4.0, 1.5) == dt.DelayedTF([2.0], [4.0, 1.0], 1.5)
    assert dt.ipdt(0.5, 2.0) == dt.DelayedTF([0.5], [1.0, 0.0], 2.0)
    assert dt.ufopdt(1.0, 2.0, 0.4) == dt.DelayedTF([1.0], [2.0, -1.0], 0.4)
    assert dt.fopdt(2.0, 4.0, 1.5).dcgain() == pytest.approx(2.0)
    assert dt.ipdt(1, 1).dcgain() == np.inf
    assert dt.ufopdt(1.0, 2.0, 0.4).dcgain() == pytest.approx(-1.0)


def test_frequency_response_has_the_exact_delay():
    P = dt.fopdt(1.0, 1.0, 2.0)
    w = np.array([0.1, 1.0, 10.0])
    expected = 1 / (1j * w + 1) * np.exp(-2j * w)
    np.testing.assert_allclose(P.freqresp(w), expected, rtol=1e-14)
    np.testing.assert_allclose(np.abs(P.freqresp(w)), np.abs(dt.fopdt(1, 1, 0).freqresp(w)), rtol=1e-14)


def test_python_control_round_trip_and_products():
    tf = control.tf([1.0, 2.0], [1.0, 3.0, 2.0])
    P = dt.DelayedTF.from_tf(tf, delay=0.7)
    assert P.delay == 0.7
    back = P.to_tf()
    np.testing.assert_allclose(back.num[0][0], [1.0, 2.0])
    np.testing.assert_allclose(back.den[0][0], [1.0, 3.0, 2.0])
    # Pade: the rational approximation matches the exact delay at low frequency
    w = np.array([0.05, 0.2])
    np.testing.assert_allclose(P.to_tf(pade=6)(1j * w), P.freqresp(w), rtol=1e-8)
    # products with python-control TFs and numbers keep the delay
    C = control.tf([1.0, 1.0], [1.0, 0.0])
    for prod in (P * C, C * P, 2.0 * P, P * np.float64(2.0)):
        assert isinstance(prod, dt.DelayedTF) and prod.delay == 0.7
    np.testing.assert_allclose((P * C).freqresp(w), P.freqresp(w) * C(1j * w), rtol=1e-12)
    with pytest.raises(ValueError, match="continuous"):
        dt.DelayedTF.from_tf(control.tf([1], [1, -0.5], 0.1))


@pytest.mark.parametrize(
    "num, den, delay, exc, match",
    [
        ([1, 0, 0], [1, 1], 0, ValueError, "improper"),
        ([0], [1, 1], 0, ValueError, "num is zero"),
        ([1], [0, 0], 0, ValueError, "den"),
        ([1], [1, 1], -1.0, ValueError, "delay"),
        ([1], [1, 1], float("nan"), ValueError, "delay"),
        ([1], [1, 1], "2", TypeError, "delay"),
        ([np.inf], [1, 1], 0, ValueError, "non-finite"),
        ([[1, 2]], [1, 1], 0, ValueError, "one-dimensional"),
        ("ab", [1, 1], 0, TypeError, "num"),
    ],
)
def test_bad_plants(num, den, delay, exc, match):
    with pytest.raises(exc, match=match):
        dt.DelayedTF(num, den, delay)


@pytest.mark.parametrize("fn, args, match", [(dt.fopdt, (1, 0, 1), "tau"), (dt.fopdt, (0, 1, 1), "K"),
                                              (dt.ufopdt, (1, -2, 1), "tau"), (dt.ipdt, (1, -1), "delay")])
def test_bad_first_order_parameters(fn, args, match):
    with pytest.raises(ValueError, match=match):
        fn(*args)


def test_as_delayed_tf_accepts_strings_and_rejects_others():
    assert dt.plants.as_delayed_tf("exp(-2*s)/(s+1)") == dt.fopdt(1, 1, 2)
    with pytest.raises(TypeError, match="DelayedTF"):
        dt.plants.as_delayed_tf([1, 2])
