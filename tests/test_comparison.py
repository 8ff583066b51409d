"""deadtime.comparison: the constrained comparison of section 3.2.2 over noise level x limit tightness.

The references are independent of the module's batch loop: each controller is
rebuilt here from the library's public constructors as the mapping lesson
(book/constraints/mapping.ipynb) builds it, run through ``dt.simulate`` and
scored with ``dt.performance_index``; the values the lesson reports for Figs.
20 and 21 are typed from its stored output.
"""

import numpy as np
import pytest

import deadtime as dt
from deadtime import comparison

Ts = 0.1
P = dt.ipdt(1.0, 1.0)
MODEL = dt.c2d(P, Ts)


def lesson_controller(tuning, name, lim):
    """The controllers as book/constraints/mapping.ipynb builds them (sections 4 and 5), at the limits ``lim``."""
    if name == "PID+ER+CM":
        pid = dt.pid_from_fsp(P, 0.72 if tuning == "fast" else 1.78)
        return pid.controller(Ts, antiwindup="ER", limits=lim,
                              mapping=dt.ConstraintMapping(MODEL, 9, infeasible="drop", limits=lim))
    if name == "GPC":
        if tuning == "fast":
            return dt.GPC(MODEL, N=9, Nu=1, lam=5.0, limits=lim)
        return dt.GPC(MODEL, 30, 1, 1250.0, limits=lim, soft_y=1e3)
    if name == "DTC-GPC":
        z_r, p_r = 0.977, 0.944
        c_r = (1 - p_r) ** 2 / (1 - z_r)
        Fr = ([0.0, c_r, -c_r * z_r], [1.0, -2 * p_r, p_r ** 2])      # eq. 3.33 rescaled to F_r(1) = 1
        return dt.DTCGPC(MODEL, 15, 1, 1.0, Fr=Fr, limits=lim, soft_y=1e3)
    N, lam = (36, 2230.0) if tuning == "fast" else (68, 20600.0)
    design = dt.pid_from_gpc(dt.DiscreteModel([0.1], [1.0, -1.0], 0, Ts), N=N, lam=lam)
    return design.controller(dt.Limits(u=lim.u, du=lim.du))


def one_run(tuning, name, noise, s, seed):
    """J of one run, built and simulated here (the limits scaled by s by hand)."""
    u, du = ((-0.1, 0.6), (-0.1, 0.1)) if tuning == "fast" else ((-0.1, 0.3), (-0.02, 0.02))
    lim = dt.Limits(u=(s * u[0], s * u[1]), du=(s * du[0], s * du[1]), y=(0.0, 1.1))
    plant = P if tuning == "fast" else dt.ipdt(1.2, 1.2)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", dt.QPInfeasible)
        res = dt.simulate(plant, lesson_controller(tuning, name, lim), 100.0, r=dt.step(1.0, at=1.0),
                          q=dt.step(-0.2, at=50.0), noise_var=noise ** 2, seed=seed, limits=lim)
    return dt.performance_index(res, t_r=1.0, t_p=50.0, L=1.0, per_sample=True)


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """A small grid of each tuning, computed once (cache in a temporary folder)."""
    folder = tmp_path_factory.mktemp("comparison-cache")
    out = {}
    for tuning in comparison.TUNINGS:
        out[tuning] = comparison.constrained_comparison(tuning, noise=(0.0, 0.02), tightness=(0.75, 1.0),
                                                        seeds=(1, 2), progress=False, cache=True, cache_dir=folder)
    return out, folder


def test_batch_entries_equal_one_at_a_time_runs_of_the_same_controllers(small):
    grids, _ = small
    rng = np.random.default_rng(16)
    for tuning, c in grids.items():
        assert c.J.shape == (len(comparison.CONTROLLERS[tuning]), 2, 2, 2)
        assert np.all(np.isfinite(c.J))
        for _ in range(3):
            ci, i, j, k = (int(rng.integers(n)) for n in c.J.shape)
            name = c.controllers[ci]
            ref = one_run(tuning, name, c.noise[i], c.tightness[j], int(c.seeds[k]))
            assert c.J[ci, i, j, k] == pytest.approx(ref, rel=1e-9, abs=1e-9), (tuning, name, i, j, k)


def test_noise_free_points_give_the_same_J_for_every_seed(small):
    grids, _ = small
    c = grids["robust"]
    assert c.noise[0] == 0.0
    for ci, name in enumerate(c.controllers):
        assert np.ptp(c.J[ci, 0], axis=-1).max() == 0.0
        # the shortcut (one run for every seed) against a run with another seed
        assert c.J[ci, 0, 1, 1] == pytest.approx(one_run("robust", name, 0.0, 1.0, 2), rel=1e-12)
    assert c.spread("J")[:, 0].max() == 0.0
    assert c.spread("J")[:, 1].min() > 0.0                       # with noise the seeds differ


def test_fig_20_values_of_the_mapping_lesson_at_s_1_without_noise(small):
    grids, _ = small
    c = grids["fast"]
    # book/constraints/mapping.ipynb, section 4: PID + ER + CM 8.62, GPC N=9, lam=5: 6.81 (printed 9.8 and 7.7)
    assert c.value("PID+ER+CM", 0.0, 1.0) == pytest.approx(8.62, abs=0.005)
    assert c.value("GPC", 0.0, 1.0) == pytest.approx(6.81, abs=0.005)
    assert c.ratio("GPC", "PID+ER+CM")[0, 1] == pytest.approx(7.7 / 9.8, abs=0.005)
    assert c.value("PID+ER+CM", 0.0, 1.0, "y_over") == 0.0          # the mapping keeps y <= 1.1
    assert c.value("GPC", 0.0, 1.0, "y_over") == 0.0


def test_fig_21_values_of_the_mapping_lesson_at_s_1_and_a_noise_std_of_0_02():
    c = comparison.constrained_comparison("robust", noise=(0.0, 0.02), tightness=(1.0,), seeds=(1, 2, 3),
                                          progress=False, cache=False)
    # the lesson's section 5 table (plant 1.2 e^{-1.2s}/s, mean of seeds 1-3): "CM, output dropped" 24.2 with
    # noise std 0.02 (printed J_PID = 24.1), GPC 76.7, DTC-GPC 32.8; without noise 20.7, 23.2 and 30.9
    for name, noisy, quiet in (("PID+ER+CM", 24.2, 20.7), ("GPC", 76.7, 23.2), ("DTC-GPC", 32.8, 30.9)):
        assert c.value(name, 0.02, 1.0) == pytest.approx(noisy, abs=0.05), name
        assert c.value(name, 0.0, 1.0) == pytest.approx(quiet, abs=0.05), name
    # seed by seed, the PID of Fig. 21 (the lesson's reproduction of 24.1)
    seeds = [c.value("PID+ER+CM", 0.02, 1.0, seed=s) for s in (1, 2, 3)]
    assert seeds == pytest.approx([one_run("robust", "PID+ER+CM", 0.02, 1.0, s) for s in (1, 2, 3)], rel=1e-9)


def test_the_cache_returns_identical_values_and_keys_by_the_inputs(tmp_path):
    kw = dict(noise=(0.0, 0.02), tightness=(1.0,), seeds=(1,), controllers=["GPC", "PID from GPC+CSG"],
              progress=False, cache_dir=tmp_path)
    first = comparison.constrained_comparison("fast", cache=True, **kw)
    files = list(tmp_path.iterdir())
    assert len(files) == 1 and files[0].name.startswith("comparison-fast-") and files[0].suffix == ".npz"
    again = comparison.constrained_comparison("fast", cache=True, **kw)
    fresh = comparison.constrained_comparison("fast", cache=False, **kw)
    for q in ("J", "active", "y_over"):
        assert np.array_equal(getattr(again, q), getattr(first, q))
        assert np.array_equal(getattr(fresh, q), getattr(first, q))
    assert again.settings["key"] == first.settings["key"] == fresh.settings["key"]
    assert again.controllers == first.controllers
    # the second call really reads the file: a marked copy comes back
    with np.load(files[0], allow_pickle=False) as data:
        stored = {k: data[k] for k in data.files}
    stored["J"] = stored["J"] + 1000.0
    np.savez_compressed(files[0], **stored)
    marked = comparison.constrained_comparison("fast", cache=True, **kw)
    assert np.array_equal(marked.J, first.J + 1000.0)
    # other inputs, another file
    comparison.constrained_comparison("fast", cache=True, **dict(kw, seeds=(2,)))
    assert len(list(tmp_path.iterdir())) == 2


def test_limits_scale_u_and_du_and_keep_y():
    st = comparison.comparison_setup("robust")
    lim = st.limits(0.75)
    assert lim.u == pytest.approx((-0.075, 0.225)) and lim.du == pytest.approx((-0.015, 0.015))
    assert lim.y == (0.0, 1.1)
    assert st.min_tightness() == pytest.approx(1.05 * 0.2 / 0.3)
    assert comparison.comparison_setup("fast").min_tightness() == pytest.approx(1.05 * 0.2 / 0.6)


def test_pid_from_gpc_tuning_matches_the_ms_and_integral_time_of_each_tuning():
    # the rule of the module notes: Ti of the FSP-rule PID, Ms of the thesis's tuning, on the nominal sampled loop
    for tuning, Ms, Ti in (("fast", 3.8, 2.44), ("robust", 1.9, 4.56)):
        d = comparison.comparison_setup(tuning).pid_gpc
        m = dt.margins(dt.LinearController(d.C, Ts=Ts, F=d.F), P)
        assert m.stable
        assert m.Ms == pytest.approx(Ms, abs=0.01)
        assert d.Kp / d.Ki == pytest.approx(Ti, abs=0.02)
        assert d.kind == "PI"


def test_ratio_table_and_plots(small):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    grids, _ = small
    c = grids["robust"]
    R = c.ratio("GPC", "PID+ER+CM")
    assert R.shape == (2, 2)
    assert R[1, 1] == pytest.approx(c.J[c.index("GPC"), 1, 1].mean() / c.J[c.index("PID+ER+CM"), 1, 1].mean())
    text = c.table("GPC", "PID+ER+CM")
    assert f"{R[1, 1]:6.2f}" in text.splitlines()[-1]
    art = c.plot("GPC", "PID+ER+CM")
    assert art.get_array().shape == (2, 2)
    ax = c.plot_noise(1.0)
    assert len(ax.lines) == len(c.controllers)
    plt.close("all")


@pytest.mark.parametrize("kwargs, error, words", [
    (dict(tuning="medium"), ValueError, "tuning must be one of"),
    (dict(noise=[-0.1]), ValueError, "noise[0] must be a finite number in [0, 1]"),
    (dict(noise=["a"]), TypeError, "noise[0]"),
    (dict(noise=[]), ValueError, "noise must hold at least one"),
    (dict(noise=[0.0, 0.0]), ValueError, "must not repeat"),
    (dict(tightness=[20.0]), ValueError, "tightness[0] must be a finite number in"),
    (dict(tuning="robust", tightness=[0.5]), ValueError, "[0.7, 10]"),
    (dict(seeds=[-1]), ValueError, "seeds[0]"),
    (dict(seeds=[1.5]), TypeError, "seeds[0]"),
    (dict(seeds=None), TypeError, "seeds must be a sequence"),
    (dict(controllers=["DTC-GPC"]), ValueError, "controllers must be distinct names among"),
])
def test_bad_input_names_the_parameter_and_the_allowed_range(kwargs, error, words):
    kw = dict(noise=[0.0], tightness=[1.0], seeds=[1], progress=False, cache=False)
    kw.update(kwargs)
    with pytest.raises(error) as info:
        comparison.constrained_comparison(**kw)
    assert words in str(info.value)


def test_bad_lookups_raise(small):
    grids, _ = small
    c = grids["fast"]
    with pytest.raises(ValueError, match="controller must be one of"):
        c.ratio("DTC-GPC", "GPC")
    with pytest.raises(ValueError, match="noise must be one of the grid's levels"):
        c.value("GPC", 0.05, 1.0)
    with pytest.raises(ValueError, match="seed must be one of the grid's seeds"):
        c.value("GPC", 0.02, 1.0, seed=7)
    with pytest.raises(ValueError, match="quantity must be"):
        c.mean("Ms")
    st = comparison.comparison_setup("fast")
    with pytest.raises(ValueError, match="controller must be one of"):
        st.controller("DTC-GPC")
    with pytest.raises(ValueError, match=r"noise \(standard deviation\) must be a finite number in \[0, 1\]"):
        st.run("GPC", noise=2.0)
