"""The batch maps of deadtime.maps against the one-at-a-time library (margins, simulate, performance_index).

References are independent of the batch path: ``dt.margins`` on each design (its own grid refinement,
brentq, bounded minimisation and Nyquist count), ``dt.simulate`` (the plant propagated exactly sample by
sample with the library's discrete controllers) with ``dt.performance_index``, and
``dt.robustness_index``/``dt.uncertainty_bound``. The sample of points is drawn at random (seeded) from
the default 40 x 40 axes of each class.
"""

import warnings

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

import deadtime as dt
from deadtime import maps
from deadtime.maps import _fsp_blocks, _pid_blocks
from deadtime.polynomials import tf_to_z
from test_pid import assert_printed

GRID_X = np.logspace(np.log10(0.05), np.log10(20.0), 40)
GRID_T0 = np.logspace(np.log10(0.3), np.log10(5.0), 40)
REL = 1e-6


def _sampled_map(kind, seed, k=3):
    rng = np.random.default_rng(seed)
    ix = np.sort(rng.choice(40, size=k, replace=False))
    it = np.sort(rng.choice(40, size=k, replace=False))
    return maps.process_map(kind, x=GRID_X[ix], t0=GRID_T0[it], cache=False, progress=False)


@pytest.fixture(scope="module")
def sampled():
    """Three x values by three T0/L values of each class, at random from the default grid."""
    return {kind: _sampled_map(kind, seed) for seed, kind in enumerate(maps.KINDS, start=16)}


def _rel(a, b):
    return abs(a - b) / abs(b)


def _each_design(m):
    """Every (i, j, point, controller) of a map, the point rebuilt one at a time (ProcessMap.point)."""
    for i in range(m.x.size):
        for j in range(m.t0.size):
            pt = m.point(i, j)
            for c in maps.CONTROLLERS:
                yield i, j, pt, c


def _ill_conditioned(kind, x, controller):
    """The unstable class's FSP beyond L/tau = 2: beta ~ tau e^{L/tau}; the batch's log grid under-resolves its crossovers."""
    return kind == "unstable" and controller == "fsp" and x > 2.0


# ------------------------------------------------------------ margins
@pytest.mark.parametrize("kind", maps.KINDS)
def test_margins_equal_the_one_at_a_time_margins(sampled, kind):
    m = sampled[kind]
    checked = 0
    for i, j, pt, c in _each_design(m):
        design = pt[c]
        assert m.valid[c][i, j] == (design is not None)
        if design is None:
            assert np.isnan(m.DM[c][i, j])
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")      # margins warns where it cannot resolve every crossover
            ref = dt.margins(design, pt["plant"])
        assert m.Ms[c][i, j] == pytest.approx(ref.Ms, rel=REL)
        if _ill_conditioned(kind, m.x[i], c):
            # margins' default grid follows |L| ~ 1 over every turn of the dead time; the batch's log grid
            # (400 a decade) finds only some of the crossovers, so its DM is an upper bound. The nominal FSP
            # is stable by construction; margins agrees, or cannot tell (L/tau beyond about 8).
            assert m.n_crossovers[c][i, j] <= len(ref.crossovers)
            assert m.stable[c][i, j] == 1 and ref.stable is not False
            assert m.DM[c][i, j] >= ref.DM * (1 - REL)
            continue
        assert m.n_crossovers[c][i, j] == len(ref.crossovers)
        assert m.stable[c][i, j] == {True: 1, False: 0, None: -1}[ref.stable]
        if np.isfinite(ref.DM) and ref.DM > 0:
            assert m.DM[c][i, j] == pytest.approx(ref.DM, rel=REL)
            assert m.wc[c][i, j] == pytest.approx(ref.wc, rel=REL)
        else:
            assert m.DM[c][i, j] == ref.DM
        checked += 1
    assert checked >= 6


def test_fsp_of_an_unstable_process_is_stable_for_margins_too():
    """L/tau = 5: margins' count on C_eq (340 unstable poles) says stable, as the sampled FSP's exact polynomial does."""
    m = maps.process_map("unstable", x=[5.0], t0=[1.0], cache=False, progress=False)
    pt = m.point(0, 0)
    ref = dt.margins(pt["fsp"], pt["plant"])
    assert ref.stable is True and pt["fsp"].unstable_pole_count() == 340
    # all 681 crossovers (the batch's grid finds 275); the smallest PM/wc is among those both find
    assert len(ref.crossovers) == 681 and m.n_crossovers["fsp"][0, 0] == 275
    assert m.DM["fsp"][0, 0] == pytest.approx(ref.DM, rel=REL)
    assert dt.margins(pt["fsp"].controller(pt["Ts"]), pt["plant"], exact_dm=False).stable is True
    assert m.stable["fsp"][0, 0] == 1 and 0 < m.DM["fsp"][0, 0] < 0.01 * 5.0
    assert np.isfinite(m.J["fsp"][0, 0]) and m.settled["fsp"][0, 0]


# ------------------------------------------------------------ J
@pytest.mark.parametrize("kind", maps.KINDS)
def test_J_equals_simulate_and_performance_index(sampled, kind):
    m = sampled[kind]
    checked = 0
    for i, j, pt, c in _each_design(m):
        if pt[c] is None:
            assert np.isnan(m.J[c][i, j])
            continue
        ctrl = pt[c].controller(pt["Ts"])
        if not np.isfinite(m.J[c][i, j]):
            # an unstable sampled loop: J is infinite; the exact sampled-loop test agrees
            assert m.J[c][i, j] == np.inf
            assert dt.margins(ctrl, pt["plant"], exact_dm=False).stable is False
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = dt.simulate(pt["plant"], ctrl, pt["t_end"], r=dt.step(pt["r_step"], at=0.0),
                              q=dt.step(pt["q_step"], at=pt["t_p"]))
        assert res.t.size == round(pt["t_end"] / pt["Ts"]) + 1
        ref = dt.performance_index(res, t_r=0.0, t_p=pt["t_p"], L=pt["L"], per_sample=True)
        # beyond L/tau = 15 the unstable class's FSP has beta > 1e7 tau and J > 1e8: both paths lose digits
        rel = 1e-3 if (_ill_conditioned(kind, m.x[i], c) and m.x[i] > 15) else REL
        assert m.J[c][i, j] == pytest.approx(ref, rel=rel)
        assert m.settled[c][i, j]
        checked += 1
    assert checked >= 6


def test_J_of_a_slow_pid_on_an_unstable_process_against_a_40_digit_reference():
    """The case where the closed loop's direct form alone was off by 4e-6 (refined by the loop's own equations).

    Reference: the loop's low-order difference equations (plant A y = x^{d+1} B w, reference filter,
    PID) run sample by sample in 40-digit arithmetic (mpmath); simulate agrees to 4e-12.
    """
    m = maps.process_map("unstable", x=[0.5009130066684768], t0=[4.027], cache=False, progress=False)
    assert m.J["pid"][0, 0] == pytest.approx(77.9604353647634, rel=1e-10)


def test_unstable_sampled_pid_loop_gets_infinite_J():
    """A barely stable continuous PID (PM 2 deg) whose sampled loop (Ts = L/20) is unstable."""
    m = maps.process_map("integrating", x=[0.07927357886906199], t0=[0.3224413344426212], cache=False,
                         progress=False)
    pt = m.point(0, 0)
    assert m.stable["pid"][0, 0] == 1 and dt.margins(pt["pid"], pt["plant"]).stable is True
    assert m.J["pid"][0, 0] == np.inf and not m.settled["pid"][0, 0]
    assert dt.margins(pt["pid"].controller(pt["Ts"]), pt["plant"], exact_dm=False).stable is False


def test_discrete_blocks_equal_the_library_controllers():
    rng = np.random.default_rng(7)
    for kind in maps.KINDS:
        done = 0
        while done < 4:
            x = float(rng.choice(GRID_X[GRID_X < 1.9])) if kind == "unstable" else float(rng.choice(GRID_X))
            t0 = float(rng.choice(GRID_T0))
            plant, L = maps._plant(kind, x)
            Ts = L / 20
            pid, fsp = maps._designs(kind, plant, t0 * L, "thesis")
            if pid is None:        # eq. 2.18 gives Ti < 0 for slow tunings of some stable processes
                continue
            done += 1
            (Nc, Dc), F = _pid_blocks(pid, Ts)
            ctrl = pid.controller(Ts)
            n_ref, d_ref = ctrl.feedback_polynomials()
            np.testing.assert_allclose(Nc, n_ref / d_ref[0], rtol=1e-9, atol=1e-12 * np.max(np.abs(Nc)))
            np.testing.assert_allclose(Dc, d_ref / d_ref[0], rtol=1e-9, atol=1e-12)
            nf, df = tf_to_z(ctrl.F)
            np.testing.assert_allclose(F[0], nf / df[0], rtol=1e-9)
            np.testing.assert_allclose(F[1], df / df[0], rtol=1e-9)
            C, Fr, Ff = _fsp_blocks(fsp, dt.c2d(plant, Ts), Ts)
            lib = fsp.controller(Ts)
            for mine, ref in ((C, lib.C), (Fr, lib.Fr)) + (((Ff, lib.F),) if lib.F is not None else ()):
                # the same fraction (each side scaled so that its denominator starts with 1)
                (n1, d1), (n2, d2) = ((np.atleast_1d(a) / np.atleast_1d(b)[0], np.atleast_1d(b) / np.atleast_1d(b)[0])
                                      for a, b in (mine, ref))
                np.testing.assert_allclose(n1, n2, rtol=1e-9)
                np.testing.assert_allclose(d1, d2, rtol=1e-9)
            assert (Ff is None) == (lib.F is None)


# ------------------------------------------------------------ R_I
@pytest.mark.parametrize("kind", maps.KINDS)
def test_robustness_tests_equal_robustness_index_against_uncertainty_bound(sampled, kind):
    m = sampled[kind]
    errors = m.settings["model_errors"]
    assert errors == [0.02, 0.10]
    for i in range(m.x.size):
        for j in range(m.t0.size):
            pt = m.point(i, j)
            w = maps.ri_grid(pt["L"])
            for c in maps.CONTROLLERS:
                if pt[c] is None:
                    continue
                ri = dt.robustness_index(pt[c], pt["plant"], w)
                for e, err in enumerate(errors):
                    dP = dt.uncertainty_bound(pt["plant"], w, gain=err, tau=0.0 if kind == "integrating" else err,
                                              delay=err)
                    assert m.ri_ok[c][e, i, j] == bool(np.all(ri > dP))
                    assert m.ri_margin[c][e, i, j] == pytest.approx(np.min(ri / dP), rel=1e-9)
                # a larger model error can only make the test harder
                assert m.ri_margin[c][1, i, j] <= m.ri_margin[c][0, i, j]


# ------------------------------------------------------------ thesis
REPRODUCED = {  # book/errata.md: the printed values that do not reproduce, and what the library gives
    ("integrating", 1.0, "pid"): 0.5708,
    ("integrating", 1.0, "fsp"): 0.4412,
    ("stable", 0.3, "fsp"): 0.2825,
}


@pytest.mark.parametrize("case", maps.THESIS_CASES, ids=lambda c: f"{c.kind}-L{c.L:g}-T0{c.T0:g}")
def test_case_points_of_section_3_1_1(case):
    m = maps.process_map(case.kind, x=[case.x], t0=[case.t0], cache=False, progress=False)
    for c, printed in (("pid", case.DM_pid), ("fsp", case.DM_fsp)):
        DM = m.DM[c][0, 0]
        assert m.stable[c][0, 0] == 1
        known = REPRODUCED.get((case.kind, case.T0, c))
        if known is not None:
            assert DM == pytest.approx(known, abs=5e-4)
            with pytest.raises(AssertionError):
                assert_printed(DM, printed)
        elif (case.kind, case.T0, c) == ("stable", 0.15, "fsp"):
            assert DM == pytest.approx(0.0679, abs=5e-5)        # printed 0.06: truncated
        else:
            assert_printed(DM, printed)


def test_default_grid_and_case_points_on_it():
    m = maps.process_map("stable", x=[0.2, 5.0], t0=[0.6, 0.75, 1.5], cache=False, progress=False)
    assert m.x_label == r"$L/\tau$"
    # the robust tunings: similar J and DM; the fast lag-dominant one: the FSP is better and more fragile
    assert m.ratio("DM")[0, 2] == pytest.approx(0.2825 / 0.2718, rel=1e-3)
    assert m.ratio("J")[0, 1] < 1 and m.ratio("DM")[0, 1] < 1


# ------------------------------------------------------------ laws
@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(L1=st.floats(0.05, 20.0), L2=st.floats(0.05, 20.0), t0=st.floats(0.3, 5.0))
def test_delay_margin_scales_with_the_dead_time(L1, L2, t0):
    """IPDT e^{-Ls}/s at fixed T0/L: time scales with L, so DM/L, Ms and the crossover count do not change."""
    m = maps.process_map("integrating", x=[L1, L2], t0=[t0], model_errors=0.02, cache=False, progress=False)
    for c in maps.CONTROLLERS:
        assert m.DM[c][0, 0] / L1 == pytest.approx(m.DM[c][1, 0] / L2, rel=1e-6)
        assert m.Ms[c][0, 0] == pytest.approx(m.Ms[c][1, 0], rel=1e-6)
        assert m.wc[c][0, 0] * L1 == pytest.approx(m.wc[c][1, 0] * L2, rel=1e-6)
        assert m.ri_margin[c][0, 0, 0] == pytest.approx(m.ri_margin[c][0, 1, 0], rel=1e-6)


def _row(kind, plant, T0s):
    """The batch frequency-domain indices of the designs of one plant (maps' own row function)."""
    designs = [maps._designs(kind, plant, T0, "thesis") for T0 in T0s]
    out = {}
    for c, pos, keys in (("pid", 0, ("kc", "Ti", "Td", "alpha")), ("fsp", 1, ("K", "tau_i", "beta", "Tf"))):
        ds = [d[pos] for d in designs]
        params = {k: np.array([getattr(d, k) if d is not None else np.nan for d in ds]) for k in keys}
        with np.errstate(all="ignore"):
            out[c] = maps._frequency_row(kind, plant, c, params, ds, [0.02])
    return out


@settings(max_examples=10, deadline=None)
@given(kind=st.sampled_from(["stable", "unstable"]), ratio=st.floats(0.05, 1.9), t0=st.floats(0.3, 5.0),
       tau=st.floats(0.01, 100.0))
def test_delay_margin_scales_with_time_at_fixed_L_over_tau(kind, ratio, t0, tau):
    """K e^{-Ls}/(tau s -+ 1) with tau and L scaled together (fixed L/tau, T0/L): DM, 1/wc scale, Ms does not."""
    make = dt.fopdt if kind == "stable" else dt.ufopdt
    one = _row(kind, make(1.0, 1.0, ratio), [t0 * ratio])
    other = _row(kind, make(1.0, tau, tau * ratio), [t0 * ratio * tau])
    for c in maps.CONTROLLERS:
        a, b = one[c], other[c]
        if np.isnan(a["DM"][0]):
            assert np.isnan(b["DM"][0])
            continue
        assert b["DM"][0] == pytest.approx(tau * a["DM"][0], rel=1e-6)
        assert b["wc"][0] * tau == pytest.approx(a["wc"][0], rel=1e-6)
        assert b["Ms"][0] == pytest.approx(a["Ms"][0], rel=1e-6)
        assert b["n_crossovers"][0] == a["n_crossovers"][0] and b["stable"][0] == a["stable"][0]
        assert b["ri_margin"][0, 0] == pytest.approx(a["ri_margin"][0, 0], rel=1e-6)


@settings(max_examples=12, deadline=None)
@given(kind=st.sampled_from(["stable", "integrating"]), x=st.floats(0.05, 20.0), t0=st.floats(0.3, 5.0),
       scale=st.floats(-5.0, 5.0).filter(lambda v: abs(v) > 1e-3))
def test_J_scales_with_the_step_sizes(kind, x, t0, scale):
    """The loop is linear: scaling both steps by c scales |r - y| and J by |c| (eq. 2.75)."""
    base = maps.process_map(kind, x=[x], t0=[t0], model_errors=0.02, cache=False, progress=False)
    r, q = base.settings["r_step"], base.settings["q_step"]
    scaled = maps.process_map(kind, x=[x], t0=[t0], model_errors=0.02, r_step=scale * r, q_step=scale * q,
                              cache=False, progress=False)
    for c in maps.CONTROLLERS:
        if np.isfinite(base.J[c][0, 0]):
            assert scaled.J[c][0, 0] == pytest.approx(abs(scale) * base.J[c][0, 0], rel=1e-7)
    np.testing.assert_array_equal(scaled.t_p, base.t_p)


def test_PID_of_eq_2_20_needs_L_below_twice_tau():
    m = maps.process_map("unstable", x=[1.0, 1.99, 2.0, 10.0], t0=[1.0], cache=False, progress=False)
    assert m.valid["pid"][:, 0].tolist() == [True, True, False, False]
    assert m.valid["fsp"][:, 0].all()
    assert np.isnan(m.ratio("J")[2:, 0]).all()


# ------------------------------------------------------------ cache and progress
def test_cache_is_keyed_by_the_inputs(tmp_path, monkeypatch, capsys):
    kw = dict(x=[0.5, 2.0], t0=[1.0, 2.0], progress=False)
    first = maps.process_map("stable", cache_dir=tmp_path, **kw)
    files = sorted(tmp_path.glob("stable-*.npz"))
    assert len(files) == 1
    import time

    t = time.perf_counter()
    again = maps.process_map("stable", cache_dir=tmp_path, **kw)
    assert time.perf_counter() - t < 0.5
    for name in ("J", "DM", "Ms", "ri_margin", "stable", "valid"):
        for c in maps.CONTROLLERS:
            np.testing.assert_array_equal(getattr(again, name)[c], getattr(first, name)[c])
    assert again.settings == first.settings and again.settings["version"] == first.settings["version"]
    maps.process_map("stable", cache_dir=tmp_path, q_step=-0.5, **kw)     # another input: another file
    assert len(list(tmp_path.glob("stable-*.npz"))) == 2
    # the environment variable moves the default directory, never into the package
    monkeypatch.setenv("DEADTIME_MAPS_CACHE", str(tmp_path / "env"))
    assert maps.default_cache_dir() == tmp_path / "env"
    maps.process_map("stable", **kw)
    assert len(list((tmp_path / "env").glob("stable-*.npz"))) == 1
    monkeypatch.delenv("DEADTIME_MAPS_CACHE")
    import pathlib

    package = pathlib.Path(maps.__file__).resolve().parent
    assert package not in maps.default_cache_dir().resolve().parents
    assert capsys.readouterr().err == ""


def test_progress_bar_only_when_asked(capsys):
    maps.process_map("integrating", x=[1.0, 2.0], t0=[1.0], cache=False, progress=True)
    assert "integrating map" in capsys.readouterr().err
    maps.process_map("integrating", x=[1.0, 2.0], t0=[1.0], cache=False, progress=False)
    assert capsys.readouterr().err == ""


# ------------------------------------------------------------ input and plot
@pytest.mark.parametrize("kwargs, error, match", [
    (dict(kind="stabel"), ValueError, "kind must be one of"),
    (dict(kind="stable", x=[0.0]), ValueError, r"x must be finite values in \[0.001, 1000\]"),
    (dict(kind="stable", x="abc"), TypeError, "x must be a sequence of real numbers"),
    (dict(kind="stable", t0=[1e3]), ValueError, r"t0 must be finite values in \[0.01, 100\]"),
    (dict(kind="stable", n=1), ValueError, "n"),
    (dict(kind="stable", model_errors=(0.02, 1.5)), ValueError, "model_errors"),
    (dict(kind="stable", samples_per_delay=1), ValueError, "samples_per_delay"),
    (dict(kind="stable", r_step=0.0, q_step=0.0), ValueError, "both 0"),
    (dict(kind="stable", r_step="one"), TypeError, "r_step"),
    (dict(kind="stable", fsp_beta="exakt"), ValueError, "fsp_beta must be"),
    (dict(kind="unstable", fsp_beta="pade"), ValueError, "exact beta"),
])
def test_bad_input_names_the_parameter(kwargs, error, match):
    with pytest.raises(error, match=match):
        maps.process_map(**kwargs, cache=False, progress=False)


def test_ratio_and_plot(sampled):
    import matplotlib.pyplot as plt

    m = sampled["stable"]
    with pytest.raises(ValueError, match="quantity must be"):
        m.ratio("PM")
    with pytest.raises(ValueError, match="model errors"):
        m.ratio("ri_margin", error=0.05)
    np.testing.assert_allclose(m.ratio("ri_margin", error=0.10), m.ri_margin["fsp"][1] / m.ri_margin["pid"][1])
    fig, ax = plt.subplots()
    art = m.plot("J", ax=ax)
    fig.colorbar(art, ax=ax)
    assert ax.get_xscale() == "log" and ax.get_yscale() == "log"
    assert any(line.get_label() == "sec. 3.1.1" for line in ax.get_lines())
    m.plot("DM", ax=ax, levels=8, cases=False)
    plt.close(fig)
