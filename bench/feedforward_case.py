"""Feedforward of the measured load in the case study of section 5.4 (issue 17, part 3): numbers for the chapter.

The DC motor ``P(s) = 2/(s^2 + 12 s + 24)`` at ``Ts = 0.02`` s with the GPC
tuning of section 5.4 (``N = 10``, ``Nu = 2``, ``lambda = 0``), limits
``du in [-1, 1]``, ``u in [0, 14]``; a reference step of 0.5 at 0.5 s and a
load step of 5 at the plant input at 1.5 s (Fig. 38). Without feedforward
the loop is that of Fig. 38 (PID + predictor + CSG = constrained GPC); with
it the load, measured at each sample, enters the GPC's predictions
(``GPC(..., disturbance="input")``) and the PID's two rows
(``pid_from_gpc(..., disturbance="input")``).

:func:`deadtime.simulate` gives a controller with a disturbance model the
load of each sample (``set_disturbance``) before it computes.

Prints J (per-sample scale, ``per_sample=True``), the load part of J alone,
the largest deviation of the output from the reference after the load step,
the time the output needs to come back within 2 % of the reference step,
and how close the PID + CSG is to the constrained GPC, move by move. For
contrast the same loops run without limits (the linear law; with
``lambda = 0`` its reference response asks for moves of hundreds, so only its
load part means much): there the feedforward of a load at the input is
``u_ff = -v`` and cancels the load exactly. Deterministic (no noise), about
a second. Run: ``python bench/feedforward_case.py``.
"""

from __future__ import annotations

import numpy as np

import deadtime as dt

PLANT = dt.DelayedTF([2.0], [1.0, 12.0, 24.0])
TS, N, LAM = 0.02, 10, 0.0
LIM = dt.Limits(u=(0.0, 14.0), du=(-1.0, 1.0))
T_R, T_P, T_END = 0.5, 1.5, 3.0
R, Q = dt.step(0.5, T_R), dt.step(5.0, T_P)


def run(controller):
    return dt.simulate(PLANT, controller, T_END, r=R, q=Q)


def summary(res):
    J = dt.performance_index(res, t_r=T_R, t_p=T_P, L=0.0, per_sample=True)
    after = res.t >= T_P - 1e-9
    J_load = 0.5 * float(np.sum(np.abs(res.r - res.y)[after]))           # the load part, per-sample scale
    dev = np.abs(res.y - res.r)[after]
    k_peak = int(np.argmax(dev))
    settled = np.nonzero(dev > 0.02 * 0.5)[0]                            # outside 2 % of the reference step
    t_settle = float(res.t[after][settled[-1] + 1] - T_P) if settled.size and settled[-1] + 1 < dev.size else 0.0
    return J, J_load, float(dev[k_peak]), float(res.t[after][k_peak]), t_settle


def main():
    rows = {}
    for lim in (LIM, None):
        for ff in (False, True):
            dist = "input" if ff else None
            design = dt.pid_from_gpc(PLANT, N=N, lam=LAM, Ts=TS, disturbance=dist)
            gpc = dt.GPC(design.gpc.model, N, Nu=2, lam=LAM, limits=lim, disturbance=dist)
            a = run(gpc)
            b = run(design.controller(lim))
            rows[lim is not None, ff] = (a, b, summary(a))
    print("Section 5.4 case (DC motor, Ts = 0.02 s, N = 10, Nu = 2, lambda = 0), reference 0.5 at 0.5 s,")
    print("load 5 at the plant input at 1.5 s, t_end = 3 s; constrained GPC (PID + predictor + CSG alike).")
    print("J per-sample scale (performance_index(..., per_sample=True), L = 0); 'J load': its part from 1.5 s.")
    print(f"{'limits':<22} {'feedforward':<12} {'J':>8} {'J load':>8} {'peak |r-y|':>11} {'at t (s)':>9}"
          f" {'2% settle (s)':>14} {'max|u_PID-u_GPC|':>17}")
    for constrained in (True, False):
        for ff in (False, True):
            a, b, (J, J_load, peak, t_peak, t_settle) = rows[constrained, ff]
            name = "du [-1,1], u [0,14]" if constrained else "none (linear law)"
            gap = float(np.max(np.abs(a.u_applied - b.u_applied)) / max(1.0, np.max(np.abs(a.u_applied))))
            at = f"{t_peak:9.2f}" if peak > 1e-9 else f"{'-':>9}"
            print(f"{name:<22} {'yes' if ff else 'no':<12} {J:8.3f} {J_load:8.4f} {peak:11.5f} {at}"
                  f" {t_settle:14.2f} {gap:17.1e}")
    print("(max|u_PID-u_GPC| relative to max(1, max|u|))")
    a0, a1 = rows[True, False][0], rows[True, True][0]
    k = int(round(T_P / TS))
    t0 = (k - 1) * TS
    for name, res in (("feedforward", a1), ("without", a0)):
        moves = " ".join(f"{v:.3f}" for v in res.u_applied[k - 1:k + 7])
        print(f"u(k) from t = {t0:.2f} s, with the limits ({name + '):':<13} {moves}")
    same_ref = float(np.max(np.abs(a0.y[:k] - a1.y[:k])))
    s0, s1 = rows[True, False][2], rows[True, True][2]
    print(f"with the limits, before the load the two runs agree to {same_ref:.1e}; without/with feedforward: "
          f"peak ratio {s0[2] / s1[2]:.2f}, J load ratio {s0[1] / s1[1]:.2f}")


if __name__ == "__main__":
    main()
