# The visible checks of 05_antiwindup.ipynb, written by `deadtime-exercises generate`: do not edit.
# grading.run("<name>") in the notebook runs one of them against your work.
# cell 05-antiwindup-04
_ER_LIBRARY = ["deadtime.LinearController", "deadtime.antiwindup.AntiWindupLaw", "deadtime.antiwindup.ControlPath",
               "deadtime.antiwindup.BackCalculationPID", "deadtime.antiwindup.ReferenceFilter"]

def _er_pair(res, call):
    """The student's (u, e_stored) as two floats, or a failure about the form of what er_step returned."""
    if res is None:
        raise grading.ExpectationFailed(f"`{call}` returned None instead of the pair (u, e_stored)", "missing",
                                        hint="every path of er_step must end with return u, e (the clipped one too)")
    grading.expect_type(res, tuple, name=call, hint="return the pair as a tuple: return u, e")
    if len(res) != 2:
        raise grading.ExpectationFailed(f"`{call}` returned {len(res)} values; it should return the pair "
                                        "(u, e_stored)", "shape")
    if res[0] is None and res[1] is None:
        raise grading.ExpectationFailed(f"`{call}` returned (None, None): write the function's body (it still "
                                        "returns the stub)", "missing")
    for v, part, hint in ((res[0], "u", "u is the control to apply, clipped to [u_min, u_max]"),
                          (res[1], "e_stored", "e_stored is the error to store: the original e when nothing "
                                               "saturates, the recalculated one of eq. (2.64) otherwise")):
        if v is None:
            raise grading.ExpectationFailed(f"`{call}` returned None as {part}", "missing", hint=hint)
        grading.expect_type(v, float, name=f"the {part} returned by {call}", hint=hint)
    return float(res[0]), float(res[1])

def _run_er(er_step, b, a, r, y, lo, hi):
    q, s = len(b) - 1, len(a) - 1
    e_past, u_past, out = [0.0] * q, [0.0] * s, []
    for rk, yk in zip(r, y):
        e_k = rk - yk
        call = (f"er_step({np.round(b, 4).tolist()}, {np.round(a, 4).tolist()}, {np.round(e_past, 4).tolist()}, "
                f"{np.round(u_past, 4).tolist()}, {e_k:.4g}, {lo:g}, {hi:g})")
        u, e = _er_pair(er_step(b, a, list(e_past), list(u_past), e_k, lo, hi), call)
        e_past = ([e] + e_past)[:q]
        u_past = ([u] + u_past)[:s]
        out.append(u)
    return np.array(out)

def _library_er(b, a, r, y, lo, hi):
    c = dt.LinearController((b, a), Ts=0.1, antiwindup="ER")
    out = []
    for rk, yk in zip(r, y):
        u = min(max(c.compute(rk, yk), lo), hi)
        c.update(u)
        out.append(u)
    return np.array(out)

@grading.check("ex1-er", points=2, library=_ER_LIBRARY,
               hint="eq. (2.64): the new e(k) is the error that makes eq. (2.59) give exactly the clipped u(k).")
def _check_er_pi(student):
    b, a = [1.2, -1.0], [1.0, -1.0]
    r = np.r_[np.zeros(5), np.ones(40), -np.ones(40)]
    y = 0.5 * np.sin(np.arange(r.size) / 7.0)
    grading.expect_array(_run_er(student.function("er_step"), b, a, r, y, -0.5, 0.8),
                         _library_er(b, a, r, y, -0.5, 0.8), atol=1e-9, name="the controls of a saturating PI")


# cell 05-antiwindup-08
def _check_parallel(student, kc, Ti, Td, alpha):
    call = f"parallel_gains({kc}, {Ti}, {Td}, {alpha})"
    got = student.call("parallel_gains", kc, Ti, Td, alpha)
    grading.expect_type(got, tuple, name=call, hint="return the four numbers as a tuple: return Kp, Ki, Kd, Tf")
    if len(got) != 4:
        raise grading.ExpectationFailed(f"`{call}` returned {len(got)} values; it should return (Kp, Ki, Kd, Tf)",
                                        "shape")
    for part, v in zip(("Kp", "Ki", "Kd", "Tf"), got):
        grading.expect_type(v, float, name=f"the returned {part}")
    Kp, Ki, Kd, Tf = (float(v) for v in got)
    s = 1j * np.logspace(-2, 2, 30)
    series = dt.SeriesPID(kc, Ti, Td, alpha)(s)
    grading.expect_array(Kp + Ki / s + Kd * s / (Tf * s + 1), series, rtol=1e-9,
                         name=f"your parallel PID's frequency response (kc={kc}, Ti={Ti}, Td={Td}, alpha={alpha})")

@grading.check("ex2-parallel", points=1, library=["deadtime.SeriesPID.parallel"],
               hint="Ki = kc/Ti; compare the s^2 and s coefficients for Kp and Kd.")
def _check_parallel_example(student):
    _check_parallel(student, 0.8715, 0.8853, 0.5, 0.2399)


# cell 05-antiwindup-12
def _check_velocity(student, a):
    call = f"velocity_denominator({np.round(a, 4).tolist()})"
    got = student.call("velocity_denominator", list(a))
    grading.expect_type(got, (np.ndarray, list, tuple, float), name=call,
                        hint="return the coefficients of A' (ascending powers of z^-1) as an array or a list")
    only_quotient = ("return only the coefficients of A' (numpy's polydiv returns the pair (quotient, remainder): "
                     "keep the quotient)")
    try:
        got = np.atleast_1d(np.asarray(got, dtype=float))
    except (TypeError, ValueError):
        raise grading.ExpectationFailed(f"`{call}` should return an array of numbers, got {got!r}"[:300], "type",
                                        hint=only_quotient) from None
    if got.ndim != 1:
        raise grading.ExpectationFailed(f"`{call}` should return one row of coefficients, got shape {got.shape}",
                                        "shape", hint=only_quotient)
    back = np.polynomial.polynomial.polymul(got, [1.0, -1.0])
    grading.expect_array(back[:len(a)], np.asarray(a, dtype=float), atol=1e-10,
                         name=f"(1 - z^-1) times your A' for A_c = {np.round(a, 4).tolist()}")

@grading.check("ex3-velocity", points=1, library=["deadtime.antiwindup.AntiWindupLaw"],
               hint="divide A_c by [1, -1] (numpy.polynomial.polynomial.polydiv, ascending powers).")
def _check_velocity_pid(student):
    _check_velocity(student, [1.0, -1.4117, 0.4117])


# cell 05-antiwindup-16
import functools

def _reference_error(scheme, seeds):
    errs = []
    for seed in seeds:
        res = dt.simulate(P, pid.controller(0.1, antiwindup=scheme), 60.0, r=dt.step(0.9, 12.0), limits=limits,
                          noise_var=0.05, seed=seed)
        errs.append(np.mean((res.r - res.y)[res.t > 30]))
    return float(np.mean(errs))

@functools.lru_cache(maxsize=None)
def _reference_best():
    """The scheme with the smallest mean error over the seeds 0, 1, 2 (computed once per process)."""
    return min(("IA", "BC", "ER"), key=lambda s: _reference_error(s, range(3)))

@grading.check("ex4-noise", points=2, timeout=60,
               hint="only samples after t = 30 s count; pass antiwindup=scheme to pid.controller and seed=seed to "
                    "dt.simulate.")
def _check_noise(student):
    grading.expect_close(student.call("mean_error", "ER", [0, 1]), _reference_error("ER", [0, 1]), atol=1e-9,
                         name='mean_error("ER", [0, 1])')
    best = student.value("best")
    grading.expect_type(best, str, name="best", hint='best is the name of a scheme, a string: "IA", "BC" or "ER"')
    if best != _reference_best():
        raise grading.ExpectationFailed(
            f"best = {best!r}, but that is not the scheme with the smallest mean error",
            hint='compare mean_error(scheme, range(3)) for "IA", "BC" and "ER" and keep the smallest '
                 "(min(..., key=...)).")


# cell 05-antiwindup-23
_BC_LIBRARY = ["deadtime.antiwindup.BackCalculationPID", "deadtime.antiwindup.ControlPath",
               "deadtime.LinearController"]


def _bc_triple(res, call):
    """The student's (u, ui, ud) as three floats, or a failure about the form of what bc_step returned."""
    if res is None or (isinstance(res, tuple) and res and all(v is None for v in res)):
        raise grading.ExpectationFailed(f"`{call}` returned None: write the function's body", "missing",
                                        hint="every path of bc_step must end with return u, ui, ud")
    grading.expect_type(res, tuple, name=call, hint="return the three numbers as a tuple: return u, ui, ud")
    if len(res) != 3:
        raise grading.ExpectationFailed(f"`{call}` returned {len(res)} values; it should return (u, ui, ud)",
                                        "shape")
    for v, part in zip(res, ("u", "ui", "ud")):
        if v is None:
            raise grading.ExpectationFailed(f"`{call}` returned None as {part}", "missing")
        grading.expect_type(v, float, name=f"the {part} returned by {call}")
    return tuple(float(v) for v in res)


def _bc_loop(student, gains, Tt, lo, hi, r, plant, n):
    """bc_step and the library's BackCalculationPID, each in its own closed loop on the plant
    y(k) = p y(k-1) + K (1 - p) u(k-1-d); stops at the first sample where they differ."""
    Kp, Ki, Kd, Tf = (float(gains[k]) for k in ("Kp", "Ki", "Kd", "Tf"))
    K, p, d = plant
    law = dt.antiwindup.BackCalculationPID(Kp, Ki, Kd, Tf, Ts=Ts, Tt=Tt, method="backward")
    ys = yl = 0.0
    us_hist, ul_hist = [0.0] * (d + 1), [0.0] * (d + 1)        # u(k-1), ..., u(k-1-d)
    e_prev, ui, ud = 0.0, 0.0, 0.0
    for k in range(n):
        if k:
            ys = p * ys + K * (1 - p) * us_hist[d]
            yl = p * yl + K * (1 - p) * ul_hist[d]
        rk = r(k)
        e = rk - ys
        call = (f"bc_step({e:.4g}, {e_prev:.4g}, {ui:.4g}, {ud:.4g}, {Kp:.4g}, {Ki:.4g}, {Kd:.4g}, {Tf:.4g}, "
                f"{Ts:g}, {Tt:.4g}, {lo:.4g}, {hi:.4g})")
        u_s, ui_s, ud_s = _bc_triple(student.call("bc_step", e, e_prev, ui, ud, Kp, Ki, Kd, Tf, Ts, Tt, lo, hi), call)
        u_l = law.compute(rk - yl)
        u_lr = min(max(u_l, lo), hi)
        law.correct(u_lr)
        for got, ref, part in ((u_s, u_lr, "u"), (ui_s, law.u_i, "ui"), (ud_s, law.u_d, "ud")):
            if not np.isclose(got, ref, rtol=1e-9, atol=1e-9):
                where = ("the control is saturated here (Algorithm 1, lines 6-9, and eq. 2.57)" if u_lr != u_l else
                         "the control is inside its limits here (eqs. 2.53-2.56)")
                raise grading.ExpectationFailed(
                    f"at sample {k} of the closed loop {call} gives {part} = {got:.6g}, but the back-calculation "
                    f"PID gives {ref:.6g}; {where}.")
        e_prev, ui, ud = e, ui_s, ud_s
        us_hist = [u_s] + us_hist[:-1]
        ul_hist = [u_lr] + ul_hist[:-1]


@grading.check("ex5-bc", points=2, library=_BC_LIBRARY,
               hint="u_i*(k) = u_i(k-1) + [K_i e(k) + (u_r(k) - u(k))/T_t] T_s, with the T_s that line 8 of "
                    "Algorithm 1 drops (see the errata page).")
def _check_bc(student):
    # 40 samples (40 calls): a step of 0.5 that saturates at u_max = 0.6, then back to 0, which saturates at 0
    _bc_loop(student, par, 0.68, 0.0, 0.6, lambda k: 0.5 if k < 30 else 0.0, (0.9, 0.9, 2), 40)


# cell 05-antiwindup-28
_RG_LIBRARY = ["deadtime.LinearController", "deadtime.antiwindup.AntiWindupLaw", "deadtime.antiwindup.ControlPath",
               "deadtime.antiwindup.ReferenceFilter"]


def _rg_triple(res, call):
    """The student's (u, r_star, state), u and r_star as floats, or a failure about their form."""
    if res is None or (isinstance(res, tuple) and len(res) == 3 and res[0] is None and res[1] is None):
        raise grading.ExpectationFailed(f"`{call}` returned None: write the function's body", "missing",
                                        hint="every path of rg_step must end with return u, r_star, state")
    grading.expect_type(res, tuple, name=call, hint="return the three results as a tuple: return u, r_star, state")
    if len(res) != 3:
        raise grading.ExpectationFailed(f"`{call}` returned {len(res)} values; it should return (u, r_star, state)",
                                        "shape")
    for v, part in zip(res[:2], ("u", "r_star")):
        if v is None:
            raise grading.ExpectationFailed(f"`{call}` returned None as {part}", "missing")
        grading.expect_type(v, float, name=f"the {part} returned by {call}")
    return float(res[0]), float(res[1]), res[2]


def _rg_loop(student, b, a, F, lo, hi, r, plant, n):
    """rg_step and the library's reference governor, each in its own closed loop on the plant
    y(k) = p y(k-1) + K (1 - p) u(k-1-d); stops at the first sample where they differ."""
    K, p, d = plant
    lib = dt.LinearController((b, a), Ts=Ts, F=F, antiwindup="RG", limits=dt.Limits(u=(lo, hi)))
    ys = yl = 0.0
    us_hist, ul_hist = [0.0] * (d + 1), [0.0] * (d + 1)
    state = None
    for k in range(n):
        if k:
            ys = p * ys + K * (1 - p) * us_hist[d]
            yl = p * yl + K * (1 - p) * ul_hist[d]
        rk = r(k)
        call = f"rg_step(b, a, F, state, {rk:.4g}, {ys:.4g}, {lo:.4g}, {hi:.4g}) at sample {k}"
        u_s, r_s, state = _rg_triple(student.call("rg_step", b, a, F, state, rk, ys, lo, hi), call)
        u_l = lib.compute(rk, yl)
        lib.update(u_l)
        for got, ref, part in ((u_s, u_l, "u"), (r_s, lib.path.r_governed, "r_star")):
            if not np.isclose(got, ref, rtol=1e-9, atol=1e-9):
                where = ("the control is on a limit here, so the governor changes the reference (eq. 2.73)"
                         if lib.path.active_limit else
                         "the control is inside its limits here: r_star = r, and u is eq. (2.70) with the stored "
                         "values")
                raise grading.ExpectationFailed(
                    f"{call} gives {part} = {got:.6g}, but the reference governor gives {ref:.6g}; {where}.")
        us_hist = [u_s] + us_hist[:-1]
        ul_hist = [u_l] + ul_hist[:-1]


@grading.check("ex6-rg", points=2, library=_RG_LIBRARY,
               hint="the governed reference enters F: the filter's stored input becomes r* and its stored output "
                    "r_f* = y + (u_r - u_aux)/b_c0 (eq. 2.73).")
def _check_rg(student):
    # 40 samples (40 calls): a step of 0.5 that saturates at u_max = 0.6, then back to 0, which saturates at 0
    _rg_loop(student, b_pid, a_pid, F_pid, 0.0, 0.6, lambda k: 0.5 if k < 30 else 0.0, (0.9, 0.9, 2), 40)
