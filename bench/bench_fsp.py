"""Benchmark: 10,000 samples of the FSP as Fig. 3 (predictor + filters) against its equivalent
2DOF controller (Fig. 5) and against the Tustin PID of the same T0, on e^{-s}/s.

The equivalent controller has a denominator of the degree of the dead time in samples (here 20),
the structure of Fig. 3 only first-order filters plus S(z); both give the same control signal.
Run:  python bench/bench_fsp.py
"""

import deadtime as dt
from bench_simulate import best_of  # same directory


def main():
    P, Ts, n = dt.ipdt(1.0, 1.0), 0.05, 10_000
    t_end = (n - 1) * Ts
    fsp = dt.fsp_tuning(P, 0.5).controller(Ts)
    cases = {
        "FSP, Fig. 3 structure": fsp,
        "FSP, equivalent controller (Fig. 5)": fsp.equivalent(),
        "PID from the FSP (Tustin)": dt.pid_from_fsp(P, 0.5).controller(Ts),
    }
    base = None
    print(f"{'controller':40s} {'time (ms)':>10s} {'ratio':>7s}")
    for name, ctrl in cases.items():
        t = best_of(lambda: dt.simulate(P, ctrl, t_end, r=dt.step(1.0, 1.0), q=dt.step(0.2, 200.0)))
        base = base or t
        print(f"{name:40s} {1e3 * t:10.1f} {t / base:7.2f}")


if __name__ == "__main__":
    main()
