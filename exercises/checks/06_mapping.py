# The visible checks of 06_mapping.ipynb, written by `deadtime-exercises generate`: do not edit.
# grading.run("<name>") in the notebook runs one of them against your work.
# cell 06-mapping-04
PREDICTOR_LIBRARY = ["deadtime.ConstraintMapping", "deadtime.GPC"]
PREDICTOR_HINT = "start the recursion with s_0 = (1, 0) and s_-1 = (0, 1); g_j is the model's step response."


def _check_predictor(student, a, b, d, N, rng):
    call = f"first_order_predictor({a}, {b}, {N})"
    got = student.call("first_order_predictor", a, b, N)
    grading.expect_type(got, tuple, name=call, hint="return the three arrays as a tuple: return s1, s2, g")
    if len(got) != 3:
        raise grading.ExpectationFailed(f"`{call}` should return three arrays (s1, s2, g), got {len(got)} values",
                                        "shape")
    for i, (part, v) in enumerate(zip(("s1", "s2", "g"), got)):
        grading.expect_type(v, (np.ndarray, list, tuple), name=f"{call}[{i}]")
        if np.shape(v) != (N,):
            raise grading.ExpectationFailed(f"`{call}[{i}]` ({part}) should hold N = {N} numbers, one per "
                                            f"j = 1 ... N; got shape {np.shape(v)}", "shape")
    s1, s2, g = (np.asarray(v, dtype=float) for v in got)
    k = 30
    u = rng.normal(size=k + d + N + 2)
    du_k = 0.4
    u[k] = u[k - 1] + du_k
    u[k + 1:] = u[k]                                      # control held after k
    y = lfilter(np.r_[np.zeros(d + 1), b], [1.0, a], u)  # the model itself
    free = u.copy(); free[k:] = u[k - 1]
    yf = lfilter(np.r_[np.zeros(d + 1), b], [1.0, a], free)
    pred = s1 * yf[k + d] + s2 * yf[k + d - 1] + g * du_k
    grading.expect_array(pred, y[k + d + 1:k + d + 1 + N], rtol=1e-8, atol=1e-10,
                         name=f"your predictions for a={a}, b={b}, d={d}")


@grading.check("ex1-predictor", points=2, library=PREDICTOR_LIBRARY, hint=PREDICTOR_HINT)
def _check_predictor_example(student):
    _check_predictor(student, -0.9, 0.09, 10, 9, np.random.default_rng(1))


# cell 06-mapping-08
INTERVAL_LIBRARY = ["deadtime.output_bounds", "deadtime.control_interval"]
INTERVAL_HINT = "the output limit gives one bound per j; keep the tightest, then combine with eq. (3.29)."


def _check_interval(student, f, g, u_prev, u_lim, du_lim, y_lim):
    got = student.call("u_interval", f, g, u_prev, u_lim, du_lim, y_lim)
    grading.expect_type(got, tuple, name="u_interval(...)", hint="return the two bounds as a tuple: return U_min, U_max")
    if len(got) != 2:
        raise grading.ExpectationFailed(f"`u_interval(...)` should return two numbers (U_min, U_max), got {len(got)} "
                                        "values", "shape")
    u_y = dt.output_bounds(f, g, u_prev, y_lim)
    lo, hi, *_ = dt.control_interval(u_prev, dt.Limits(u=u_lim, du=du_lim), u_y)
    grading.expect_array(list(got), [lo, hi], atol=1e-10, name=f"(U_min, U_max) for u_prev={u_prev:.4g}")


@grading.check("ex2-interval", points=2, library=INTERVAL_LIBRARY, hint=INTERVAL_HINT)
def _check_interval_example(student):
    g = 0.1 * np.arange(1, 10)                            # the IPDT of section 3.2.2: g_j = 0.1 j
    f = np.linspace(0.9, 1.05, 9)
    _check_interval(student, f, g, 0.3, (-0.1, 0.6), (-0.1, 0.1), (0.0, 1.1))


# cell 06-mapping-12
import functools


@functools.cache
def _reference_run(N):
    """The simulation with the library's PID + ER + mapping of horizon N (the same for every student)."""
    return run(dt.pid_from_fsp(P, 0.72).controller(0.1, antiwindup="ER", limits=lim, mapping=N))


@grading.check("ex3-pid-cm", points=2, timeout=60,
               hint="pid.controller(Ts, antiwindup=..., limits=..., mapping=N); the limits include y.")
def _check_pid_cm(student):
    c = student.call("pid_er_cm", 9)
    if c is None:
        raise grading.ExpectationFailed("`pid_er_cm(9)` returned None: write the function's body (it still returns "
                                        "None)", "missing")
    if not isinstance(c, grading.observe.Opaque):
        raise grading.ExpectationFailed(f"`pid_er_cm(9)` should return a controller (what pid.controller(...) "
                                        f"returns), got {type(c).__name__}", "type")
    ref = _reference_run(9)
    grading.expect_array(student.evaluate("run(pid_er_cm(9)).u_applied"), ref.u_applied, atol=1e-9,
                         name="the applied control with N = 9")
    grading.expect_close(student.evaluate("run(pid_er_cm(9)).y.max()"), ref.y.max(), atol=1e-9,
                         name="the largest output with N = 9")
