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

Nu = 3 (issue 17): the exact governor CSG.step with a 3x3 H against DAQP on the same instances (the moves of
the constrained GPC with Nu = 3 in the same closed loop, plus random unconstrained optima), beside the Nu = 2
numbers, in one table of ratios. Then how far the approach goes: for Nu = 2..5 the number of active sets, the
number that pass the pruning rule (a violated constraint is active) and the candidates of the nested
clamped-projection rule, counted; and a generic "enumerate candidate active sets, stop at the KKT point"
step in pure Python for Nu = 3, 4, 5 timed against DAQP.

Run:  python bench/bench_csg.py  [--n 20000] [--skip-nu2]
"""

import argparse
import itertools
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


def main_nu2(args):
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
    return rows[0][1], rows[2][1]          # Nu = 2: CSG exact and DAQP in place, mean us


# ------------------------------------------------------------------ Nu = 3 and beyond (issue 17)
def instances_nu(nu, n, seed=0):
    """The case study's constrained GPC with control horizon nu in the closed loop of section 5.4 (what the
    governor sees at each sample: the unconstrained moves K (r - f) and u(k-1)), repeated, plus random
    unconstrained optima over a wide range (half of the n instances)."""
    motor = dt.DelayedTF([2.0], [1.0, 12.0, 24.0])
    lim = dt.Limits(u=(0.0, 14.0), du=(-1.0, 1.0))
    g = dt.GPC(dt.c2d(motor, 0.02), 10, nu, 0.0, limits=lim)
    rows = []
    solve = g.solve_qp

    def recording(f, r, u_prev, **kw):
        rows.append((*(g.K @ (r - f)).tolist(), u_prev))
        return solve(f, r, u_prev, **kw)

    g.solve_qp = recording
    dt.simulate(motor, g, 3.0, r=dt.step(0.5, 0.5), q=dt.step(5.0, 1.5))
    loop = np.array(rows)
    rng = np.random.default_rng(seed)
    m = n // 2
    rand = np.column_stack([rng.normal(0, 1, (m, nu)) * 10 ** rng.uniform(-2, 2, (m, 1)), rng.uniform(0, 14, m)])
    reps = int(np.ceil((n - m) / len(loop)))
    return g.H, lim, np.vstack([np.tile(loop, (reps, 1))[: n - m], rand])


def timed_rows(fn, X):
    """Mean time per call (bulk loop) and results, for rows (x_UC..., u_prev) of Python floats."""
    rows = [tuple(r) for r in X.tolist()]
    out = [fn(*r) for r in rows[:2000]]           # warm up
    t0 = time.perf_counter()
    out = [fn(*r) for r in rows]
    return np.array(out), (time.perf_counter() - t0) / len(rows) * 1e6


def daqp_inplace(H, lim, nu):
    import daqp

    (dlo, dhi), (ulo, uhi) = lim.du, lim.u
    A = np.vstack([np.eye(nu), np.tril(np.ones((nu, nu)))])
    Hc = np.ascontiguousarray(H)
    h = H.tolist()
    q = np.zeros(nu)
    lo = np.array([dlo] * nu + [0.0] * nu)
    hi = np.array([dhi] * nu + [0.0] * nu)
    sense = np.zeros(2 * nu, dtype=np.int32)
    idx = range(nu)

    def solve(*a):
        u = a[-1]
        for i in idx:
            hr = h[i]
            q[i] = -sum(hr[j] * a[j] for j in idx)
        lo[nu:] = ulo - u
        hi[nu:] = uhi - u
        return daqp.solve(Hc, q, A, hi, lo, sense)[0][0]

    return solve


def orientations(nu):
    """The 2 nu - 1 distinct constraint orientations: du(k+i) (i = 0..nu-1; u(k) has the orientation of du(k))
    and u(k+i) - u(k-1) = du(k) + ... + du(k+i) (i = 1..nu-1)."""
    A = [np.eye(nu)[i] for i in range(nu)] + [np.r_[np.ones(i + 1), np.zeros(nu - i - 1)] for i in range(1, nu)]
    return np.array(A)


def independent_subsets(A, kmax):
    out = []
    for k in range(1, kmax + 1):
        for S in itertools.combinations(range(len(A)), k):
            if np.linalg.matrix_rank(A[list(S)]) == k:
                out.append(S)
    return out


def counts(nu):
    """Active sets for Nu = nu: all of them (merged rows of du(k) and u(k); in brackets with the 4 nu
    half-spaces kept apart), those the pruning rule keeps in the worst case (every orientation violated:
    at least one active constraint is violated by x_UC), and the candidates of the nested rule (projections
    on the planes of violated constraints, then on the faces their projections violate, ..., down to
    segments that are clamped): worst case as ordered chains, and distinct faces."""
    A = orientations(nu)
    subs = independent_subsets(A, nu)
    total = 1 + sum(2 ** len(S) for S in subs)
    Af = np.vstack([np.eye(nu), np.tril(np.ones((nu, nu)))])
    total_full = 1 + sum(2 ** len(S) for S in independent_subsets(Af, nu))
    pruned = sum(2 ** len(S) - 1 for S in subs)
    chains = 0
    level = [()]
    for _ in range(nu - 1):                  # ordered chains of independent orientations
        nxt = []
        for c in level:
            for j in range(len(A)):
                if j not in c and np.linalg.matrix_rank(A[list(c) + [j]]) == len(c) + 1:
                    nxt.append(c + (j,))
        chains += len(nxt)
        level = nxt
    segments = len(level)
    faces = sum(1 for S in subs if len(S) == nu - 1)
    return total, total_full, pruned, chains, segments, faces


def make_generic(H, lim, nu):
    """A generic exact step for any Nu: candidate active sets (independent, one bound per orientation, at
    least one bound violated by x_UC) by increasing size, each solved in closed form from precomputed
    matrices, stopping at the first KKT point (primal and dual feasible). Returns step and a counter."""
    A = orientations(nu)
    Hi = np.linalg.inv(H)
    subs = independent_subsets(A, nu)
    tab = []
    for S in subs:
        AS = A[list(S)]
        W = np.linalg.inv(AS @ Hi @ AS.T)
        P = A @ Hi @ AS.T                        # z = A x = r - P mu
        tab.append((S, W.tolist(), P.tolist(), list(itertools.product((0, 1), repeat=len(S)))))
    (dlo, dhi), (ulo, uhi) = lim.du, lim.u
    m = len(A)
    rows = range(m)
    tried = [0]

    def step(*a):
        u = a[-1]
        x = a[:-1]
        c, e = ulo - u, uhi - u
        s = list(itertools.accumulate(x))
        r = list(x) + s[1:]
        lo = [max(dlo, c)] + [dlo] * (nu - 1) + [c] * (nu - 1)
        hi = [min(dhi, e)] + [dhi] * (nu - 1) + [e] * (nu - 1)
        viol = [1 if r[k] > hi[k] else (-1 if r[k] < lo[k] else 0) for k in rows]
        if not any(viol):
            return x[0]
        n_try = 0
        tol = 1e-9 * (1.0 + max(abs(v) for v in x))     # rounding grows with cond(H) and |x_UC|
        for S, W, P, sides in tab:
            if not any(viol[k] for k in S):
                continue
            for sd in sides:
                if not any(viol[k] == (1 if b else -1) for k, b in zip(S, sd)):
                    continue
                n_try += 1
                d = [r[k] - (hi[k] if b else lo[k]) for k, b in zip(S, sd)]
                mu = [sum(wr[q] * d[q] for q in range(len(S))) for wr in W]
                if any((mv < 0.0) if b else (mv > 0.0) for mv, b in zip(mu, sd)):
                    continue
                ok = True
                for k in rows:
                    if k in S:
                        continue
                    zk = r[k] - sum(P[k][q] * mu[q] for q in range(len(S)))
                    if zk > hi[k] + tol or zk < lo[k] - tol:
                        ok = False
                        break
                if ok:
                    tried[0] += n_try
                    return r[0] - sum(P[0][q] * mu[q] for q in range(len(S)))
        raise RuntimeError("no KKT point found")

    return step, tried


def make_nested(H, lim, nu):
    """The nested rule of deadtime.csg for any Nu, written generically: project x_UC on the plane of each
    violated bound; where the projection breaks other bounds, on the faces they make with it, and so on
    down to vertices; keep the cheapest feasible projection, skip faces that already cost more than it,
    and stop at the first projection where the KKT conditions hold. Returns step and a counter."""
    A = orientations(nu)
    Hi = np.linalg.inv(H)
    tab = {}
    for S in independent_subsets(A, nu):
        AS = A[list(S)]
        tab[S] = (np.linalg.inv(AS @ Hi @ AS.T).tolist(), (A @ Hi @ AS.T).tolist())
    (dlo, dhi), (ulo, uhi) = lim.du, lim.u
    m = len(A)
    rows = range(m)
    visits = [0]
    inf = float("inf")

    def step(*a):
        u = a[-1]
        x = a[:-1]
        c, e = ulo - u, uhi - u
        s = list(itertools.accumulate(x))
        r = list(x) + s[1:]
        lo = [max(dlo, c)] + [dlo] * (nu - 1) + [c] * (nu - 1)
        hi = [min(dhi, e)] + [dhi] * (nu - 1) + [e] * (nu - 1)
        first = [(k, 1) for k in rows if r[k] > hi[k]] + [(k, 0) for k in rows if r[k] < lo[k]]
        if not first:
            return x[0]
        tol = 1e-9 * (1.0 + max(abs(v) for v in x))
        best = [inf, None]
        seen = set()

        def visit(S, sides):
            key = (S, sides)
            if key in seen or S not in tab:
                return None
            seen.add(key)
            visits[0] += 1
            W, P = tab[S]
            d = [r[k] - (hi[k] if sd else lo[k]) for k, sd in zip(S, sides)]
            n = len(S)
            mu = [sum(wr[q] * d[q] for q in range(n)) for wr in W]
            J = sum(mu[q] * d[q] for q in range(n))
            if J >= best[0]:
                return None                      # every point of this face costs more than the best
            z = [r[k] - sum(P[k][q] * mu[q] for q in range(n)) for k in rows]
            viol = [(k, 1 if z[k] > hi[k] else 0) for k in rows
                    if k not in S and (z[k] > hi[k] + tol or z[k] < lo[k] - tol)]
            if not viol:
                if all((mv >= 0.0) if sd else (mv <= 0.0) for mv, sd in zip(mu, sides)):
                    return z[0]                  # KKT: the optimum
                best[0], best[1] = J, z[0]
                return None
            for k, sd in viol:
                S2 = tuple(sorted(S + (k,)))
                side2 = tuple(sides[S.index(q)] if q in S else sd for q in S2)
                res = visit(S2, side2)
                if res is not None:
                    return res
            return None

        for k, sd in first:
            res = visit((k,), (sd,))
            if res is not None:
                return res
        return best[1]

    return step, visits


def nested_candidates(H, lim, X):
    """For Nu = 3: per instance, the violated planes and the segments the rule would clamp without its
    early exits (the worst the step does), counted with numpy."""
    K, w, KL, WL, CL, DL, WV = dt.csg._tables3(H)
    (dlo, dhi), (ulo, uhi) = lim.du, lim.u
    x0, x1, x2, up = X.T
    c, e = ulo - up, uhi - up
    r = [x0, x1, x2, x0 + x1, x0 + x1 + x2]
    lo = [np.maximum(dlo, c), dlo + 0 * x0, dlo + 0 * x0, c, c]
    hi = [np.minimum(dhi, e), dhi + 0 * x0, dhi + 0 * x0, e, e]
    planes = np.zeros(len(x0), int)
    segs = np.zeros(len(x0), int)
    for i in range(5):
        vi = (r[i] > hi[i]) | (r[i] < lo[i])
        planes += vi
        bi = np.where(r[i] > hi[i], hi[i], lo[i])
        di = np.where(vi, r[i] - bi, 0.0)
        p = [r[k] - K[i][k] * di for k in range(5)]
        for j in range(5):
            if j != i:
                segs += vi & ((p[j] > hi[j]) | (p[j] < lo[j]))
    return planes, segs


def nested_candidates_any(X, lim, nu):
    """Per instance: does x_UC violate a limit (a list of booleans)?"""
    (dlo, dhi), (ulo, uhi) = lim.du, lim.u
    x, up = X[:, :nu], X[:, nu]
    s = np.cumsum(x, 1)
    return list(np.any((x < dlo) | (x > dhi), 1) | np.any((s < (ulo - up)[:, None]) | (s > (uhi - up)[:, None]), 1))


def main_nu3(args, nu2):
    print(f"\n## Nu = 3: CSG.step against DAQP ({args.n} instances: the case-study closed loop with the "
          f"constrained GPC, Nu = 3, and random optima)\n")
    H, lim, X = instances_nu(3, args.n)
    csg = CSG(H, lim.du, lim.u)
    ref, t_csg = timed_rows(csg.step, X)
    got, t_dq = timed_rows(daqp_inplace(H, lim, 3), X)
    scale = np.maximum(1.0, np.abs(X[:, :3]).max(1))
    cond = np.linalg.cond(H)
    Xb = np.tile(X, (int(np.ceil(args.n_batch / len(X))), 1))[: args.n_batch]
    t0 = time.perf_counter()
    b = csg.batch(Xb[:, :3], Xb[:, 3])
    t_b = (time.perf_counter() - t0) / len(Xb) * 1e6
    moved = np.mean(np.abs(ref - X[:, 0]) > 1e-9 * scale)
    print(f"cond(H) = {cond:.3g}; the governor moved Δu_UC(k) in {100 * moved:.1f} % of the instances; "
          f"max |CSG - DAQP| / max(1, |x_UC|) = {np.max(np.abs(ref - got) / scale):.2e}; "
          f"batch vs step {np.max(np.abs(b[: len(X)] - ref) / scale):.1e}\n")
    print("| method | Nu = 2 mean (us) | Nu = 3 mean (us) | Nu = 3 / Nu = 2 |")
    print("|---|---|---|---|")
    for name, a2, a3 in (("CSG.step (exact)", nu2[0], t_csg), ("DAQP (arrays written in place)", nu2[1], t_dq)):
        print(f"| {name} | {a2:.2f} | {a3:.2f} | {a3 / a2:.2f} |")
    print(f"| DAQP / CSG.step | {nu2[1] / nu2[0]:.2f} | {t_dq / t_csg:.2f} | |")
    print(f"| CSG.batch, Nu = 3 (per instance, {len(Xb):,} at once) | | {t_b:.3f} | |")
    planes, segs = nested_candidates(H, lim, X)
    con = planes > 0
    print(f"\nNu = 3 rule on these instances: x_UC feasible in {100 * np.mean(~con):.1f} %; when not, violated "
          f"planes mean {planes[con].mean():.2f} (max {planes.max()}), segments to clamp without early exits "
          f"mean {segs[con].mean():.2f} (max {segs.max()}); worst case 5 planes + 20 segments")


def main_scaling(args):
    print("\n## How far it goes: candidate active sets for Nu = 2..5\n")
    print("| Nu | orientations | active sets (merged; 4 Nu half-spaces apart) | pass the pruning rule, worst case "
          "| nested rule: projections, worst case (of them clamped segments) | distinct faces of dim. 1 |")
    print("|---|---|---|---|---|---|")
    for nu in (2, 3, 4, 5):
        total, total_full, pruned, chains, segments, faces = counts(nu)
        print(f"| {nu} | {2 * nu - 1} | {total} ({total_full}) | {pruned} | {chains} ({segments}) | {faces} |")
    print(f"\n## Generic implementations for any Nu (pure Python) against DAQP, {args.n_generic} instances each\n")
    print("enumeration: candidate active sets by increasing size, stop at the KKT point; nested: the rule of "
          "deadtime.csg (nested projections with bounds and KKT exits) written for any Nu; counts are per "
          "infeasible x_UC\n")
    print("| Nu | enumeration (us) | sets tried | nested rule (us) | projections | DAQP (us) | enumeration / DAQP "
          "| nested / DAQP | dedicated CSG.step (us) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for nu in (3, 4, 5):
        H, lim, X = instances_nu(nu, args.n_generic, seed=nu)
        n_con = np.sum(nested_candidates_any(X, lim, nu))
        ref, t_d = timed_rows(daqp_inplace(H, lim, nu), X)
        scale = np.maximum(1.0, np.abs(X[:, :nu]).max(1))
        res = []
        for make in (make_generic, make_nested):
            step, counter = make(H, lim, nu)
            for r in X.tolist():                    # count (once, untimed)
                step(*r)
            n_per = counter[0] / n_con
            got, t = timed_rows(step, X)
            res.append((t, n_per, np.max(np.abs(got - ref) / scale)))
        ded = ""
        if nu == 3:
            _, t_c = timed_rows(CSG(H, lim.du, lim.u).step, X)
            ded = f"{t_c:.2f}"
        (t_e, n_e, err_e), (t_n, n_n, err_n) = res
        print(f"| {nu} | {t_e:.1f} | {n_e:.1f} | {t_n:.1f} | {n_n:.1f} | {t_d:.2f} | {t_e / t_d:.1f} | "
              f"{t_n / t_d:.2f} | {ded} |")
        print(f"|  | max deviation from DAQP / max(1, |x_UC|): enumeration {err_e:.1e}, "
              f"nested {err_n:.1e} | | | | | | | |")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=20_000, help="instances for the per-call timings")
    ap.add_argument("--n-cvxpy", type=int, default=2_000, help="instances for cvxpy (slow)")
    ap.add_argument("--n-batch", type=int, default=1_000_000, help="instances for CSG.batch")
    ap.add_argument("--n-generic", type=int, default=4_000, help="instances for the generic enumeration, Nu = 3..5")
    ap.add_argument("--skip-nu2", action="store_true", help="skip the Nu = 2 solver table (quadprog, cvxpy)")
    args = ap.parse_args()
    if args.skip_nu2:
        H, lim, X = instances(args.n)
        c2 = CSG(H, lim.du, lim.u)
        nu2 = (timed_rows(c2.step, X)[1], timed_rows(daqp_inplace(H, lim, 2), X)[1])
    else:
        print("## Nu = 2\n")
        nu2 = main_nu2(args)
    main_nu3(args, nu2)
    main_scaling(args)


if __name__ == "__main__":
    main()
