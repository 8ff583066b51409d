"""Benchmark: the constrained first move of a GPC with Nu = 2 and output limits (issue 17 part 2), per move.

Instances (the same for every method):

  loop     what the governor sees in the closed loop of section 5.4 (DC motor, N = 10, lambda = 0,
           |du| <= 1, 0 <= u <= 14, y <= 0.52, reference step 0.5 and load step 5), ``GovernedGPC``
  random   the motor's GPC (N = 10) with the same limits and random free responses and references
           around the output limit (so that the limit binds, or cannot be met, often)
  random N=30  the same on the motor's GPC with N = 30 (60 more edges of the polygon)

Methods (one call per instance, timed with perf_counter_ns, passes interleaved; mean, p99, worst):

  CSG.step_y        the exact governor with output limits, pure Python floats, f passed as a list
  CSG.step_y (arr)  the same with f as a numpy array (converted inside)
  CSG.step          the box-only governor (no output limits), for reference
  DAQP              dense active-set QP, H and A built once, bounds written into preallocated arrays
  GPC.solve_qp      the library's own call (qp_data + DAQP), as a controller makes it

The ratios DAQP / CSG.step_y are printed. The governor's work per sample is also counted:
the moves with x_UC infeasible, and the lines it projects on per such move before it stops (early exit)
or gives up (no line meets the polygon: the output limits are dropped).

Run:  python bench/bench_csg_output.py  [--n 20000]
"""

import argparse
import time
import warnings

import daqp
import numpy as np

import deadtime as dt
from deadtime.csg import CSG, GovernedGPC

MOTOR = dt.DelayedTF([2.0], [1.0, 12.0, 24.0])
LIM = dt.Limits(du=(-1.0, 1.0), u=(0.0, 14.0), y=(-np.inf, 0.52))


def loop_instances():
    """(x_UC0, x_UC1, u_prev, f, r) at each sample of the loop, formed by a second unconstrained GPC that is
    fed the same outputs and applied controls as the ``GovernedGPC`` that runs the loop."""
    c = GovernedGPC(MOTOR, 10, lam=0.0, Ts=0.02, limits=LIM)
    g2 = dt.GPC(MOTOR, 10, Nu=2, lam=0.0, Ts=0.02)
    inst = []

    class Recorder:
        Ts = c.Ts
        limits = LIM

        def reset(self):
            c.reset()
            g2.reset()

        def compute(self, r, y):
            y1, u1 = g2.push_output(float(y))
            f = g2.free_response(y1, u1)
            xuc = g2.K @ (float(r) - f)
            inst.append((float(xuc[0]), float(xuc[1]), g2.u_prev, f.copy(), float(r)))
            return c.compute(r, y)

        def update(self, ua):
            c.update(ua)
            g2.update(ua)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", dt.QPInfeasible)
        dt.simulate(MOTOR, Recorder(), 3.0, r=dt.step(0.5, 0.5), q=dt.step(5.0, 1.5))
    return inst


def random_instances(g, n, seed):
    """Free responses that leave the limit reachable (the predictions of a random feasible pair of moves
    below 0.52), one in ten shifted up by 0.02-0.2 (then often not), and references around 0.52."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        up = float(rng.choice([0.0, 14.0, rng.uniform(0, 14)]))
        x0 = rng.uniform(max(-1, -up), min(1, 14 - up))
        x1 = rng.uniform(max(-1, -up - x0), min(1, 14 - up - x0))
        f = 0.52 - g.G @ np.array([x0, x1]) - np.abs(rng.normal(0, 0.05, g.N))
        if rng.random() < 0.1:
            f = f + rng.uniform(0.02, 0.2)
        r = float(0.52 + rng.normal(0, 0.2))
        xuc = g.K @ (r - f)
        out.append((float(xuc[0]), float(xuc[1]), up, f, r))
    return out


def timeit(methods, repeat=5):
    """Per-call times (us) of each ``(fn, args_list)``, the best pass of ``repeat`` by mean; the methods are
    interleaved pass by pass, so that a busy machine slows them alike."""
    best = [None] * len(methods)
    pc = time.perf_counter_ns
    for _ in range(repeat):
        for m, (fn, args_list) in enumerate(methods):
            ts = np.empty(len(args_list))
            for i, a in enumerate(args_list):
                t0 = pc()
                fn(*a)
                ts[i] = pc() - t0
            if best[m] is None or ts.mean() < best[m].mean():
                best[m] = ts
    return [b / 1e3 for b in best]


def work(csg, inst):
    """(calls with x_UC infeasible, mean lines projected on per such call) of the rule, counted by a
    counting copy of the step (the same code with a counter)."""
    count = [0, 0]
    step = csg._make_step_y(csg.step, count=count)
    for a in inst:
        step(*a)
    return count[0], count[1] / max(1, count[0])


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=20000, help="random instances per set (default 20000)")
    args = ap.parse_args()
    print(f"deadtime bench_csg_output: n = {args.n} random instances per set")
    rows = []
    sets = [("loop", 10, None), ("random", 10, 1), ("random N=30", 30, 2)]
    for name, N, seed in sets:
        g = dt.GPC(MOTOR, N, Nu=2, lam=0.0, Ts=0.02, limits=LIM)
        if seed is None:
            inst = loop_instances()
            inst = inst * max(1, args.n // (10 * len(inst)))     # repeated: the loop is 150 samples long
        else:
            inst = random_instances(g, args.n, seed)
        csg = CSG(g.H, LIM.du, LIM.u, G=g.G, y_limits=LIM.y)
        lists = [(a, b, up, f.tolist()) for a, b, up, f, _ in inst]
        arrs = [(a, b, up, f) for a, b, up, f, _ in inst]
        # DAQP on the same QP: H, A once; q and bounds per instance (prepared outside the timing)
        H, q0, A, lo0, hi0, _ = g.qp_data(inst[0][3], inst[0][4], inst[0][2])
        H = np.ascontiguousarray(H)
        A = np.ascontiguousarray(A)
        sense = np.zeros(A.shape[0], dtype=np.int32)
        dq = []
        for a, b, up, f, r in inst:
            _, q, _, lo, hi, _ = g.qp_data(f, r, up)
            dq.append((np.ascontiguousarray(q), np.ascontiguousarray(hi), np.ascontiguousarray(lo)))
        ok = drops = 0
        err = 0.0
        for (a, b, up, f, r), (q, hi, lo) in zip(inst, dq):
            x, _, flag, _ = daqp.solve(H, q, A, hi, lo, sense, primal_tol=1e-10)
            m = csg.step_y(a, b, up, f.tolist())
            if flag >= 1:
                ok += 1
                err = max(err, abs(m - x[0]) / max(1.0, abs(a), abs(b)))
            else:
                drops += 1
        def daqp_call(q, hi, lo):
            return daqp.solve(H, q, A, hi, lo, sense, primal_tol=1e-10)

        t_y, t_ya, t_box, t_dq, t_gpc = timeit([
            (csg.step_y, lists), (csg.step_y, arrs), (csg.step, [(a, b, up) for a, b, up, _ in lists]),
            (daqp_call, dq), (g.solve_qp, [(f, r, up) for a, b, up, f, r in inst])])
        nv, nl = work(csg, lists)
        print(f"\n[{name}] N = {N}: {len(inst)} instances, {ok} feasible (max |CSG - DAQP| / max(1, |x_UC|) = "
              f"{err:.1e}), {drops} with the output limit dropped; x_UC infeasible in {nv}, "
              f"lines projected on per such move: {nl:.2f}")
        print(f"  {'method':18s} {'mean us':>9s} {'p99 us':>9s} {'max us':>9s}")
        for label, t in (("CSG.step_y", t_y), ("CSG.step_y (arr)", t_ya), ("CSG.step (box)", t_box),
                         ("DAQP", t_dq), ("GPC.solve_qp", t_gpc)):
            print(f"  {label:18s} {t.mean():9.2f} {np.percentile(t, 99):9.2f} {t.max():9.1f}")
        rows.append((name, t_dq.mean() / t_y.mean(), np.percentile(t_dq, 99) / np.percentile(t_y, 99),
                     t_gpc.mean() / t_y.mean()))
    print("\nratios (how many times faster CSG.step_y is)")
    print(f"  {'set':12s} {'DAQP/CSG mean':>14s} {'DAQP/CSG p99':>13s} {'solve_qp/CSG':>13s}")
    for name, a, b, c in rows:
        print(f"  {name:12s} {a:14.1f} {b:13.1f} {c:13.1f}")


if __name__ == "__main__":
    main()
