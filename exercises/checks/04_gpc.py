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
