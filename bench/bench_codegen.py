"""Benchmark: the generated C controller per move, natively, beside Python's controller, CSG.step and DAQP.

Instances: the closed loop of section 5.4 (DC motor, GPC N = 10, Nu = 2, lambda = 0, |du| <= 1,
0 <= u <= 14, reference step 0.5, load step 5, measurement noise), 151 samples, in which the limits
are active most of the time. In one run:

  C move (double, float)    dt_compute + dt_update, compiled with -O2, timed by a loop in C with
                            clock_gettime over all samples, repeated (ns per move)
  C governor                dt_governor alone on the same (du_UC(k), du_UC(k+1), u(k-1))
  Python compute            GPCPIDController.compute + update (the same move)
  Python CSG.step           the exact governor alone, Python floats
  DAQP                      the same QP (eq. 2.44 in x_UC: 1/2 x'Hx - (H x_UC)'x, four two-sided
                            constraints), arrays written in place, the fastest call from Python

Run:  python bench/bench_codegen.py  [--reps 20000]
"""

import argparse
import pathlib
import subprocess
import sys
import tempfile
import time

import numpy as np

import deadtime as dt
from deadtime import codegen


def case_study():
    motor = dt.DelayedTF([2.0], [1.0, 12.0, 24.0])
    lim = dt.Limits(u=(0.0, 14.0), du=(-1.0, 1.0))
    ctrl = dt.pid_from_gpc(motor, N=10, lam=0.0, Ts=0.02).controller(lim)
    res = dt.simulate(motor, ctrl, 3.0, r=dt.step(0.5, at=0.5), q=dt.step(5.0, at=1.5), noise_var=1e-6, seed=3)
    return ctrl, lim, res


def governor_inputs(ctrl, res):
    """(du_UC(k), du_UC(k+1), u(k-1)) at every sample of the loop, as Python floats."""
    rows = []
    ctrl.reset()
    for r, y, ua in zip(res.r.tolist(), res.y_meas.tolist(), res.u_applied.tolist()):
        up = ctrl.u_prev
        ctrl.compute(r, y)
        rows.append((*ctrl.du_uc, up))
        ctrl.update(ua)
    return rows


def best_ns(fn, n_calls, repeat=5):
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter_ns()
        fn()
        best = min(best, (time.perf_counter_ns() - t0) / n_calls)
    return best


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=20000, help="passes over the loop's samples in the C timing loop")
    args = ap.parse_args(argv)
    cc = codegen.find_compiler()
    if cc is None:
        sys.exit("no C compiler found (cc, gcc or clang; or set CC)")
    ctrl, lim, res = case_study()
    n = res.t.size
    data = [f"D {r!r} {y!r} {u!r}" for r, y, u in zip(res.r.tolist(), res.y_meas.tolist(), res.u_applied.tolist())]
    times = {}
    with tempfile.TemporaryDirectory() as tmp:
        for real in ("double", "float"):
            src = codegen.generate_c(ctrl, real=real, harness=True)
            exe, _ = codegen.compile_harness(src, pathlib.Path(tmp) / real, cc=cc, opt="-O2")
            best = (np.inf, np.inf)
            for _ in range(7):                     # best of seven runs: the machine may be shared
                out = subprocess.run([str(exe)], input="\n".join(data + [f"B {args.reps}"]) + "\n",
                                     capture_output=True, text=True, check=True).stdout.split()
                best = (min(best[0], float(out[0])), min(best[1], float(out[1])))
            times[f"C move, {real} (compute + update)"] = best[0]
            times[f"C governor alone, {real}"] = best[1]

    rows_py = list(zip(res.r.tolist(), res.y_meas.tolist(), res.u_applied.tolist()))
    compute, update = ctrl.compute, ctrl.update

    def python_moves():
        ctrl.reset()
        for r, y, ua in rows_py:
            compute(r, y)
            update(ua)

    times["Python GPCPIDController.compute + update"] = best_ns(lambda: [python_moves() for _ in range(20)], 20 * n)
    g = governor_inputs(ctrl, res)
    step = ctrl.csg.step
    times["Python CSG.step (exact)"] = best_ns(lambda: [step(a, b, u) for _ in range(50) for a, b, u in g], 50 * n)

    import daqp

    H = np.ascontiguousarray(ctrl.csg.H)
    h = H.tolist()
    A = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 0.0], [1.0, 1.0]])
    (dlo, dhi), (ulo, uhi) = lim.du, lim.u
    q0, lo0, hi0 = np.zeros(2), np.array([dlo, dlo, 0.0, 0.0]), np.array([dhi, dhi, 0.0, 0.0])
    sense = np.zeros(4, dtype=np.int32)

    def with_daqp(a, b, u):
        q0[0] = -(h[0][0] * a + h[0][1] * b)
        q0[1] = -(h[1][0] * a + h[1][1] * b)
        lo0[2] = lo0[3] = ulo - u
        hi0[2] = hi0[3] = uhi - u
        return daqp.solve(H, q0, A, hi0, lo0, sense)[0][0]

    worst = max(abs(with_daqp(a, b, u) - step(a, b, u)) for a, b, u in g)
    times["DAQP, same QP (arrays in place)"] = best_ns(lambda: [with_daqp(a, b, u) for _ in range(10) for a, b, u in g],
                                                       10 * n)

    base = times["C move, double (compute + update)"]
    governed = np.mean(np.abs(res.u - res.u_unconstrained) > 1e-9)
    print(f"case study of section 5.4, {n} samples (the governor changes the move in {governed:.0%}); "
          f"DAQP vs CSG.step: max |difference| {worst:.1e}")
    print(f"compiler: {cc}, flags {' '.join(codegen.FLAGS)} -O2")
    print(f"{'':44s} {'ns/move':>10s} {'/ C move (double)':>18s}")
    for name, t in times.items():
        print(f"{name:44s} {t:10.1f} {t / base:18.1f}")
    return times


if __name__ == "__main__":
    main()
