"""Benchmark: a 10,000-sample closed loop with deadtime.simulate, side by side with python-control.

python-control's forced_response computes the same *linear* loop (no limits, no noise) from its
closed-loop transfer function; simulate runs the controller sample by sample, which is what limits,
anti-windup and nonlinear controllers need. Run:  python bench/bench_simulate.py
"""

import time

import control
import numpy as np

import deadtime as dt


def best_of(fn, repeat=5):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main():
    Ts, n = 0.05, 10_000
    t_end = (n - 1) * Ts
    cases = {
        "FOPDT e^{-s}/(s+1), PI": (dt.fopdt(1, 1, 1), control.tf([0.6, 0.6], [1, 0])),
        "boiler, 4th order + delay, PI": (dt.parse_plant("2*exp(-5*s)/(s*(s+1)*(0.5*s+1)*(0.1*s+1))"),
                                          control.tf([0.02, 0.0005], [1, 0])),
    }
    print(f"{'case':34s} {'simulate':>10s} {'+ limits':>10s} {'control.forced_response':>24s} {'ratio':>7s}")
    for name, (P, C) in cases.items():
        ctrl = dt.LinearController.from_continuous(C, Ts)
        t_sim = best_of(lambda: dt.simulate(P, ctrl, t_end))
        lim = dt.Limits(u=(-0.5, 0.5), du=(-0.01, 0.01))
        t_lim = best_of(lambda: dt.simulate(P, ctrl, t_end, limits=lim))
        T = control.feedback(control.sample_system(C, Ts, method="tustin") * dt.c2d(P, Ts).to_tf(), 1)
        tt = np.arange(n) * Ts
        t_ctl = best_of(lambda: control.forced_response(T, T=tt, U=np.ones(n)))
        res = dt.simulate(P, ctrl, t_end)
        _, y_ref = control.forced_response(T, T=tt, U=np.ones(n))
        assert np.allclose(res.y, y_ref, atol=1e-8), "the two computations disagree"
        print(f"{name:34s} {t_sim * 1e3:8.1f} ms {t_lim * 1e3:8.1f} ms {t_ctl * 1e3:21.1f} ms {t_sim / t_ctl:7.1f}x")
    print(f"({n} samples each; best of 5 runs)")


if __name__ == "__main__":
    main()
