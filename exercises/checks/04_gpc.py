# The visible checks of 04_gpc.ipynb, written by `deadtime-exercises generate`: do not edit.
# grading.run("<name>") in the notebook runs one of them against your work.
# cell 04-gpc-04
@grading.check("ex1-G", points=2, library=["deadtime.GPC"],
               hint="G[i, l] = g(i-l+1) and 0 for l > i, with g1 = y(d+1) of the step response in the first row: "
                    "G is lower triangular (Toeplitz).")
def _check_G_ipdt(student):
    model = dt.c2d(dt.ipdt(1.0, 1.0), 0.1)       # 0.1 z^-10/(z - 1), eq. 3.30
    G = student.call("build_G", model, 9, 2)
    grading.expect_array(G, dt.GPC(model, N=9, Nu=2).G, rtol=1e-9, atol=1e-12, name="build_G(model, 9, 2)")


# cell 04-gpc-08
def _history(model, n, seed):
    rng = np.random.default_rng(seed)            # a seed, or the check's own generator
    u = rng.normal(size=n + 1)
    y = lfilter(model.num, model.a, u)
    return u[:n], y[:n + 1]

def _library_free_response(model, N, u_past, y_past):
    g = dt.GPC(model, N=N)
    k = len(y_past) - 1
    du = np.diff(np.r_[0.0, u_past])
    y1 = np.array([y_past[k - s] if k - s >= 0 else 0.0 for s in range(g.na + 1)])
    u1 = np.array([du[k - p] if k - p >= 0 else 0.0 for p in range(1, g.F.shape[1] + 1)])
    return g.free_response(y1, u1)

@grading.check("ex2-free", points=2, library=["deadtime.GPC"],
               hint="keep u at u(k-1) for all future samples; the first predicted sample is y(k+d+1).")
def _check_free_fopdt(student):
    model = dt.c2d(dt.fopdt(1.0, 2.0, 0.5), 0.1)
    u_past, y_past = _history(model, 40, 1)
    grading.expect_array(student.call("free_response", model, 8, u_past, y_past),
                         _library_free_response(model, 8, u_past, y_past), rtol=1e-8, atol=1e-10,
                         name="free_response(model, 8, u_past, y_past)")


# cell 04-gpc-12
_QP_LIBRARY = ["deadtime.GPC.solve_qp", "deadtime.GPC.qp_problem", "deadtime.GPC.qp_data", "deadtime.CSG"]

def _reference_move(g, f, r, u_prev, u_lim, du_lim):
    ref = dt.GPC(g.model, N=g.N, Nu=g.Nu, lam=g.lam, delta=g.delta, limits=dt.Limits(u=u_lim, du=du_lim))
    x, status = ref.solve_qp(f, r, u_prev)
    return x[0]

@grading.check("ex3-qp", points=2, timeout=60, library=_QP_LIBRARY,
               hint="without limits the first move would be 0.37 here: keep every du in du_lim and every "
                    "u_prev + cp.cumsum(du) in u_lim, and weigh the squared errors by gpc.delta, the squared "
                    "increments by gpc.lam.")
def _check_move_example(student):
    g = dt.GPC(dt.c2d(dt.ipdt(1.0, 1.0), 0.1), N=9, Nu=2, lam=5.0)
    f = np.full(9, 0.2)
    got = student.call("constrained_move", g, f, 1.0, 0.5, (-0.1, 0.6), (-0.1, 0.1))
    grading.expect_type(got, float, name="constrained_move(gpc, f, 1.0, 0.5, (-0.1, 0.6), (-0.1, 0.1))",
                        hint="return the first increment alone, as a number: float(du.value[0]).")
    grading.expect_close(got, _reference_move(g, f, 1.0, 0.5, (-0.1, 0.6), (-0.1, 0.1)), atol=1e-5,
                         name="the first increment")


# cell 04-gpc-18
_DTC_LIBRARY = ["deadtime.GPC", "deadtime.DTCGPC", "deadtime.FilteredSmithPredictor"]


def _mismatched_history(model, real, n, rng, noise=0.05):
    # n past controls and n + 1 measured outputs of the plant `real` (not the model), with noise
    u = rng.normal(size=n + 1)
    y = lfilter(real.num, real.a, u) + noise * rng.normal(size=n + 1)
    return u[:n], y[:n + 1]


def _library_dtc_free(model, N, Fr, u_past, y_past):
    # the free response of dt.DTCGPC after it has seen the same history
    g = dt.DTCGPC(model, N=N, Nu=1, lam=1.0, Fr=Fr)
    for y_k, u_k in zip(y_past[:-1], u_past):
        g.push_output(float(y_k))
        g.update(float(u_k))
    y1, u1 = g.push_output(float(y_past[-1]))
    return g.free_response(y1.copy(), u1.copy())


def _unit_gain_333():
    # eq. 3.33 with its gain rescaled to F_r(1) = 1 (errata): c (z - 0.977)/(z - 0.944)^2 in powers of z^-1
    c = (1 - 0.944) ** 2 / (1 - 0.977)
    return np.array([0.0, c, -c * 0.977]), np.array([1.0, -2 * 0.944, 0.944 ** 2])


def _check_dtc_free(student, model, real, N, Fr, n, rng, name):
    u_past, y_past = _mismatched_history(model, real, n, rng)
    got = student.call("dtc_free_response", model, N, Fr, u_past, y_past)
    ref = _library_dtc_free(model, N, Fr, u_past, y_past)
    if isinstance(got, np.ndarray) and got.shape == ref.shape:
        plain = _library_free_response(model, N, u_past, y_past)      # the GPC's free response from y itself
        if np.allclose(got, plain, rtol=1e-8, atol=1e-10):
            raise grading.ExpectationFailed(
                f"`{name}` is the GPC's free response from the measured y (exercise 2), not the DTC-GPC's",
                hint="form y_p(k) first (FSP prediction with the filter Fr), then run the predictor of the model "
                     "without dead time from y_p(k), y_p(k-1), ...")
    grading.expect_array(got, ref, rtol=1e-7, atol=1e-9 * max(1.0, np.max(np.abs(ref))), name=name)


@grading.check("ex4-dtc-free", points=2, library=_DTC_LIBRARY,
               hint="y_p(k) = G_n u + F_r (y - P_n u) uses u up to u(k-1); then f_1 = y_hat(k+1) from "
                    "y_hat(k) = y_p(k), y_hat(k-1) = y_p(k-1), ... with the coefficients of A~ = (1 - z^-1) A.")
def _check_dtc_free_ipdt(student):
    model = dt.c2d(dt.ipdt(1.0, 1.0), 0.1)                 # the DTC-GPC of section 3.2.2
    real = dt.c2d(dt.ipdt(1.2, 1.2), 0.1)                  # 20 % more gain and dead time (Fig. 21)
    _check_dtc_free(student, model, real, 15, _unit_gain_333(), 60, np.random.default_rng(4),
                    "dtc_free_response(model of e^-s/s, 15, Fr of eq. 3.33, u_past, y_past of 1.2e^-1.2s/s)")


# cell 04-gpc-23
import numpy.polynomial.polynomial as npoly


def _check_filter(student, zero, pole):
    name = f"dtc_filter({zero:.4g}, {pole:.4g})"
    num, den = grading.expect_tuple(student.call("dtc_filter", zero, pole), ("num", "den"), name=name,
                                    types=(tuple, list))
    num, den = (grading.expect_coefficients(c, name=f"{part} of {name}") for c, part in ((num, "num"), (den, "den")))
    grading.expect_close(np.sum(num) / np.sum(den), 1.0, rtol=1e-12, name=f"the static gain F_r(1) of {name}",
                         hint="at z = 1 the filter is c (1 - zero)/(1 - pole)^2: choose c so that this is 1")
    z = np.exp(1j * np.linspace(0.05, 3.1, 12))
    ref = (1 - pole) ** 2 / (1 - zero) * (z - zero) / (z - pole) ** 2
    grading.expect_close(npoly.polyval(1 / z, num) / npoly.polyval(1 / z, den), ref, rtol=1e-9,
                         name=f"F_r(e^(jw)) of {name}",
                         hint="in powers of z^-1: (z - zero)/(z - pole)^2 = (z^-1 - zero z^-2)/(1 - 2 pole z^-1 + "
                              "pole^2 z^-2), so num = [0, c, -c zero] and den = [1, -2 pole, pole^2]")


def _reference_margins(plant, Ts, N, lam, Fr):
    model = dt.c2d(plant, Ts)
    return (dt.margins(dt.GPC(model, N=N, Nu=1, lam=lam), plant).DM,
            dt.margins(dt.DTCGPC(model, N=N, Nu=1, lam=lam, Fr=Fr), plant).DM)


def _check_margins(student, plant, Ts, N, lam, Fr):
    name = f"delay_margins({plant}, {Ts:g}, {N}, {lam:g}, Fr)"
    got = grading.expect_tuple(student.call("delay_margins", plant, Ts, N, lam, Fr), ("DM_gpc", "DM_dtc"), name=name,
                               types=(tuple, list))
    ref = _reference_margins(plant, Ts, N, lam, Fr)
    for value, expected, which in zip(got, ref, ("DM_gpc", "DM_dtc")):
        grading.expect_close(value, expected, rtol=1e-6, name=f"{which} of {name}",
                             hint="sample the plant with dt.c2d(plant, Ts), build dt.GPC(model, N=N, Nu=1, lam=lam) "
                                  "and dt.DTCGPC(model, N=N, Nu=1, lam=lam, Fr=Fr), and take dt.margins(c, plant).DM "
                                  "of each (the continuous plant, not the model)")
    return got


@grading.check("ex5-filter", points=2, timeout=60)
def _check_filter_333(student):
    _check_filter(student, 0.977, 0.944)
    dm_gpc, dm_dtc = _check_margins(student, dt.ipdt(1.0, 1.0), 0.1, 15, 1.0, _unit_gain_333())
    assert dm_dtc > 10 * dm_gpc, f"the DTC-GPC's delay margin {dm_dtc:.3g} s should be far above the GPC's {dm_gpc:.3g} s"
