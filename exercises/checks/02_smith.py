# The visible checks of 02_smith.ipynb, written by `deadtime-exercises generate`: do not edit.
# grading.run("<name>") in the notebook runs one of them against your work.
# cell 02-smith-04
def _expect_samples(value, n, name):
    """`value` as an array of n samples (else a clear failure: None, not an array, wrong length)."""
    grading.expect_type(value, (np.ndarray, list, tuple), name=name)
    if np.shape(value) != (n,):
        raise grading.ExpectationFailed(f"`{name}` should hold one value per sample, shape ({n},), "
                                        f"got shape {np.shape(value)}", "shape")
    return np.asarray(value)


@grading.check("ex1-prediction", points=2,
               library=["deadtime.FilteredSmithPredictor.predict", "deadtime.FilteredSmithPredictor.advance"],
               hint="nominally y = P_n u, so y_p = G_n u: G_n(z) is P_n(z) without the z^-d, "
                    "drop the first d coefficients of model.num.")
def _check_prediction_nominal(student):
    P, Ts = dt.fopdt(1.0, 2.0, 1.0), 0.1
    fsp = dt.fsp_tuning(P, 1.0).controller(Ts)
    res = dt.simulate(P, fsp, 12.0, r=dt.step(1.0, 0.5))
    name = "fsp_prediction(y, u, fsp.model, fsp.Fr)"
    yp = student.call("fsp_prediction", res.y.copy(), res.u_applied.copy(), fsp.model, fsp.Fr)
    yp = _expect_samples(yp, len(res.y), name)
    d = fsp.model.d
    # nominal, no disturbance: the prediction is the output d samples ahead (eq. 2.5)
    grading.expect_array(yp[:-d], res.y[d:], atol=1e-8, name="y_p(k) against y(k + d)")


# cell 02-smith-08
@grading.check("ex2-offset", points=2,
               hint="H_yq(s) = P_n [1 - C P_n/(1 + C G_n)]; multiply by q0/s and let s -> 0.")
def _check_offset_example(student):
    K, KG, L, q0 = 5.0, 1.0, 1.0, 0.5
    value = student.call("sp_load_offset", K, KG, L, q0)
    grading.expect_type(value, float, name="sp_load_offset(5, 1, 1, 0.5)")
    sp = dt.SmithPredictor(dt.ipdt(KG, L), K, Ts=0.01)
    res = dt.simulate(dt.ipdt(KG, L), sp, 40.0, r=1.0, q=dt.step(q0, 10.0))
    grading.expect_close(value, res.y[-1] - 1.0, rtol=1e-3, name="sp_load_offset(5, 1, 1, 0.5)")


# cell 02-smith-12
@grading.check("ex3-beta", points=2, library=["deadtime.fsp_tuning"],
               hint="H_yq = P_n [1 - e^(-Ls) F_r(s)/(1 + s T0)]: make the bracket zero at s = -1/T and solve for beta.")
def _check_beta_example(student):
    value = student.call("beta_stable", 1.0, 1.0, 0.5)
    grading.expect_type(value, float, name="beta_stable(1, 1, 0.5)")
    # the load response must not have a pole at s = -1/T: its bracket vanishes there
    s = -1.0
    bracket = 1 - np.exp(-s) * (1 + value * s) / (1 + 0.5 * s) ** 2
    assert abs(bracket) < 1e-9, (f"with beta = {value:.4g}, 1 - e^(-Ls) F_r/(1 + s T0) is {bracket:.3g} at s = -1/T, "
                                 "so the slow pole stays in H_yq")
