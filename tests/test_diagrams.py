"""The block diagrams of deadtime.diagrams: valid SVG, the right labels, a clean layout, matplotlib axes, options.

Labels are read back from the SVG itself: schemdraw's SVG backend writes each
label as a ``<text>`` element whose sub- and superscripts are ``<tspan>``
children, so the text content of ``u_r(k)`` is ``"ur(k)"``. (With the
optional ziamath package schemdraw would draw text as paths instead; the
tests switch its SVG text mode to ``'text'`` for their duration.)

The layout checks use schemdraw's own estimate of each label's extent: no two
labels overlap, and no line (signal, block edge, junction) crosses a label.
"""

import itertools
import re
import xml.etree.ElementTree as ET

import matplotlib
import matplotlib.pyplot as plt
import pytest
import schemdraw
from schemdraw.segments import Segment, SegmentText

from deadtime import diagrams

SVG_NS = "{http://www.w3.org/2000/svg}"
M = "\u2212"   # the minus sign of the labels

# every label (as the text content of its <text> element) that each default diagram must show
LABELS = {
    "smith_predictor": ["r(t)", "e(t)", "u(t)", "q(t)", "y(t)", "ŷ(t)", "ep(t)", "yp(t)",
                        "C(s)", "P(s)", "Pn(s)", "Gn(s)", "+", M],
    "filtered_smith_predictor": ["r(k)", "e(k)", "u(k)", "q(t)", "n(t)", "y(k)", "ŷ(k)", "ep(k)", "yp(k)",
                                 "F(z)", "C(z)", "ZOH", "P(s)", "Ts", f"Gn(z)z{M}dn", "Gn(z)", "Fr(z)"],
    "fsp_implementation": ["r(k)", "e(k)", "u(k)", "y(k)", "yp(k)", "F(z)", "C(z)", "S(z)", "Fr(z)", "P(s)"],
    "fsp_continuous": ["r(t)", "e(t)", "u(t)", "y(t)", "ŷ(t)", "ep(t)", "yp(t)", "F(s)", "C(s)",
                       f"Gn(s)e{M}Ln s", "Gn(s)", "Fr(s)", "P(s)"],
    "fsp_two_dof": ["r(k)", "e(k)", "u(k)", "y(k)", "q", "n", "Feq(z)", "Ceq(z)", "P(z)"],
    "mpc_structure": ["Optimiser", "Model", "Process", "r(k+j)", "u(k)", "y(k)", "Δu(k+j)", "ŷ(k+j|k)",
                      "cost", "constraints", "first move only", "past inputs and outputs"],
    "gpc_two_dof": ["r(k)", "e(k)", "u(k)", "y(k)", f"FGPC(z{M}1)", f"CGPC(z{M}1)", "P(z)"],
    "saturated_loop": ["r(k)", "e(k)", "u(k)", "ur(k)", "y(k)", "C(z)", "P(z)", "umin", "umax"],
    "back_calculation": ["e(k)", "up(k)", "ui(k)", "ud(k)", "u(k)", "ur(k)", "ecf(k)", "Kp", "Ki",
                         "Ts", f"1 {M} z{M}1", "1", "Tt", "umin", "umax"],
    "input_nonlinearity_loop": ["r(k)", "e(k)", "u(k)", "ur(k)", "y*(k)", "n(k)", "y(k)", "C(z)", "P(z)",
                                "ϕ(·)"],
    "error_recalculation": ["r(k)", "e(k)", "e*(k)", "u(k)", "ur(k)", "y*(k)", "n(k)", "y(k)",
                            "f[u(k), ur(k), e(k)]", "C(z)", "P(z)", "ϕ(·)"],
    "reference_governor": ["r(k)", "r*(k)", "e(k)", "u(k)", "ur(k)", "y*(k)", "n(k)", "y(k)",
                           "f[u(k), ur(k), r(k)]", "C(z)", "P(z)", "ϕ(·)"],
    "csg_increment_structure": ["r(k)", "y(k)", "ΔuUC*(k+1)", "ΔuUC*(k)", "dy", "dx", "Δu*(k)", "u*(k)",
                                f"u(k{M}1)", "Δumin", "Δumax", "1", "Kf", f"Kf = {M}γ", "CSG", f"z{M}1"],
    "pid_with_csg": ["r(k)", "y(k)", "u(k)", f"u(k{M}1)", "ΔuUC*(k)", "ΔuUC*(k+1)", "Δu*(k)", "Δu(k)",
                     f"F(z{M}1)", "PI/PID", "Predictor", "CSG", "P(z)", f"z{M}1"],
    "future_move_predictor": ["r(k)", "y(k)", "Δu(k)", "ΔuUC*(k+1)", "ṽ", f"l\u0303y(z{M}1)", "l\u0303u₁",
                              f"z{M}1"],
    "controller_choice": ["a process", "with dead time", "unstable?", "L/τ ≥ 0.68?", "FSP: smaller J,",
                          "larger DM", "alike:", "compare both", "large model", "error?", "robust tuning",
                          "T₀/L ≥ 1", "T₀ rule", "gives a PID?", "PID: as good", "as the FSP", "fast tuning",
                          "T₀/L ≤ 0.5", "L/τ ≥ 1?", "FSP; check DM", "check your own process with",
                          "deadtime.advisor.recommend", "yes", "no"],
}


@pytest.fixture(autouse=True)
def svg_text_mode(monkeypatch):
    """Labels as <text> elements, whether or not ziamath is installed."""
    monkeypatch.setattr(schemdraw.svgconfig, "_text", "text")


def _svg(d):
    return ET.fromstring(d.get_imagedata("svg").decode())


def _texts(root):
    return ["".join(t.itertext()) for t in root.iter(SVG_NS + "text")]


def test_every_public_function_has_its_labels_listed():
    assert sorted(LABELS) == sorted(diagrams.__all__)


@pytest.mark.parametrize("name", diagrams.__all__)
def test_svg_is_well_formed_sized_and_labelled(name):
    d = getattr(diagrams, name)()
    assert isinstance(d, schemdraw.Drawing)
    root = _svg(d)
    assert root.tag == SVG_NS + "svg"
    width, height = (float(re.match(r"([\d.]+)pt$", root.get(k)).group(1)) for k in ("width", "height"))
    assert width > 100 and height > 50
    vb = [float(v) for v in root.get("viewBox").split()]
    assert vb[2] == pytest.approx(width) and vb[3] == pytest.approx(height)
    texts = _texts(root)
    missing = [label for label in LABELS[name] if label not in texts]
    assert not missing, f"{name}: labels not found {missing} among {texts}"
    assert not any("$" in t or "\\" in t for t in texts), f"raw TeX left in the SVG: {texts}"
    # at least the blocks' rectangles, the junctions' circles and the arrows are drawn
    assert len(list(root.iter(SVG_NS + "path"))) >= 5


def _text_boxes(d):
    out = []
    for e in d.elements:
        if len(e.segments) == 1 and isinstance(e.segments[0], SegmentText):
            out.append((e.segments[0].text, e.get_bbox(transform=True)))
    return out


def _line_pieces(d):
    out = []
    for e in d.elements:
        for s in e.segments:
            if isinstance(s, Segment):
                pts = list(s.xform(e.transform).path)
                out.extend(zip(pts[:-1], pts[1:]))
    return out


def _crosses(p, q, box, margin):
    x0, y0, x1, y1 = box.xmin + margin, box.ymin + margin, box.xmax - margin, box.ymax - margin
    if x0 >= x1 or y0 >= y1:
        return False
    for i in range(41):
        t = i / 40
        x, y = p[0] + (q[0] - p[0]) * t, p[1] + (q[1] - p[1]) * t
        if x0 < x < x1 and y0 < y < y1:
            return True
    return False


def _layout_problems(d, margin=0.08):
    boxes = _text_boxes(d)
    problems = [f"labels {a!r} and {b!r} overlap" for (a, ba), (b, bb) in itertools.combinations(boxes, 2)
                if ba.xmin + margin < bb.xmax - margin and bb.xmin + margin < ba.xmax - margin
                and ba.ymin + margin < bb.ymax - margin and bb.ymin + margin < ba.ymax - margin]
    pieces = _line_pieces(d)
    problems += [f"a line crosses the label {t!r}" for t, b in boxes
                 if any(_crosses(p, q, b, margin) for p, q in pieces)]
    return problems


def test_layout_check_finds_a_bad_layout():
    """The layout check itself: a label on top of a line and on another label is flagged."""
    from deadtime.diagrams import _Canvas
    c = _Canvas(None, 12, 0.5, "test")
    c.path((0, 0), (4, 0))
    c.text(2, 0, "$u(k)$")
    c.text(2.1, 0.05, "$y(k)$")
    problems = _layout_problems(c.done())
    assert any("overlap" in p for p in problems) and any("crosses" in p for p in problems)


@pytest.mark.parametrize("name", diagrams.__all__)
def test_layout_is_clean(name):
    assert _layout_problems(getattr(diagrams, name)()) == []


@pytest.mark.parametrize("name, kwargs", [
    ("smith_predictor", {"disturbance": False}),
    ("filtered_smith_predictor", {"disturbances": False}),
    ("fsp_implementation", {"disturbances": False}),
    ("fsp_continuous", {"disturbances": False}),
    ("fsp_two_dof", {"disturbances": False, "formulas": False}),
    ("gpc_two_dof", {"disturbances": True}),
    ("input_nonlinearity_loop", {"saturation": True}),
    ("error_recalculation", {"saturation": True}),
    ("reference_governor", {"saturation": True}),
    ("csg_increment_structure", {"limits": "magnitude"}),
    ("csg_increment_structure", {"limits": "both"}),
    ("future_move_predictor", {"pid": False}),
    ("back_calculation", {"fontsize": 9}),
    ("controller_choice", {"fontsize": 9}),
    ("controller_choice", {"fontsize": 10}),
])
def test_layout_is_clean_with_options(name, kwargs):
    d = getattr(diagrams, name)(**kwargs)
    ET.fromstring(d.get_imagedata("svg").decode())
    assert _layout_problems(d) == []


@pytest.mark.parametrize("name", diagrams.__all__)
def test_draws_on_a_matplotlib_axes(name):
    fig, ax = plt.subplots(figsize=(8, 4))
    try:
        d = getattr(diagrams, name)(ax=ax)
        assert isinstance(d, schemdraw.Drawing)
        assert len(ax.texts) >= 5
        assert len(ax.lines) + len(ax.patches) >= 5
        assert not ax.axison and ax.get_aspect() == 1.0
        fig.canvas.draw()                                   # mathtext labels parse
        assert any(t.get_text().startswith("$") for t in ax.texts)
        # not drawn a second time by Jupyter's rich display
        assert d._repr_svg_() is None and d._repr_png_() is None
    finally:
        plt.close(fig)


def test_text_on_an_axes_scales_with_the_axes():
    sizes = []
    for figsize in [(6, 3), (12, 6)]:
        fig, ax = plt.subplots(figsize=figsize)
        diagrams.saturated_loop(ax=ax)
        sizes.append(max(t.get_fontsize() for t in ax.texts))
        plt.close(fig)
    assert sizes[1] == pytest.approx(2 * sizes[0], rel=1e-6)


def test_no_global_state_changes():
    style = dict(schemdraw.schemdraw.schemdrawstyle)
    canvas = schemdraw.default_canvas.default_canvas
    rc = dict(matplotlib.rcParams)
    for name in diagrams.__all__:
        getattr(diagrams, name)().get_imagedata("svg")
    assert schemdraw.schemdraw.schemdrawstyle == style
    assert schemdraw.default_canvas.default_canvas == canvas
    assert dict(matplotlib.rcParams) == rc


def test_repr_is_stable_and_svg_display():
    d = diagrams.smith_predictor()
    assert repr(d) == "<deadtime.diagrams.smith_predictor>"
    assert d._repr_svg_().startswith("<svg")
    assert d._repr_png_() is None


def test_scale_sets_the_size():
    def width(d):
        return float(_svg(d).get("width").rstrip("pt"))
    assert width(diagrams.saturated_loop(scale=1.0)) == pytest.approx(2 * width(diagrams.saturated_loop()),
                                                                     rel=1e-3)


def test_fontsize_sets_the_label_size():
    root = _svg(diagrams.saturated_loop(fontsize=16))
    sizes = {t.get("font-size") for t in root.iter(SVG_NS + "text")} | {
        re.search(r"font-size:\s*([\d.]+)", t.get("style", "")).group(1)
        for t in root.iter(SVG_NS + "text") if "font-size" in t.get("style", "")}
    assert any(s and s.startswith("16") for s in sizes), sizes


def test_save_writes_an_svg_file(tmp_path):
    path = tmp_path / "fsp.svg"
    diagrams.fsp_implementation().save(str(path))
    root = ET.parse(path).getroot()
    assert root.tag == SVG_NS + "svg" and "S(z)" in _texts(root)


def test_options_change_the_drawing():
    texts = _texts(_svg(diagrams.fsp_two_dof(formulas=False, disturbances=False)))
    assert "q" not in texts and not any(t.startswith("Ceq =") for t in texts)
    assert any(t.startswith("Ceq = C Fr/(1 + C S)") for t in _texts(_svg(diagrams.fsp_two_dof())))
    assert "q(t)" not in _texts(_svg(diagrams.smith_predictor(disturbance=False)))
    assert "n(t)" not in _texts(_svg(diagrams.filtered_smith_predictor(disturbances=False)))
    pi = _texts(_svg(diagrams.future_move_predictor(pid=False)))
    assert "Δu(k)" not in pi and "l\u0303u₁" not in pi
    mag = _texts(_svg(diagrams.csg_increment_structure(limits="magnitude")))
    assert f"umin {M} u(k{M}1)" in mag and f"Kf = {M}γ {M} 1" in mag and "U1max" in mag
    both = _texts(_svg(diagrams.csg_increment_structure(limits="both")))
    assert "Ufmin" in both and "Ugmax" in both
    sat = _texts(_svg(diagrams.error_recalculation(saturation=True)))
    assert "umax" in sat and "ϕ(·)" not in sat
    assert "ϕ(·)" not in _texts(_svg(diagrams.reference_governor(saturation=True)))
    assert "umin" in _texts(_svg(diagrams.input_nonlinearity_loop(saturation=True)))


@pytest.mark.parametrize("kwargs, error, words", [
    ({"fontsize": 0}, ValueError, "fontsize"),
    ({"fontsize": "12"}, ValueError, "fontsize"),
    ({"fontsize": True}, ValueError, "fontsize"),
    ({"scale": 5}, ValueError, "scale"),
    ({"ax": "axes"}, TypeError, "ax must be a matplotlib Axes"),
    ({"disturbance": "yes"}, TypeError, "disturbance"),
    ({"colour": "red"}, TypeError, "colour"),
])
def test_bad_options_raise_clear_errors(kwargs, error, words):
    with pytest.raises(error, match=words):
        diagrams.smith_predictor(**kwargs)


def test_bad_choices_raise_clear_errors():
    with pytest.raises(ValueError, match="limits must be one of 'increment', 'magnitude', 'both'"):
        diagrams.csg_increment_structure(limits="rate")
    with pytest.raises(TypeError, match="pid must be True or False"):
        diagrams.future_move_predictor(pid=1)
    with pytest.raises(TypeError, match="formulas"):
        diagrams.gpc_two_dof(formulas=None)
    with pytest.raises(TypeError, match="saturation"):
        diagrams.error_recalculation(saturation="on")


def test_every_option_is_keyword_only():
    with pytest.raises(TypeError):
        diagrams.saturated_loop(None)


def test_notebook_displays_svg(tmp_path):
    """In a real kernel the diagram is displayed as image/svg+xml, with a text repr free of addresses."""
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    nb = nbformat.v4.new_notebook()
    nb.cells = [
        nbformat.v4.new_code_cell("from deadtime import diagrams\ndiagrams.csg_increment_structure()"),
        nbformat.v4.new_code_cell("import matplotlib.pyplot as plt\nfig, ax = plt.subplots()\n"
                                  "d = diagrams.saturated_loop(ax=ax)\nd"),
    ]
    nbclient.NotebookClient(nb, timeout=120, kernel_name="python3",
                            resources={"metadata": {"path": str(tmp_path)}}).execute()
    first = nb.cells[0].outputs
    assert [o["output_type"] for o in first] == ["execute_result"]
    assert set(first[0]["data"]) == {"image/svg+xml", "text/plain"}
    assert first[0]["data"]["image/svg+xml"].lstrip().startswith("<svg")
    assert first[0]["data"]["text/plain"] == "<deadtime.diagrams.csg_increment_structure>"
    # on an axes: the Drawing itself shows only its text repr, the figure is the picture
    second = [o for o in nb.cells[1].outputs if o["output_type"] in ("execute_result", "display_data")]
    kinds = [set(o["data"]) for o in second]
    assert {"text/plain"} in kinds and any("image/png" in k for k in kinds)
    assert not any("image/svg+xml" in k for k in kinds)


def test_controller_choice_is_a_flowchart():
    """Start and end terminals, five decisions with a yes and a no each, result boxes, the advisor at the end."""
    from schemdraw import flow

    from deadtime.advisor import recommend
    d = diagrams.controller_choice()
    kinds = [type(e) for e in d.elements]
    assert kinds.count(flow.Decision) == 5 and kinds.count(flow.Terminal) == 2
    assert kinds.count(flow.Box) == 8                   # six results and the two tunings
    texts = _texts(_svg(d))
    assert texts.count("yes") == 5 and texts.count("no") == 5
    assert sum(t.endswith("?") for t in texts) == 5     # one question per diamond
    assert texts[-2:] == ["check your own process with", "deadtime.advisor.recommend"]
    assert callable(recommend)
    assert repr(d) == "<deadtime.diagrams.controller_choice>"


def test_controller_choice_thresholds_match_the_chapter():
    """The flowchart's thresholds are those the chapter prints (stored outputs of book/choosing/choosing.ipynb)."""
    import json
    import pathlib
    nb_path = pathlib.Path(__file__).resolve().parents[1] / "book" / "choosing" / "choosing.ipynb"
    nb = json.loads(nb_path.read_text(encoding="utf-8"))
    printed = "".join("".join(o.get("text", "")) for c in nb["cells"] if c["cell_type"] == "code"
                      for o in c.get("outputs", []) if o.get("output_type") == "stream")
    x_win = re.search(r"from L/tau = ([\d.]+) on the FSP has the smaller J and the larger D_M", printed)
    assert x_win, "the chapter's claim-4 line is missing from its stored outputs"
    prose = "".join("".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "markdown")
    assert "Call a tuning robust when $T_0/L \\ge 1$" in prose
    assert "Call a tuning fast when $T_0/L \\le 0.5$" in prose
    texts = _texts(_svg(diagrams.controller_choice()))
    assert f"L/τ ≥ {x_win.group(1)}?" in texts
    assert "T₀/L ≥ 1" in texts and "T₀/L ≤ 0.5" in texts
