# The visible checks of 02_smith.ipynb, written by `deadtime-exercises generate`: do not edit.
# grading.run("<name>") in the notebook runs one of them against your work.
# cell 02-smith-04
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
    yp = grading.expect_shape(yp, len(res.y), name=name, what="one value per sample")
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


# cell 02-smith-18
def _fsp_filter(student, kind, T, L, T0):
    name = f'fsp_filter("{kind}", {T if T is None else format(T, ".4g")}, {L:.4g}, {T0:.4g})'
    return grading.expect_tuple(student.call("fsp_filter", kind, T, L, T0), ("beta", "Tf"), name=name,
                                types=(tuple, list), numbers=True)


@grading.check("ex4-filter", points=2, library=["deadtime.fsp_tuning"],
               hint="write the bracket 1 - e^(-Ls) F_r(s) T(s) with the table's F_r and T, and impose the "
                    "condition of the statement on it (for the unstable model at s = 1/T).")
def _check_filter_examples(student):
    # integrating model e^-s/s, T0 = 1 s
    beta, Tf = _fsp_filter(student, "integrating", None, 1.0, 1.0)
    grading.expect_close(Tf, 1.0, rtol=1e-12, name="Tf of the integrating model", hint="eq. 2.9: the pole is at -1/T0")
    slope = 1.0 + 2 * 1.0 - beta          # H_yq(0)/K_G = d/ds of the bracket at s = 0 = L + 2 T0 - beta
    assert abs(slope) < 1e-9, (f"with beta = {beta:.4g} the bracket has a simple zero only at s = 0: H_yq(0) = "
                               f"K_G (L + 2 T0 - beta) = {slope:.3g} K_G, so a load step q0 leaves that offset times q0. "
                               "Make the derivative of e^(-Ls)(1 + beta s)/(1 + s T0)^2 vanish at s = 0")
    # unstable model e^-0.4s/(s - 1), T0 = 1 s (the unstable plant of Fig. 6)
    T, L, T0 = 1.0, 0.4, 1.0
    beta, Tf = _fsp_filter(student, "unstable", T, L, T0)
    grading.expect_close(Tf, T0 * (2 + T0 / T), rtol=1e-12, name="Tf of the unstable model",
                         hint="eq. 2.10: Tf = tau_i = T0 (2 + T0/T), a product (the sentence after eq. 2.8 has a "
                              "misprint, see the errata page)")
    p = 1.0 / T
    bracket = 1 - np.exp(-L * p) * (1 + beta * p) / (1 + T0 * p) ** 2
    assert abs(bracket) < 1e-9, (f"with beta = {beta:.4g} the bracket 1 - e^(-Ls) F_r T is {bracket:.3g} at the "
                                 "unstable pole s = 1/T, so the pole stays in H_yq (the FSP is internally unstable). "
                                 "There F_r T = (1 + beta s)/(1 + s T0)^2")


# cell 02-smith-23
from deadtime.controller import DiscreteFilter


class _FSPWithS:
    # The FSP of Fig. 3 with a given S(z): u = C (F r - y_p), y_p = S u + F_r y; the controller protocol of dt.simulate.
    def __init__(self, fsp, S):
        self.Ts = fsp.Ts
        self.C, self.Fr, self.S = DiscreteFilter(*fsp.C), DiscreteFilter(*fsp.Fr), DiscreteFilter(*S)
        self.F = None if fsp.F is None else DiscreteFilter(*fsp.F)

    def reset(self):
        for f in (self.C, self.Fr, self.S, self.F):
            if f is not None:
                f.reset()

    def compute(self, r, y):
        y_p = self.S.peek() + self.Fr.step(y)
        return self.C.step((r if self.F is None else self.F.step(r)) - y_p)

    def update(self, u_applied):
        self.S.step(u_applied)


def _check_S(student, P, fsp, name):
    # the student's S for the FSP `fsp` of plant P: same S as the library, stable, and a loop that rejects a load step
    num, den = grading.expect_tuple(student.call("predictor_S", fsp.model, fsp.Fr), ("num", "den"), name=name,
                                    types=(tuple, list))
    num, den = (grading.expect_coefficients(c, name=f"{part} of {name}") for c, part in ((num, "num"), (den, "den")))
    den_z = np.trim_zeros(den, "b")
    if den_z.size == 0 or den_z[0] == 0:
        raise grading.ExpectationFailed(f"den of `{name}` must start with a non-zero coefficient (the constant term)")
    poles = np.roots(den_z)                               # D(z^-1) = 0  <=>  poles in z
    bad = poles[np.abs(poles) >= 1 - 1e-7]
    if bad.size:
        raise grading.ExpectationFailed(
            f"your S(z) from `{name}` has the pole(s) {np.round(bad, 4).tolist()} on or outside the unit circle: the "
            "predictor would be internally unstable",
            hint="the model pole z = p must leave S: divide Dr - z^-d Nr by model.a = [1, -p] with npoly.polydiv "
                 "(the remainder is zero) and do not multiply the denominator by model.a")
    if num[0] != 0:
        raise grading.ExpectationFailed(f"num of `{name}` should start with 0: S = G_n [1 - F_r z^-d] and G_n has the "
                                        "factor z^-1 (model.b multiplies u(k-1))")
    w = np.linspace(0.0, 0.98 * np.pi / fsp.Ts, 25)
    x = np.exp(-1j * w * fsp.Ts)                          # z^-1 on the unit circle, z = 1 included
    mine = npoly.polyval(x, num) / npoly.polyval(x, den)
    ref = npoly.polyval(x, fsp.S[0]) / npoly.polyval(x, fsp.S[1])
    grading.expect_close(mine, ref, rtol=1e-7, atol=1e-9 * np.max(np.abs(ref)), name=f"S(e^(jw Ts)) of {name}",
                         hint="S = z^-1 B(z^-1) (Dr - z^-d Nr) / ((1 - p z^-1) Dr): check the shift by d "
                              "(np.concatenate([np.zeros(model.d), Nr])) and the factor z^-1 of G_n")
    kw = dict(r=dt.step(1.0, 1.0), q=dt.step(-0.2, 10.0))
    t_end = max(30.0, 10.0 + 12 * max(fsp.design.T0, fsp.design.Tf))      # long enough to settle after the load
    res = dt.simulate(P, _FSPWithS(fsp, (num, den)), t_end, **kw)
    ref_run = dt.simulate(P, fsp, t_end, **kw)
    grading.expect_array(res.y, ref_run.y, atol=1e-6, name=f"the output of the FSP built with {name}")
    assert abs(res.r[-1] - res.y[-1]) < 1e-3, f"with {name} a load step leaves an offset of {res.r[-1] - res.y[-1]:.3g}"


# S(z) of a new model and filter comes only from building a predictor (its __init__); the S property
# also gives it away for a predictor built before the check.
_S_LIBRARY = ["deadtime.FilteredSmithPredictor", "deadtime.FilteredSmithPredictor.S"]


@grading.check("ex5-S", points=2, library=_S_LIBRARY)
def _check_S_examples(student):
    P = dt.ipdt(1.0, 1.0)                                  # e^-s/s, Ts = 0.1 s: p = 1, d = 10
    _check_S(student, P, dt.fsp_tuning(P, 1.0).controller(0.1), "predictor_S(model of e^-s/s, Fr)")
    P = dt.ufopdt(1.0, 1.0, 0.5)                           # e^-0.5s/(s - 1), Ts = 0.05 s: p = e^0.05, d = 10
    _check_S(student, P, dt.fsp_tuning(P, 0.5).controller(0.05), "predictor_S(model of e^-0.5s/(s - 1), Fr)")
