"""simulate: exact sampled plant, controller protocol, actuator limits, noise."""

import warnings

import control
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import deadtime as dt
from test_discretize import _analytic_step, factored_plants


class Constant(dt.DiscreteController):
    """Open loop: always asks for the same control."""

    def __init__(self, value, Ts):
        super().__init__(Ts)
        self.value = value
        self.applied = []

    def reset(self):
        self.applied = []

    def compute(self, r, y):
        return self.value

    def update(self, u_applied):
        self.applied.append(u_applied)


def fopdt_step(K, tau, L, t):
    return np.where(t >= L, K * (1 - np.exp(-np.clip(t - L, 0, None) / tau)), 0.0)


def test_open_loop_is_exact_at_samples_with_fractional_delay():
    K, tau, L, Ts = 2.0, 3.0, 1.234, 0.1
    res = dt.simulate(dt.fopdt(K, tau, L), Constant(1.0, Ts), t_end=20.0)
    np.testing.assert_allclose(res.y, fopdt_step(K, tau, L, res.t), rtol=1e-12, atol=1e-12)


@given(factored_plants(), st.floats(0.02, 1.0))
@settings(max_examples=60, deadline=None)
@pytest.mark.filterwarnings("ignore::deadtime.SimulationDiverged")    # open-loop steps of unstable plants grow
def test_open_loop_simulation_matches_analytic_step(case, Ts):
    K, zeros, poles, L, _ = case
    num = K * np.real(np.poly(zeros)) if zeros.size else np.array([K])
    P = dt.DelayedTF(num, np.real(np.poly(poles)), L)
    pmax = max(np.max(poles.real), 0.0)
    t_end = L + min(25.0, 15.0 / pmax if pmax > 0 else 25.0)
    res = dt.simulate(P, Constant(1.0, Ts), t_end)
    y_c = _analytic_step(K, zeros, poles, L, res.t)
    np.testing.assert_allclose(res.y, y_c, rtol=1e-10, atol=1e-10 * max(1.0, np.max(np.abs(y_c))))


def test_load_disturbance_enters_at_the_plant_input():
    K, tau, L, Ts = 1.5, 2.0, 0.5, 0.05
    res = dt.simulate(dt.fopdt(K, tau, L), Constant(0.0, Ts), t_end=10.0, q=dt.step(-0.4, at=2.0))
    np.testing.assert_allclose(res.y, -0.4 * fopdt_step(K, tau, L, res.t - 2.0), atol=1e-12)


def test_string_plants_and_control_tfs_are_accepted():
    ctrl = Constant(1.0, 0.5)
    a = dt.simulate("exp(-1*s)/(s+1)", ctrl, 5.0)
    b = dt.simulate(dt.fopdt(1, 1, 1), ctrl, 5.0)
    c = dt.simulate(control.tf([1], [1, 1]), ctrl, 5.0)
    np.testing.assert_allclose(a.y, b.y)
    np.testing.assert_allclose(c.y, fopdt_step(1, 1, 0, c.t), atol=1e-12)


def test_closed_loop_matches_python_control():
    """PI (Tustin) on an FOPDT: the sampled loop against control.feedback of the ZOH models."""
    Ts = 0.1
    P = dt.fopdt(1.0, 2.0, 0.7)
    Cc = control.tf([1.2 * 2.0, 1.2], [2.0, 0.0])  # 1.2 (1 + 1/(2 s))
    ctrl = dt.LinearController.from_continuous(Cc, Ts)
    res = dt.simulate(P, ctrl, t_end=15.0, r=1.0)
    Cd = control.sample_system(Cc, Ts, method="tustin")
    Pd = dt.c2d(P, Ts).to_tf()
    T = control.feedback(Cd * Pd, 1)
    _, y_ref = control.forced_response(T, T=res.t, U=np.ones_like(res.t))
    np.testing.assert_allclose(res.y, y_ref, atol=1e-9)
    assert res.y[-1] == pytest.approx(1.0, abs=1e-3)


def test_prefilter_and_feedback():
    Ts = 0.1
    P = dt.fopdt(1.0, 1.0, 0.3)
    C = control.sample_system(control.tf([0.5, 0.5], [1, 0]), Ts, method="tustin")
    F = control.sample_system(control.tf([1], [2, 1]), Ts, method="tustin")
    res = dt.simulate(P, dt.LinearController(C, F=F), t_end=20.0)
    T = control.feedback(C * dt.c2d(P, Ts).to_tf(), 1) * F
    _, y_ref = control.forced_response(T, T=res.t, U=np.ones_like(res.t))
    np.testing.assert_allclose(res.y, y_ref, atol=1e-9)


def test_actuator_limits():
    Ts = 0.1
    ctrl = dt.LinearController.from_continuous(control.tf([5.0, 1.0], [1.0, 0.0]), Ts)
    lim = dt.Limits(u=(-0.5, 0.8), du=(-0.05, 0.1))
    res = dt.simulate(dt.fopdt(1, 1, 1), ctrl, 30.0, r=dt.step(1.0, 0) + dt.step(-2.0, 15), limits=lim)
    assert np.all(res.u_applied <= 0.8 + 1e-15) and np.all(res.u_applied >= -0.5 - 1e-15)
    du = np.diff(np.concatenate([[0.0], res.u_applied]))
    assert np.all(du <= 0.1 + 1e-12) and np.all(du >= -0.05 - 1e-12)
    assert res.saturated.any()
    assert np.max(res.u) > 0.8  # the controller wound up: it wanted more than it got


def test_controller_is_told_the_applied_control():
    ctrl = Constant(3.0, 0.1)
    res = dt.simulate(dt.fopdt(1, 1, 1), ctrl, 1.0, limits=dt.Limits(u=(0, 1)))
    assert ctrl.applied == [1.0] * res.t.size


def test_noise_is_seeded():
    ctrl = Constant(0.0, 0.1)
    a = dt.simulate(dt.fopdt(1, 1, 1), ctrl, 200.0, noise_var=0.04, seed=3)
    b = dt.simulate(dt.fopdt(1, 1, 1), ctrl, 200.0, noise_var=0.04, seed=3)
    c = dt.simulate(dt.fopdt(1, 1, 1), ctrl, 200.0, noise_var=0.04, seed=4)
    np.testing.assert_array_equal(a.y_meas, b.y_meas)
    assert not np.array_equal(a.y_meas, c.y_meas)
    assert np.var(a.y_meas - a.y) == pytest.approx(0.04, rel=0.1)
    np.testing.assert_array_equal(a.y, np.zeros_like(a.y))  # noise does not enter the plant


def test_resimulating_resets_the_controller():
    ctrl = dt.LinearController.from_continuous(control.tf([1.0, 0.5], [1.0, 0.0]), 0.1)
    a = dt.simulate(dt.fopdt(1, 1, 1), ctrl, 10.0)
    b = dt.simulate(dt.fopdt(1, 1, 1), ctrl, 10.0)
    np.testing.assert_array_equal(a.y, b.y)


@pytest.mark.parametrize(
    "kwargs, exc, match",
    [
        ({"t_end": 0}, ValueError, "t_end"),
        ({"t_end": float("inf")}, ValueError, "t_end"),
        ({"t_end": 5.0, "noise_var": -1}, ValueError, "noise_var"),
        ({"t_end": 5.0, "limits": (0, 1)}, TypeError, "Limits"),
        ({"t_end": 5.0, "r": [1.0, 2.0]}, ValueError, "r has 2 values"),
        ({"t_end": 5.0, "Ts": 0.2}, ValueError, "differs"),
    ],
)
def test_bad_arguments(kwargs, exc, match):
    with pytest.raises(exc, match=match):
        dt.simulate(dt.fopdt(1, 1, 1), Constant(1.0, 0.1), **kwargs)


def test_bad_controllers():
    with pytest.raises(TypeError, match="compute"):
        dt.simulate(dt.fopdt(1, 1, 1), object(), 1.0)
    with pytest.raises(ValueError, match="sample 0"):
        dt.simulate(dt.fopdt(1, 1, 1), Constant(float("nan"), 0.1), 1.0)
    with pytest.raises(TypeError, match="returned str"):
        dt.simulate(dt.fopdt(1, 1, 1), Constant("x", 0.1), 1.0)


@pytest.mark.parametrize("bad", [(1, 0), (0, float("nan")), "ab", 3])
def test_bad_limits(bad):
    with pytest.raises((ValueError, TypeError), match="Limits.u"):
        dt.Limits(u=bad)


def test_rate_limit_must_allow_holding():
    with pytest.raises(ValueError, match="contain 0"):
        dt.Limits(du=(0.1, 0.2))


# -------------------------------------------------------------- properties
def _pi_loop(K, tau, L, Ts=0.1):
    # conservative PI: integral time = tau, gain giving a closed-loop time constant of about tau/2 + L
    kp = tau / (K * (tau / 2 + 2 * L))
    C = control.tf([kp * tau, kp], [tau, 0.0])
    return dt.fopdt(K, tau, L), dt.LinearController.from_continuous(C, Ts)


@given(st.floats(0.5, 3.0), st.floats(0.5, 3.0), st.floats(0.0, 2.0), st.floats(-3.0, 3.0))
@settings(max_examples=25, deadline=None)
def test_linearity_in_the_reference(K, tau, L, alpha):
    P, ctrl = _pi_loop(K, tau, L)
    a = dt.simulate(P, ctrl, 10.0, r=dt.step(1.0, 0.5), q=dt.step(0.3, 5.0))
    b = dt.simulate(P, ctrl, 10.0, r=dt.step(alpha, 0.5), q=dt.step(0.3 * alpha, 5.0))
    np.testing.assert_allclose(b.y, alpha * a.y, atol=1e-9 * max(1.0, abs(alpha)))


@given(st.floats(0.5, 3.0), st.floats(0.5, 3.0), st.floats(0.0, 2.0), st.floats(-2.0, 2.0))
@settings(max_examples=20, deadline=None)
def test_integral_action_removes_steady_state_error(K, tau, L, rv):
    P, ctrl = _pi_loop(K, tau, L)
    res = dt.simulate(P, ctrl, 120.0, r=rv, q=dt.step(0.5, 40.0))
    assert res.y[-1] == pytest.approx(rv, abs=1e-4 * max(1.0, abs(rv)))
    assert res.u_applied[-1] == pytest.approx(rv / K - 0.5, abs=1e-3 * max(1.0, abs(rv)))


# ------------------------------------------------------------- divergence
def test_a_diverging_loop_is_flagged_warned_and_stopped():
    c = dt.pid_from_fsp(dt.fopdt(1, 1, 1), 1.0).controller(0.1)
    with pytest.warns(dt.SimulationDiverged,
                      match=r"diverged.*t = \d"):
        res = dt.simulate(dt.fopdt(3, 1, 1.5), c, 3000.0)         # the gain is three times the model's
    assert res.diverged_at is not None and 20.0 < res.diverged_at < 60.0
    assert np.isnan(res.y[-1]) and np.isnan(res.u[-1])            # stopped: no overflow to inf
    assert not np.isinf(res.y).any()
    assert np.nanmax(np.abs(res.y)) > 1e6
    assert "DIVERGED" in repr(res)


def test_stable_loops_are_not_flagged_even_with_large_signals():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        pi = dt.LinearController(([0.5, -0.4], [1, -1]), Ts=0.1)
        assert dt.simulate(dt.fopdt(1, 1, 0.5), pi, 30.0).diverged_at is None
        # a plant gain of 1e7 and a load of 1: a large but bounded output
        weak = dt.LinearController(([1e-9], [1.0]), Ts=0.1)
        res = dt.simulate(dt.fopdt(1e7, 1.0, 0.5), weak, 30.0, r=0.0, q=1.0)
        assert res.diverged_at is None and res.y[-1] > 1e6


@pytest.mark.parametrize("bad", ["1.5", True, [1.0, 2.0], None])
def test_a_controller_must_return_a_real_number(bad):
    class Odd:
        Ts = 0.1

        def compute(self, r, y):
            return bad

        def update(self, u):
            pass

    with pytest.raises(TypeError, match="expected a real number"):
        dt.simulate("1/(s+1)", Odd(), 1.0)


def test_numpy_scalars_and_one_element_arrays_are_accepted_as_controls():
    class Np:
        Ts = 0.1

        def compute(self, r, y):
            return np.array([0.5])

        def update(self, u):
            pass

    assert dt.simulate("1/(s+1)", Np(), 1.0).u[0] == 0.5
