"""The control signal governor with output limits (Nu = 2, issue 17 part 2) against DAQP and the GPC.

Reference: ``deadtime.GPC.solve_qp`` (DAQP) on the QP of eq. 2.44 with the increment, magnitude and
output limits. Tolerance (stated once): the governor's first move and DAQP's agree to
``max(1e-9, 1e-15 cond(H)) * max(1, ||x_UC||_inf)`` (1e-9 relative while ``cond(H) <= 1e6``; the
rounding floor of the problem beyond, as in tests/test_csg3.py). When DAQP finds no moves that meet
the output limits, the governor must say ``"y dropped"`` and return the first move of the QP without
them (the hard-limit rule of ``GPC``).
"""

import warnings

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import deadtime as dt
from plant_cases import random_plant
from deadtime.csg import CSG, GovernedGPC

MOTOR = dt.DelayedTF([2.0], [1.0, 12.0, 24.0])          # eq. 5.52
TS = 0.02


def _tol(H, xuc):
    return max(1e-9, 1e-15 * np.linalg.cond(H)) * max(1.0, float(np.max(np.abs(xuc))))


def _random_gpcs(rng, n):
    """GPCs with Nu = 2 on stable, integrating, unstable and underdamped plants (some with a right-half-plane
    zero), random N, Ts and lambda (a quarter with lambda = 0), and the section 5.4 motor."""
    out = [dt.GPC(MOTOR, 10, Nu=2, lam=0.0, Ts=TS)]
    kinds = [0]
    while len(out) < n:
        kind = len(out) % 4
        P = random_plant(rng, kind)
        lam = 0.0 if rng.random() < 0.25 else 10 ** rng.uniform(-3, 2)
        try:
            g = dt.GPC(P, int(rng.integers(2, 25)), 2, lam, Ts=float(rng.choice([0.05, 0.1, 0.5])))
        except ValueError:
            continue
        if np.linalg.cond(g.H) > 1e9:
            continue
        out.append(g)
        kinds.append(kind)
    return out, kinds


def _groups(rng, g, n_groups, per):
    """``n_groups`` sets of limits for one GPC, each with ``per`` instances (f, r, u_prev).

    Each group fixes ``du``, ``u`` and ``y`` limits (one side of ``y`` infinite in a third of them; no
    ``du`` or no ``u`` limit in a tenth each). Each instance draws a feasible pair of moves ``x0`` and
    a free response that puts the predictions ``f + G x0`` around the middle of the output limits
    (inside them most of the time), and a reference around them too, so that the unconstrained
    predictions often break the limits; one instance in ten shifts ``f`` far beyond ``y_max``, which is
    often impossible to correct within the increment limits (beyond ``y_min`` when ``y_max`` is infinite).
    """
    N = g.N
    out = []
    for _ in range(n_groups):
        dlim = (-rng.uniform(0.05, 1.0), rng.uniform(0.05, 1.0))
        ulim = tuple(np.sort(rng.uniform(-2, 2, 2)) + [0.0, 1e-2])
        kind = rng.random()
        if kind < 0.1:
            dlim = None
        elif kind < 0.2:
            ulim = None
        c, w = rng.normal(0, 2), 10 ** rng.uniform(-1, 1)
        ymin, ymax = c - w, c + w
        side = rng.random()
        if side < 0.15:
            ymin = -np.inf
        elif side < 0.3:
            ymax = np.inf
        lim = dt.Limits(du=dlim, u=ulim, y=(ymin, ymax))
        inst = []
        lo_u, hi_u = ulim if ulim is not None else (-3.0, 3.0)
        d0, d1 = dlim if dlim is not None else (-1.0, 1.0)
        for _ in range(per):
            up = float(rng.choice([lo_u, hi_u, rng.uniform(lo_u, hi_u)]))
            x0 = rng.uniform(max(d0, lo_u - up), min(d1, hi_u - up))
            x1 = rng.uniform(max(d0, lo_u - up - x0), min(d1, hi_u - up - x0))
            f = c - g.G @ np.array([x0, x1]) + rng.normal(0, 0.5 * w, N)
            if rng.random() < 0.1:
                shift = rng.uniform(1, 5) * w
                f = f + shift if np.isfinite(ymax) else f - shift
            r = float(c + rng.normal(0, 2 * w))
            inst.append((f, r, up))
        out.append((lim, inst))
    return out


def _check_against_daqp(seed, n_gpcs, n_groups, per):
    rng = np.random.default_rng(seed)
    gpcs, kinds = _random_gpcs(rng, n_gpcs)
    counts = {"ok": 0, "y dropped": 0, "x_UC feasible": 0}
    for g in gpcs:
        for lim, inst in _groups(rng, g, n_groups, per):
            csg = CSG(g.H, lim.du, lim.u, G=g.G, y_limits=lim.y)
            box = dt.Limits(du=lim.du, u=lim.u)
            for f, r, up in inst:
                xuc = g.K @ (r - f)
                got = csg.step_y(float(xuc[0]), float(xuc[1]), up, f)
                ref, status = g.solve_qp(f, r, up, limits=lim)
                if ref is None:
                    assert csg.last_status == "y dropped", (g, lim, f, r, up)
                    ref, status = g.solve_qp(f, r, up, limits=box)
                    assert got == csg.step(float(xuc[0]), float(xuc[1]), up)
                else:
                    assert csg.last_status == "ok", (g, lim, f, r, up)
                    counts["x_UC feasible"] += bool(np.all(np.abs(ref - xuc) <= 1e-12 * max(1, np.max(np.abs(xuc)))))
                counts[csg.last_status] += 1
                assert abs(got - ref[0]) <= _tol(g.H, xuc), (got, ref, g, lim, up)
    return counts


def test_random_instances_against_daqp():
    """20,000 random QPs on 40 GPCs (stable, integrating, unstable, underdamped; lambda including 0)."""
    counts = _check_against_daqp(17, 40, 50, 10)
    assert counts["ok"] + counts["y dropped"] == 20_000
    # the draw exercises every branch: feasible x_UC, binding limits, and samples with the limits dropped
    assert counts["y dropped"] > 500
    assert counts["ok"] - counts["x_UC feasible"] > 10_000


def test_output_rows_change_nothing_when_loose():
    """Output limits that no move can reach give the moves of ``step`` (the box-only governor)."""
    g = dt.GPC(MOTOR, 10, Nu=2, lam=0.0, Ts=TS)
    csg = CSG(g.H, (-1.0, 1.0), (0.0, 14.0), G=g.G, y_limits=(-1e6, 1e6))
    rng = np.random.default_rng(3)
    for _ in range(500):
        x = rng.normal(0, 3, 2)
        up = float(rng.uniform(0, 14))
        f = rng.normal(0, 1, 10)
        assert csg.step_y(float(x[0]), float(x[1]), up, f) == pytest.approx(csg.step(float(x[0]), float(x[1]), up),
                                                                             abs=1e-12)
        assert csg.last_status == "ok"


def test_zero_row_of_G():
    """A prediction that no move affects (a zero row of G): its limit is met by f alone, or dropped."""
    H = np.array([[2.0, 0.5], [0.5, 1.0]])
    G = np.array([[0.0, 0.0], [1.0, 1.0]])
    csg = CSG(H, (-1.0, 1.0), G=G, y_limits=(-np.inf, 1.0))
    plain = CSG(H, (-1.0, 1.0), G=G[1:], y_limits=(-np.inf, 1.0))
    assert csg.step_y(1.0, 1.0, 0.0, [0.5, 0.0]) == plain.step_y(1.0, 1.0, 0.0, [0.0])
    assert csg.last_status == "ok"
    assert csg.step_y(1.0, 1.0, 0.0, [2.0, 0.0]) == csg.step(1.0, 1.0, 0.0)
    assert csg.last_status == "y dropped"


# ------------------------------------------------------------------ closed loop
@pytest.mark.parametrize("y_lim", [(-np.inf, 0.52), (-np.inf, 0.55), (0.0, 0.51)])
def test_closed_loop_equals_constrained_gpc(y_lim):
    """Section 5.4 motor, N = 10, lambda = 0, |du| <= 1, 0 <= u <= 14, output limit on a 0.5 step: the
    governor-wrapped unconstrained GPC gives the constrained GPC's (DAQP) control to 1e-9, including the
    samples where the output limit cannot be met (both drop it there: same count)."""
    lim = dt.Limits(du=(-1.0, 1.0), u=(0.0, 14.0), y=y_lim)
    g = dt.GPC(MOTOR, 10, Nu=2, lam=0.0, Ts=TS, limits=lim)
    c = GovernedGPC(MOTOR, 10, lam=0.0, Ts=TS, limits=lim)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", dt.QPInfeasible)
        a = dt.simulate(MOTOR, g, 2.0, r=0.5)
        b = dt.simulate(MOTOR, c, 2.0, r=0.5)
    assert np.max(np.abs(a.u - b.u)) <= 1e-9 * max(1.0, np.max(np.abs(a.u)))
    assert np.max(np.abs(a.y - b.y)) <= 1e-9
    assert g.infeasible == c.infeasible
    if y_lim[1] == 0.52:
        assert c.infeasible == 11                  # the step cannot be braked in time at 11 samples
        assert np.max(b.y) <= 0.52 + 1e-9          # ... but the output stays under the limit here


def test_closed_loop_drops_warn_once():
    lim = dt.Limits(du=(-1.0, 1.0), u=(0.0, 14.0), y=(-np.inf, 0.52))
    c = GovernedGPC(MOTOR, 10, lam=0.0, Ts=TS, limits=lim)
    with pytest.warns(dt.QPInfeasible, match="dropped") as rec:
        dt.simulate(MOTOR, c, 1.0, r=0.5)
    assert len([w for w in rec if issubclass(w.category, dt.QPInfeasible)]) == 1


def test_governed_gpc_without_output_limits():
    """Without ``y`` limits the wrapper is the box governor: the constrained GPC's control too."""
    lim = dt.Limits(du=(-1.0, 1.0), u=(0.0, 14.0))
    a = dt.simulate(MOTOR, dt.GPC(MOTOR, 10, Nu=2, lam=0.0, Ts=TS, limits=lim), 1.0, r=0.5)
    b = dt.simulate(MOTOR, GovernedGPC(MOTOR, 10, lam=0.0, Ts=TS, limits=lim), 1.0, r=0.5)
    assert np.max(np.abs(a.u - b.u)) <= 1e-9 * 14
    free = dt.simulate(MOTOR, dt.GPC(MOTOR, 10, Nu=2, lam=0.5, Ts=TS), 1.0, r=0.5)
    mine = dt.simulate(MOTOR, GovernedGPC(MOTOR, 10, lam=0.5, Ts=TS), 1.0, r=0.5)
    assert np.max(np.abs(free.u - mine.u)) <= 1e-12 * max(1.0, np.max(np.abs(free.u)))


# ------------------------------------------------------------------ properties
def _problem(data):
    """A random SPD H, G (N x 2), limits and f from hypothesis draws."""
    fl = st.floats(-3, 3, allow_nan=False)
    b = np.array(data.draw(st.lists(fl, min_size=4, max_size=4)))
    H = np.array([[b[0], 0.0], [b[1], b[2]]])
    H = H @ H.T + (0.05 + abs(b[3])) * np.eye(2)
    N = data.draw(st.integers(1, 8))
    G = np.array(data.draw(st.lists(st.lists(fl, min_size=2, max_size=2), min_size=N, max_size=N)))
    f = np.array(data.draw(st.lists(fl, min_size=N, max_size=N)))
    d = data.draw(st.tuples(st.floats(0.05, 2), st.floats(0.05, 2)))
    return H, G, f, (-d[0], d[1])


def _feasible_x2(x1, rows, lo, hi, tol):
    """The interval of x2 such that (x1, x2) meets every row a' x in [lo - tol, hi + tol] (empty: a > b)."""
    a, b = -np.inf, np.inf
    for (r0, r1), l, h in zip(rows, lo, hi):
        c = r0 * x1
        if abs(r1) < 1e-12:
            if not l - tol <= c <= h + tol:
                return np.inf, -np.inf
            continue
        t1, t2 = (l - tol - c) / r1, (h + tol - c) / r1
        a, b = max(a, min(t1, t2)), min(b, max(t1, t2))
    return a, b


@settings(max_examples=150, deadline=None)
@given(st.data())
def test_property_feasible_xuc_is_returned(data):
    H, G, f, dlim = _problem(data)
    x = np.array(data.draw(st.tuples(st.floats(0.9 * dlim[0], 0.9 * dlim[1]), st.floats(0.9 * dlim[0], 0.9 * dlim[1]))))
    y = f + G @ x
    csg = CSG(H, dlim, G=G, y_limits=(float(np.min(y)) - 0.1, float(np.max(y)) + 0.1))
    assert csg.step_y(float(x[0]), float(x[1]), 0.0, f) == x[0]
    assert csg.last_status == "ok"


@settings(max_examples=150, deadline=None)
@given(st.data())
def test_property_result_feasible_when_limits_can_be_met(data):
    H, G, f, dlim = _problem(data)
    x0 = np.array(data.draw(st.tuples(st.floats(dlim[0], dlim[1]), st.floats(dlim[0], dlim[1]))))
    y0 = f + G @ x0
    margin = data.draw(st.floats(1e-3, 1.0))
    ylim = (float(np.min(y0)) - margin, float(np.max(y0)) + margin)
    xuc = np.array(data.draw(st.tuples(st.floats(-5, 5), st.floats(-5, 5))))
    csg = CSG(H, dlim, G=G, y_limits=ylim)
    x1 = csg.step_y(float(xuc[0]), float(xuc[1]), 0.0, f)
    assert csg.last_status == "ok"
    rows = [(1.0, 0.0), (0.0, 1.0)] + [tuple(r) for r in G]
    lo = [dlim[0], dlim[0]] + list(ylim[0] - f)
    hi = [dlim[1], dlim[1]] + list(ylim[1] - f)
    scale = 1.0 + float(np.max(np.abs(G))) + float(np.max(np.abs(f)))
    a, b = _feasible_x2(x1, rows, lo, hi, 1e-9 * scale)      # every row met to 1e-9 of its scale
    assert a <= b, (x1, a, b)


# ------------------------------------------------------------------ validation
def test_validation_names_the_parameter():
    H = np.eye(2)
    with pytest.raises(ValueError, match="G and y_limits"):
        CSG(H, (-1, 1), G=[[1.0, 0.0]])
    with pytest.raises(ValueError, match="G and y_limits"):
        CSG(H, (-1, 1), y_limits=(0, 1))
    with pytest.raises(ValueError, match="Nu = 2 only"):
        CSG(np.eye(3), (-1, 1), G=np.ones((4, 3)), y_limits=(0, 1))
    with pytest.raises(ValueError, match="method='exact'"):
        CSG(H, (-1, 1), method="thesis", G=[[1.0, 0.0]], y_limits=(0, 1))
    with pytest.raises(ValueError, match=r"G must have shape \(N, 2\)"):
        CSG(H, (-1, 1), G=[1.0, 0.0], y_limits=(0, 1))
    with pytest.raises(ValueError, match="G must be finite"):
        CSG(H, (-1, 1), G=[[np.nan, 0.0]], y_limits=(0, 1))
    with pytest.raises(TypeError, match="G must be"):
        CSG(H, (-1, 1), G=[["a", 0.0]], y_limits=(0, 1))
    with pytest.raises(ValueError, match="y_limits must satisfy low < high"):
        CSG(H, (-1, 1), G=[[1.0, 0.0]], y_limits=(1, 0))
    with pytest.raises(ValueError, match="step_y needs a CSG built with y_limits"):
        CSG(H, (-1, 1)).step_y(0.0, 0.0, 0.0, [0.0])
