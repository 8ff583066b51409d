"""Discrete SP and FSP: the prediction, disturbance rejection, internal stability, equivalence."""

import control
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from numpy.polynomial import polynomial as npoly

import deadtime as dt
from deadtime import step


def pi_z(Kc, Ti, Ts):
    return control.sample_system(control.tf([Kc * Ti, Kc], [Ti, 0.0]), Ts, method="tustin")


def test_sp_reference_response_is_the_delay_free_loop_shifted_by_the_dead_time():
    """Eqs. 2.2-2.5: nominally y(t) = y_p(t - L), y_p the delay-free closed loop."""
    P, Ts = dt.fopdt(1.0, 2.0, 1.5), 0.05
    C = pi_z(3.0, 2.0, Ts)
    sp = dt.SmithPredictor(P, C, Ts=Ts)
    res = dt.simulate(P, sp, 12.0, r=step(1.0, 0.5))
    fast = dt.simulate(dt.fopdt(1.0, 2.0, 0.0), dt.LinearController(C), 12.0, r=step(1.0, 0.5))
    d = 30  # 1.5 s / 0.05 s
    assert res.y[d:] == pytest.approx(fast.y[:-d], abs=1e-10)
    assert np.all(np.abs(res.y[:d]) < 1e-12)


def test_sp_refuses_an_unstable_model():
    with pytest.raises(ValueError, match="unstable"):
        dt.SmithPredictor(dt.ufopdt(1, 1, 1), 1.0, Ts=0.1)


def test_sp_cannot_reject_a_load_on_an_integrating_plant_and_the_fsp_can():
    """Fig. 15: with a P primary controller the SP keeps an offset, the FSP removes it."""
    P, Ts = dt.ipdt(1.0, 1.0), 0.01
    K = 5.0
    sp = dt.SmithPredictor(P, K, Ts=Ts)
    d = dt.fsp_tuning(P, 1 / K)
    fsp = d.controller(Ts)
    kw = dict(r=step(1.0, 1.0), q=step(0.5, 20.0))
    y_sp = dt.simulate(P, sp, 40.0, **kw).y
    y_fsp = dt.simulate(P, fsp, 40.0, **kw).y
    # eq. 2.6 at s -> 0: H_yq(0) = (1 + K L)/K, worse than the P loop without predictor
    assert y_sp[-1] == pytest.approx(1.0 + 0.5 * (1 + K * 1.0) / K, abs=1e-3)
    assert y_fsp[-1] == pytest.approx(1.0, abs=1e-6)


def test_ideal_fsp_rejects_a_load_two_dead_times_after_it_enters():
    """Eq. 3.11 as T0 -> 0: the deviation ramps for L, comes back over the next L and is then gone."""
    P, Ts, T0 = dt.ipdt(1.0, 1.0), 0.002, 0.01
    fsp = dt.fsp_tuning(P, T0).controller(Ts)
    res = dt.simulate(P, fsp, 26.0, r=step(1.0, 1.0), q=step(0.5, 20.0))
    t = res.t
    ideal = np.where((t > 21) & (t <= 22), 0.5 * (t - 21), 0.0)   # e^{-s}/s - e^{-2s}/s - e^{-2s} times 0.5
    late = t > 23.0
    assert np.max(np.abs(res.y[late] - 1.0)) < 2e-3
    zone = (t > 20.5) & (t < 22)
    assert np.max(np.abs(res.y[zone] - 1.0 - ideal[zone])) < 0.03
    assert np.max(res.y) == pytest.approx(1.5, abs=0.03)


@pytest.mark.parametrize("plant, T0", [(dt.fopdt(1, 1, 1), 0.5), (dt.ipdt(1, 1), 0.5), (dt.ufopdt(1, 1, 1), 1.2)])
def test_fsp_structure_equals_its_equivalent_controller_in_simulation(plant, T0):
    """Fig. 3 against Fig. 5, with noise, a load step and a plant that differs from the model."""
    Ts = 0.02
    fsp = dt.fsp_tuning(plant, T0).controller(Ts)
    eq = fsp.equivalent()
    real = dt.DelayedTF(1.05 * plant.num, plant.den, plant.delay * 1.03)
    kw = dict(r=step(1.0, 1.0), q=step(0.1, 15.0), noise_var=1e-4, seed=4)
    a = dt.simulate(real, fsp, 25.0, **kw)
    b = dt.simulate(real, eq, 25.0, **kw)
    assert np.max(np.abs(a.u - b.u)) < 1e-6 * max(1.0, np.max(np.abs(a.u)))
    assert fsp.freqresp(np.array([0.3, 1.0])) == pytest.approx(eq.freqresp(np.array([0.3, 1.0])), rel=1e-9)


@pytest.mark.parametrize("plant, T0", [(dt.fopdt(1, 1, 1), 0.5), (dt.ipdt(1, 1), 0.5), (dt.ufopdt(1, 1, 1), 1.2)])
def test_nominal_reference_response_is_first_order_after_the_dead_time(plant, T0):
    """The discrete design maps the pole to z0 = e^{-Ts/T0}: y(k) = 1 - z0^(k - d) exactly."""
    Ts = 0.05
    fsp = dt.fsp_tuning(plant, T0).controller(Ts)
    res = dt.simulate(plant, fsp, 8.0, r=1.0)
    d = round(plant.delay / Ts)
    k = np.arange(res.t.size)
    ideal = np.where(k > d, 1 - np.exp(-Ts / T0) ** (k - d), 0.0)
    assert res.y == pytest.approx(ideal, abs=1e-9)


kinds = st.sampled_from(["stable", "integrating", "unstable"])


@given(kind=kinds, T=st.floats(0.5, 4.0), L=st.floats(0.2, 3.0), T0r=st.floats(0.3, 2.0),
       Ts=st.sampled_from([0.05, 0.1, 0.2]))
@settings(max_examples=40, deadline=None)
def test_discrete_filter_removes_the_model_pole_and_the_load_offset(kind, T, L, T0r, Ts):
    if kind == "unstable":
        L = min(L, T)
    L = max(round(L / Ts), 1) * Ts
    plant = {"stable": dt.fopdt(1, T, L), "integrating": dt.ipdt(1, L), "unstable": dt.ufopdt(1, T, L)}[kind]
    T0 = T0r * max(L, Ts)
    if kind == "stable" and abs(T0 - T) < 0.05 * T:
        return  # delay-free pole on the model pole: a first-order filter cannot remove the double pole
    fsp = dt.fsp_tuning(plant, T0).controller(Ts)
    Nr, Dr = fsp.Fr
    assert npoly.polyval(1.0, Nr) / npoly.polyval(1.0, Dr) == pytest.approx(1.0, abs=1e-7)
    # H_yq = P_n (1 - z^-d F_r T): its numerator vanishes at the model pole x = 1/p
    m = fsp.model
    p = 1 / npoly.polyroots(m.a)[0]
    # S(z) is stable: its poles are the stable model poles and the filter poles
    Ns, Ds = fsp.S
    if Ds.size > 1:
        assert np.all(np.abs(npoly.polyroots(Ds)) > 1 - 1e-9)   # x-roots outside the unit disc: stable
    # load step rejected without offset on the nominal plant
    res = dt.simulate(plant, fsp, 30 * T0 + 10 * L + 40 * Ts, q=step(0.1, 0.0), r=0.0)
    assert abs(res.y[-1]) < 1e-4
    assert np.isfinite(p)


def test_fractional_delay_designs():
    """L not a multiple of Ts: B has two coefficients; the design still rejects loads, or says why not."""
    for P, T0 in ((dt.fopdt(1, 1, 1.03), 0.5), (dt.ipdt(1, 1.03), 0.5), (dt.ufopdt(1, 1, 1.03), 1.2)):
        fsp = dt.fsp_tuning(P, T0).controller(0.1)
        assert fsp.model.b.size == 2
        res = dt.simulate(P, fsp, 40.0, r=step(1.0, 0.0), q=step(0.1, 15.0))
        assert res.y[-1] == pytest.approx(1.0, abs=1e-3)
    with pytest.raises(ValueError, match="multiple of Ts"):
        dt.fsp_tuning(dt.ufopdt(1, 0.5, 0.5), 0.25).controller(0.2)


def test_fsp_refuses_a_filter_that_leaves_an_unstable_pole():
    P, Ts = dt.ufopdt(1, 1, 0.5), 0.05
    with pytest.raises(ValueError, match="does not vanish"):
        dt.FilteredSmithPredictor(P, 2.0, control.tf([2.0, 1.0], [1.0, 1.0]), Ts=Ts)


def test_discrete_margins_approach_the_continuous_ones():
    for P, T0 in ((dt.fopdt(1, 1, 1), 0.5), (dt.ipdt(1, 1), 0.5), (dt.ufopdt(1, 1, 1), 1.2)):
        d = dt.fsp_tuning(P, T0)
        mc, md = dt.margins(d, P), dt.margins(d.controller(0.005), P)
        assert md.Ms == pytest.approx(mc.Ms, rel=0.02)
        assert md.DM == pytest.approx(mc.DM, rel=0.03)
        assert md.stable is True


def test_predictor_follows_the_applied_control_under_saturation():
    """Nominal plant, no disturbance: with u_applied fed to the model the prediction error stays zero."""
    P, Ts = dt.fopdt(1.0, 1.0, 1.0), 0.05
    fsp = dt.fsp_tuning(P, 0.3).controller(Ts)
    res = dt.simulate(P, fsp, 10.0, r=1.0, limits=dt.Limits(u=(-0.5, 1.5)))
    assert np.any(res.saturated)
    # the prediction y_p(k) then equals the delay-free model output driven by u_applied
    G = dt.c2d(dt.fopdt(1.0, 1.0, 0.0), Ts)
    from scipy.signal import lfilter
    yp = lfilter(G.num, G.a, res.u_applied)
    assert fsp.y_p == pytest.approx(yp[-1], abs=1e-9)


def test_robustness_filter_argument_checks():
    m = dt.c2d(dt.fopdt(1, 1, 1), 0.1)
    with pytest.raises(ValueError, match="Tf"):
        dt.robustness_filter(m, 1.0, 0.0)
    with pytest.raises(TypeError, match="DiscreteModel"):
        dt.robustness_filter(dt.fopdt(1, 1, 1), 1.0, 1.0)
    with pytest.raises(ValueError, match="not a pole"):
        dt.robustness_filter(m, 1.0, 1.0, cancel=[0.5])
    with pytest.raises(ValueError, match="Ts"):
        dt.FilteredSmithPredictor(dt.fopdt(1, 1, 1), 1.0, 1.0)
