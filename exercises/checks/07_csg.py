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
