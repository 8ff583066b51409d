"""Block diagrams of the course's control structures, drawn from code with schemdraw.

None of the thesis's structure figures survives in its text (only captions and
the description around them), so the course draws them here, with the signal
and block names the lessons use. One function per structure:

=================================  ==========================================================
function                           structure (thesis figure)
=================================  ==========================================================
:func:`smith_predictor`            Smith predictor, continuous time (Fig. 1)
:func:`filtered_smith_predictor`   filtered Smith predictor, discrete time (Fig. 2)
:func:`fsp_implementation`         FSP with the stable filter :math:`S` of eq. 2.7 (Fig. 3)
:func:`fsp_continuous`             continuous-time FSP used for the PID tuning (Fig. 4)
:func:`fsp_two_dof`                equivalent 2DOF structure of the FSP, eq. 2.12 (Fig. 5)
:func:`mpc_structure`              model, optimiser, predictions, receding horizon (Fig. 8)
:func:`gpc_two_dof`                the unconstrained GPC as a 2DOF loop (eqs. 5.40-5.41)
:func:`saturated_loop`             discrete loop with actuator saturation (Fig. 9)
:func:`back_calculation`           parallel PID with back-calculation, eq. 2.57 (Fig. 10)
:func:`input_nonlinearity_loop`    loop with an input nonlinearity and noise (Fig. 11)
:func:`error_recalculation`        error recalculation anti-windup, eq. 2.63 (Fig. 12)
:func:`reference_governor`         reference governor, eq. 2.72 (Fig. 14)
:func:`csg_increment_structure`    the CSG's optimal first move for :math:`N_u = 2` (Fig. 33)
:func:`pid_with_csg`               PI/PID + predictor + CSG (Fig. 36)
:func:`future_move_predictor`      the predictor of the second move, eq. 5.49 (Fig. 37)
:func:`controller_choice`          flowchart: PID or FSP, section 3.1.1 over the maps
=================================  ==========================================================

Every function returns a :class:`schemdraw.Drawing`. With ``ax=None`` the
drawing is built on schemdraw's ``'svg'`` canvas, so Jupyter displays it as
``image/svg+xml`` (vector figures in the HTML book) and ``drawing.save("x.svg")``
or ``drawing.get_imagedata("svg")`` give the SVG text; no global schemdraw or
matplotlib setting is changed. With a matplotlib ``ax`` the diagram is drawn
on that axes (aspect set equal, axis hidden), for a lesson that puts a
diagram next to a plot.

Labels are written in matplotlib's mathtext. schemdraw's SVG backend
without the optional ziamath package writes text as ``<text>`` elements and
understands only sub- and superscripts and Greek letters, so for the SVG
canvas each label is rewritten into that subset (``\\hat{y}`` becomes ``ŷ``,
``\\mathrm{sat}`` plain ``sat``, and so on).

Examples
--------
>>> from deadtime import diagrams
>>> d = diagrams.smith_predictor()
>>> svg = d.get_imagedata("svg").decode()
>>> svg.startswith("<svg")
True
"""

from __future__ import annotations

import numbers
import re

import schemdraw
from schemdraw import flow
from schemdraw.elements import Element
from schemdraw.segments import Segment, SegmentCircle, SegmentText

__all__ = [
    "smith_predictor",
    "filtered_smith_predictor",
    "fsp_implementation",
    "fsp_continuous",
    "fsp_two_dof",
    "mpc_structure",
    "gpc_two_dof",
    "saturated_loop",
    "back_calculation",
    "input_nonlinearity_loop",
    "error_recalculation",
    "reference_governor",
    "csg_increment_structure",
    "pid_with_csg",
    "future_move_predictor",
    "controller_choice",
]

MINUS = "\u2212"          # a real minus sign for the junctions

# mathtext -> the subset schemdraw's SVG <text> writer understands
_SVG_REPLACEMENTS = [
    (r"\hat{y}", "\u0177"),             # ŷ
    (r"\tilde{v}", "\u1e7d"),           # ṽ
    (r"\tilde{l}", "l\u0303"),          # l̃
    (r"\cdot", "\u00b7"),
    (r"\,", "\u2009"),
    (r"\;", " "),
    (r"\quad", "\u2003"),
    (r"\min", "min"),
    (r"\max", "max"),
    (r"\ldots", "\u2026"),
    ("-", MINUS),
]


def _svg_text(s):
    """Rewrite a mathtext label for schemdraw's SVG <text> writer."""
    s = re.sub(r"\\mathrm\{([^{}]*)\}", r"\1", s)
    s = re.sub(r"\\Delta\s*", "\u0394", s)
    s = re.sub(r"\\text\{([^{}]*)\}", r"\1", s)
    for old, new in _SVG_REPLACEMENTS:
        s = s.replace(old, new)
    return s


# ----------------------------------------------------------------------------------------------
# the drawing primitives: absolute coordinates in drawing units, y up


class _Diagram(schemdraw.Drawing):
    """A schemdraw Drawing with a stable text repr (no memory address, so stored notebook outputs do not
    change from run to run), which is not re-drawn by Jupyter when it was drawn on a matplotlib axes."""

    name = "diagram"

    def __repr__(self):
        return f"<deadtime.diagrams.{self.name}>"

    def _repr_svg_(self):
        if hasattr(self.canvas, "plot"):        # already on the user's axes: the figure shows it
            return None
        return self.draw(show=False).getimage("svg").decode()

    def _repr_png_(self):
        return None


class _Canvas:
    """A schemdraw Drawing plus the few shapes a block diagram needs, placed by coordinates."""

    def __init__(self, ax, fontsize, scale, name):
        if ax is not None and not hasattr(ax, "plot"):
            raise TypeError(f"ax must be a matplotlib Axes or None, got {type(ax).__name__}")
        if isinstance(fontsize, bool) or not isinstance(fontsize, numbers.Real) or not 6 <= fontsize <= 40:
            raise ValueError(f"fontsize must be a number between 6 and 40 (points), got {fontsize!r}")
        if isinstance(scale, bool) or not isinstance(scale, numbers.Real) or not 0.1 <= scale <= 3:
            raise ValueError(f"scale must be a number between 0.1 and 3 (inches per drawing unit), got {scale!r}")
        self.ax = ax
        self.svg = ax is None
        self.fs = float(fontsize)
        self.d = _Diagram(canvas="svg" if ax is None else ax, show=False)
        self.d.name = name
        self.d.config(fontsize=self.fs, lw=1.3, margin=0.3, inches_per_unit=float(scale), font="sans-serif")

    # text ------------------------------------------------------------------------------------
    def tx(self, s):
        return _svg_text(s) if self.svg else s

    def _add(self, segments):
        e = Element()
        e.segments.extend(segments)
        self.d.add(e.at((0, 0)).theta(0))
        return e

    def text(self, x, y, s, ha="center", va="center", size=None, color=None):
        """A label at (x, y)."""
        self._add([SegmentText((x, y), self.tx(s), align=(ha, va), fontsize=size or self.fs, color=color)])

    # lines -----------------------------------------------------------------------------------
    def path(self, *pts, arrow=True, ls="-", color=None, lw=None):
        """A polyline through pts, with an arrow head at its end."""
        pts = [tuple(map(float, p)) for p in pts]
        segs = []
        if len(pts) > 2:
            segs.append(Segment(pts[:-1], ls=ls, color=color, lw=lw))
        segs.append(Segment(pts[-2:], arrow="->" if arrow else None, arrowwidth=0.2, arrowlength=0.28,
                            ls=ls, color=color, lw=lw))
        self._add(segs)

    def dot(self, x, y):
        self._add([SegmentCircle((x, y), 0.07, fill=True)])

    def rect(self, x0, y0, x1, y1, ls="--", color=None):
        self._add([Segment([(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)], ls=ls, color=color, lw=1.0)])

    # blocks ----------------------------------------------------------------------------------
    def block(self, x, y, label, w=1.6, h=1.0, size=None):
        """A box centred at (x, y); label may hold several lines (a list)."""
        self.d.add(flow.Box(w=w, h=h).at((x, y)).theta(0).anchor("center"))
        lines = [label] if isinstance(label, str) else list(label)
        step = 0.38 * (size or self.fs) / 12
        y0 = y + step * (len(lines) - 1) / 2
        for i, line in enumerate(lines):
            self.text(x, y0 - i * step, line, size=size)
        return _Box(x, y, w, h)

    def frac_block(self, x, y, num, den, w=1.8, h=1.1):
        """A box with a fraction num/den drawn with a bar (the SVG writer has no \\frac)."""
        self.d.add(flow.Box(w=w, h=h).at((x, y)).theta(0).anchor("center"))
        self._add([Segment([(x - w / 2 + 0.25, y), (x + w / 2 - 0.25, y)], lw=1.0)])
        self.text(x, y + 0.22, num)
        self.text(x, y - 0.24, den)
        return _Box(x, y, w, h)

    def saturation(self, x, y, w=1.2, h=1.0, lo=None, hi=None):
        """A box with the saturation characteristic inside; lo and hi label the limits."""
        self.d.add(flow.Box(w=w, h=h).at((x, y)).theta(0).anchor("center"))
        a, b = 0.36 * w, 0.3 * h
        self._add([Segment([(x - a, y - b), (x - 0.13 * w, y - b), (x + 0.13 * w, y + b), (x + a, y + b)], lw=1.2),
                   Segment([(x - a, y), (x + a, y)], lw=0.5, color="#888888"),
                   Segment([(x, y - 0.4 * h), (x, y + 0.4 * h)], lw=0.5, color="#888888")])
        if hi is not None:
            self.text(x, y + h / 2 + 0.12, hi, va="bottom", size=self.fs * 0.85)
        if lo is not None:
            self.text(x, y - h / 2 - 0.12, lo, va="top", size=self.fs * 0.85)
        return _Box(x, y, w, h)

    def junction(self, x, y, signs, r=0.28):
        """A summing junction (empty circle) at (x, y); signs maps 'W', 'N', 'S', 'E' to '+' or '-'."""
        self._add([SegmentCircle((x, y), r)])
        # each sign sits beside its arrow head, on the side away from the signal labels
        place = {"W": (-r - 0.1, -0.1, "right", "top"), "E": (r + 0.1, -0.1, "left", "top"),
                 "N": (0.1, r + 0.08, "left", "bottom"), "S": (-0.1, -r - 0.08, "right", "top")}
        for side, sign in signs.items():
            dx, dy, ha, va = place[side]
            self.text(x + dx, y + dy, "+" if sign == "+" else MINUS, ha=ha, va=va)
        return _Junction(x, y, r)

    # output ----------------------------------------------------------------------------------
    def done(self):
        if self.ax is not None:
            # the axes fixes the drawing's size: scale the text so it keeps its size relative to the blocks
            box = self.d.get_bbox()
            pos = self.ax.get_position()
            fw, fh = self.ax.figure.get_size_inches()
            fit = min(pos.width * fw / max(box.xmax - box.xmin, 1e-9), pos.height * fh / max(box.ymax - box.ymin, 1e-9))
            ratio = fit / self.d.dwgparams["inches_per_unit"]
            for element in self.d.elements:
                for seg in element.segments:
                    if isinstance(seg, SegmentText):
                        seg.fontsize *= ratio
            self.ax.set_aspect("equal")
            self.ax.axis("off")
            self.d.draw(canvas=self.ax, show=False)
        return self.d


class _Box:
    """Anchor points of a block."""

    def __init__(self, x, y, w, h):
        self.x, self.y, self.w, self.h = x, y, w, h
        self.W, self.E = (x - w / 2, y), (x + w / 2, y)
        self.N, self.S = (x, y + h / 2), (x, y - h / 2)

    def west(self, dy=0.0):
        return (self.x - self.w / 2, self.y + dy)

    def east(self, dy=0.0):
        return (self.x + self.w / 2, self.y + dy)

    def north(self, dx=0.0):
        return (self.x + dx, self.y + self.h / 2)

    def south(self, dx=0.0):
        return (self.x + dx, self.y - self.h / 2)


class _Junction:
    """Anchor points of a summing junction."""

    def __init__(self, x, y, r):
        self.x, self.y = x, y
        self.W, self.E = (x - r, y), (x + r, y)
        self.N, self.S = (x, y + r), (x, y - r)


def _check_bool(name, value):
    if not isinstance(value, bool):
        raise TypeError(f"{name} must be True or False, got {value!r}")


def _check_choice(name, value, allowed):
    if value not in allowed:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, allowed))}; got {value!r}")


# ----------------------------------------------------------------------------------------------
# dead-time compensators (section 2.1)


# The options and the return value every diagram function shares, written once and put into each
# docstring by @_diagram (numpydoc and the doctests read the finished __doc__).
_OPTIONS_DOC = """    ax : matplotlib.axes.Axes or None, optional
        Axes to draw on. ``None`` (the default) builds the drawing on
        schemdraw's SVG canvas, which Jupyter displays as ``image/svg+xml``.
    fontsize : float, optional
        Font size of the labels in points, 6 to 40 (default 12). The layout is made for 9 to 12
        points; to enlarge a diagram, raise ``scale`` instead.
    scale : float, optional
        Inches per drawing unit, 0.1 to 3 (default 0.5); sets the size of the SVG.
"""
_RETURNS_DOC = """    Returns
    -------
    schemdraw.Drawing
        The diagram.
"""


def _diagram(func):
    func.__doc__ = (func.__doc__.replace("    <drawing options>\n", _OPTIONS_DOC)
                    .replace("    <returns the drawing>\n", _RETURNS_DOC))
    return func


@_diagram
def smith_predictor(*, ax=None, fontsize=12, scale=0.5, disturbance=True):
    """The Smith predictor (thesis Fig. 1): two copies of the model feed the controller the predicted output.

    The primary controller :math:`C(s)` sees :math:`y_p = G_n u + (y - P_n u)`:
    the fast model's output plus the prediction error :math:`e_p = y - \\hat y`,
    with :math:`P_n = G_n e^{-L_n s}` the nominal model and :math:`q` a load
    disturbance at the plant input (section 2.1.1, eqs. 2.1-2.6).

    Parameters
    ----------
    <drawing options>
    disturbance : bool, optional
        Draw the load disturbance :math:`q` at the plant input (default True).

    <returns the drawing>

    Examples
    --------
    >>> from deadtime import diagrams
    >>> d = diagrams.smith_predictor()
    >>> b"G" in d.get_imagedata("svg")
    True
    """
    _check_bool("disturbance", disturbance)
    c = _Canvas(ax, fontsize, scale, "smith_predictor")
    y0, y1, y2, yb = 0.0, -1.7, -3.3, -4.4
    s1 = c.junction(1.3, y0, {"W": "+", "S": "-"})
    C = c.block(3.2, y0, "$C(s)$")
    xu = 4.8
    sq = c.junction(5.9, y0, {"W": "+", "N": "+"} if disturbance else {"W": "+"})
    P = c.block(7.7, y0, "$P(s)$")
    xy = 9.6
    Pn = c.block(7.7, y1, "$P_n(s)$")
    Gn = c.block(7.7, y2, "$G_n(s)$")
    s2 = c.junction(xy, y1, {"N": "+", "W": "-"})
    s3 = c.junction(xy, y2, {"W": "+", "N": "+"})
    c.path((0, y0), s1.W); c.text(0.1, y0 + 0.15, "$r(t)$", ha="left", va="bottom")
    c.path(s1.E, C.W); c.text((s1.E[0] + C.W[0]) / 2, y0 + 0.15, "$e(t)$", va="bottom")
    c.path(C.E, sq.W); c.text(xu - 0.3, y0 + 0.15, "$u(t)$", va="bottom")
    c.dot(xu, y0)
    if disturbance:
        c.path((sq.x, 1.3), sq.N); c.text(sq.x, 1.4, "$q(t)$", va="bottom")
    c.path(sq.E, P.W)
    c.path(P.E, (11.0, y0)); c.text(10.95, y0 + 0.15, "$y(t)$", ha="right", va="bottom")
    c.dot(xy, y0)
    c.path((xu, y0), (xu, y2), Gn.W, arrow=True)
    c.dot(xu, y1); c.path((xu, y1), Pn.W)
    c.path(Pn.E, s2.W); c.text((Pn.E[0] + s2.W[0]) / 2, y1 + 0.15, "$\\hat{y}(t)$", va="bottom")
    c.path((xy, y0), s2.N)
    c.path(s2.S, s3.N); c.text(xy + 0.15, (y1 + y2) / 2 + 0.2, "$e_p(t)$", ha="left")
    c.path(Gn.E, s3.W)
    c.path(s3.S, (xy, yb), (s1.x, yb), s1.S); c.text((xy + s1.x) / 2, yb + 0.15, "$y_p(t)$", va="bottom")
    return c.done()


def _fsp(c, *, discrete, disturbances, form):
    """Shared layout of Figs. 2-4: form is 'Fr' (Figs. 2 and 4) or 'S' (Fig. 3)."""
    arg = "z" if discrete else "s"
    t = "k" if discrete else "t"
    y0 = 0.0
    F = c.block(1.6, y0, f"$F({arg})$", w=1.4)
    s1 = c.junction(3.2, y0, {"W": "+", "S": "-"})
    C = c.block(5.0, y0, "$C(z)$" if discrete else "$C(s)$", w=1.5)
    xu = 6.5
    x = 7.7
    if discrete:
        Z = c.block(x, y0, "ZOH", w=1.1, size=c.fs * 0.9)
        x += 1.4
    sq = c.junction(x, y0, {"W": "+", "N": "+"} if disturbances else {"W": "+"})
    P = c.block(x + 1.7, y0, "$P(s)$", w=1.5)
    x = x + 3.4
    sn = c.junction(x, y0, {"W": "+", "N": "+"} if disturbances else {"W": "+"})
    if discrete:
        T = c.block(x + 1.3, y0, "$T_s$", w=0.9, size=c.fs * 0.9)
        xy = x + 2.7
    else:
        xy = x + (2.6 if form == "Fr" else 1.2)
    xend = xy + 1.1
    c.path((0, y0), F.W); c.text(0.05, y0 + 0.15, f"$r({t})$", ha="left", va="bottom")
    c.path(F.E, s1.W)
    c.path(s1.E, C.W); c.text((s1.E[0] + C.W[0]) / 2, y0 + 0.15, f"$e({t})$", va="bottom")
    c.dot(xu, y0); c.text(xu - 0.2, y0 + 0.15, f"$u({t})$", ha="center", va="bottom")
    if discrete:
        c.path(C.E, Z.W); c.path(Z.E, sq.W)
    else:
        c.path(C.E, sq.W)
    c.path(sq.E, P.W)
    c.path(P.E, sn.W)
    if disturbances:
        c.path((sq.x, 1.3), sq.N); c.text(sq.x, 1.4, "$q(t)$", va="bottom")
        c.path((sn.x, 1.3), sn.N); c.text(sn.x, 1.4, "$n(t)$", va="bottom")
    if discrete:
        c.path(sn.E, T.W); c.path(T.E, (xend, y0))
    else:
        c.path(sn.E, (xend, y0))
    c.text(xend - 0.05, y0 + 0.15, f"$y({t})$", ha="right", va="bottom")
    c.dot(xy, y0)
    if form == "S":
        y1, yb = -1.7, -2.9
        S = c.block(xu + 1.7, y1, f"$S({arg})$", w=1.5)
        s3 = c.junction(xu + 3.4, y1, {"W": "+", "E": "+"})
        Fr = c.block(xy - 1.7, y1, f"$F_r({arg})$", w=1.5)
        c.path((xu, y0), (xu, y1), S.W)
        c.path(S.E, s3.W)
        c.path((xy, y0), (xy, y1), Fr.E)
        c.path(Fr.W, s3.E)
        c.path(s3.S, (s3.x, yb), (s1.x, yb), s1.S)
        c.text((s3.x + s1.x) / 2, yb + 0.15, f"$y_p({t})$", va="bottom")
        return c
    y1, y2, yb = -1.7, -3.4, -4.5
    model = f"$G_n(z)z^{{-d_n}}$" if discrete else "$G_n(s)e^{-L_n s}$"
    Pn = c.block(P.x, y1, model, w=2.1)
    Gn = c.block(P.x, y2, f"$G_n({arg})$", w=1.5)
    s2 = c.junction(xy, y1, {"N": "+", "W": "-"})
    Fr = c.block(xy - 1.2, y2, f"$F_r({arg})$", w=1.3)
    s3 = c.junction(Gn.E[0] + 0.75, y2, {"W": "+", "E": "+"})
    c.path((xu, y0), (xu, y2), Gn.W)
    c.dot(xu, y1); c.path((xu, y1), Pn.W)
    c.path(Pn.E, s2.W); c.text((Pn.E[0] + s2.W[0]) / 2, y1 + 0.15, f"$\\hat{{y}}({t})$", va="bottom")
    c.path((xy, y0), s2.N)
    c.path(s2.S, (xy, y2), Fr.E); c.text(xy + 0.15, (y1 + y2) / 2, f"$e_p({t})$", ha="left")
    c.path(Fr.W, s3.E)
    c.path(Gn.E, s3.W)
    c.path(s3.S, (s3.x, yb), (s1.x, yb), s1.S)
    c.text((s3.x + s1.x) / 2, yb + 0.15, f"$y_p({t})$", va="bottom")
    return c


@_diagram
def filtered_smith_predictor(*, ax=None, fontsize=12, scale=0.5, disturbances=True):
    """The discrete filtered Smith predictor (thesis Fig. 2): the prediction error passes through :math:`F_r`.

    :math:`y_p = G_n u + F_r (y - P_n u)` with :math:`P_n(z) = G_n(z) z^{-d_n}`,
    a reference filter :math:`F`, the primary controller :math:`C`, a
    zero-order hold before the plant and a sampler after it; :math:`q` is the
    load disturbance and :math:`n` the output disturbance or noise (section 2.1.2).

    Parameters
    ----------
    <drawing options>
    disturbances : bool, optional
        Draw the load disturbance :math:`q` and the output disturbance :math:`n` (default True).

    <returns the drawing>

    Examples
    --------
    >>> from deadtime import diagrams
    >>> d = diagrams.filtered_smith_predictor(disturbances=False)
    >>> b"ZOH" in d.get_imagedata("svg")
    True
    """
    _check_bool("disturbances", disturbances)
    c = _Canvas(ax, fontsize, scale, "filtered_smith_predictor")
    return _fsp(c, discrete=True, disturbances=disturbances, form="Fr").done()


@_diagram
def fsp_implementation(*, ax=None, fontsize=12, scale=0.5, disturbances=True):
    """The FSP as it is implemented (thesis Fig. 3): :math:`y_p = S u + F_r y`, with :math:`S` stable.

    Collecting the terms in :math:`u` of Fig. 2 gives the filter
    :math:`S(z) = G_n(z)[1 - F_r(z) z^{-d_n}]` (eq. 2.7), stable when
    :math:`F_r` cancels the poles of :math:`G_n` on or outside the unit circle,
    so that no unstable model runs in open loop inside the controller.

    Parameters
    ----------
    <drawing options>
    disturbances : bool, optional
        Draw the load disturbance :math:`q` and the output disturbance :math:`n` (default True).

    <returns the drawing>

    Examples
    --------
    >>> from deadtime import diagrams
    >>> d = diagrams.fsp_implementation()
    >>> b"S(z)" in d.get_imagedata("svg")
    True
    """
    _check_bool("disturbances", disturbances)
    c = _Canvas(ax, fontsize, scale, "fsp_implementation")
    return _fsp(c, discrete=True, disturbances=disturbances, form="S").done()


@_diagram
def fsp_continuous(*, ax=None, fontsize=12, scale=0.5, disturbances=True):
    """The continuous-time filtered Smith predictor (thesis Fig. 4), the basis of the PID tuning of sec. 2.1.3.

    The same elements as Fig. 2 in the Laplace domain, without hold and
    sampler: :math:`y_p = G_n u + F_r (y - G_n e^{-L_n s} u)`, with the primary
    PI :math:`C` of eq. 2.8, the robustness filter :math:`F_r` of eqs. 2.9-2.10
    and the reference filter :math:`F` of eq. 2.11.

    Parameters
    ----------
    <drawing options>
    disturbances : bool, optional
        Draw the load disturbance :math:`q` and the output disturbance :math:`n` (default True).

    <returns the drawing>

    Examples
    --------
    >>> from deadtime import diagrams
    >>> d = diagrams.fsp_continuous()
    >>> b"ZOH" in d.get_imagedata("svg")
    False
    """
    _check_bool("disturbances", disturbances)
    c = _Canvas(ax, fontsize, scale, "fsp_continuous")
    return _fsp(c, discrete=False, disturbances=disturbances, form="Fr").done()


def _two_dof(c, Fl, Cl, Pl, t, disturbances, note=None, Fw=1.6, Cw=1.6):
    """r -> F -> (+/-) -> C -> u -> P -> y with unit feedback; note is a list of lines under the loop."""
    y0 = 0.0
    F = c.block(0.9 + Fw / 2, y0, Fl, w=Fw)
    s1 = c.junction(F.E[0] + 0.9, y0, {"W": "+", "S": "-"})
    C = c.block(s1.x + 1.2 + Cw / 2, y0, Cl, w=Cw)
    x = C.E[0] + 1.3
    sq = c.junction(x, y0, {"W": "+", "N": "+"}) if disturbances else None
    P = c.block(x + 1.6 if disturbances else x + 0.5, y0, Pl, w=1.5)
    x = P.E[0] + 0.9
    sn = c.junction(x, y0, {"W": "+", "N": "+"}) if disturbances else None
    xy = (x + 1.0) if disturbances else (P.E[0] + 0.8)
    xend = xy + 1.0
    yb = -1.4
    c.path((0, y0), F.W); c.text(0.05, y0 + 0.15, f"$r({t})$", ha="left", va="bottom")
    c.path(F.E, s1.W)
    c.path(s1.E, C.W); c.text((s1.E[0] + C.W[0]) / 2, y0 + 0.15, f"$e({t})$", va="bottom")
    if disturbances:
        c.path(C.E, sq.W); c.text((C.E[0] + sq.W[0]) / 2, y0 + 0.15, f"$u({t})$", va="bottom")
        c.path(sq.E, P.W)
        c.path((sq.x, 1.3), sq.N); c.text(sq.x, 1.4, "$q$", va="bottom")
        c.path(P.E, sn.W)
        c.path((sn.x, 1.3), sn.N); c.text(sn.x, 1.4, "$n$", va="bottom")
        c.path(sn.E, (xend, y0))
    else:
        c.path(C.E, P.W); c.text((C.E[0] + P.W[0]) / 2, y0 + 0.15, f"$u({t})$", va="bottom")
        c.path(P.E, (xend, y0))
    c.text(xend - 0.05, y0 + 0.15, f"$y({t})$", ha="right", va="bottom")
    c.dot(xy, y0)
    c.path((xy, y0), (xy, yb), (s1.x, yb), s1.S)
    if note:
        for i, line in enumerate(note):
            c.text(xend / 2, yb - 0.45 - 0.55 * i, line, va="top")
    return c


@_diagram
def fsp_two_dof(*, ax=None, fontsize=12, scale=0.5, disturbances=True, formulas=True):
    """The FSP's equivalent two-degree-of-freedom loop (thesis Fig. 5, eq. 2.12).

    From :math:`u = C(F r - S u - F_r y)`:
    :math:`u = C_{eq}(F_{eq} r - y)` with :math:`C_{eq} = C F_r / (1 + C S)` and
    :math:`F_{eq} = F / F_r` (discrete form; eq. 2.12 is the continuous one).
    The form used for the frequency-domain analysis (margins, :math:`M_s`).

    Parameters
    ----------
    <drawing options>
    disturbances : bool, optional
        Draw the load disturbance :math:`q` and the output disturbance :math:`n` (default True).
    formulas : bool, optional
        Write :math:`C_{eq}` and :math:`F_{eq}` under the loop (default True).

    <returns the drawing>

    Examples
    --------
    >>> from deadtime import diagrams
    >>> d = diagrams.fsp_two_dof(formulas=False)
    >>> b"eq" in d.get_imagedata("svg")
    True
    """
    _check_bool("disturbances", disturbances)
    _check_bool("formulas", formulas)
    note = ["$C_{eq} = C F_r/(1 + C S),\\quad F_{eq} = F/F_r,\\quad S = G_n(1 - F_r z^{-d_n})$"] if formulas else None
    c = _two_dof(_Canvas(ax, fontsize, scale, "fsp_two_dof"), "$F_{eq}(z)$", "$C_{eq}(z)$", "$P(z)$", "k", disturbances,
                 note=note, Fw=1.8, Cw=1.8)
    return c.done()


# ----------------------------------------------------------------------------------------------
# model predictive control (section 2.2)


@_diagram
def mpc_structure(*, ax=None, fontsize=12, scale=0.5):
    """The structure of a predictive controller (thesis Fig. 8): model, optimiser, and the receding horizon.

    The model predicts :math:`\\hat y(k+j|k)` from past inputs and outputs and
    the candidate future moves; the optimiser weighs the predictions against
    the future reference with the cost (eq. 2.26) under the constraints
    (eq. 2.40); only the first move :math:`u(k) = u(k-1) + \\Delta u(k)` is
    applied, and the plan is made again at the next sample (section 2.2.1).

    Parameters
    ----------
    <drawing options>

    <returns the drawing>

    Examples
    --------
    >>> from deadtime import diagrams
    >>> d = diagrams.mpc_structure()
    >>> b"Optimiser" in d.get_imagedata("svg")
    True
    """
    c = _Canvas(ax, fontsize, scale, "mpc_structure")
    y0, ym = 0.0, -2.6
    O = c.block(4.3, y0, "Optimiser", w=2.8, h=1.2)
    M = c.block(4.3, ym, "Model", w=2.8, h=1.2)
    P = c.block(10.9, y0, "Process", w=2.0, h=1.2)
    xu, xy, xend = 8.6, 13.0, 14.0
    c.path((0, y0), O.W); c.text(0.05, y0 + 0.15, "$r(k+j)$", ha="left", va="bottom")
    c.text(0.05, y0 - 0.15, "future reference", ha="left", va="top", size=c.fs * 0.8)
    c.path((O.x - 0.8, 1.5), O.north(-0.8)); c.text(O.x - 0.8, 1.6, "cost", va="bottom", size=c.fs * 0.85)
    c.path((O.x + 0.8, 1.5), O.north(0.8)); c.text(O.x + 0.8, 1.6, "constraints", va="bottom", size=c.fs * 0.85)
    c.path(O.E, P.W); c.text((O.E[0] + xu) / 2, y0 + 0.15, "$u(k)$", va="bottom")
    c.text((O.E[0] + xu) / 2, y0 - 0.15, "first move only", va="top", size=c.fs * 0.8)
    c.path(P.E, (xend, y0)); c.text(xend - 0.05, y0 + 0.15, "$y(k)$", ha="right", va="bottom")
    c.dot(xu, y0); c.dot(xy, y0)
    c.path(O.south(-0.6), M.north(-0.6))
    c.text(O.x - 0.75, (y0 + ym) / 2, "future moves", ha="right", size=c.fs * 0.8)
    c.text(O.x - 0.75, (y0 + ym) / 2 - 0.42, "$\\Delta u(k+j)$", ha="right", size=c.fs * 0.9)
    c.path(M.north(0.6), O.south(0.6))
    c.text(O.x + 0.75, (y0 + ym) / 2, "predictions", ha="left", size=c.fs * 0.8)
    c.text(O.x + 0.75, (y0 + ym) / 2 - 0.42, "$\\hat{y}(k+j|k)$", ha="left", size=c.fs * 0.9)
    c.path((xu, y0), (xu, ym + 0.3), M.east(0.3))
    c.path((xy, y0), (xy, ym - 0.3), M.east(-0.3))
    c.text(xu + 0.15, ym - 0.3 + 0.12, "past inputs and outputs", ha="left", va="bottom", size=c.fs * 0.8)
    return c.done()


@_diagram
def gpc_two_dof(*, ax=None, fontsize=12, scale=0.5, disturbances=False, formulas=True):
    """The unconstrained GPC as a linear two-degree-of-freedom loop (eqs. 5.40-5.41; also eqs. 2.45-2.46).

    With a constant future reference the GPC's first move is a fixed linear
    function of the data (eqs. 5.38-5.39), i.e. the classical loop
    :math:`u = C_{GPC}(F_{GPC} r - y)`, where the factor :math:`1 - z^{-1}` in
    the denominator of :math:`C_{GPC}` is the integral action of the CARIMA model.

    Parameters
    ----------
    <drawing options>
    disturbances : bool, optional
        Draw a load disturbance :math:`q` and an output disturbance :math:`n` (default False).
    formulas : bool, optional
        Write the polynomial forms of :math:`C_{GPC}` and :math:`F_{GPC}` under the loop (default True).

    <returns the drawing>

    Examples
    --------
    >>> from deadtime import diagrams
    >>> d = diagrams.gpc_two_dof()
    >>> b"GPC" in d.get_imagedata("svg")
    True
    """
    _check_bool("disturbances", disturbances)
    _check_bool("formulas", formulas)
    note = None
    if formulas:
        note = ["$C_{GPC} = -(l_{y_1} + l_{y_2}z^{-1} + \\ldots)\\,/\\,[(1 - z^{-1})(1 - l_{u_1}z^{-1} - \\ldots)]$",
                "$F_{GPC} = -(v_1 + \\ldots + v_N)\\,/\\,(l_{y_1} + l_{y_2}z^{-1} + \\ldots)$"]
    c = _two_dof(_Canvas(ax, fontsize, scale, "gpc_two_dof"), "$F_{GPC}(z^{-1})$", "$C_{GPC}(z^{-1})$", "$P(z)$", "k",
                 disturbances, note=note, Fw=2.4, Cw=2.4)
    return c.done()


# ----------------------------------------------------------------------------------------------
# input constraints (section 2.3)


@_diagram
def saturated_loop(*, ax=None, fontsize=12, scale=0.5):
    """A discrete loop whose actuator saturates (thesis Fig. 9): the plant gets :math:`u_r`, not :math:`u`.

    The controller :math:`C(z)` computes :math:`u(k)`; the actuator applies
    :math:`u_r(k) = \\mathrm{sat}(u(k), u_{\\min}, u_{\\max})` to the plant
    :math:`P(z)`. The gap :math:`u - u_r` is what winds up a controller with
    integral action (section 2.3).

    Parameters
    ----------
    <drawing options>

    <returns the drawing>

    Examples
    --------
    >>> from deadtime import diagrams
    >>> d = diagrams.saturated_loop()
    >>> d.get_imagedata("svg").count(b"<text") >= 8
    True
    """
    c = _Canvas(ax, fontsize, scale, "saturated_loop")
    y0, yb = 0.0, -1.5
    s1 = c.junction(1.3, y0, {"W": "+", "S": "-"})
    C = c.block(3.3, y0, "$C(z)$")
    S = c.saturation(6.0, y0, lo="$u_{\\min}$", hi="$u_{\\max}$")
    P = c.block(8.9, y0, "$P(z)$")
    xy, xend = 10.6, 11.6
    c.path((0, y0), s1.W); c.text(0.05, y0 + 0.15, "$r(k)$", ha="left", va="bottom")
    c.path(s1.E, C.W); c.text((s1.E[0] + C.W[0]) / 2, y0 + 0.15, "$e(k)$", va="bottom")
    c.path(C.E, S.W); c.text((C.E[0] + S.W[0]) / 2, y0 + 0.15, "$u(k)$", va="bottom")
    c.path(S.E, P.W); c.text((S.E[0] + P.W[0]) / 2, y0 + 0.15, "$u_r(k)$", va="bottom")
    c.path(P.E, (xend, y0)); c.text(xend - 0.05, y0 + 0.15, "$y(k)$", ha="right", va="bottom")
    c.dot(xy, y0)
    c.path((xy, y0), (xy, yb), (s1.x, yb), s1.S)
    return c.done()


@_diagram
def back_calculation(*, ax=None, fontsize=12, scale=0.5):
    """Back-calculation anti-windup on a parallel PID (thesis Fig. 10, eqs. 2.53-2.58).

    The PID is split into :math:`u = u_p + u_i + u_d` (eqs. 2.54-2.56); when
    the actuator saturates, the gap :math:`e_{cf} = u_r - u` weighted by
    :math:`1/T_t` (the tracking time) is added to the input of the integral
    part (eq. 2.57), which pulls :math:`u_i` back towards a consistent value.

    Parameters
    ----------
    <drawing options>

    <returns the drawing>

    Examples
    --------
    >>> from deadtime import diagrams
    >>> d = diagrams.back_calculation()
    >>> b"cf" in d.get_imagedata("svg")
    True
    """
    c = _Canvas(ax, fontsize, scale, "back_calculation")
    yp, yd, yi, yt = 1.7, 0.0, -1.7, -3.5
    xe = 1.0
    Kp = c.block(3.0, yp, "$K_p$", w=1.2)
    D = c.frac_block(3.6, yd, "$K_d(1 - z^{-1})$", "$\\alpha + T_s - \\alpha z^{-1}$", w=3.2, h=1.2)
    Ki = c.block(2.6, yi, "$K_i$", w=1.0)
    si = c.junction(4.2, yi, {"W": "+", "S": "+"})
    I = c.frac_block(6.0, yi, "$T_s$", "$1 - z^{-1}$", w=1.8)
    su = c.junction(8.6, yd, {"N": "+", "W": "+", "S": "+"})
    xu = 9.7
    S = c.saturation(11.2, yd, lo="$u_{\\min}$", hi="$u_{\\max}$")
    xr, xend = 12.7, 14.4
    st = c.junction(xu, yt, {"N": "-", "E": "+"})
    Tt = c.frac_block(6.0, yt, "$1$", "$T_t$", w=1.2)
    c.path((0, yd), (xe, yd)); c.text(0.05, yd + 0.15, "$e(k)$", ha="left", va="bottom")
    c.dot(xe, yd)
    c.path((xe, yd), (xe, yp), Kp.W)
    c.path((xe, yd), D.W)
    c.path((xe, yd), (xe, yi), Ki.W)
    c.path(Kp.E, (su.x, yp), su.N); c.text(7.2, yp + 0.15, "$u_p(k)$", va="bottom")
    c.path(D.E, su.W); c.text((D.E[0] + su.W[0]) / 2, yd + 0.15, "$u_d(k)$", va="bottom")
    c.path(Ki.E, si.W)
    c.path(si.E, I.W)
    c.path(I.E, (su.x, yi), su.S); c.text(7.75, yi + 0.15, "$u_i(k)$", va="bottom")
    c.path(su.E, S.W); c.text(xu + 0.05, yd + 0.15, "$u(k)$", va="bottom", ha="center")
    c.dot(xu, yd)
    c.path(S.E, (xend, yd)); c.text(xend - 0.05, yd + 0.15, "$u_r(k)$", ha="right", va="bottom")
    c.text(xend - 0.05, yd - 0.15, "to the plant", ha="right", va="top", size=c.fs * 0.8)
    c.dot(xr, yd)
    c.path((xu, yd), st.N)
    c.path((xr, yd), (xr, yt), st.E)
    c.path(st.W, Tt.E); c.text((st.W[0] + Tt.E[0]) / 2, yt + 0.15, "$e_{cf}(k)$", va="bottom")
    c.path(Tt.W, (si.x, yt), si.S)
    return c.done()


def _nonlinearity(c, x, y, saturation):
    if saturation:
        return c.saturation(x, y, lo="$u_{\\min}$", hi="$u_{\\max}$")
    return c.block(x, y, "$\\phi(\\cdot)$", w=1.2)


def _nonlinear_loop(c, s1, x_first, saturation, feedback_y=-1.7):
    """The part r/e -> C -> u -> phi -> u_r -> P -> y* -> (+n) -> y shared by Figs. 11, 12, 14.

    The controller block starts at x_first; returns the positions of u and u_r branch points and the box."""
    y0 = 0.0
    C = c.block(x_first + 0.8, y0, "$C(z)$")
    xu = C.E[0] + 1.25
    N = _nonlinearity(c, xu + 1.2, y0, saturation)
    xr = N.E[0] + 1.3
    P = c.block(xr + 1.4, y0, "$P(z)$")
    sn = c.junction(P.E[0] + 1.3, y0, {"W": "+", "N": "+"})
    xy, xend = sn.x + 1.1, sn.x + 2.1
    c.path(C.E, N.W); c.text(C.E[0] + 0.6, y0 + 0.15, "$u(k)$", va="bottom")
    c.path(N.E, P.W); c.text(N.E[0] + 0.62, y0 + 0.15, "$u_r(k)$", va="bottom")
    c.path(P.E, sn.W); c.text((P.E[0] + sn.W[0]) / 2, y0 + 0.15, "$y^*(k)$", va="bottom")
    c.path((sn.x, 1.3), sn.N); c.text(sn.x, 1.4, "$n(k)$", va="bottom")
    c.path(sn.E, (xend, y0)); c.text(xend - 0.05, y0 + 0.15, "$y(k)$", ha="right", va="bottom")
    c.dot(xy, y0)
    c.path((xy, y0), (xy, feedback_y), (s1.x, feedback_y), s1.S)
    return C, xu, xr


@_diagram
def input_nonlinearity_loop(*, ax=None, fontsize=12, scale=0.5, saturation=False):
    """A discrete loop with an input nonlinearity and measurement noise (thesis Fig. 11).

    The controller's output :math:`u(k)` passes through the nonlinearity
    :math:`\\phi(\\cdot)` (a saturation, for instance) and the plant receives
    :math:`u_r(k)`; the measured output is :math:`y = y^* + n` (eq. 2.67).

    Parameters
    ----------
    <drawing options>
    saturation : bool, optional
        Draw the nonlinearity as a saturation between :math:`u_{\\min}` and
        :math:`u_{\\max}` instead of a block :math:`\\phi(\\cdot)` (default False).

    <returns the drawing>

    Examples
    --------
    >>> from deadtime import diagrams
    >>> d = diagrams.input_nonlinearity_loop()
    >>> "ϕ".encode() in d.get_imagedata("svg")
    True
    """
    _check_bool("saturation", saturation)
    c = _Canvas(ax, fontsize, scale, "input_nonlinearity_loop")
    y0 = 0.0
    s1 = c.junction(1.3, y0, {"W": "+", "S": "-"})
    C, _, _ = _nonlinear_loop(c, s1, 2.6, saturation)
    c.path((0, y0), s1.W); c.text(0.05, y0 + 0.15, "$r(k)$", ha="left", va="bottom")
    c.path(s1.E, C.W); c.text((s1.E[0] + C.W[0]) / 2, y0 + 0.15, "$e(k)$", va="bottom")
    return c.done()


def _governor_lines(c, G, xu, xr):
    """u and u_r fed back into the top of the governor block G, routed above the loop."""
    ya, yb_ = 1.7, 2.4
    c.dot(xu, 0.0); c.dot(xr, 0.0)
    c.path((xu, 0.0), (xu, ya), (G.x + 0.5, ya), G.north(0.5))
    c.path((xr, 0.0), (xr, yb_), (G.x - 0.5, yb_), G.north(-0.5))
    c.text(G.x + 0.62, ya + 0.1, "$u(k)$", ha="left", va="bottom", size=c.fs * 0.9)
    c.text(G.x - 0.38, yb_ + 0.1, "$u_r(k)$", ha="left", va="bottom", size=c.fs * 0.9)


@_diagram
def error_recalculation(*, ax=None, fontsize=12, scale=0.5, saturation=False):
    """Error recalculation anti-windup (thesis Fig. 12, eqs. 2.62-2.63): the error is replaced by :math:`e^*`.

    When :math:`u(k) \\ne u_r(k)` the controller is fed the error
    :math:`e^*(k) = e(k) + (u_r(k) - u(k))/b_{c_0}` for which it would have
    produced :math:`u_r(k)`; otherwise :math:`e^* = e`. The diagram has an
    algebraic loop through the nonlinearity: the scheme is implemented by
    solving eq. 2.59 for :math:`e(k)` (eq. 2.64, Algorithm 2).

    Parameters
    ----------
    <drawing options>
    saturation : bool, optional
        Draw the nonlinearity as a saturation between :math:`u_{\\min}` and
        :math:`u_{\\max}` instead of a block :math:`\\phi(\\cdot)` (default False).

    <returns the drawing>

    Examples
    --------
    >>> from deadtime import diagrams
    >>> d = diagrams.error_recalculation()
    >>> "e*".encode() in d.get_imagedata("svg") or b"super" in d.get_imagedata("svg")
    True
    """
    _check_bool("saturation", saturation)
    c = _Canvas(ax, fontsize, scale, "error_recalculation")
    y0 = 0.0
    s1 = c.junction(1.3, y0, {"W": "+", "S": "-"})
    G = c.block(4.2, y0, ["$f[u(k), u_r(k), e(k)]$", "if $u_r \\neq u$, else $e(k)$"], w=3.3, h=1.2,
                size=c.fs * 0.85)
    C, xu, xr = _nonlinear_loop(c, s1, G.E[0] + 1.2, saturation)
    c.path((0, y0), s1.W); c.text(0.05, y0 + 0.15, "$r(k)$", ha="left", va="bottom")
    c.path(s1.E, G.W); c.text((s1.E[0] + G.W[0]) / 2, y0 + 0.15, "$e(k)$", va="bottom")
    c.path(G.E, C.W); c.text((G.E[0] + C.W[0]) / 2, y0 + 0.15, "$e^*(k)$", va="bottom")
    _governor_lines(c, G, xu, xr)
    return c.done()


@_diagram
def reference_governor(*, ax=None, fontsize=12, scale=0.5, saturation=False):
    """The reference governor (thesis Fig. 14, eqs. 2.71-2.72): the reference is replaced by :math:`r^*`.

    When :math:`u(k) \\ne u_r(k)` the loop is fed the reference
    :math:`r^*(k) = r(k) + (u_r(k) - u(k))/b_{c_0}` for which the controller
    would have produced :math:`u_r(k)`; otherwise :math:`r^* = r`. Like error
    recalculation it has an algebraic loop and is implemented through eq. 2.73
    (Algorithm 3).

    Parameters
    ----------
    <drawing options>
    saturation : bool, optional
        Draw the nonlinearity as a saturation between :math:`u_{\\min}` and
        :math:`u_{\\max}` instead of a block :math:`\\phi(\\cdot)` (default False).

    <returns the drawing>

    Examples
    --------
    >>> from deadtime import diagrams
    >>> d = diagrams.reference_governor(saturation=True)
    >>> b"max" in d.get_imagedata("svg")
    True
    """
    _check_bool("saturation", saturation)
    c = _Canvas(ax, fontsize, scale, "reference_governor")
    y0 = 0.0
    G = c.block(2.6, y0, ["$f[u(k), u_r(k), r(k)]$", "if $u_r \\neq u$, else $r(k)$"], w=3.3, h=1.2,
                size=c.fs * 0.85)
    s1 = c.junction(G.E[0] + 1.3, y0, {"W": "+", "S": "-"})
    C, xu, xr = _nonlinear_loop(c, s1, s1.x + 1.2, saturation)
    c.path((0, y0), G.W); c.text(0.05, y0 + 0.15, "$r(k)$", ha="left", va="bottom")
    c.path(G.E, s1.W); c.text((G.E[0] + s1.W[0]) / 2, y0 + 0.15, "$r^*(k)$", va="bottom")
    c.path(s1.E, C.W); c.text((s1.E[0] + C.W[0]) / 2, y0 + 0.15, "$e(k)$", va="bottom")
    _governor_lines(c, G, xu, xr)
    return c.done()


# ----------------------------------------------------------------------------------------------
# the control signal governor (chapter 5)

_CSG_LIMITS = {
    # sat_1 limits, sat_2 limits, gain
    "increment": (("$\\Delta u_{\\min}$", "$\\Delta u_{\\max}$"), ("$\\Delta u_{\\min}$", "$\\Delta u_{\\max}$"),
                  "$K_f = -\\gamma$"),
    "magnitude": (("$U_{1\\min}$", "$U_{1\\max}$"), ("$u_{\\min} - u(k-1)$", "$u_{\\max} - u(k-1)$"),
                  "$K_f = -\\gamma - 1$"),
    "both": (("$U_{f\\min}$", "$U_{f\\max}$"), ("$U_{g\\min}$", "$U_{g\\max}$"),
             "$K_f \\in \\{K_{\\Delta u}, K_u\\}$"),
}


@_diagram
def csg_increment_structure(*, ax=None, fontsize=12, scale=0.5, limits="increment"):
    """The control signal governor's optimal first move for :math:`N_u = 2` (thesis Fig. 33, eqs. 5.15-5.18).

    The unconstrained GPC gives both planned moves. The excess of the second,
    :math:`d_y = \\Delta u_{UC}^*(k+1) - \\mathrm{sat}_1(\\Delta u_{UC}^*(k+1))`,
    divided by :math:`K_f`, is the correction :math:`d_x` of the first;
    :math:`\\mathrm{sat}_2` keeps the corrected first move feasible, and
    :math:`u^*(k) = u(k-1) + \\Delta u^*(k)`. The dashed box is the CSG.

    Parameters
    ----------
    <drawing options>
    limits : {'increment', 'magnitude', 'both'}, optional
        Which limits the saturations and the gain stand for: increment
        limits (Fig. 33, eqs. 5.17-5.18, the default), magnitude limits
        (eqs. 5.22-5.25) or both (eqs. 5.32-5.35, Algorithm 7).

    <returns the drawing>

    Examples
    --------
    >>> from deadtime import diagrams
    >>> d = diagrams.csg_increment_structure(limits="both")
    >>> b"CSG" in d.get_imagedata("svg")
    True
    """
    _check_choice("limits", limits, tuple(_CSG_LIMITS))
    (lo1, hi1), (lo2, hi2), gain = _CSG_LIMITS[limits]
    c = _Canvas(ax, fontsize, scale, "csg_increment_structure")
    yt, yl = 1.0, -1.0
    G = c.block(1.7, 0.0, ["unconstrained", "GPC"], w=2.8, h=3.0)
    c.path((-0.9, 0.5), G.west(0.5)); c.text(-0.85, 0.65, "$r(k)$", ha="left", va="bottom")
    c.path((-0.9, -0.5), G.west(-0.5)); c.text(-0.85, -0.35, "$y(k)$", ha="left", va="bottom")
    xd = 6.2
    S1 = c.saturation(7.8, yt, lo=lo1, hi=hi1, w=1.3)
    sd = c.junction(9.6, yt, {"W": "-", "N": "+"})
    K = c.frac_block(11.3, yt, "$1$", "$K_f$", w=1.2)
    sx = c.junction(13.0, yl, {"W": "+", "N": "+"})
    S2 = c.saturation(14.8, yl, lo=lo2, hi=hi2, w=1.3)
    x0, x1 = xd - 0.6, S2.x + (1.75 if limits == "magnitude" else 0.9)      # the CSG's dashed box
    su = c.junction(x1 + 2.1, yl, {"W": "+", "S": "+"})
    xo, xend = su.x + 1.1, su.x + 2.2
    Z = c.block(xo, -2.7, "$z^{-1}$", w=1.0, h=0.8)
    c.path(G.east(yt), (xd, yt), S1.W)
    c.text(G.E[0] + 0.15, yt + 0.15, "$\\Delta u_{UC}^*(k+1)$", ha="left", va="bottom")
    c.dot(xd, yt)
    c.path((xd, yt), (xd, 2.5), (sd.x, 2.5), sd.N)
    c.path(S1.E, sd.W)
    c.path(sd.E, K.W); c.text((sd.E[0] + K.W[0]) / 2, yt + 0.15, "$d_y$", va="bottom")
    c.path(K.E, (sx.x, yt), sx.N); c.text(sx.x + 0.12, (yt + yl) / 2 + 0.2, "$d_x$", ha="left")
    c.path(G.east(yl), sx.W); c.text(G.E[0] + 0.15, yl + 0.15, "$\\Delta u_{UC}^*(k)$", ha="left", va="bottom")
    c.path(sx.E, S2.W)
    c.path(S2.E, su.W); c.text((x1 + su.W[0]) / 2, yl + 0.15, "$\\Delta u^*(k)$", va="bottom")
    c.path(su.E, (xend, yl)); c.text(xend - 0.05, yl + 0.15, "$u^*(k)$", ha="right", va="bottom")
    c.dot(xo, yl)
    c.path((xo, yl), Z.N)
    c.path(Z.W, (su.x, Z.y), su.S); c.text(su.x - 0.12, (su.S[1] + Z.y) / 2 + 0.1, "$u(k-1)$", ha="right")
    c.rect(x0, -2.55, x1, 3.0)
    c.text(x0 + 0.15, -2.45, "CSG", ha="left", va="bottom", size=c.fs * 0.9)
    c.text(K.x, yt - 0.85, gain, va="top", size=c.fs * 0.85)
    return c.done()


@_diagram
def pid_with_csg(*, ax=None, fontsize=12, scale=0.5):
    """The PI/PID derived from the GPC, with its predictor and the CSG (thesis Fig. 36, section 5.3.3).

    The incremental PI/PID (eq. 5.38, reference filter :math:`F` of eq. 5.47)
    gives :math:`\\Delta u_{UC}^*(k)`, the predictor of Fig. 37 gives
    :math:`\\Delta u_{UC}^*(k+1)` (eq. 5.49), and the CSG of Fig. 33 turns them
    into the constrained move :math:`\\Delta u^*(k)`; both filters remember the
    applied increments, so nothing winds up.

    Parameters
    ----------
    <drawing options>

    <returns the drawing>

    Examples
    --------
    >>> from deadtime import diagrams
    >>> d = diagrams.pid_with_csg()
    >>> b"Predictor" in d.get_imagedata("svg")
    True
    """
    c = _Canvas(ax, fontsize, scale, "pid_with_csg")
    y0, yp, ytop, yz = 0.0, -2.2, 1.8, 1.05
    xr = 0.9
    F = c.block(2.5, y0, "$F(z^{-1})$", w=1.6)
    se = c.junction(4.3, y0, {"W": "+", "N": "-"})
    Cb = c.block(6.3, y0, ["PI/PID", "incremental"], w=2.3, h=1.1, size=c.fs * 0.9)
    Pr = c.block(6.3, yp, "Predictor", w=2.0, h=1.1)
    G = c.block(10.4, -1.1, "CSG", w=1.4, h=2.6)
    xa = 12.1
    su = c.junction(13.4, y0, {"W": "+", "N": "+"})
    xb = 15.3
    Z = c.block(14.35, yz, "$z^{-1}$", w=0.9, h=0.6)
    P = c.block(17.0, y0, "$P(z)$", w=1.4)
    xy, xend = 18.6, 19.6
    c.path((0, y0), F.W); c.text(0.05, y0 + 0.15, "$r(k)$", ha="left", va="bottom")
    c.dot(xr, y0)
    c.path(F.E, se.W)
    c.path(se.E, Cb.W)
    c.path(Cb.E, (G.W[0], y0))
    c.text((Cb.E[0] + G.W[0]) / 2, y0 + 0.15, "$\\Delta u_{UC}^*(k)$", va="bottom", size=c.fs * 0.9)
    c.path(Pr.E, (G.W[0], yp))
    c.text((Pr.E[0] + G.W[0]) / 2, yp + 0.15, "$\\Delta u_{UC}^*(k+1)$", va="bottom", size=c.fs * 0.9)
    c.path((G.E[0], y0), su.W); c.text(xa - 0.3, y0 + 0.15, "$\\Delta u^*(k)$", va="bottom", size=c.fs * 0.9)
    c.dot(xa, y0)
    c.path(su.E, P.W); c.text((su.E[0] + xb) / 2, y0 + 0.12, "$u(k)$", va="bottom", size=c.fs * 0.9)
    c.dot(xb, y0)
    c.path((xb, y0), (xb, yz), Z.E)
    c.path(Z.W, (su.x, yz), su.N)
    c.dot(su.x, yz)
    c.path((su.x, yz), (G.x, yz), G.N)
    c.text(G.x + 0.15, yz + 0.1, "$u(k-1)$", ha="left", va="bottom", size=c.fs * 0.9)
    c.path(P.E, (xend, y0)); c.text(xend - 0.05, y0 + 0.15, "$y(k)$", ha="right", va="bottom")
    c.dot(xy, y0)
    c.path((xy, y0), (xy, ytop), (se.x, ytop), se.N)
    # predictor inputs: r from the left, y and the applied increment from below
    c.path((xr, y0), (xr, yp), Pr.W)
    yy, yu = -3.9, -3.4
    c.path((xy, y0), (xy, yy), (Pr.x - 0.5, yy), Pr.south(-0.5))
    c.path((xa, y0), (xa, yu), (Pr.x + 0.5, yu), Pr.south(0.5))
    c.text(Pr.x + 0.65, yu + 0.1, "$\\Delta u(k)$", ha="left", va="bottom", size=c.fs * 0.9)
    c.text(Pr.x - 0.35, yy - 0.1, "$y(k)$", ha="left", va="top", size=c.fs * 0.9)
    return c.done()


@_diagram
def future_move_predictor(*, ax=None, fontsize=12, scale=0.5, pid=True):
    """The predictor of the second unconstrained move (thesis Fig. 37, eqs. 5.49-5.51).

    :math:`\\Delta u_{UC}^*(k+1) = \\tilde v\\, r(k) + \\tilde l_y(z^{-1})\\, y(k) + \\tilde l_{u_1} \\Delta u(k-1)`,
    with :math:`\\tilde v = \\sum_i \\tilde v_i` and
    :math:`\\tilde l_y(z^{-1}) = \\tilde l_{y_1} + \\tilde l_{y_2} z^{-1} + \\ldots`; the
    term in :math:`\\Delta u(k-1)` exists only for the PID (second-order model).

    Parameters
    ----------
    <drawing options>
    pid : bool, optional
        Draw the branch in :math:`\\Delta u(k-1)` (PID, the default); False
        gives the PI's predictor, which has no such term.

    <returns the drawing>

    Examples
    --------
    >>> from deadtime import diagrams
    >>> svg = diagrams.future_move_predictor(pid=False).get_imagedata("svg")
    >>> "ṽ".encode() in svg
    True
    """
    _check_bool("pid", pid)
    c = _Canvas(ax, fontsize, scale, "future_move_predictor")
    yr, yy, yu = 1.5, 0.0, -1.5
    V = c.block(3.6, yr, "$\\tilde{v}$", w=1.2)
    L = c.block(3.6, yy, "$\\tilde{l}_y(z^{-1})$", w=2.0)
    s = c.junction(6.3, yy, {"N": "+", "W": "+", "S": "+"} if pid else {"N": "+", "W": "+"})
    xend = 9.4
    c.path((0, yr), V.W); c.text(0.05, yr + 0.15, "$r(k)$", ha="left", va="bottom")
    c.path((0, yy), L.W); c.text(0.05, yy + 0.15, "$y(k)$", ha="left", va="bottom")
    c.path(V.E, (s.x, yr), s.N)
    c.path(L.E, s.W)
    if pid:
        Z = c.block(2.1, yu, "$z^{-1}$", w=0.9, h=0.8)
        Lu = c.block(4.2, yu, "$\\tilde{l}_{u_1}$", w=1.2)
        c.path((0, yu), Z.W); c.text(0.05, yu + 0.15, "$\\Delta u(k)$", ha="left", va="bottom",
                                     size=c.fs * 0.9)
        c.path(Z.E, Lu.W)
        c.path(Lu.E, (s.x, yu), s.S)
    c.path(s.E, (xend, yy)); c.text(xend - 0.05, yy + 0.15, "$\\Delta u_{UC}^*(k+1)$", ha="right", va="bottom")
    return c.done()


# ----------------------------------------------------------------------------------------------
# choosing a controller (chapter "PID or an advanced controller?", section 3.1.1)


def _lines_at(c, x, y, lines, size=None):
    """Lines of text stacked and centred on (x, y)."""
    step = 0.4 * (size or c.fs) / 12
    y0 = y + step * (len(lines) - 1) / 2
    for i, line in enumerate(lines):
        c.text(x, y0 - i * step, line, size=size)


def _decision(c, x, y, lines, w=3.4, h=1.7):
    """A decision diamond centred at (x, y) with its question inside."""
    c.d.add(flow.Decision(w=w, h=h).at((x, y)).theta(0).anchor("center"))
    _lines_at(c, x, y, lines)
    return _Box(x, y, w, h)


def _terminal(c, x, y, lines, w, h=1.0):
    """A start or end terminal (rounded ends) centred at (x, y)."""
    c.d.add(flow.Terminal(w=w, h=h).at((x, y)).theta(0).anchor("center"))
    _lines_at(c, x, y, lines)
    return _Box(x, y, w, h)


@_diagram
def controller_choice(*, ax=None, fontsize=12, scale=0.5):
    """A decision flowchart: a PID or a filtered Smith predictor, as the chapter's maps of process space answer.

    It sums up the findings of the chapter "PID or an advanced controller?",
    which compares the PID and the FSP of the :math:`T_0` rules (section 2.1.3)
    over maps of :math:`L/\\tau` and :math:`T_0/L` and tests the four claims
    of section 3.1.1: for unstable processes the FSP wins on :math:`J` and
    :math:`D_M` at every tuning from :math:`L/\\tau = 0.68` on, while below the
    two are alike; a robust tuning (:math:`T_0/L \\ge 1`, what a large model
    error calls for) makes the PID as good as the FSP, except where the
    :math:`T_0` rule gives no PID (slow tunings of delay-dominant stable
    processes); a fast tuning (:math:`T_0/L \\le 0.5`, possible with an
    accurate model) lets the FSP cut :math:`J`, at the cost of a delay margin
    about half the PID's for delay-dominant processes. Every path ends at
    :func:`deadtime.advisor.recommend`, which decides for one given process.
    The thresholds are those the chapter computes; the flowchart does not
    recompute them.

    Parameters
    ----------
    <drawing options>

    <returns the drawing>

    Examples
    --------
    >>> from deadtime import diagrams
    >>> d = diagrams.controller_choice()
    >>> b"advisor.recommend" in d.get_imagedata("svg")
    True
    """
    c = _Canvas(ax, fontsize, scale, "controller_choice")
    A, B, C, D = 0.0, 4.4, 8.8, 13.2          # columns
    bw, bh = 3.5, 1.2                         # result boxes
    y0, y1, y2, y3, y4 = 0.0, -2.2, -4.2, -6.4, -10.6
    yend = -14.6
    xbus = D + bw / 2 + 0.7

    def yes_no(start, end, word, side):
        """An arrow start -> end with its yes/no word beside it (side 'above' or 'right')."""
        c.path(start, end)
        if side == "above":
            c.text((start[0] + end[0]) / 2, start[1] + 0.12, word, va="bottom", size=c.fs * 0.85)
        else:
            c.text(start[0] + 0.12, (start[1] + end[1]) / 2, word, ha="left", size=c.fs * 0.85)

    def to_bus(box, dot=True):
        c.path(box.E, (xbus, box.y), arrow=False)
        if dot:
            c.dot(xbus, box.y)

    S = _terminal(c, A, y0, ["a process", "with dead time"], w=3.4, h=1.1)
    D1 = _decision(c, A, y1, ["unstable?"], w=3.0, h=1.4)
    c.path(S.S, D1.N)
    # unstable processes (claim 4)
    D1b = _decision(c, B, y1, ["$L/\\tau$ ≥ 0.68?"], w=3.4, h=1.4)
    yes_no(D1.E, D1b.W, "yes", "above")
    R1 = c.block(C + 0.2, y1, ["FSP: smaller $J$,", "larger $D_M$"], w=bw, h=bh)
    c.text(R1.x, R1.S[1] - 0.15, "$D_M$ tiny from $L/\\tau$ = 3", va="top", size=c.fs * 0.8)
    yes_no(D1b.E, R1.W, "yes", "above")
    R2 = c.block(B, y2, ["alike:", "compare both"], w=3.0, h=bh)
    yes_no(D1b.S, R2.N, "no", "right")
    # stable and integrating: the model error sets how fast one may tune (claims 1-3)
    D2 = _decision(c, A, y3, ["large model", "error?"], w=3.6, h=1.9)
    yes_no(D1.S, D2.N, "no", "right")
    Rb = c.block(B, y3, ["robust tuning", "$T_0/L$ ≥ 1"], w=3.2, h=bh)
    yes_no(D2.E, Rb.W, "yes", "above")
    D3 = _decision(c, C + 0.2, y3, ["$T_0$ rule", "gives a PID?"], w=3.6, h=1.8)
    c.path(Rb.E, D3.W)
    R3 = c.block(D, y3, ["PID: as good", "as the FSP"], w=bw, h=bh)
    yes_no(D3.E, R3.W, "yes", "above")
    R4 = c.block(C + 0.2, y3 - 2.1, ["FSP: the only", "design here"], w=bw, h=bh)
    yes_no(D3.S, R4.N, "no", "right")
    Fa = c.block(A, y4, ["fast tuning", "$T_0/L$ ≤ 0.5"], w=3.2, h=bh)
    yes_no(D2.S, Fa.N, "no", "right")
    D4 = _decision(c, B, y4, ["delay dominant,", "$L/\\tau$ ≥ 1?"], w=4.3, h=2.0)
    c.path(Fa.E, D4.W)
    R5 = c.block(C + 0.2, y4, ["FSP; check $D_M$", "(about half)"], w=bw, h=bh)
    yes_no(D4.E, R5.W, "yes", "above")
    R6 = c.block(B, y4 - 2.2, ["FSP: much", "smaller $J$"], w=3.0, h=bh)
    yes_no(D4.S, R6.N, "no", "right")
    # every result leads to the advisor
    to_bus(R1, dot=False)                   # the bus starts at the top result
    for box in (R2, R3, R4, R5, R6):
        to_bus(box)
    E = _terminal(c, (A + xbus) / 2, yend, ["check your own process with", "deadtime.advisor.recommend"],
                  w=6.4, h=1.1)
    c.path((xbus, R1.y), (xbus, yend), E.E)
    return c.done()
