# The visible checks of 05_antiwindup.ipynb, written by `deadtime-exercises generate`: do not edit.
# grading.run("<name>") in the notebook runs one of them against your work.
# cell 05-antiwindup-04
_ER_LIBRARY = ["deadtime.LinearController", "deadtime.antiwindup.AntiWindupLaw", "deadtime.antiwindup.ControlPath",
               "deadtime.antiwindup.BackCalculationPID", "deadtime.antiwindup.ReferenceFilter"]

_ER_HINTS = {"u": "u is the control to apply, clipped to [u_min, u_max]",
             "e_stored": "e_stored is the error to store: the original e when nothing saturates, the recalculated "
                         "one of eq. (2.64) otherwise"}

def _run_er(er_step, b, a, r, y, lo, hi):
    q, s = len(b) - 1, len(a) - 1
    e_past, u_past, out = [0.0] * q, [0.0] * s, []
    for rk, yk in zip(r, y):
        e_k = rk - yk
        call = (f"er_step({np.round(b, 4).tolist()}, {np.round(a, 4).tolist()}, {np.round(e_past, 4).tolist()}, "
                f"{np.round(u_past, 4).tolist()}, {e_k:.4g}, {lo:g}, {hi:g})")
        u, e = grading.expect_tuple(er_step(b, a, list(e_past), list(u_past), e_k, lo, hi), ("u", "e_stored"),
                                    name=call, numbers=True, hints=_ER_HINTS)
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
    Kp, Ki, Kd, Tf = grading.expect_tuple(got, ("Kp", "Ki", "Kd", "Tf"), name=call, numbers=True)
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
    if not isinstance(got, (list, tuple)) and np.ndim(got) == 0:        # a single number: A' = [number]
        got = [got]
    got = grading.expect_coefficients(got, name=call, hint=only_quotient)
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


def _compare_in_closed_loop(plant, r, n, student_step, library_step, reference):
    """The student's control law and the library's, each in its own closed loop on the plant
    y(k) = p y(k-1) + K (1 - p) u(k-1-d), for n samples; fails at the first sample where they differ.

    student_step(r_k, y_k) -> (call, u, {part: value}) runs the student's step on its loop's output;
    library_step(r_k, y_k) -> (u, {part: value}, where) runs the library's on its own, `where` saying what
    the library did at that sample (for the message); `reference` names the library's law.
    """
    K, p, d = plant
    ys = yl = 0.0
    us_hist, ul_hist = [0.0] * (d + 1), [0.0] * (d + 1)        # u(k-1), ..., u(k-1-d)
    for k in range(n):
        if k:
            ys = p * ys + K * (1 - p) * us_hist[d]
            yl = p * yl + K * (1 - p) * ul_hist[d]
        rk = r(k)
        call, u_s, mine = student_step(rk, ys)
        u_l, ref, where = library_step(rk, yl)
        for part, got in mine.items():
            if not np.isclose(got, ref[part], rtol=1e-9, atol=1e-9):
                raise grading.ExpectationFailed(
                    f"at sample {k} of the closed loop {call} gives {part} = {got:.6g}, but {reference} gives "
                    f"{ref[part]:.6g}; {where}.")
        us_hist = [u_s] + us_hist[:-1]
        ul_hist = [u_l] + ul_hist[:-1]


def _bc_loop(student, gains, Tt, lo, hi, r, plant, n):
    """bc_step and the library's BackCalculationPID, each in its own closed loop (_compare_in_closed_loop)."""
    Kp, Ki, Kd, Tf = (float(gains[k]) for k in ("Kp", "Ki", "Kd", "Tf"))
    law = dt.antiwindup.BackCalculationPID(Kp, Ki, Kd, Tf, Ts=Ts, Tt=Tt, method="backward")
    past = {"e": 0.0, "ui": 0.0, "ud": 0.0}                     # what bc_step gets back at the next sample

    def mine(rk, y):
        e = rk - y
        call = (f"bc_step({e:.4g}, {past['e']:.4g}, {past['ui']:.4g}, {past['ud']:.4g}, {Kp:.4g}, {Ki:.4g}, "
                f"{Kd:.4g}, {Tf:.4g}, {Ts:g}, {Tt:.4g}, {lo:.4g}, {hi:.4g})")
        u, ui, ud = grading.expect_tuple(
            student.call("bc_step", e, past["e"], past["ui"], past["ud"], Kp, Ki, Kd, Tf, Ts, Tt, lo, hi),
            ("u", "ui", "ud"), name=call, numbers=True)
        past.update(e=e, ui=ui, ud=ud)
        return call, u, {"u": u, "ui": ui, "ud": ud}

    def library(rk, y):
        u = law.compute(rk - y)
        u_r = min(max(u, lo), hi)
        law.correct(u_r)
        where = ("the control is saturated here (Algorithm 1, lines 6-9, and eq. 2.57)" if u_r != u else
                 "the control is inside its limits here (eqs. 2.53-2.56)")
        return u_r, {"u": u_r, "ui": law.u_i, "ud": law.u_d}, where

    _compare_in_closed_loop(plant, r, n, mine, library, "the back-calculation PID")


@grading.check("ex5-bc", points=2, library=_BC_LIBRARY,
               hint="u_i*(k) = u_i(k-1) + [K_i e(k) + (u_r(k) - u(k))/T_t] T_s, with the T_s that line 8 of "
                    "Algorithm 1 drops (see the errata page).")
def _check_bc(student):
    # 40 samples (40 calls): a step of 0.5 that saturates at u_max = 0.6, then back to 0, which saturates at 0
    _bc_loop(student, par, 0.68, 0.0, 0.6, lambda k: 0.5 if k < 30 else 0.0, (0.9, 0.9, 2), 40)


# cell 05-antiwindup-28
_RG_LIBRARY = ["deadtime.LinearController", "deadtime.antiwindup.AntiWindupLaw", "deadtime.antiwindup.ControlPath",
               "deadtime.antiwindup.ReferenceFilter"]


def _rg_loop(student, b, a, F, lo, hi, r, plant, n):
    """rg_step and the library's reference governor, each in its own closed loop (_compare_in_closed_loop)."""
    lib = dt.LinearController((b, a), Ts=Ts, F=F, antiwindup="RG", limits=dt.Limits(u=(lo, hi)))
    past = {"state": None}                                      # the state rg_step returned at the last sample

    def mine(rk, y):
        call = f"rg_step(b, a, F, state, {rk:.4g}, {y:.4g}, {lo:.4g}, {hi:.4g})"
        u, r_star, past["state"] = grading.expect_tuple(
            student.call("rg_step", b, a, F, past["state"], rk, y, lo, hi), ("u", "r_star", "state"), name=call,
            numbers=("u", "r_star"))
        return call, u, {"u": u, "r_star": r_star}

    def library(rk, y):
        u = lib.compute(rk, y)
        lib.update(u)
        where = ("the control is on a limit here, so the governor changes the reference (eq. 2.73)"
                 if lib.path.active_limit else
                 "the control is inside its limits here: r_star = r, and u is eq. (2.70) with the stored values")
        return u, {"u": u, "r_star": lib.path.r_governed}, where

    _compare_in_closed_loop(plant, r, n, mine, library, "the reference governor")


@grading.check("ex6-rg", points=2, library=_RG_LIBRARY,
               hint="the governed reference enters F: the filter's stored input becomes r* and its stored output "
                    "r_f* = y + (u_r - u_aux)/b_c0 (eq. 2.73).")
def _check_rg(student):
    # 40 samples (40 calls): a step of 0.5 that saturates at u_max = 0.6, then back to 0, which saturates at 0
    _rg_loop(student, b_pid, a_pid, F_pid, 0.0, 0.6, lambda k: 0.5 if k < 30 else 0.0, (0.9, 0.9, 2), 40)
