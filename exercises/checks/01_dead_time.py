# The visible checks of 01_dead_time.ipynb, written by `deadtime-exercises generate`: do not edit.
# grading.run("<name>") in the notebook runs one of them against your work.
# cell 01-dead-time-04
@grading.check("ex1-zoh", points=2,
               library=["deadtime.c2d", "deadtime.zoh_state_space", "control.sample_system",
                        "scipy.signal.cont2discrete"],
               hint="a1 is minus the pole e^(-Ts/tau); the static gain b0/(1 + a1) must equal K.")
def _check_zoh_shower(student):
    name = "zoh_fopdt(18.7, 13.7, 8.0, 1.0)"
    result = student.call("zoh_fopdt", 18.7, 13.7, 8.0, 1.0)          # the shower model, eq. (3.34)
    b0, a1, d = grading.expect_tuple(result, ("b0", "a1", "d"), name=name)
    grading.expect_type(d, int, name="d", hint="d counts samples: make it an int, e.g. int(round(L / Ts))")
    if d != 8:
        raise grading.ExpectationFailed(f"d = {d}, but a dead time of 8 s sampled every 1 s is 8 samples",
                                        hint="d = L / Ts, rounded to the nearest whole number")
    grading.expect_close(a1, -np.exp(-1 / 13.7), rtol=1e-9, name="a1")
    grading.expect_close(b0, 18.7 * (1 - np.exp(-1 / 13.7)), rtol=1e-9, name="b0")


# cell 01-dead-time-08
@grading.check("ex2-margins", points=2, library=["deadtime.margins"],
               hint="|Kc/(j w tau + 1)| = 1 gives wc; the phase of P at wc is -atan(tau wc) - wc L.")
def _check_margins_example(student):
    result = student.call("p_control_margins", 3.0, 2.0, 0.5)
    wc, DM = grading.expect_tuple(result, ("wc", "DM"), name="p_control_margins(3.0, 2.0, 0.5)")
    ref = dt.margins(3.0, dt.fopdt(1.0, 2.0, 0.5))
    grading.expect_close(wc, ref.wc, rtol=1e-6, name="wc")
    grading.expect_close(DM, ref.DM, rtol=1e-6, name="DM",
                         hint="your wc is right: PM = pi - atan(tau wc) - wc L, in radians, and DM = PM / wc.")


# cell 01-dead-time-12
import control


@grading.check("ex3-J", points=2, library=["deadtime.performance_index"],
               hint="the reference part starts at t_r + L, the disturbance part at t_p + 2L; do not forget the 1/2.")
def _check_J_example(student):
    P = dt.fopdt(1.0, 1.0, 1.0)
    ctrl = dt.LinearController.from_continuous(control.tf([0.6, 0.6], [1, 0]), 0.05)
    res = dt.simulate(P, ctrl, 60.0, r=dt.step(1.0, at=1.0), q=dt.step(-0.2, at=30.0))
    ref = dt.performance_index(res, t_r=1.0, t_p=30.0, L=1.0)
    J = student.call("J_index", res.t, res.r, res.y, 1.0, 30.0, 1.0)
    grading.expect_close(J, ref, rtol=1e-2, name="J_index(t, r, y, 1.0, 30.0, 1.0)")
