"""Tests for deadtime.polynomials (z^-1 polynomials, root cancellation, unit-circle counts) and deadtime.validation."""

import control
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from numpy.polynomial import polynomial as npoly

import deadtime as dt
from deadtime import polynomials as pz
from deadtime import validation as va


# ----------------------------------------------------------- unit-circle counts
def test_zero_count_in_unit_disc_against_polynomial_roots():
    rng = np.random.default_rng(0)
    for _ in range(40):
        roots = rng.uniform(0.3, 2.0, 5) * np.exp(1j * rng.uniform(0, np.pi, 5))
        roots = np.r_[roots, roots.conj(), 1.0]           # real polynomial with an integrator
        p = np.real(npoly.polyfromroots(roots))
        assert pz.count_zeros_in_unit_disc(p) == int(np.sum(np.abs(roots) < 1 - 1e-12))


def test_winding_counts_roots_very_close_to_the_circle():
    # a slow sampled pole: x = 1/0.99999 is just outside the disc, x = 0.99999 just inside
    for r, inside in ((0.99999, 1), (1 / 0.99999, 0)):
        assert pz.unit_circle_winding(np.real(npoly.polyfromroots([r, 0.5]))) == inside + 1


def test_root_on_the_circle_is_reported():
    with pytest.raises(ValueError, match="unit circle"):
        pz.count_zeros_in_unit_disc(np.real(npoly.polyfromroots([1.0, 0.5])), strip_unit_roots=False)


# ---------------------------------------------------------- root cancellation
@settings(max_examples=60, deadline=None)
@given(common=st.lists(st.floats(0.1, 3.0), min_size=1, max_size=2),
       zeros=st.lists(st.floats(-3.0, -0.1), max_size=2),
       poles=st.lists(st.floats(0.2, 4.0), min_size=1, max_size=3),
       gain=st.floats(0.5, 5.0))
def test_cancel_common_roots_removes_shared_factors_and_keeps_the_function(common, zeros, poles, gain):
    # distinct common roots (repeated roots are ill-conditioned: the routine leaves them alone on purpose)
    assume(all(abs(a - b) > 0.1 for i, a in enumerate(common) for b in common[i + 1:]))
    num = gain * np.real(npoly.polyfromroots(common + zeros))
    den = np.real(npoly.polyfromroots(common + [p + 10.0 for p in poles]))   # distinct from the zeros
    n2, d2 = pz.cancel_common_roots(num, den)
    assert n2.size == num.size - len(common) and d2.size == den.size - len(common)
    x = np.array([0.3 + 0.2j, -0.7j, 1.5 + 0.5j, 2.0 + 1.0j])    # off the real axis, where all roots lie
    np.testing.assert_allclose(npoly.polyval(x, n2) / npoly.polyval(x, d2),
                               npoly.polyval(x, num) / npoly.polyval(x, den), rtol=1e-8)


def test_cancel_common_roots_conventions_agree():
    num = np.real(npoly.polyfromroots([0.5, -2.0]))        # ascending
    den = np.real(npoly.polyfromroots([0.5, 0.25, 3.0]))
    a_n, a_d = pz.cancel_common_roots(num, den)
    d_n, d_d = pz.cancel_common_roots(num[::-1], den[::-1], descending=True)
    np.testing.assert_allclose(a_n / a_d[0], d_n[::-1] / d_d[-1], rtol=1e-12)
    np.testing.assert_allclose(a_d / a_d[0], d_d[::-1] / d_d[-1], rtol=1e-12)


@pytest.mark.parametrize("k_num, k_den", [(2, 2), (3, 3), (1, 2), (2, 1), (4, 5), (8, 8)])
def test_cancel_common_roots_removes_repeated_roots(k_num, k_den):
    # np.roots splits a root of multiplicity m into a ring about eps^(1/m) wide: cancelled as one cluster
    num = np.real(npoly.polyfromroots([0.5] * k_num + [3.0]))
    den = np.real(npoly.polyfromroots([0.5] * k_den + [-2.0, 5.0]))
    n2, d2 = pz.cancel_common_roots(num, den)
    k = min(k_num, k_den)
    assert n2.size == num.size - k and d2.size == den.size - k
    x = np.array([0.3 + 0.2j, 1.5 + 0.5j, -1.0 + 1.0j])
    np.testing.assert_allclose(npoly.polyval(x, n2) / npoly.polyval(x, d2),
                               npoly.polyval(x, num) / npoly.polyval(x, den), rtol=1e-9)


@settings(max_examples=40, deadline=None)
@given(r=st.floats(-3.0, 3.0).filter(lambda v: abs(v) > 0.2), k=st.integers(2, 4),
       other=st.floats(4.0, 8.0))
def test_repeated_common_factors_leave_a_reduced_plant(r, k, other):
    # eq. 2.27-type plants written with a repeated common factor, as CSPS users type them
    text = f"(s + {-r:.6g})^{k}/((s + {-r:.6g})^{k} * (s + {other:.6g}))"
    P = dt.parse_plant(text)
    assert P.num.size == 1 and P.den.size == 2
    assert P.den[1] == pytest.approx(float(f"{other:.6g}"), rel=1e-9)


def test_cancel_common_roots_leaves_near_misses_alone():
    num = np.real(npoly.polyfromroots([0.5]))
    den = np.real(npoly.polyfromroots([0.5 + 1e-6, 2.0]))
    n2, d2 = pz.cancel_common_roots(num, den)            # 1e-6 apart: not the same root at rtol=1e-9
    assert n2.size == 2 and d2.size == 3


# ------------------------------------------------------ conversions and values
def test_evaluate_z_against_python_control():
    G = control.tf([0.2, 0.1], [1.0, -1.3, 0.4], 0.1)
    num, den = pz.tf_to_z(G)
    w = np.logspace(-2, np.log10(np.pi / 0.1), 50)
    np.testing.assert_allclose(pz.evaluate_z(num, den, w, 0.1), G(np.exp(1j * w * 0.1)), rtol=1e-12)


def test_tf_to_z_and_back():
    num, den = [0.0, 0.0, 0.3, 0.1], [1.0, -0.5]
    G = pz.z_to_tf(num, den, 0.05)
    n2, d2 = pz.tf_to_z(G)
    assert G.dt == 0.05
    np.testing.assert_allclose(pz.trim(n2), num)
    np.testing.assert_allclose(pz.trim(d2), den)


def test_z_fraction_rules():
    n, d = pz.z_fraction(2.0, 0.1, "K")
    assert n.tolist() == [2.0] and d.tolist() == [1.0]
    with pytest.raises(ValueError, match="continuous"):
        pz.z_fraction(control.tf([1.0], [1.0, 1.0]), 0.1, "C")
    n, d = pz.z_fraction(control.tf([1.0], [1.0, 1.0]), 0.1, "C", continuous="tustin")
    assert n.sum() / d.sum() == pytest.approx(1.0)
    with pytest.raises(ValueError, match="dt=0.2"):
        pz.z_fraction(control.tf([1.0], [1.0, -0.5], 0.2), 0.1, "C")
    with pytest.raises(TypeError, match="C must be"):
        pz.z_fraction("1/(s+1)", 0.1, "C")
    with pytest.raises(ValueError, match="den"):
        pz.z_fraction(([1.0], [0.0, 1.0]), 0.1, "C")


def test_trim_one_convention_two_orders():
    assert pz.trim([0.0, 1.0, 0.0]).tolist() == [0.0, 1.0]
    assert pz.trim([0.0, 1.0, 0.0], descending=True).tolist() == [1.0, 0.0]
    assert pz.trim([0.0, 0.0]).tolist() == [0.0]


# --------------------------------------------------------------- validation
@pytest.mark.parametrize("bad", [True, "1", None, [1.0], 1j])
def test_wrong_types_are_both_type_and_value_errors(bad):
    with pytest.raises(TypeError, match="T0"):
        va.check_positive("T0", bad)
    with pytest.raises(ValueError, match="T0"):
        va.check_positive("T0", bad)


@pytest.mark.parametrize("check, value, text", [
    (va.check_positive, 0.0, "T0 must be a finite number > 0, got 0.0"),
    (va.check_nonnegative, -1, "T0 must be a finite number >= 0, got -1"),
    (va.check_nonzero, 0, "T0 must be a finite non-zero number, got 0"),
    (va.check_positive, np.inf, "T0 must be a finite number > 0, got inf"),
])
def test_messages_name_parameter_value_and_range(check, value, text):
    with pytest.raises(ValueError) as err:
        check("T0", value)
    assert str(err.value) == text


def test_numpy_scalars_are_numbers():
    assert va.check_positive("Ts", np.float32(0.5)) == 0.5
    assert va.check_integer("N", np.int64(3), low=1) == 3
    with pytest.raises(TypeError):
        va.check_integer("N", 3.0)


def test_package_errors_use_the_checks():
    with pytest.raises(ValueError, match=r"tau must be a finite number > 0, got -1"):
        dt.fopdt(1.0, -1, 1.0)
    with pytest.raises(ValueError, match=r"Nu must be an integer in 1 \.\. 3, got 4"):
        dt.GPC(dt.c2d(dt.fopdt(1, 1, 1), 0.1), N=3, Nu=4)
