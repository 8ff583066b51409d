"""How fast the CSPS session answers a change: the boiler of case study 4.2 (Ts = 0.5 min, 250 min).

    python bench/bench_csps.py

For each controller, a field of the simulation panel is changed and the session re-run, 30 times:
the simulation and J alone (what the app draws first), the robustness indices that follow
(Ms, DM, GM, R_I), and in the app the time to the first redraw (simulation, J and the figure rendered
to PNG) and to the complete one (with the robustness indices). Median and 95th percentile, in ms.
"""

from __future__ import annotations

import statistics
import sys
import time

import matplotlib

matplotlib.use("Agg")

from deadtime.csps import Session  # noqa: E402
from deadtime.csps_app import CSPSApp  # noqa: E402

CASES = {
    "PID T0 = 4, ER": dict(controller=dict(family="PID", tuning="T0", T0=4.0), constraints=dict(antiwindup="ER")),
    "FSP T0 = 8, ER": dict(controller=dict(family="FSP", tuning="T0", T0=8.0), constraints=dict(antiwindup="ER")),
    "DTC-GPC N = 40, Nu = 12": dict(controller=dict(family="DTC-GPC", tuning="GPC", N=40, Nu=12, lam=15e3,
                                                    Fr=((0.0, 1.13, -1.12), (1.0, -0.99))),
                                    constraints=dict(soft_y=1e3)),
}


def percentiles(samples):
    s = sorted(samples)
    return statistics.median(s) * 1e3, s[min(len(s) - 1, int(round(0.95 * (len(s) - 1))))] * 1e3


def measure(settings, n=30):
    """Median and p95 (ms) of: a run without robustness, the robustness part, the app's whole redraw."""
    s = Session.example("boiler").update(settings)
    s.run()
    fast, robust = [], []
    for i in range(n):
        s.simulation.q_amplitude = -0.04 - 0.001 * (i % 5)
        t0 = time.perf_counter()
        run = s.run(robustness=False)
        t1 = time.perf_counter()
        s.analyse(run)
        t2 = time.perf_counter()
        fast.append(t1 - t0)
        robust.append(t2 - t1)
    app = CSPSApp(Session.example("boiler").update(settings))
    first, complete = [], []
    for i in range(n):
        app.set("simulation.q_amplitude", -0.04 - 0.001 * (i % 5))
        first.append(app.timing["first"])
        complete.append(app.timing["complete"])
    return percentiles(fast), percentiles(robust), percentiles(first), percentiles(complete)


def main() -> int:
    print(f"{'controller':24s} {'simulation + J':>16s} {'robustness':>16s} {'app: first draw':>16s} "
          f"{'app: complete':>16s}   (median / p95, ms)")
    for name, settings in CASES.items():
        cols = measure(settings)
        print(f"{name:24s} " + " ".join(f"{a:8.1f} /{b:6.1f}" for a, b in cols))
    return 0


if __name__ == "__main__":
    sys.exit(main())
