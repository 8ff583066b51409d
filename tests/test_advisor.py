"""deadtime.advisor.recommend against independent computations and section 3.1.1's conclusions.

References: ``dt.margins``, ``dt.robustness_index``/``dt.uncertainty_bound`` and a fresh
``dt.simulate`` + ``dt.performance_index`` on the returned designs; the designs one step below the
chosen T0, rebuilt with ``dt.pid_from_fsp``/``dt.fsp_tuning``; and the batch maps of
``deadtime.maps`` (a closed form of the sampled loop, on the normalised process ``K = tau = 1``), which
the T0 rules' scale invariance makes comparable with a scaled process.
"""

import matplotlib

matplotlib.use("Agg")

import control
import matplotlib.pyplot as plt
import numpy as np
import pytest

import deadtime as dt
from deadtime import advisor, maps

LAG = (1.0, 1.0, 0.2)
DELAY = (1.0, 1.0, 5.0)
INTEGRATING = (1.0, None, 1.0, "integrating")
UNSTABLE = (1.0, 1.0, 1.0, "unstable")
SCALED = (2.0, 3.0, 0.6)          # L/tau = 0.2 as LAG, other gain and time scale


@pytest.fixture(scope="module")
def scaled():
    return advisor.recommend(SCALED, DM_min="1L")


@pytest.fixture(scope="module")
def lag_robust():
    return advisor.recommend(LAG, DM_min="1L")


def _ri_margin(design, plant, L, err):
    w = maps.ri_grid(L)
    dP = dt.uncertainty_bound(plant, w, gain=err["gain"], tau=err["tau"], delay=err["delay"])
    return float(np.min(dt.robustness_index(design, plant, w) / dP))


def _meets(design, plant, L, rec):
    """The requirement of rec, checked from scratch on a design."""
    m = dt.margins(design, plant)
    req = rec.requirement
    return bool(m.stable and _ri_margin(design, plant, L, req["model_error"]) > 1
                and (req["DM_min"] is None or m.DM >= req["DM_min"])
                and (req["Ms_max"] is None or m.Ms <= req["Ms_max"]))


# ------------------------------------------------------------ independent indices
def test_indices_equal_margins_simulate_and_performance_index(scaled):
    rec = scaled
    plant = dt.fopdt(*SCALED)
    for t in (rec.pid, rec.fsp):
        m = dt.margins(t.design, plant)
        assert t.DM == pytest.approx(m.DM, rel=1e-12)
        assert t.Ms == pytest.approx(m.Ms, rel=1e-12)
        assert t.ri_margin == pytest.approx(_ri_margin(t.design, plant, 0.6, rec.requirement["model_error"]), rel=1e-12)
        t_p, t_end = rec.experiment["t_p"], rec.experiment["t_end"]
        assert t_p == pytest.approx(round(t_p / rec.Ts) * rec.Ts, abs=1e-9)       # the load acts at a sample
        res = dt.simulate(plant, t.design.controller(rec.Ts), t_end, r=dt.step(1.0, at=0.0),
                          q=dt.step(-0.2 / 2.0, at=t_p))
        J = dt.performance_index(res, t_r=0.0, t_p=t_p, L=0.6, per_sample=True)
        assert t.J == pytest.approx(J, rel=1e-12)
        # a run twice as long changes nothing: the loop had settled
        res2 = dt.simulate(plant, t.design.controller(rec.Ts), 2 * t_end, r=dt.step(1.0, at=0.0),
                           q=dt.step(-0.1, at=2 * t_p))
        assert t.J == pytest.approx(dt.performance_index(res2, t_r=0.0, t_p=2 * t_p, L=0.6, per_sample=True),
                                    rel=1e-5)
        assert t.settled


def test_scaled_process_sits_on_the_normalised_map(scaled):
    """K = 2, tau = 3 s, L = 0.6 s is the map's point L/tau = 0.2: J and Ms equal, DM scales with tau."""
    rec = scaled
    assert rec.map_point["kind"] == "stable" and rec.map_point["x"] == pytest.approx(0.2)
    assert rec.Ts == pytest.approx(0.6 / 20)
    for t in (rec.pid, rec.fsp):
        t0 = rec.map_point["t0"][t.structure]
        assert t0 == pytest.approx(t.T0 / 0.6)
        m = maps.process_map("stable", x=[0.2], t0=[t0], model_errors=(0.02,), cache=False, progress=False)
        c = t.structure
        assert t.J == pytest.approx(m.J[c][0, 0], rel=1e-5)
        assert t.Ms == pytest.approx(m.Ms[c][0, 0], rel=1e-6)
        assert t.DM == pytest.approx(3.0 * m.DM[c][0, 0], rel=1e-6)
        assert t.ri_margin == pytest.approx(m.ri_margin[c][0, 0, 0], rel=1e-6)


# ------------------------------------------------------------ the search
@pytest.mark.parametrize("which", ["scaled", "lag_fast"])
def test_chosen_T0_meets_the_requirement_and_a_slightly_smaller_one_does_not(which, scaled):
    if which == "scaled":
        rec, P = scaled, dt.fopdt(*SCALED)
    else:
        rec, P = advisor.recommend(LAG, Ms_max=3.0), dt.fopdt(*LAG)
    L = rec.model.L
    for t in (rec.pid, rec.fsp):
        assert t.met and t.limited_by in ("DM", "Ms", "R_I")
        assert _meets(t.design, P, L, rec)
        smaller = 0.99 * t.T0
        d = dt.pid_from_fsp(P, smaller) if t.structure == "pid" else dt.fsp_tuning(P, smaller, beta="pade")
        assert not _meets(d, P, L, rec)
        # the limit named is the one that binds
        if t.limited_by == "DM":
            assert t.DM == pytest.approx(rec.requirement["DM_min"], rel=5e-3)
        elif t.limited_by == "Ms":
            assert t.Ms == pytest.approx(rec.requirement["Ms_max"], rel=5e-3)


def test_a_tf_a_string_and_the_tuple_give_the_same_recommendation(scaled):
    rec = advisor.recommend(control.tf([2.0], [3.0, 1.0]), delay=0.6, DM_min="1L")     # the whole search
    assert not rec.reduced and rec.fit_error == 0.0 and rec.model == scaled.model
    assert rec.structure == scaled.structure
    for c in ("pid", "fsp"):
        a, b = getattr(rec, c), getattr(scaled, c)
        assert a.T0 == pytest.approx(b.T0, rel=1e-12)
        assert a.J == pytest.approx(b.J, rel=1e-9)
        assert a.DM == pytest.approx(b.DM, rel=1e-12)
    # the other spellings, at a given T0 (no search): the same model, the same indices
    ref = advisor.recommend(SCALED, T0=scaled.pid.T0)
    for process in ("2*exp(-0.6*s)/(3*s + 1)", dt.fopdt(2.0, 3.0, 0.6), {"K": 2.0, "tau": 3.0, "L": 0.6}):
        rec = advisor.recommend(process, T0=scaled.pid.T0)
        assert rec.model == ref.model and not rec.reduced
        assert rec.pid.J == pytest.approx(ref.pid.J, rel=1e-9) and rec.fsp.DM == pytest.approx(ref.fsp.DM, rel=1e-12)


# ------------------------------------------------------------ section 3.1.1
@pytest.mark.parametrize("case", maps.THESIS_CASES, ids=lambda c: f"{c.kind}-L{c.L}-T0{c.T0}")
def test_thesis_tunings_give_the_conclusions_of_section_3_1_1(case):
    """At the printed T0: robust tunings (the larger T0 of each pair) -> PID, except the unstable process;
    fast tunings -> FSP, even for the lag-dominant process; the FSP's DM is then the smaller one."""
    process = {"stable": (1.0, 1.0, case.L), "integrating": (1.0, None, case.L, "integrating"),
               "unstable": (1.0, 1.0, case.L, "unstable")}[case.kind]
    rec = advisor.recommend(process, T0=case.T0)
    robust = case.T0 == max(c.T0 for c in maps.THESIS_CASES if c.kind == case.kind and c.L == case.L)
    assert rec.pid.limited_by == rec.fsp.limited_by == "given"
    assert rec.pid.T0 == rec.fsp.T0 == case.T0
    if case.kind == "unstable":                                 # better everywhere: J, DM and Ms
        assert rec.structure == "FSP"
        assert rec.fsp.J < 0.95 * rec.pid.J and rec.fsp.DM > 1.1 * rec.pid.DM and rec.fsp.Ms < 0.9 * rec.pid.Ms
    elif robust:
        assert rec.structure == "PID"
        assert abs(rec.fsp.J / rec.pid.J - 1) < 0.05           # "practically the same"
    else:
        assert rec.structure == "FSP"
        assert rec.fsp.DM < rec.pid.DM                          # but more fragile to dead-time errors
    if (case.kind, case.T0) != ("integrating", 1.0):
        # the printed PID margins reproduce (book/errata.md lists the integrating case at T0 = 1 s)
        assert rec.pid.DM == pytest.approx(float(case.DM_pid), abs=0.011)


@pytest.mark.parametrize("process, requirement, structure", [
    (LAG, {"DM_min": "1L"}, "PID"),              # robust: similar J, the simpler PID
    (INTEGRATING, {"DM_min": "1L"}, "PID"),
    # delay dominant, robust: at the DM of the thesis's T0 = 3 s (8.94 s, 1.8 L) the FSP's J is only 13 %
    # lower at *equal DM* (at equal T0 they are within 2 %, test above): the claim holds in degree, not in kind
    (DELAY, {"DM_min": "1.8L"}, "FSP"),
    (LAG, {"Ms_max": 3.0}, "FSP"),               # fast: the FSP wins even for a lag-dominant process
    (INTEGRATING, {"Ms_max": 3.0}, "FSP"),
    (DELAY, {"Ms_max": 2.0}, "FSP"),
    (UNSTABLE, {"DM_min": "0.1L"}, "FSP"),       # unstable: the FSP
], ids=["lag-robust", "int-robust", "delay-robust", "lag-fast", "int-fast", "delay-fast", "unstable"])
def test_searched_tunings_follow_section_3_1_1(process, requirement, structure, lag_robust):
    rec = lag_robust if (process, requirement) == (LAG, {"DM_min": "1L"}) else advisor.recommend(process, **requirement)
    assert rec.pid.met and rec.fsp.met
    assert rec.structure == structure
    ratio = rec.fsp.J / rec.pid.J
    assert (ratio <= 0.9) == (structure == "FSP")
    if process == DELAY and "DM_min" in requirement:
        assert 0.8 < ratio < 0.9


def test_unstable_process_beyond_the_pid_rule_gets_the_fsp():
    rec = advisor.recommend((1.0, 1.0, 2.5, "unstable"), DM_min="0.01L", model_error=0.0, T0_range=(0.3, 3.0))
    assert rec.pid.design is None and rec.structure == "FSP"
    assert "2 tau" in rec.reason and rec.fsp.met and "does not meet" not in rec.reason
    assert "no design" in rec.summary()


def test_the_only_structure_that_cannot_meet_the_requirement_is_flagged_and_warns():
    with pytest.warns(UserWarning, match="the PID has no design and no FSP tuning meets the requirement"):
        rec = advisor.recommend((1.0, 1.0, 3.0, "unstable"), Ms_max=2.0)
    assert rec.structure == "FSP" and not rec.fsp.met and rec.fsp.Ms > 2.0
    assert "does not meet the requirement either" in rec.reason


def test_an_unreachable_requirement_warns_and_returns_the_most_robust_tuning():
    with pytest.warns(UserWarning, match="no T0 in the searched range meets"):
        rec = advisor.recommend(UNSTABLE, Ms_max=2.0)          # the unstable loop's Ms stays above 4
    assert not rec.pid.met and not rec.fsp.met
    assert "neither structure meets" in rec.reason
    P = dt.ufopdt(1.0, 1.0, 1.0)
    for t in (rec.pid, rec.fsp):                    # no T0 of the grid has a smaller Ms
        grid = np.logspace(-1, 1, 25)
        design = dt.pid_from_fsp if t.structure == "pid" else dt.fsp_tuning
        others = []
        for T0 in grid:
            try:
                mg = dt.margins(design(P, T0), P)
            except ValueError:
                continue
            if mg.stable:
                others.append(mg.Ms)
        assert t.Ms == pytest.approx(min(others), rel=1e-9) and t.Ms > 2.0


def test_a_higher_order_plant_is_reduced_and_says_so():
    rec = advisor.recommend("exp(-2*s)/(s^2 + 0.8*s + 1)", DM_min="1L")       # eq. 3.12
    assert rec.reduced and 0.2 < rec.fit_error < 0.3
    m = rec.model
    assert m.kind == "stable" and m.K == pytest.approx(1.0)
    assert m.T == pytest.approx(0.62, abs=0.15) and m.L == pytest.approx(2.7, abs=0.1)    # eq. 3.13
    assert "reduced" in rec.summary() and "on the plant as given" in rec.summary()
    P = dt.parse_plant("exp(-2*s)/(s^2 + 0.8*s + 1)")
    for t in (rec.pid, rec.fsp):                # both designs checked on the plant itself
        ref = dt.margins(t.design, P)
        assert rec.on_plant[t.structure]["DM"] == pytest.approx(ref.DM, rel=1e-12)
        assert rec.on_plant[t.structure]["stable"] is ref.stable
    # the 26 % fit error is not covered by the default 2 %: the fast PID loses DM on the real plant
    assert rec.on_plant["pid"]["DM"] < rec.requirement["DM_min"] <= rec.pid.DM
    # the reduced model's step response is the least-squares fit: a perturbed model fits worse
    t = np.linspace(0.0, 2.0 + 10 / 0.4, 2000)
    y = control.step_response(control.tf([1.0], [1.0, 0.8, 1.0]), T=t).outputs
    y = np.interp(t - 2.0, t, y, left=0.0)

    def sse(tau, L):
        return float(np.sum((np.where(t > L, 1 - np.exp(-np.maximum(t - L, 0) / tau), 0.0) - y) ** 2))

    best = sse(m.T, m.L)
    assert all(sse(m.T * (1 + a), m.L + b) > best for a, b in ((0.05, 0), (-0.05, 0), (0, 0.05), (0, -0.05)))


# ------------------------------------------------------------ output
def test_summary_repr_and_plots(lag_robust):
    rec = lag_robust
    text = rec.summary()
    assert "recommended: PID" in text and "DM >= 0.2 s (1.000 L)" in text
    assert repr(rec).startswith("Recommendation(PID: T0_PID=")
    assert repr(rec.fsp).startswith("Tuning(FSP: T0=")
    assert rec.design is rec.pid.design and rec.T0 == rec.pid.T0
    assert rec.on_plant is None and not rec.reduced and "on the plant as given" not in text
    assert rec.controller().Ts == rec.Ts
    ax = rec.plot()
    assert len(ax.lines) == 3                                   # reference, PID, FSP
    m = maps.process_map("stable", x=[0.1, 0.4], t0=[0.5, 2.0], model_errors=(0.02,), cache=False, progress=False)
    ax = rec.plot(on_map=m)
    assert ax.get_ylabel() == "$T_0/L$"
    with pytest.raises(ValueError, match="on_map is a map of the integrating class"):
        rec.plot(on_map=maps.process_map("integrating", x=[1.0], t0=[1.0], model_errors=(0.02,), cache=False,
                                          progress=False))
    plt.close("all")


# ------------------------------------------------------------ bad input
@pytest.mark.parametrize("process, kwargs, exc, match", [
    ((1.0, 1.0, -0.2), {}, ValueError, r"L \(dead time, seconds\) must be a finite number > 0"),
    ((1.0, 0.0, 0.2), {}, ValueError, r"tau \(time constant, seconds\) must be a finite number > 0"),
    ((0.0, 1.0, 0.2), {}, ValueError, r"K \(process gain\)"),
    ((1.0, 1.0), {}, ValueError, r"\(K, tau, L\) or \(K, tau, L, kind\)"),
    ((1.0, 1.0, 0.2, "oscillating"), {}, ValueError, "process kind must be one of"),
    ({"K": 1.0, "L": 0.2}, {}, ValueError, "needs K, L and"),
    (42, {}, TypeError, "process must be"),
    ("1/(s + 1)", {}, ValueError, "dead time L > 0"),
    ("exp(-s)/(s^2 - 1)", {}, ValueError, "plant must be stable"),
    (LAG, {"model_error": 1.0}, ValueError, r"model_error \(gain, a relative error\) must be .*in \[0, 1\)"),
    (LAG, {"model_error": (0.02, -0.1, 0.02)}, ValueError, r"model_error \(tau, a relative error\)"),
    (LAG, {"model_error": {"gain": 0.1, "K": 0.1}}, ValueError, "unknown keys"),
    (LAG, {"DM_min": 0.0}, ValueError, r"DM_min \(minimum delay margin, seconds\) must be a finite number > 0"),
    (LAG, {"DM_min": "half of L"}, ValueError, "DM_min must be seconds"),
    (LAG, {"Ms_max": 1.0}, ValueError, r"Ms_max \(maximum sensitivity\) must be .*> 1"),
    (LAG, {"T0": -1.0}, ValueError, r"T0 \(seconds\)"),
    (LAG, {"Ts": 0.0}, ValueError, r"Ts \(sampling period, seconds\)"),
    (LAG, {"min_improvement": 1.5}, ValueError, "min_improvement"),
    (LAG, {"T0_range": (2.0, 1.0)}, ValueError, "low < high"),
    (LAG, {"delay": 1.0}, ValueError, "delay= is only for"),
    ("exp(-s)/(s + 1)", {"delay": 1.0}, TypeError, "delay= is only for"),
    (UNSTABLE, {"fsp_beta": "pade"}, ValueError, "fsp_beta='pade' is not possible"),
    (LAG, {"fsp_beta": "magic"}, ValueError, "fsp_beta must be"),
])
def test_bad_input_names_the_parameter(process, kwargs, exc, match):
    with pytest.raises(exc, match=match):
        advisor.recommend(process, **kwargs)


# ------------------------------------------------------------ reading a map instead of searching
@pytest.fixture(scope="module")
def row_maps():
    """Rows of the maps on recommend()'s T0/L range (0.1-10, 61 values: a step of 8 %)."""
    t0 = np.logspace(-1, 1, 61)
    return {k: maps.process_map(k, x=[0.2, 1.0, 5.0] if k != "unstable" else [0.2, 1.0], t0=t0,
                                model_errors=(0.02, 0.10), cache=False, progress=False) for k in maps.KINDS}


MAP_CASES = [("stable", 0.2, 0.10, {"DM_min": "1L"}), ("stable", 0.2, 0.10, {"Ms_max": 2.0}),
             ("stable", 5.0, 0.10, {"DM_min": "1L"}), ("stable", 1.0, 0.10, {"Ms_max": 1.4}),
             ("integrating", 1.0, 0.10, {"Ms_max": 2.0}), ("integrating", 1.0, 0.10, {"DM_min": "1L"}),
             ("unstable", 0.2, 0.10, {"Ms_max": 2.0}), ("unstable", 1.0, 0.02, {"DM_min": 0.1})]


@pytest.mark.parametrize("kind, x, error, req", MAP_CASES)
def test_the_map_reading_agrees_with_the_search_and_with_margins(row_maps, kind, x, error, req):
    pmap = row_maps[kind]
    got = advisor.recommend_from_map(pmap, x, model_error=error, **req)
    ref = advisor.recommend((1.0, 1.0, x, kind), model_error=error, **req)
    assert got.source == "map" and ref.source == "search"
    step = float(pmap.t0[1] / pmap.t0[0])
    plant = got.plant
    for a, b in ((got.pid, ref.pid), (got.fsp, ref.fsp)):
        assert a.met and b.met
        # the map's first grid value that meets the requirement lies within one grid step above the search's
        # T0 (which its bisection finds to 0.2 %)
        assert b.T0 / 1.002 <= a.T0 <= b.T0 * step * 1.002, (a.name, a.T0, b.T0)
        # and its indices are those of the design, computed afresh one at a time
        m = dt.margins(a.design, plant)
        assert a.DM == pytest.approx(m.DM, rel=1e-6) and a.Ms == pytest.approx(m.Ms, rel=1e-6)
    # the rule then decides alike, except within a few per cent of its 10 % threshold
    gain = 1 - ref.fsp.J / ref.pid.J
    if abs(gain - 0.10) > 0.04:
        assert got.structure == ref.structure, (got.reason, ref.reason)


def test_the_map_reading_picks_the_first_grid_value_that_meets_the_requirement(row_maps):
    pmap = row_maps["stable"]
    rec = advisor.recommend_from_map(pmap, 1.0, model_error=0.02, Ms_max=1.7)
    i = rec.map_point["row"]
    assert pmap.x[i] == pytest.approx(1.0)
    for t in (rec.pid, rec.fsp):
        c = t.structure
        ok = (pmap.valid[c][i] & (pmap.stable[c][i] == 1) & (pmap.Ms[c][i] <= 1.7) & pmap.ri_ok[c][0, i])
        j = int(np.flatnonzero(ok)[0])
        assert t.T0 == pytest.approx(pmap.t0[j] * 1.0)
        assert t.J == pmap.J[c][i, j] and t.limited_by == "Ms"
        assert not (pmap.Ms[c][i, j - 1] <= 1.7)
    assert "read from the stable map: row L/tau = 1" in rec.summary()
    with pytest.raises(ValueError, match="holds no runs"):
        rec.plot()
    ax = rec.plot(on_map=pmap)
    assert len(ax.lines) >= 2
    plt.close("all")


@pytest.mark.parametrize("args, kwargs, exc, match", [
    (("not a map", 1.0), {}, TypeError, "pmap must be a deadtime.maps.ProcessMap"),
    ((None, 30.0), {}, ValueError, "x must lie on the map's axis"),
    ((None, 1.0), {"model_error": 0.05}, ValueError, "one of the map's model errors"),
    ((None, 1.0), {"Ms_max": 0.9}, ValueError, "Ms_max"),
    ((None, 1.0), {"DM_min": "half L"}, ValueError, "DM_min"),
])
def test_the_map_reading_names_bad_input(row_maps, args, kwargs, exc, match):
    args = (row_maps["stable"] if args[0] is None else args[0],) + args[1:]
    with pytest.raises(exc, match=match):
        advisor.recommend_from_map(*args, **kwargs)
