"""Benchmark: 10,000 samples of the PID of section 3.2.2 with each anti-windup scheme, with constraint
mapping (N = 9), and the constrained GPC (N = 9, Nu = 1, DAQP) on the same loop, side by side.

The loop is e^{-s}/s at Ts = 0.1 s with the limits of section 3.2.2 (u in [-0.1, 0.6], |du| <= 0.1,
y in [0, 1.1]) and a reference that steps up and down every 50 s, so the limits bind often.
Times include the simulator (about a third of the PID's time). Run:  python bench/bench_antiwindup.py
"""

import deadtime as dt
from bench_simulate import best_of  # same directory


def main():
    P, Ts, n = dt.ipdt(1.0, 1.0), 0.1, 10_000
    t_end = (n - 1) * Ts
    lim = dt.Limits(u=(-0.1, 0.6), du=(-0.1, 0.1), y=(0.0, 1.1))
    r = sum((dt.step(1.0 if k % 2 == 0 else -1.0, 1.0 + 50.0 * k) for k in range(int(t_end // 50) + 1)),
            dt.step(0.0))
    pid = dt.pid_from_fsp(P, 0.72)
    cases = {"PID, no anti-windup": pid.controller(Ts)}
    for aw in ("IA", "BC", "ER", "RG"):
        cases[f"PID + {aw}"] = pid.controller(Ts, antiwindup=aw)
    cases["PID + ER + constraint mapping (N = 9)"] = pid.controller(Ts, antiwindup="ER", limits=lim, mapping=9)
    cases["GPC N = 9, Nu = 1, constrained (DAQP)"] = dt.GPC(P, 9, 1, 5.0, limits=lim, Ts=Ts)
    base = None
    print(f"{'controller':42s} {'time (ms)':>10s} {'per sample (us)':>16s} {'ratio':>7s}")
    for name, ctrl in cases.items():
        t = best_of(lambda: dt.simulate(P, ctrl, t_end, r=r, limits=lim))
        base = base or t
        print(f"{name:42s} {1e3 * t:10.1f} {1e6 * t / n:16.1f} {t / base:7.2f}")


if __name__ == "__main__":
    main()
