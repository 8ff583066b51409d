# The visible checks of 03_pid_from_fsp.ipynb, written by `deadtime-exercises generate`: do not edit.
# grading.run("<name>") in the notebook runs one of them against your work.
# cell 03-pid-from-fsp-04
_PID_HINTS = {
    "Ti": "Ti is the Padé-based beta of the FSP filter (eq. 2.18), not the exact beta.",
    "Td": "Td = L/2.",
    "kc": "your Ti is right: check how eq. (2.18) gives kc from Ti, K, L and T0.",
    "alpha": "check the brackets of the alpha formula of eq. (2.18).",
}


@grading.check("ex1-pid", points=2, library=["deadtime.pid_from_fsp", "deadtime.fsp_tuning"])
def _check_pid_case_study(student):
    result = student.call("pid_stable", 1.0, 0.62, 2.7, 2.0)
    kc, Ti, Td, alpha = grading.expect_tuple(result, ("kc", "Ti", "Td", "alpha"), name="pid_stable(1, 0.62, 2.7, 2)")
    grading.expect_close(Ti, 1.758, atol=1e-3, name="Ti", hint=_PID_HINTS["Ti"])
    grading.expect_close(Td, 1.35, atol=1e-9, name="Td", hint=_PID_HINTS["Td"])
    grading.expect_close(kc, 0.3557, atol=1e-3, name="kc", hint=_PID_HINTS["kc"])
    grading.expect_close(alpha, 1.3056, atol=1e-3, name="alpha", hint=_PID_HINTS["alpha"])


# cell 03-pid-from-fsp-08
@grading.check("ex2-tustin", points=2,
               library=["control.sample_system", "scipy.signal.cont2discrete", "scipy.signal.bilinear",
                        "deadtime.SeriesPID.controller"])
def _check_tustin_example(student):
    name = "tustin_pid(0.99, 2.44, 0.5, 0.21, 0.1)"
    num, den = grading.expect_tuple(student.call("tustin_pid", 0.99, 2.44, 0.5, 0.21, 0.1), ("num", "den"), name=name)
    ref = control.sample_system(dt.SeriesPID(0.99, 2.44, 0.5, 0.21).tf()[0], 0.1, method="tustin")
    rnum, rden = ref.num[0][0] / ref.den[0][0][0], ref.den[0][0] / ref.den[0][0][0]
    grading.expect_array(den, rden, rtol=1e-9, name="den",
                         hint="after multiplying by (z + 1)^2, the denominator is Ti c (z - 1)(z + 1 + c alpha Td (z - 1)), "
                              "c = 2/Ts; divide num and den by its leading coefficient, so that den[0] == 1.")
    grading.expect_array(num, rnum, rtol=1e-9, name="num",
                         hint="your den is right: after multiplying by (z + 1)^2 the numerator is "
                              "kc (z + 1 + c Ti (z - 1))(z + 1 + c Td (z - 1)), c = 2/Ts, divided by the same "
                              "leading coefficient as den.")


# cell 03-pid-from-fsp-12
BRACKET_HINT = ("brentq needs gap(a) and gap(b) of opposite signs: Ms is large for small T0 and tends to 1 for "
                "large T0.")


def _T0_for_Ms(student, P, target):
    """The student's T0_for_Ms(P, target); brentq's complaint about its bracket gets the bracket hint."""
    try:
        return student.call("T0_for_Ms", P, target)
    except grading.StudentError as exc:
        if "different signs" in exc.text:
            raise grading.ExpectationFailed(exc.message(), hint=BRACKET_HINT) from None
        raise


def _Ms_of(P, T0, name):
    """Ms of the loop with the PID that dt.pid_from_fsp tunes for T0 (a T0 it refuses fails the check)."""
    grading.expect_type(T0, float, name=name)
    try:
        return dt.margins(dt.pid_from_fsp(P, T0), P).Ms
    except ValueError as exc:
        raise grading.ExpectationFailed(f"`{name}` = {T0:.4g}, a T0 for which dt.pid_from_fsp has no PID: {exc}",
                                        hint="return the root of gap(T0) that brentq finds, within the bracket") from None


@grading.check("ex3-T0", points=2, timeout=60,
               hint="return the root T0 of gap(T0) = dt.margins(dt.pid_from_fsp(plant, T0), plant).Ms - Ms_target "
                    "(the PID's Ms, not the FSP's), found to a tight tolerance (xtol=1e-6).")
def _check_T0_ipdt(student):
    P, target = dt.ipdt(1.0, 1.0), 1.9
    T0 = _T0_for_Ms(student, P, target)
    Ms = _Ms_of(P, T0, "T0_for_Ms(ipdt(1, 1), 1.9)")
    grading.expect_close(Ms, 1.9, atol=1e-4, name="Ms at your T0")
    grading.expect_close(T0, 1.78, atol=0.01, name="T0 (the thesis prints 1.78 s)")
