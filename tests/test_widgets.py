"""The lesson widgets: static figure and explorer build, and report the loop's margins."""

import matplotlib

matplotlib.use("Agg")

import control  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import deadtime as dt  # noqa: E402
from deadtime.widgets import dead_time_explorer, dead_time_figure  # noqa: E402


def test_static_figure_reports_the_margins_of_its_loop():
    axes, m = dead_time_figure(L=0.5, Kc=1.0, Ti=1.0)
    ref = dt.margins(control.tf([1.0, 1.0], [1.0, 0.0]), dt.fopdt(1, 1, 0.5))
    assert m.DM == pytest.approx(ref.DM) and m.PM == pytest.approx(ref.PM)
    assert "PM = 61.4 deg" in axes[1].get_title()
    assert "unstable" not in axes[0].get_title()


def test_static_figure_marks_an_unstable_loop():
    axes, m = dead_time_figure(L=2.0, Kc=1.0, Ti=1.0)
    assert m.stable is False
    assert "unstable" in axes[0].get_title()


def test_explorer_has_three_sliders():
    import ipywidgets as ipw

    box = dead_time_explorer()
    sliders = box.children[0].children
    assert [s.description for s in sliders] == ["L (s)", "Kc", "Ti (s)"]
    assert all(isinstance(s, ipw.FloatSlider) for s in sliders)


def test_sampling_figure_shows_the_discrete_model():
    from deadtime.widgets import sampling_explorer, sampling_figure

    ax, G = sampling_figure(L=1.05, Ts=0.3)
    assert G.d == 3 and G.b.size == 2
    assert "d = 3" in ax.get_title()
    # the sampled points lie on the continuous curve
    cont, samples = ax.lines[0], ax.lines[1]
    np.testing.assert_allclose(samples.get_ydata(), np.interp(samples.get_xdata(), *cont.get_data()), atol=1e-9)
    assert len(sampling_explorer().children[0].children) == 2


def test_fsp_figure_reports_the_margins_of_its_design():
    from deadtime.widgets import fsp_explorer, fsp_figure

    axes, m = fsp_figure(dt.ipdt(1.0, 1.0), T0=0.5)
    ref = dt.margins(dt.fsp_tuning(dt.ipdt(1.0, 1.0), 0.5), dt.ipdt(1.0, 1.0))
    assert m.DM == pytest.approx(ref.DM) and m.Ms == pytest.approx(ref.Ms)
    assert f"DM = {ref.DM:.3f} s" in axes[0].get_title()
    # the nominal FSP returns to the reference after the load step
    y = axes[0].lines[1].get_ydata()
    assert y[-1] == pytest.approx(1.0, abs=1e-3)
    box = fsp_explorer()
    assert [w.description for w in box.children[0].children] == ["T0 (s)", "L error"]
    exact, beta = box.children[1].children
    assert beta.disabled
    exact.value = False
    assert not beta.disabled


def test_pid_fsp_figure_compares_the_two_designs():
    from deadtime.widgets import pid_fsp_explorer, pid_fsp_figure

    P = dt.fopdt(1.0, 1.0, 5.0)
    axes, ms = pid_fsp_figure(P, T0=3.0)
    assert ms["PID"].DM == pytest.approx(dt.margins(dt.pid_from_fsp(P, 3.0), P).DM)
    labels = [line.get_label() for line in axes[0].lines[1:]]
    assert labels[0].startswith("PID: Ms = ") and labels[1].startswith("FSP: Ms = ")
    box = pid_fsp_explorer()
    assert box.children[0].children[0].options[2] == "integrating"


def test_gpc_figure_reports_the_unconstrained_margins_and_respects_limits():
    from deadtime.widgets import gpc_explorer, gpc_figure

    axes, m = gpc_figure(N=30, Nu=1, lam=1250.0)
    assert f"Ms = {m.Ms:.2f}" in axes[0].get_title() and round(m.Ms, 1) == 1.9
    axes, _ = gpc_figure(N=9, Nu=1, lam=5.0, u_max=0.3, du_max=0.02)
    u = axes[1].lines[0].get_ydata()
    assert np.max(u) <= 0.3 + 1e-9 and np.max(np.abs(np.diff(u))) <= 0.02 + 1e-9
    box = gpc_explorer()
    assert [w.description for w in box.children[0].children] == ["N", "Nu", "lambda"]


def test_antiwindup_figure_compares_schemes_near_saturation():
    import matplotlib.pyplot as plt

    from deadtime.widgets import antiwindup_explorer, antiwindup_figure

    axes, errors = antiwindup_figure(("none", "IA", "ER"), noise_var=0.05, seed=0)
    assert list(errors) == ["none", "IA", "ER"]
    assert errors["ER"] < errors["IA"]
    applied = [line for line in axes[1].lines if line.get_label().endswith("applied")]
    assert len(applied) == 3
    for line in applied:
        u = line.get_ydata()
        assert u.min() >= -1e-12 and u.max() <= 1.0 + 1e-12
    plt.close("all")
    box = antiwindup_explorer()
    assert [w.description for w in box.children[0].children] == ["none", "IA", "BC", "ER", "RG"]


def test_mapping_figure_keeps_the_output_inside_with_mapping():
    import matplotlib.pyplot as plt

    from deadtime.widgets import mapping_explorer, mapping_figure

    axes, info = mapping_figure()
    with_cm = info["with mapping (N = 9)"]
    assert with_cm["y_max"] <= 1.1 and info["without mapping"]["y_max"] > 1.1
    assert with_cm["J"] == pytest.approx(8.62, abs=0.01)
    assert any(p.get_label() == "y limit active" for p in axes[1].patches)
    plt.close("all")
    box = mapping_explorer()
    assert box.children[0].children[2].value == "ER"


def test_csg_figure_draws_the_polygon_and_both_answers():
    import matplotlib.pyplot as plt

    from deadtime.widgets import csg_explorer, csg_figure

    ax, ans = csg_figure()
    assert ans["exact"] == pytest.approx(-0.74, abs=1e-9) and ans["thesis"] == pytest.approx(-0.6888, abs=1e-4)
    labels = [h.get_label() for h in ax.get_legend().legend_handles]
    assert "feasible polygon" in labels and any(lab.startswith("Algorithm 7: du(k)") for lab in labels)
    ax, ans2 = csg_figure(transformed=True)
    assert ans2 == ans
    plt.close("all")
    box = csg_explorer()
    assert [w.description for w in box.children[0].children] == ["du_UC(k)", "du_UC(k+1)"]


def test_grid_explorer_draws_every_setting_and_switches_by_css_alone():
    import re

    import matplotlib

    matplotlib.use("Agg")
    from deadtime.widgets import grid_explorer, margins_readout, sampling_figure

    calls = []

    def draw(**kw):
        calls.append(kw)
        return sampling_figure(**kw)

    html = grid_explorer(draw, {"L": [0.6, 1.05], "Ts": [0.1, 0.3, 0.5]}, start={"Ts": 0.3},
                         readout=lambda G, s: f"d = {G.d}", name="t").data
    assert len(calls) == 6 and {(c["L"], c["Ts"]) for c in calls} == {(a, b) for a in (0.6, 1.05) for b in (0.1, 0.3, 0.5)}
    assert html.count("data-setting=") == 6 and "<script" not in html and "http" not in html
    checked = re.findall(r'id="(t-p\d-\d)" checked', html)
    assert checked == ["t-p0-0", "t-p1-1"]                       # L = 0.6 and the start Ts = 0.3
    assert "#t > .dtx-p0-1:checked ~ .dtx-p1-2:checked ~ .dtx-states .dtx-s-1-2 {display: block;}" in html
    import deadtime as dt
    assert f"d = {dt.c2d(dt.fopdt(1.0, 1.0, 1.05), 0.5).d}" in html
    with pytest.raises(ValueError, match="too large"):
        grid_explorer(draw, {"L": list(range(13))})
    with pytest.raises(ValueError, match="start"):
        grid_explorer(draw, {"L": [0.6]}, start={"L": 0.7})
    assert margins_readout(dt.margins(5.0, "exp(-s)/(s+1)")) == "unstable loop"


# ------------------------------------------------------------ which controller for my process?
def test_recommend_grid_writes_every_answer_the_map_reading_gives():
    import html as _html
    import re

    from deadtime import advisor
    from deadtime.widgets import advice_maps, recommend_grid

    x, errors = (0.2, 5.0), (0.02, 0.10)
    reqs = ({"Ms_max": 2.0}, {"DM_min": "1L"})
    tables = advice_maps(x, errors)
    page = recommend_grid(x=x, errors=errors, requirements=reqs, name="adv-test", background=tables).data
    answers = re.findall(r'<pre class="dtx-advice dtx-t-(\d)-(\d)-(\d)-(\d)" data-setting="[^"]*">(.*?)</pre>', page,
                         flags=re.S)
    assert len(answers) == 3 * 2 * 2 * 2
    kinds = ("stable", "integrating", "unstable")
    for ci, xi, ei, ri, text in answers:
        with _quiet():
            ref = advisor.recommend_from_map(tables[kinds[int(ci)]], x[int(xi)], model_error=errors[int(ei)],
                                             **reqs[int(ri)])
        assert _html.unescape(text) == ref.summary()
        # each answer is shown by exactly one rule, with one marker block per answer
        assert page.count(f".dtx-t-{ci}-{xi}-{ei}-{ri} {{display: block;}}") == 1
        assert page.count(f'class="dtx-mark dtx-k-{ci}-{xi}-{ei}-{ri}"') == 1
    assert page.count('<img class="dtx-map') == 3 and "<script" not in page
    # the first shown: stable, the x nearest 1 (here 0.2), error 2 %, Ms <= 2
    assert 'id="adv-test-p0-0" checked' in page and 'id="adv-test-p3-0" checked' in page


def _quiet():
    import contextlib
    import warnings

    @contextlib.contextmanager
    def cm():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            yield
    return cm()


@pytest.mark.parametrize("kwargs, match", [
    ({"x": ()}, "x must give 1 to 12 values"),
    ({"x": (30.0,)}, r"x must give 1 to 12 values in \[0.05, 20\]"),
    ({"errors": ()}, "errors must give 1 to 6"),
    ({"requirements": ({"Ms": 2.0},)}, "one-key mappings"),
    ({"requirements": ()}, "at least one requirement"),
    ({"start": {"colour": "red"}}, "start has unknown keys"),
])
def test_recommend_grid_names_bad_input(kwargs, match):
    from deadtime.widgets import recommend_grid

    with pytest.raises(ValueError, match=match):
        recommend_grid(**kwargs)


def test_recommend_explorer_recommends_reports_bad_input_and_takes_a_plant_string():
    import contextlib
    import io

    import matplotlib.pyplot as plt

    from deadtime.widgets import recommend_explorer

    with contextlib.redirect_stdout(io.StringIO()):
        box = recommend_explorer(process="1, 1, 0.2", requirement="DM >= (x L)", value=1.0, on_map=False)
        process, kind, error = box.children[0].children
        button, message = box.children[2], box.children[3]
        button.click()
        assert message.value == "recommended: PID", message.value      # the docstring example of recommend
        assert box.recommendation.pid.T0 == pytest.approx(0.2359, abs=1e-4)
        process.value = "1, one, 0.2"
        button.click()
        assert message.value.startswith("error: process: K, tau, L must be three numbers")
        process.value = "1, 1, -0.2"
        button.click()
        assert message.value.startswith("error: L (dead time, seconds) must be")
        process.value = "exp(-2*s)/((3*s+1)*(s+1))"
        button.click()
        assert message.value.startswith("recommended: ")
        rec = box.recommendation
        assert rec.reduced and "reduced, step-response fit error" in rec.summary()
        process.value = "exp(-2*s)/(3*s+1)); import os"
        button.click()
        assert message.value.startswith("error: ") and box.recommendation is None
    plt.close("all")
