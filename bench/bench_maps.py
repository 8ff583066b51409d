"""Benchmark: the batch maps of deadtime.maps against a loop over margins / simulate (issue 16).

Computes every map of the future chapter in one run, without the cache: 3 process classes x
2 controllers x 40 x 40 designs, with Ms, crossovers, DM, R_I against dP for two model errors (2 %
and 10 %) and J. Then times the one-at-a-time path on a random sample of the same designs
(seeded): ``margins`` on the continuous design, ``robustness_index`` + ``uncertainty_bound`` for the
two errors, ``design.controller(Ts)`` + ``simulate`` + ``performance_index`` over the same run, and
extrapolates it to all the designs of the maps. Prints both times and their ratio, then the time
of a second build read from the cache (a temporary directory).

Run:  python bench/bench_maps.py [--n 40] [--sample 24]
"""

import argparse
import tempfile
import time
import warnings

import numpy as np

import deadtime as dt
from deadtime import maps


def one_at_a_time(m, i, j, controller):
    """What the batch computes for one design, with the library's one-at-a-time functions."""
    pt = m.point(i, j)
    design = pt[controller]
    if design is None:
        return
    try:
        dt.margins(design, pt["plant"])
    except RuntimeError:        # margins cannot analyse the FSP of the unstable class near L/tau = 20
        pass
    w = maps.ri_grid(pt["L"])
    try:
        ri = dt.robustness_index(design, pt["plant"], w)
    except RuntimeError:        # the same analysis fails there inside robustness_index (see the closing note)
        return
    for err in m.settings["model_errors"]:
        tau = 0.0 if m.kind == "integrating" else err
        bool(np.all(ri > dt.uncertainty_bound(pt["plant"], w, gain=err, tau=tau, delay=err)))
    try:
        ctrl = design.controller(pt["Ts"])
    except ValueError:
        return
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = dt.simulate(pt["plant"], ctrl, pt["t_end"], r=dt.step(pt["r_step"], at=0.0),
                          q=dt.step(pt["q_step"], at=pt["t_p"]))
    dt.performance_index(res, t_r=0.0, t_p=pt["t_p"], L=pt["L"], per_sample=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=40, help="points per axis (default 40)")
    ap.add_argument("--sample", type=int, default=24, help="designs per class timed one at a time (default 24)")
    args = ap.parse_args()

    maps.process_map("integrating", x=[1.0], t0=[1.0], cache=False, progress=False)  # imports, warm-up
    t = time.perf_counter()
    per_class = {}
    all_maps = {}
    for kind in maps.KINDS:
        t_k = time.perf_counter()
        all_maps[kind] = maps.process_map(kind, n=args.n, cache=False, progress=False)
        per_class[kind] = time.perf_counter() - t_k
    batch = time.perf_counter() - t
    n_designs = sum(int(m.valid["pid"].sum() + m.valid["fsp"].sum()) for m in all_maps.values())
    print(f"batch path: {len(maps.KINDS)} classes x 2 controllers x {args.n} x {args.n} "
          f"({n_designs} valid designs), R_I for 2 errors, J")
    for kind, s in per_class.items():
        print(f"  {kind:12s} {s:7.2f} s")
    print(f"  {'total':12s} {batch:7.2f} s")

    rng = np.random.default_rng(16)
    loop_time, timed = 0.0, 0
    for kind, m in all_maps.items():
        for _ in range(args.sample):
            i, j = (int(v) for v in rng.integers(0, args.n, 2))
            for c in maps.CONTROLLERS:
                if not m.valid[c][i, j]:
                    continue
                t0 = time.perf_counter()
                one_at_a_time(m, i, j, c)
                loop_time += time.perf_counter() - t0
                timed += 1
    per_design = loop_time / timed
    loop = per_design * n_designs
    print(f"loop over margins / simulate: {timed} designs timed, {1e3 * per_design:.1f} ms per design, "
          f"extrapolated to {n_designs} designs: {loop:.0f} s")
    print(f"ratio (loop / batch): {loop / batch:.1f}x")

    with tempfile.TemporaryDirectory() as folder:      # the cache: the second build only reads files
        maps.process_maps(n=args.n, cache_dir=folder, progress=False)
        t = time.perf_counter()
        maps.process_maps(n=args.n, cache_dir=folder, progress=False)
        print(f"second build from the cache: {1e3 * (time.perf_counter() - t):.0f} ms")


if __name__ == "__main__":
    main()
