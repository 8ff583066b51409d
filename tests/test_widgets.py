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
