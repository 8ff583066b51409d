"""Benchmark: time per control move of the constrained GPC with each QP solver, side by side.

e^{-s}/s at Ts = 0.1 s, N = 10, Nu = 1, 2, 5, lambda = 5, with the magnitude, increment and
output limits of section 3.2.2 active during the set-point change. Each solver runs the same
closed loop (1000 samples, best of 7 runs; one run for cvxpy); the table gives the mean time per move of the whole controller
(prediction + QP + bookkeeping) and its ratio to DAQP. The unconstrained linear law is listed for
reference. Run:  python bench/bench_gpc.py
"""

import time
import warnings

import deadtime as dt

LIMITS = dt.Limits(u=(-0.1, 0.6), du=(-0.1, 0.1), y=(0.0, 1.1))


def per_move(ctrl, n=1000, repeat=7):
    P = dt.ipdt(1.0, 1.0)
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        dt.simulate(P, ctrl, (n - 1) * ctrl.Ts, r=dt.step(1.0, 0.5), q=dt.step(-0.05, 15.0), limits=LIMITS)
        best = min(best, (time.perf_counter() - t0) / n)
    return best


def main():
    model = dt.c2d(dt.ipdt(1.0, 1.0), 0.1)
    print(f"{'Nu':>3s} {'solver':>14s} {'us per move':>12s} {'ratio to daqp':>14s}")
    for Nu in (1, 2, 5):
        base = None
        for solver in ("daqp", "quadprog", "cvxpy"):
            g = dt.GPC(model, N=10, Nu=Nu, lam=5.0, limits=LIMITS, solver=solver)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", dt.QPInfeasible)
                t = per_move(g, n=300, repeat=1) if solver == "cvxpy" else per_move(g)
            base = base or t
            print(f"{Nu:3d} {solver:>14s} {1e6 * t:12.1f} {t / base:14.1f}")
        t = per_move(dt.GPC(model, N=10, Nu=Nu, lam=5.0))
        print(f"{Nu:3d} {'unconstrained':>14s} {1e6 * t:12.1f} {t / base:14.2f}")


if __name__ == "__main__":
    main()
