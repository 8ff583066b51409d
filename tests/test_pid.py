"""The FSP-based series PID (eqs. 2.17-2.20) against the thesis's tunings and an independent derivation."""

import control
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import deadtime as dt
from deadtime.fsp import _beta_pade


def last_digit(printed):
    """One unit of the last printed digit of a number given as a string."""
    decimals = len(printed.split(".")[1]) if "." in printed else 0
    return float(printed), 10.0 ** -decimals


def assert_printed(value, printed):
    ref, unit = last_digit(printed)
    assert abs(value - ref) <= unit * 1.0000001, f"{value:.5g} does not round to the printed {printed}"


# ------------------------------------------------------------- thesis tunings
def test_case_study_3_1_2_tuning_and_reference_filter():
    pid = dt.pid_from_fsp(dt.fopdt(1.0, 0.62, 2.7), T0=2.0)
    assert_printed(pid.kc, "0.355")
    assert_printed(pid.Ti, "1.758")
    assert_printed(pid.Td, "1.35")
    assert_printed(pid.alpha, "1.305")
    # F(s) = 1.14 (s + 0.5)/(s + 0.57)  (eq. 3.14)
    assert_printed(pid.Tr / pid.Ti, "1.14")
    assert_printed(1 / pid.Tr, "0.5")
    assert_printed(1 / pid.Ti, "0.57")
    # the FSP of the same case: PI kc = 0.31, Ti = 0.62, F_r = 1/F
    fsp = dt.fsp_tuning(dt.fopdt(1.0, 0.62, 2.7), T0=2.0, beta="pade")
    assert_printed(fsp.K, "0.31")
    assert_printed(fsp.tau_i, "0.62")
    assert fsp.beta == pytest.approx(pid.Ti) and fsp.Tf == pytest.approx(pid.Tr)


def test_ipdt_tunings_of_section_3_2_2():
    robust = dt.pid_from_fsp(dt.ipdt(1.0, 1.0), T0=1.78)
    for v, p in ((robust.kc, "0.63"), (robust.Ti, "4.56"), (robust.Td, "0.5"), (robust.alpha, "0.44")):
        assert_printed(v, p)
    # F(s) = 0.39 (s + 0.56)/(s + 0.22)  (eq. 3.32)
    assert_printed(robust.Tr / robust.Ti, "0.39")
    assert_printed(1 / robust.Tr, "0.56")
    assert_printed(1 / robust.Ti, "0.22")
    # fast tuning: printed T0 = 0.73 gives Ti = 2.46, the printed 2.44 needs T0 = 0.72 (errata)
    fast = dt.pid_from_fsp(dt.ipdt(1.0, 1.0), T0=0.72)
    for v, p in ((fast.kc, "0.99"), (fast.Ti, "2.44"), (fast.Td, "0.5"), (fast.alpha, "0.21")):
        assert_printed(v, p)
    assert dt.pid_from_fsp(dt.ipdt(1.0, 1.0), T0=0.73).Ti == pytest.approx(2.46)


def test_shower_tuning_of_section_3_2_3():
    pid = dt.pid_from_fsp(dt.fopdt(18.7, 13.7, 8.0), T0=8.0)
    assert_printed(pid.kc, "0.06")
    assert_printed(pid.Ti, "12.41")
    assert_printed(pid.Td, "4")
    # printed alpha = 0.41; eq. (2.18) gives 0.4027 (errata)
    assert pid.alpha == pytest.approx(0.40273, abs=1e-5)


def test_tustin_discretization_matches_the_bilinear_substitution():
    pid = dt.pid_from_fsp(dt.fopdt(0.9, 0.949, 1.0), T0=0.5)
    Ts = 0.1
    ctrl = pid.controller(Ts)
    w = np.linspace(0.05, np.pi / Ts * 0.95, 50)
    z = np.exp(1j * w * Ts)
    s = 2 / Ts * (z - 1) / (z + 1)
    assert ctrl.freqresp(w) == pytest.approx(pid(s), rel=1e-10)
    # a pole at z = 1 (integral action) and the filter pole at (2 aTd - Ts)/(2 aTd + Ts)
    den = np.asarray(ctrl.C.den[0][0], dtype=float)
    aTd = pid.alpha * pid.Td
    assert sorted(np.roots(den).real) == pytest.approx(sorted([1.0, (2 * aTd - Ts) / (2 * aTd + Ts)]))


def test_eq_2_66_is_not_reproduced_exactly():
    """Eq. 2.66 (P(z) = 0.09/(z - 0.9) z^-10): the closest T0 misses by about 0.02 (errata)."""
    Ts = 0.1
    P = dt.fopdt(0.9, -Ts / np.log(0.9), 10 * Ts)
    C = dt.pid_from_fsp(P, T0=0.507).controller(Ts).C
    num = np.asarray(C.num[0][0]) / C.den[0][0][0]
    den = np.asarray(C.den[0][0]) / C.den[0][0][0]
    assert num == pytest.approx([2.98, -5.10, 2.18], abs=6e-3)
    assert den == pytest.approx([1.0, -1.41, 0.41], abs=6e-3)


# ------------------------------------------------- independent derivation
def _c_eq_pade(kind, K, T, L, T0, s):
    """C_eq of eq. (2.12) with the first-order Padé approximant of e^{-Ls}, from the FSP blocks."""
    m = dt.first_order_model({"stable": dt.fopdt, "unstable": dt.ufopdt}[kind](K, T, L)
                             if kind != "integrating" else dt.ipdt(K, L))
    if kind == "stable":
        Kc, ti, Tf = T / (T0 * K), T, T0
        G = K / (s * T + 1)
    elif kind == "integrating":
        Kc, ti, Tf = 1 / (T0 * K), np.inf, T0
        G = K / s
    else:
        ti = T0 * (2 + T0 / T)
        Kc, Tf = (T0 + 2 * T) / (T0 * K), ti
        G = K / (s * T - 1)
    C = Kc if np.isinf(ti) else Kc * (1 + s * ti) / (s * ti)
    beta = _beta_pade(m, T0)
    Fr = (1 + beta * s) / (1 + Tf * s)
    pade = (1 - 0.5 * L * s) / (1 + 0.5 * L * s)
    return C * Fr / (1 + C * G * (1 - pade * Fr))


@pytest.mark.parametrize("kind", ["stable", "integrating", "unstable"])
@given(K=st.floats(0.2, 5.0), T=st.floats(0.5, 5.0), Lr=st.floats(0.1, 1.5), T0r=st.floats(0.3, 3.0))
@settings(max_examples=40, deadline=None)
def test_pid_is_the_pade_approximated_equivalent_fsp(kind, K, T, Lr, T0r):
    L = Lr * T if kind != "unstable" else min(Lr, 1.5) * T
    T0 = T0r * L
    plant = {"stable": dt.fopdt(K, T, L), "integrating": dt.ipdt(K, L), "unstable": dt.ufopdt(K, T, L)}[kind]
    try:
        pid = dt.pid_from_fsp(plant, T0)
    except ValueError:
        return  # T0 outside the range with a valid series PID: refused, tested elsewhere
    s = 1j * np.logspace(-2, 2, 60) / L
    assert pid(s) == pytest.approx(_c_eq_pade(kind, K, T, L, T0, s), rel=1e-7)


def test_pid_approximates_the_exact_fsp_at_low_frequency():
    """Fig. 6: |C_PID| and |C_eq| agree below the crossover region."""
    for P, T0 in ((dt.fopdt(1, 1, 0.5), 0.5), (dt.ipdt(1, 1), 1.0), (dt.ufopdt(1, 1, 0.4), 1.0)):
        pid = dt.pid_from_fsp(P, T0)
        fsp = dt.fsp_tuning(P, T0, beta="pade" if P.poles()[0] <= 0 else "exact")
        w = np.logspace(-2, -0.5, 20) / P.delay
        assert np.abs(pid.freqresp(w)) == pytest.approx(np.abs(fsp.freqresp(w)), rel=0.15)


# --------------------------------------------------------- delay margins
@pytest.mark.parametrize("plant, T0, printed", [
    (dt.fopdt(1, 1, 0.2), 0.3, "0.271"),
    (dt.fopdt(1, 1, 0.2), 0.15, "0.11"),
    (dt.fopdt(1, 1, 5.0), 3.0, "8.94"),
    (dt.fopdt(1, 1, 5.0), 1.0, "5.52"),
    (dt.ipdt(1, 1), 0.5, "0.192"),
    (dt.ufopdt(1, 1, 1), 2.0, "0.14"),
    (dt.ufopdt(1, 1, 1), 1.2, "0.06"),
])
def test_pid_delay_margins_of_section_3_1_1(plant, T0, printed):
    m = dt.margins(dt.pid_from_fsp(plant, T0), plant)
    assert m.stable is True
    assert_printed(m.DM, printed)


def test_integrating_case_T0_1_does_not_reproduce():
    """Printed D_M(PID) = 0.53 s; the loop gives 0.571 s (errata)."""
    m = dt.margins(dt.pid_from_fsp(dt.ipdt(1, 1), 1.0), dt.ipdt(1, 1))
    assert m.DM == pytest.approx(0.5708, abs=5e-4)


def test_case_study_3_1_2_delay_margin_is_on_the_model():
    plant = dt.DelayedTF([1.0], [1.0, 0.8, 1.0], 2.0)
    model = dt.fopdt(1.0, 0.62, 2.7)
    pid = dt.pid_from_fsp(model, 2.0)
    assert_printed(dt.margins(pid, model).DM, "5.53")
    assert dt.margins(pid, plant).DM == pytest.approx(5.69, abs=0.01)  # on eq. 3.12 instead


# ------------------------------------------------------------ bad input
@pytest.mark.parametrize("plant, T0, match", [
    (dt.DelayedTF([1], [1, 2, 1], 1.0), 1.0, "first-order"),
    (dt.DelayedTF([1, 1], [1, 2], 1.0), 1.0, "first-order"),
    (dt.fopdt(1, 1, 1), 0.0, "T0"),
    (dt.fopdt(1, 1, 1), -1.0, "T0"),
    (dt.fopdt(1, 1, 0.0), 1.0, "dead time"),
    (dt.ufopdt(1, 1, 2.5), 1.0, "L < 2T"),
])
def test_refuses_what_it_does_not_cover(plant, T0, match):
    with pytest.raises(ValueError, match=match):
        dt.pid_from_fsp(plant, T0)


def test_refuses_nan_and_strings_for_T0():
    for bad in (float("nan"), "1", None):
        with pytest.raises(ValueError, match="T0"):
            dt.pid_from_fsp(dt.fopdt(1, 1, 1), bad)


def test_unknown_antiwindup_is_refused_by_name():
    with pytest.raises(ValueError, match="antiwindup"):
        dt.pid_from_fsp(dt.ipdt(1, 1), 1.0).controller(0.1, antiwindup="clamp")
    with pytest.raises(ValueError, match="Tt"):
        dt.pid_from_fsp(dt.ipdt(1, 1), 1.0).controller(0.1, antiwindup="ER", Tt=1.0)


def test_series_pid_validates_its_parameters():
    with pytest.raises(ValueError, match="Ti"):
        dt.SeriesPID(1.0, 0.0, 1.0, 0.1)
    with pytest.raises(ValueError, match="kc"):
        dt.SeriesPID(0.0, 1.0, 1.0, 0.1)
    with pytest.raises(ValueError, match="alpha"):
        dt.SeriesPID(1.0, 1.0, 1.0, -0.1)


def test_pid_tf_and_freqresp_agree_with_python_control():
    pid = dt.pid_from_fsp(dt.fopdt(1, 1, 1), 0.8)
    C, F = pid.tf()
    w = np.logspace(-2, 2, 30)
    assert pid.freqresp(w) == pytest.approx(C(1j * w), rel=1e-12)
    assert pid.reference_filter(1j * w) == pytest.approx(F(1j * w), rel=1e-12)
    assert dt.margins(pid, dt.fopdt(1, 1, 1)).DM == pytest.approx(dt.margins(C, dt.fopdt(1, 1, 1)).DM)


def test_pid_controller_tracks_and_rejects_a_load():
    P = dt.fopdt(1.0, 0.62, 2.7)
    ctrl = dt.pid_from_fsp(P, 2.0).controller(0.05)
    res = dt.simulate(P, ctrl, 60.0, r=dt.step(1.0, 1.0), q=dt.step(-0.2, 30.0))
    assert res.y[-1] == pytest.approx(1.0, abs=1e-3)
    assert np.max(res.y[res.t < 30]) < 1.1  # the reference filter keeps the overshoot small


def test_printed_ms_and_delay_margins_of_section_3_2():
    """Ms = 3.8 at T0 = 0.72 s and Ms = 1.9 at T0 = 1.78 s (IPDT, 3.2.2); shower Ms = 1.8, DM = 12 s (3.2.3)."""
    P = dt.ipdt(1.0, 1.0)
    assert_printed(dt.margins(dt.pid_from_fsp(P, 0.72), P).Ms, "3.8")
    assert_printed(dt.margins(dt.pid_from_fsp(P, 1.78), P).Ms, "1.9")
    shower = dt.fopdt(18.7, 13.7, 8.0)
    m = dt.margins(dt.pid_from_fsp(shower, 8.0), shower)
    assert_printed(m.Ms, "1.8")
    assert_printed(m.DM, "12")


def test_pid_delay_margins_of_section_3_2_2():
    P = dt.ipdt(1.0, 1.0)
    assert_printed(dt.margins(dt.pid_from_fsp(P, 0.72), P).DM, "0.37")
    assert_printed(dt.margins(dt.pid_from_fsp(P, 1.78), P).DM, "1.09")
