# The visible checks of 07_csg.ipynb, written by `deadtime-exercises generate`: do not edit.
# grading.run("<name>") in the notebook runs one of them against your work.
# cell 07-csg-04
GAINS_LIBRARY = ["deadtime.csg_constants", "deadtime.CSG"]
GAINS_HINT = "V = I - H^-1 a' a / (a H^-1 a'); its first row is [v_a, v_b]; mind the signs of gamma."


def _check_gains(student, Hm):
    got = student.call("csg_gains", Hm)
    grading.expect_type(got, tuple, name="csg_gains(H)", hint="return the two gains as a tuple: return K_du, K_u")
    if len(got) != 2:
        raise grading.ExpectationFailed(f"`csg_gains(H)` should return two numbers (K_du, K_u), got {len(got)} values",
                                        "shape")
    ref = dt.csg_constants(Hm)
    grading.expect_array(list(got), [ref["K_du"], ref["K_u"]], rtol=1e-8, name="(K_du, K_u)")


@grading.check("ex1-gains", points=1, library=GAINS_LIBRARY, hint=GAINS_HINT)
def _check_gains_example(student):
    _check_gains(student, H)


# cell 07-csg-08
ALG5_LIBRARY = ["deadtime.CSG", "deadtime.GPC.solve_qp"]
ALG5_HINT = "only a violation of the second increment needs the projection (d_x); then saturate Δu(k)."


def _qp_first(Hm, a, b, lims):
    g = dt.CSG(Hm, du_limits=lims, method="exact")
    return g.step(a, b, 0.0)


def _check_alg5(student, Hm, cases):
    for a, b, lims in cases:
        got = student.call("algorithm5", Hm, a, b, *lims)
        grading.expect_type(got, float, name="algorithm5(...)", hint="return Δu*(k) as one number (a float)")
        grading.expect_close(got, _qp_first(Hm, a, b, lims), atol=1e-9,
                             name=f"Δu*(k) for Δu_UC = ({a:.4g}, {b:.4g}), limits ({lims[0]:.4g}, {lims[1]:.4g})")


@grading.check("ex2-alg5", points=2, library=ALG5_LIBRARY, hint=ALG5_HINT)
def _check_alg5_example(student):
    _check_alg5(student, H, [(0.5, 2.0, (-1, 1)), (0.2, -3.0, (-1, 1)), (1.5, 0.3, (-1, 1)), (0.1, 0.2, (-1, 1))])


# cell 07-csg-12
def _example_input(student, du_name, u_name):
    """The student's (a, b) and u_prev, checked for form and for lying inside the limits."""
    du = student.value(du_name)
    grading.expect_type(du, (tuple, list, np.ndarray), name=du_name, hint=f"{du_name} = (a, b): two numbers")
    if np.shape(du) != (2,):
        raise grading.ExpectationFailed(f"`{du_name}` should hold two numbers (a, b), got shape {np.shape(du)}",
                                        "shape")
    a, b = (float(grading.expect_type(v, float, name=f"{du_name}[{i}]")) for i, v in enumerate(du))
    u_prev = float(grading.expect_type(student.value(u_name), float, name=u_name))
    if not 0.0 <= u_prev <= 14.0:
        raise grading.ExpectationFailed(f"{u_name} = {u_prev:g} must lie inside the magnitude limits [0, 14]",
                                        hint="u(k-1) is the control applied at the previous sample: it always "
                                             "lies inside the magnitude limits")
    return a, b, u_prev


@grading.check("ex3-clip", points=2,
               hint="let Δu_UC(k) be feasible but Δu_UC(k+1) far outside its limit: the cost couples the two moves.")
def _check_clip(student):
    a, b, u_prev = _example_input(student, "du_uc", "u_prev")
    qp = dt.CSG(H, (-1.0, 1.0), (0.0, 14.0)).step(a, b, u_prev)
    clip = min(max(a, max(-1.0, 0.0 - u_prev)), min(1.0, 14.0 - u_prev))
    assert abs(qp - clip) > 0.2, (f"for du_uc = ({a:g}, {b:g}) and u_prev = {u_prev:g} the clipped move {clip:.4f} and "
                                  f"the QP's {qp:.4f} differ by only {abs(qp - clip):.4f}")


# cell 07-csg-15
@grading.check("ex4-alg7", points=2, hint="Δu_UC(k+1) must break both its increment limit and its magnitude limit.")
def _check_alg7(student):
    a, b, u_prev7 = _example_input(student, "du_uc7", "u_prev7")
    qp = dt.CSG(H, (-1.0, 1.0), (0.0, 14.0)).step(a, b, u_prev7)
    th = dt.CSG(H, (-1.0, 1.0), (0.0, 14.0), method="thesis").step(a, b, u_prev7)
    assert abs(qp - th) > 0.01, f"Algorithm 7 gives {th:.5f} and the QP {qp:.5f}: they agree for this instance"


# cell 07-csg-22
import daqp

ALG6_LIBRARY = ["deadtime.CSG", "deadtime.csg_constants", "deadtime.GPC.solve_qp"]
ALG6_HINT = ("the active constraint bounds u(k+1) = u(k-1) + Δu(k) + Δu(k+1): take γ from its row a = [1, 1] "
             "(i = 6 of eq. 2.43), then K_f = -γ - 1 (eq. 5.25), and saturate Δu(k) to [u_min - u(k-1), "
             "u_max - u(k-1)].")


def _qp_magnitude(Hm, x0, x1, u_prev, lo, hi):
    """Δu*(k) of min ½(x - x_UC)' H (x - x_UC) subject to lo <= u(k), u(k+1) <= hi, solved by DAQP."""
    Hm = np.ascontiguousarray(Hm, dtype=float)
    A = np.array([[1.0, 0.0], [1.0, 1.0]])                   # u(k) - u(k-1) and u(k+1) - u(k-1)
    x, _, flag, _ = daqp.solve(Hm, np.ascontiguousarray(-Hm @ np.array([x0, x1])), A,
                               np.full(2, hi - u_prev), np.full(2, lo - u_prev), np.zeros(2, dtype=np.int32),
                               primal_tol=1e-12)
    assert flag >= 1, f"DAQP failed on this instance (flag {flag})"
    return float(x[0])


def _check_alg6(student, Hm, cases):
    for x0, x1, u_prev, lo, hi in cases:
        call = f"algorithm6(H, {x0:.4g}, {x1:.4g}, {u_prev:.4g}, {lo:.4g}, {hi:.4g})"
        got = student.call("algorithm6", Hm, x0, x1, u_prev, lo, hi)
        grading.expect_type(got, float, name=call, hint="return Δu*(k) as one number (a float)")
        qp = _qp_magnitude(Hm, x0, x1, u_prev, lo, hi)
        # the library's exact governor must agree with the solver (a check of the check)
        assert abs(dt.CSG(Hm, u_limits=(lo, hi)).step(x0, x1, u_prev) - qp) <= 1e-7 * max(1.0, abs(qp)), \
            f"the QP solver and dt.CSG disagree on {call}: report this to your instructor"
        grading.expect_close(got, qp, rtol=1e-7, atol=1e-7, name=call)


@grading.check("ex5-alg6", points=2, library=ALG6_LIBRARY, hint=ALG6_HINT)
def _check_alg6_example(student):
    _check_alg6(student, H, [(0.5, 1.0, 7.0, 0.0, 14.0),       # feasible: Δu*(k) = Δu_UC(k)
                             (3.0, 2.0, 12.0, 0.0, 14.0),      # u(k+1) above its limit
                             (-2.0, -3.0, 4.0, 0.0, 14.0),     # u(k+1) below
                             (9.0, 0.5, 7.0, 0.0, 14.0),       # u(k) and u(k+1) above
                             (-1.0, 9.0, 1.0, 0.0, 14.0),      # u(k) below, u(k+1) above
                             (0.2, -8.0, 7.0, 0.0, 14.0)])     # only u(k+1), far below


# cell 07-csg-27
PID_LIBRARY = ["deadtime.pid_from_gpc", "deadtime.GPCPID"]
PID_HINT = ("l_y = -K1 S and l_u = -K1 F (eq. 5.39); the PI is eq. 5.45 (Kp = l_y2), the PID eq. 5.48 (mind the "
            "signs of l_u1 - 1 and its powers).")


def _pid_polynomials(Kp, Ki, Kd, alpha, Ts):
    """Kp + Ki Ts/(1 - z^-1) + Kd/(alpha + Ts/(1 - z^-1)) (eq. 5.47) as (num, den) in z^-1, den[0] = 1."""
    Pn = np.polynomial.polynomial
    num, den = Pn.polyadd(Kp * np.array([1.0, -1.0]), [Ki * Ts]), np.array([1.0, -1.0])
    if Kd != 0.0:                                    # Kd (1 - z^-1) / ((alpha + Ts) - alpha z^-1)
        dd = np.array([alpha + Ts, -alpha])
        num, den = Pn.polyadd(Pn.polymul(num, dd), Pn.polymul(Kd * np.array([1.0, -1.0]), den)), Pn.polymul(den, dd)
    return num / den[0], den / den[0]


def _check_pid(student, plant, g):
    """gpc_pid_gains on the GPC g of the continuous plant: the gains, then the closed loop."""
    design = dt.pid_from_gpc(plant, g.N, float(g.lam[0]), Ts=g.Ts)
    call = f"gpc_pid_gains(K1, S, F, {g.Ts:.4g}) (the {design.kind} of a GPC with N = {g.N}, λ = {g.lam[0]:.3g})"
    got = student.call("gpc_pid_gains", g.K[0], g.S, g.F, g.Ts)
    grading.expect_type(got, tuple, name=call, hint="return the four gains as a tuple: return Kp, Ki, Kd, alpha")
    if len(got) != 4:
        raise grading.ExpectationFailed(f"`{call}` returned {len(got)} values; it should return (Kp, Ki, Kd, alpha)",
                                        "shape")
    for part, v in zip(("Kp", "Ki", "Kd", "alpha"), got):
        grading.expect_type(v, float, name=f"the {part} returned by {call}")
    for part, v, w in zip(("Kp", "Ki", "Kd", "alpha"), got, (design.Kp, design.Ki, design.Kd, design.alpha)):
        grading.expect_close(v, w, rtol=1e-6, atol=1e-9 * max(1.0, abs(design.Kp)), name=f"{part} of {call}")
    # the 2DOF PI/PID with these gains and the filter of eq. (5.40) must run the GPC's own closed loop
    n = 40
    own = dt.simulate(plant, dt.LinearController(_pid_polynomials(*(float(v) for v in got), g.Ts), Ts=g.Ts,
                                                   F=design.F), n * g.Ts, r=1.0)
    ref = dt.simulate(plant, dt.GPC(plant, g.N, 2, float(g.lam[0]), Ts=g.Ts), n * g.Ts, r=1.0)
    grading.expect_array(own.y, ref.y, rtol=1e-6, atol=1e-9,
                         name=f"the output of your {design.kind}'s closed loop, against the GPC's")


@grading.check("ex6-pid", points=2, library=PID_LIBRARY, hint=PID_HINT)
def _check_pid_example(student):
    _check_pid(student, pi_plant, gpc_pi)
    _check_pid(student, motor, gpc_motor)
