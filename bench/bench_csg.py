"""Benchmark: the constrained first move of a GPC with Nu = 2, per control move, side by side.

Instances: the moves of the closed loop of section 5.4 (DC motor, N = 10, lambda = 0, |du| <= 1,
0 <= u <= 14, reference step 0.5 and load step 5), repeated, plus random unconstrained optima over
a wide range so that every kind of active set occurs. For each method we time every call with
perf_counter_ns and report mean, p99 and worst case (Table 1 and Fig. 39 of the thesis report mean
and worst case in MATLAB: quadprog 1200 / 2600 us, the CSG 2 / 7 us).

  CSG.step (exact, thesis)   pure Python floats, constants precomputed
  CSG.batch                  numpy, all instances at once (time per instance)
  DAQP                       dense active-set QP solver, matrices built once, bounds per move
                             (written into preallocated arrays, the fastest call from Python, or
                             as fresh arrays, as code usually does)
  quadprog                   dense Goldfarb-Idnani solver, the same QP
  cvxpy                      parametrized problem (cp.Parameter), re-solved with Clarabel

Run:  python bench/bench_csg.py  [--n 20000]
"""

import argparse
import time

import numpy as np

import deadtime as dt
from deadtime.csg import CSG


def instances(n, seed=0):
    motor = dt.DelayedTF([2.0], [1.0, 12.0, 24.0])
    d = dt.pid_from_gpc(motor, N=10, lam=0.0, Ts=0.02)
    lim = dt.Limits(u=(0.0, 14.0), du=(-1.0, 1.0))
    c = d.controller(lim)
    rows = []

    class Recorder:                                  # records what the governor sees at each sample
        Ts = c.Ts
        limits = lim

        def reset(self):
            c.reset()

        def compute(self, r, y):
            up = c.u_prev
            u = c.compute(r, y)
            rows.append((*c.du_uc, up))
            return u

        def update(self, ua):
            c.update(ua)

    dt.simulate(motor, Recorder(), 3.0, r=dt.step(0.5, 0.5), q=dt.step(5.0, 1.5))
    loop = np.array(rows)
    rng = np.random.default_rng(seed)
    rand = np.column_stack([rng.normal(0, 1, (n // 2, 2)) * 10 ** rng.uniform(-2, 2, (n // 2, 1)),
                            rng.uniform(0, 14, n // 2)])
    reps = int(np.ceil((n - n // 2) / len(loop)))
    return d.H, lim, np.vstack([np.tile(loop, (reps, 1))[: n - n // 2], rand])


def timed(fn, X):
    """Results, the mean time per call from one bulk loop, and per-call times (for p99 and the worst case).

    Timing every call adds the clock's own cost (about 0.1 us), so the mean comes from the bulk loop."""
    rows = [tuple(r) for r in X.tolist()]       # Python floats, as a control loop passes them
    t0 = time.perf_counter()
    for a, b, u in rows:
        fn(a, b, u)
    mean = (time.perf_counter() - t0) / len(rows) * 1e6
    out = np.empty(len(rows))
    ts = np.empty(len(rows))
    clock = time.perf_counter_ns
    for k, (a, b, u) in enumerate(rows):
        t0 = clock()
        out[k] = fn(a, b, u)
        ts[k] = clock() - t0
    return out, mean, ts / 1e3      # microseconds


def solvers(H, lim):
    import cvxpy as cp
    import daqp
    import quadprog

    (dlo, dhi), (ulo, uhi) = lim.du, lim.u
    A = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 0.0], [1.0, 1.0]])
    Hc = np.ascontiguousarray(H)
    sense = np.zeros(4, dtype=np.int32)

    def with_daqp(a, b, u):
        q = -(Hc @ np.array([a, b]))
        lo = np.array([dlo, dlo, ulo - u, ulo - u])
        hi = np.array([dhi, dhi, uhi - u, uhi - u])
        return daqp.solve(Hc, q, A, hi, lo, sense)[0][0]

    # the fastest way to call it from Python: preallocated arrays, only the changing entries written
    h = Hc.tolist()
    q0 = np.zeros(2)
    lo0 = np.array([dlo, dlo, 0.0, 0.0])
    hi0 = np.array([dhi, dhi, 0.0, 0.0])

    def with_daqp_inplace(a, b, u):
        q0[0] = -(h[0][0] * a + h[0][1] * b)
        q0[1] = -(h[1][0] * a + h[1][1] * b)
        lo0[2] = lo0[3] = ulo - u
        hi0[2] = hi0[3] = uhi - u
        return daqp.solve(Hc, q0, A, hi0, lo0, sense)[0][0]

    C = np.vstack([A, -A]).T.copy()

    def with_quadprog(a, b, u):
        q = Hc @ np.array([a, b])
        bvec = np.array([dlo, dlo, ulo - u, ulo - u, -dhi, -dhi, -(uhi - u), -(uhi - u)])
        return quadprog.solve_qp(Hc, q, C, bvec, 0)[0][0]

    xuc = cp.Parameter(2)
    lo_p, hi_p = cp.Parameter(2), cp.Parameter(2)
    x = cp.Variable(2)
    L = np.linalg.cholesky(H / np.linalg.norm(H))      # scaled: the optimum does not change, Clarabel's tolerances fit
    prob = cp.Problem(cp.Minimize(cp.sum_squares(L.T @ (x - xuc))),
                      [x >= dlo, x <= dhi, cp.hstack([x[0], x[0] + x[1]]) >= lo_p,
                       cp.hstack([x[0], x[0] + x[1]]) <= hi_p])

    def with_cvxpy(a, b, u):
        xuc.value = np.array([a, b])
        lo_p.value = np.full(2, ulo - u)
        hi_p.value = np.full(2, uhi - u)
        prob.solve(solver=cp.CLARABEL, tol_gap_abs=1e-12, tol_gap_rel=1e-12, tol_feas=1e-12)
        return x.value[0]

    gpc = dt.GPC(dt.c2d(dt.DelayedTF([2.0], [1.0, 12.0, 24.0]), 0.02), 10, 2, 0.0, limits=lim)
    Ginv = np.linalg.pinv(gpc.G)

    def with_gpc(a, b, u):
        # the library's GPC path: the QP of eq. 2.44 built for this move (qp_data), then DAQP
        f = 1.0 - gpc.G @ np.array([a, b])             # a free response whose unconstrained move is (a, b)
        return gpc.solve_qp(f, 1.0, u)[0][0]

    return {"DAQP, arrays written in place": with_daqp_inplace, "DAQP, arrays built per call": with_daqp,
            "quadprog (bare solver call)": with_quadprog,
            "GPC.solve_qp (QP built per move, DAQP)": with_gpc, "cvxpy (Clarabel, parameters)": with_cvxpy}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=20_000, help="instances for the per-call timings")
    ap.add_argument("--n-cvxpy", type=int, default=2_000, help="instances for cvxpy (slow)")
    ap.add_argument("--n-batch", type=int, default=1_000_000, help="instances for CSG.batch")
    args = ap.parse_args()
    H, lim, X = instances(args.n)
    exact = CSG(H, lim.du, lim.u, method="exact")
    thesis = CSG(H, lim.du, lim.u, method="thesis")
    rows = []
    ref, mean, t = timed(exact.step, X)
    rows.append(("CSG.step, exact", mean, t, 0.0))
    got, mean, t = timed(thesis.step, X)
    rows.append(("CSG.step, thesis (Algorithm 7)", mean, t, np.mean(np.abs(got - ref) > 1e-8)))
    for name, fn in solvers(H, lim).items():
        sub = X if "cvxpy" not in name else X[: args.n_cvxpy]
        got, mean, t = timed(fn, sub)
        rows.append((name, mean, t, np.mean(np.abs(got - ref[: len(sub)]) > 1e-5 * np.maximum(1, np.abs(ref[: len(sub)])))))
    Xb = np.tile(X, (int(np.ceil(args.n_batch / len(X))), 1))[: args.n_batch]
    best = np.inf
    for _ in range(3):
        t0 = time.perf_counter()
        exact.batch(Xb[:, :2], Xb[:, 2])
        best = min(best, time.perf_counter() - t0)
    batch_us = best / len(Xb) * 1e6
    base = rows[0][1]
    print(f"{len(X)} instances ({args.n_cvxpy} for cvxpy); times per control move in microseconds\n")
    print("| method | mean | p99 | worst | mean / CSG exact | differs from exact |")
    print("|---|---|---|---|---|---|")
    for name, mean, t, diff in rows:
        print(f"| {name} | {mean:.2f} | {np.percentile(t, 99):.2f} | {np.max(t):.1f} | "
              f"{mean / base:.1f} | {100 * diff:.2f} % |")
    print(f"| CSG.batch, exact (per instance, {len(Xb):,} at once) | {batch_us:.3f} | | | {batch_us / base:.2f} | |")


if __name__ == "__main__":
    main()
