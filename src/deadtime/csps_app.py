"""The CSPS tool as an ipywidgets app: it edits a :class:`deadtime.csps.Session` and draws its runs.

::

    from deadtime.csps_app import CSPSApp
    app = CSPSApp.example("boiler")
    app                                   # in JupyterLab, or served by Voilà (apps/csps.ipynb)

Everything the app computes comes from its session (``app.session``): a
change to a field sets that field, runs the session without the robustness
indices, redraws the figure and the readouts, and only then computes Ms,
DM, GM and R_I (the readouts say "computing..." meanwhile).  Bad input
shows the session's :class:`~deadtime.csps.FieldError` next to the field it
names and keeps the last good figure.  The figure is rendered by Agg into an
``Image`` widget, so the app needs no JavaScript beyond ipywidgets' own and
works offline.  Exports (CSV of the runs, PNG and SVG of the figure, the
Python script) are links with the data inside (``data:`` URIs).

The readouts carry CSS classes (``csps-J``, ``csps-Ms``, ``csps-DM``,
``csps-GM``, ``csps-status``, ``csps-error-<panel>-<field>``) so that a
browser test can find them.
"""

from __future__ import annotations

import base64
import html
import io
import math
import time

import ipywidgets as W
import matplotlib
import matplotlib.ticker

from .csps import ANTIWINDUP, EXAMPLES, FAMILIES, TUNINGS, FieldError, Session

__all__ = ["CSPSApp", "parse_block", "format_block", "app_figure"]


def parse_block(text: str) -> tuple:
    """Read a discrete block typed as ``"num / den"``, coefficients in powers of ``z^-1`` separated by commas.

    Parameters
    ----------
    text : str
        E.g. ``"0, 1.13, -1.12 / 1, -0.99"`` for ``(1.13 z - 1.12)/(z - 0.99)``
        (eq. 4.7); ``"0.06"`` for a gain.

    Returns
    -------
    tuple
        ``((num...), (den...))``.

    Raises
    ------
    ValueError
        If a coefficient is not a number (the text is never evaluated).

    Examples
    --------
    >>> parse_block("0, 1.13, -1.12 / 1, -0.99")
    ((0.0, 1.13, -1.12), (1.0, -0.99))
    >>> parse_block("0.06")
    ((0.06,), (1.0,))
    """
    parts = str(text).split("/")
    if len(parts) > 2:
        raise ValueError("write the block as 'num / den' with one '/'")
    out = []
    for part in parts:
        items = [p.strip() for p in part.replace(";", ",").split(",") if p.strip()]
        try:
            values = tuple(float(p) for p in items)
        except ValueError:
            raise ValueError(f"coefficients must be numbers separated by commas, got {part.strip()!r}") from None
        if not values or not all(math.isfinite(v) for v in values):
            raise ValueError(f"coefficients must be finite numbers, got {part.strip()!r}")
        out.append(values)
    if len(out) == 1:
        out.append((1.0,))
    return tuple(out)


def format_block(block) -> str:
    """The text :func:`parse_block` reads back: ``"0, 1.13, -1.12 / 1, -0.99"``.

    Parameters
    ----------
    block : tuple
        ``(num, den)``.

    Returns
    -------
    str

    Examples
    --------
    >>> format_block(((0.0, 1.13, -1.12), (1.0, -0.99)))
    '0, 1.13, -1.12 / 1, -0.99'
    """
    num, den = block
    return " / ".join(", ".join(f"{float(v):g}" for v in part) for part in (num, den))


def app_figure(session: Session, runs=None, fig=None):
    """The app's figure for ``session``: output, control and R_I of the pinned runs and the last one.

    Used by the app and, without a kernel, as the static figure of the
    book's chapter.

    Parameters
    ----------
    session : Session
        A session that has run (runs it if it has not).
    runs : list of Run, optional
        What to draw (default: pinned + last).
    fig : matplotlib.figure.Figure, optional
        A figure made by this function before: its axes are reused (the
        app redraws several times a second, and new axes cost more than
        the curves).

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> fig = app_figure(Session())
    >>> len(fig.axes)
    3
    """
    from matplotlib.figure import Figure

    if session.last is None:
        session.run()
    if runs is None:
        runs = list(session.pinned)
        if all(r is not session.last for r in runs):
            runs.append(session.last)
    if fig is None or len(fig.axes) != 3:
        fig = Figure(figsize=(9.5, 6.2), dpi=80)      # a fixed layout: constrained layout costs 10x the drawing
        grid = fig.add_gridspec(2, 2, width_ratios=(1.7, 1), left=0.08, right=0.93, bottom=0.09, top=0.97,
                                wspace=0.12, hspace=0.12)
        ax_y = fig.add_subplot(grid[0, 0])
        ax_u = fig.add_subplot(grid[1, 0], sharex=ax_y)
        ax_r = fig.add_subplot(grid[:, 1])
        ax_r.set_xscale("log")
        ax_r.set_yscale("log")
        ax_y.set_ylabel("output y")
        ax_u.set_ylabel("control u")
        ax_u.set_xlabel("time")
        ax_r.set_xlabel("frequency (rad per time unit)")
        ax_r.set_ylabel("robustness index R_I and model error")
        ax_r.yaxis.set_label_position("right")
        plain = matplotlib.ticker.FuncFormatter(lambda v, _: f"{v:g}")   # no mathtext: it is the slow part
        ax_r.xaxis.set_major_formatter(plain)
        ax_r.yaxis.set_major_formatter(plain)
        for ax in (ax_y, ax_u, ax_r):
            ax.grid(True, which="major", alpha=0.3)
    ax_y, ax_u, ax_r = fig.axes
    for ax in (ax_y, ax_u, ax_r):
        for artist in [*ax.lines, *ax.collections]:
            artist.remove()
        if ax.get_legend() is not None:
            ax.get_legend().remove()
    for i, run in enumerate(runs):
        res, color = run.result, f"C{i % 10}"
        ax_y.plot(res.t, res.y, color=color, lw=1.2, label=f"{run.label}: J = {run.J:.4g}")
        ax_u.step(res.t, res.u_applied, where="post", color=color, lw=1.0)
        if run.RI is not None:
            ax_r.plot(run.w, run.RI, color=color, lw=1.2, label=f"R_I {run.label}")
    last = runs[-1]
    ax_y.plot(last.result.t, last.result.r, "k:", lw=0.8, label="reference")
    if last.dP is not None and last.w is not None and (last.dP > 0).any():
        ax_r.plot(last.w, last.dP, "k--", lw=1.0, label="|δP|: plant vs model")
    if last.band is not None:
        ax_r.plot(last.w, last.band, "k:", lw=1.0, label="stated model error")
    lim = session.constraints
    if lim.enabled:
        for ax, lo, hi in ((ax_u, lim.u_min, lim.u_max), (ax_y, lim.y_min, lim.y_max)):
            for v in (lo, hi):
                if v is not None and math.isfinite(float(v)):
                    ax.axhline(float(v), color="0.5", ls="--", lw=0.8)
    for ax in (ax_y, ax_u, ax_r):
        ax.relim()
        ax.autoscale_view()
    ax_r.minorticks_off()                 # (the minor ticks of log axes cost more than all the curves)
    ax_y.legend(fontsize="x-small", loc="lower right")      # a fixed place: "best" searches every point
    if ax_r.lines:
        ax_r.legend(fontsize="x-small", loc="lower left")
    return fig


def _render(fig, fmt: str = "png") -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, **({"pil_kwargs": {"compress_level": 1}} if fmt == "png" else {}))
    return buf.getvalue()


def _download(name: str, data: bytes, mime: str) -> str:
    href = f"data:{mime};base64,{base64.b64encode(data).decode()}"
    return f'<a download="{html.escape(name)}" href="{href}" class="csps-download">{html.escape(name)}</a>'


class CSPSApp:
    """The CSPS tool's widgets over a :class:`~deadtime.csps.Session`.

    Parameters
    ----------
    session : Session, optional
        The session to edit (default: a new one, eq. 4.1 with a PID).

    Attributes
    ----------
    session : Session
    widget : ipywidgets.Widget
        The whole app; displaying the app displays it.
    fields : dict
        ``"panel.field"`` -> its input widget.
    errors : dict
        ``"panel.field"`` -> the HTML widget that shows its error.

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> app = CSPSApp.example("boiler")
    >>> app.set("constraints.antiwindup", "ER")
    >>> app.session.last.summary()
    'PID T0 = 4, ER: J = 23.02, Ms = 5.31, DM = 1.63, GM = 1.26'
    >>> app.set("process.plant", "1/(s+1")
    >>> "process.plant" in app.errors and app.errors["process.plant"].value != ""
    True
    """

    def __init__(self, session: Session | None = None) -> None:
        matplotlib.use("Agg", force=False) if matplotlib.get_backend() == "" else None
        self.session = session or Session()
        self.fields: dict = {}
        self.errors: dict = {}
        self._muted = False
        self._build()
        self.refresh()

    @classmethod
    def example(cls, name: str) -> "CSPSApp":
        """An app on :meth:`deadtime.csps.Session.example`.

        Parameters
        ----------
        name : str
            One of :data:`deadtime.csps.EXAMPLES`.

        Returns
        -------
        CSPSApp
        """
        return cls(Session.example(name))

    # -- layout ----------------------------------------------------------
    def _field(self, key: str, widget, label: str, help_text: str = "") -> W.Widget:
        widget.description = label
        widget.style = {"description_width": "120px"}
        widget.layout = W.Layout(width="330px")
        if help_text:
            widget.tooltip = help_text
        widget.add_class("csps-field-" + key.replace(".", "-"))
        err = W.HTML("", layout=W.Layout(width="330px"))
        err.add_class("csps-error-" + key.replace(".", "-"))
        self.fields[key], self.errors[key] = widget, err
        widget.observe(lambda change, key=key: self._changed(key, change["new"]), names="value")
        return W.VBox([widget, err])

    def _build(self) -> None:
        s = self.session
        opt = lambda v: "" if v is None else repr(float(v))   # noqa: E731 - optional numbers as text
        process = W.VBox([
            self._field("process.plant", W.Text(s.process.plant, continuous_update=False), "P(s)",
                        "the plant, e.g. 1/(s+1)*exp(-2*s)"),
            self._field("process.model", W.Text(s.process.model, continuous_update=False), "Pn(s)",
                        "the model of the model-based controllers"),
            self._field("process.Ts", W.FloatText(s.process.Ts), "Ts"),
        ])
        sim = s.simulation
        simulation = W.VBox([
            self._field("simulation.t_end", W.FloatText(sim.t_end), "duration"),
            self._field("simulation.r_amplitude", W.FloatText(sim.r_amplitude), "reference step"),
            self._field("simulation.r_time", W.FloatText(sim.r_time), "at time"),
            self._field("simulation.q_amplitude", W.FloatText(sim.q_amplitude), "load step"),
            self._field("simulation.q_time", W.FloatText(sim.q_time), "at time"),
            self._field("simulation.noise_var", W.FloatText(sim.noise_var), "noise variance"),
            self._field("simulation.seed", W.IntText(sim.seed), "noise seed"),
        ])
        k = s.constraints
        constraints = W.VBox([
            self._field("constraints.enabled", W.Checkbox(k.enabled, indent=False), "enable"),
            self._field("constraints.u_min", W.Text(opt(k.u_min), continuous_update=False), "u min"),
            self._field("constraints.u_max", W.Text(opt(k.u_max), continuous_update=False), "u max"),
            self._field("constraints.du_max", W.Text(opt(k.du_max), continuous_update=False), "|Δu| max"),
            self._field("constraints.y_min", W.Text(opt(k.y_min), continuous_update=False), "y min"),
            self._field("constraints.y_max", W.Text(opt(k.y_max), continuous_update=False), "y max"),
            self._field("constraints.antiwindup", W.Dropdown(options=["none", *ANTIWINDUP[1:]],
                                                             value=k.antiwindup or "none"), "anti-windup"),
            self._field("constraints.Tt", W.Text(opt(k.Tt), continuous_update=False), "BC Tt"),
            self._field("constraints.mapping", W.IntText(k.mapping or 0), "mapping N (0: off)"),
        ])
        c = s.controller
        controller = W.VBox([
            self._field("controller.family", W.Dropdown(options=list(FAMILIES), value=c.family), "family"),
            self._field("controller.tuning", W.Dropdown(options=list(TUNINGS[c.family]), value=c.tuning), "tuning"),
            self._field("controller.T0", W.FloatText(c.T0), "T0"),
            self._field("controller.kc", W.FloatText(c.kc), "kc"),
            self._field("controller.Ti", W.FloatText(c.Ti), "Ti"),
            self._field("controller.Td", W.FloatText(c.Td), "Td"),
            self._field("controller.alpha", W.FloatText(c.alpha), "α"),
            self._field("controller.N", W.IntText(c.N), "N"),
            self._field("controller.Nu", W.IntText(c.Nu), "Nu"),
            self._field("controller.lam", W.FloatText(c.lam), "λ"),
            self._field("controller.F", W.Text(format_block(c.F), continuous_update=False), "F(z)"),
            self._field("controller.C", W.Text(format_block(c.C), continuous_update=False), "C(z)"),
            self._field("controller.Fr", W.Text(format_block(c.Fr), continuous_update=False), "Fr(z)"),
        ])
        a = s.analysis
        analysis = W.VBox([
            self._field("analysis.robustness", W.Checkbox(a.robustness, indent=False), "robustness"),
            self._field("analysis.gain_error", W.FloatText(a.gain_error), "gain error %"),
            self._field("analysis.tau_error", W.FloatText(a.tau_error), "time constant %"),
            self._field("analysis.delay_error", W.FloatText(a.delay_error), "dead time %"),
        ])
        sections = []
        for title, box in zip(("Process", "Simulation", "Constraints", "Controller", "Performance and robustness"),
                              (process, simulation, constraints, controller, analysis)):
            sections += [W.HTML(f"<b>{title}</b>"), box]
        panels = W.VBox(sections)            # every field in view (an accordion would hide four panels of five)
        self.example_box = W.Dropdown(options=["(choose)"] + list(EXAMPLES), value="(choose)", description="example")
        self.example_box.observe(self._load_example, names="value")
        self.pin_button = W.Button(description="pin this run", icon="")
        self.pin_button.on_click(lambda _: self.pin())
        self.clear_button = W.Button(description="clear pins", icon="")
        self.clear_button.on_click(lambda _: self.clear_pins())
        self.export_button = W.Button(description="export", icon="")
        self.export_button.on_click(lambda _: self.export())
        self.image = W.Image(format="png", layout=W.Layout(width="860px"))
        self.readouts = W.HTML()
        self.status = W.HTML()
        self.status.add_class("csps-status")
        self.table = W.HTML()
        self.downloads = W.HTML()
        left = W.VBox([self.example_box, panels], layout=W.Layout(width="360px"))
        right = W.VBox([W.HBox([self.pin_button, self.clear_button, self.export_button]), self.status, self.readouts, self.image,
                        self.table, self.downloads])
        self.widget = W.HBox([left, right])
        self.widget.add_class("csps-app")

    # -- editing ---------------------------------------------------------
    def _value_for(self, key: str, value):
        if key in ("constraints.u_min", "constraints.u_max", "constraints.du_max", "constraints.y_min",
                   "constraints.y_max", "constraints.Tt"):
            text = str(value).strip()
            if text == "":
                return None
            try:
                return float(text)
            except ValueError:
                raise FieldError(key, f"needs a number (or nothing), got {text!r}") from None
        if key == "constraints.mapping":
            return None if not value else value
        if key == "constraints.antiwindup":
            return None if value == "none" else value
        if key in ("controller.F", "controller.C", "controller.Fr"):
            try:
                return parse_block(value)
            except ValueError as exc:
                raise FieldError(key, str(exc)) from None
        return value

    def _shown(self, key: str, value):
        """The widget's value for a session value (the inverse of :meth:`_value_for`)."""
        if key in ("controller.F", "controller.C", "controller.Fr") and isinstance(value, tuple):
            return format_block(value)
        if isinstance(self.fields[key], W.Text) and not isinstance(value, str):
            return "" if value is None else repr(float(value))
        if key == "constraints.mapping":
            return value or 0
        if key == "constraints.antiwindup":
            return value or "none"
        return value

    def set(self, key: str, value) -> None:
        """Set one field as the user would (the widget too), then run and redraw.

        Parameters
        ----------
        key : str
            ``"panel.field"``.
        value : object
            The new value, as the session holds it (a float, a string...).
        """
        widget = self.fields[key]
        shown = self._shown(key, value)
        if widget.value == shown:
            self._changed(key, shown)
        else:
            widget.value = shown          # observe() calls _changed

    def _changed(self, key: str, value) -> None:
        if self._muted:
            return
        self.errors[key].value = ""
        try:
            self.session.update({key: self._value_for(key, value)})
        except FieldError as err:
            self._show_error(err)
            return
        if key == "controller.family":
            tunings = list(TUNINGS[value])
            self._muted = True
            self.fields["controller.tuning"].options = tunings
            self.fields["controller.tuning"].value = tunings[0]
            self._muted = False
            self.session.controller.tuning = tunings[0]
        self.refresh()

    def _load_example(self, change) -> None:
        name = change["new"]
        if name not in EXAMPLES:
            return
        self.session = Session.example(name)
        self._muted = True
        try:
            for key, widget in self.fields.items():
                panel, field = key.split(".")
                if key == "controller.tuning":
                    widget.options = list(TUNINGS[self.session.controller.family])
                widget.value = self._shown(key, getattr(getattr(self.session, panel), field))
        finally:
            self._muted = False
        self.refresh()

    def _show_error(self, err: FieldError) -> None:
        key = err.field if err.field in self.errors else None
        if key is None:                                  # a panel-level error: the panel's first field
            panel = err.field.split(".")[0]
            key = next((k for k in self.errors if k.startswith(panel + ".")), "process.plant")
        self.errors[key].value = f'<span style="color:#b00020">{html.escape(err.message)}</span>'
        self.status.value = (f'<span style="color:#b00020">{html.escape(err.field)}: {html.escape(err.message)} '
                             "(the figure shows the last good run)</span>")

    # -- running ---------------------------------------------------------
    def refresh(self) -> None:
        """Run the session (robustness after the figure), redraw; on bad input show the error instead."""
        start = time.perf_counter()
        for err in self.errors.values():
            err.value = ""
        self.status.value = "<span>running…</span>"        # long GPC runs: the page says so at once
        try:
            run = self.session.run(robustness=False)
        except FieldError as err:
            self._show_error(err)
            return
        except Exception as exc:  # noqa: BLE001 - an app never shows a traceback; the last good run stays
            self._show_error(FieldError("controller", f"the run failed: {type(exc).__name__}: {exc}"))
            return
        robust = self.session.analysis.robustness
        self._draw(run, computing=robust)
        first = time.perf_counter() - start
        if robust:
            try:
                self.session.analyse(run)
            except Exception as exc:  # noqa: BLE001
                run.problems.append(("analysis", f"no robustness indices: {type(exc).__name__}: {exc}"))
            self._draw(run, computing=False)
        #: seconds from the change to the first redraw (simulation and J) and to the complete one
        self.timing = {"first": first, "complete": time.perf_counter() - start}

    def _draw(self, run, computing: bool) -> None:
        fig = self._fig = app_figure(self.session, fig=getattr(self, "_fig", None))
        self.image.value = _render(fig, "png")
        d = run.indices()

        def cell(name, value, fmt):
            text = "computing…" if computing and value is None else ("–" if value is None else format(value, fmt))
            return f'<td>{name}</td><td class="csps-{name}">{text}</td>'

        self.readouts.value = (
            "<table><tr>" + cell("J", d["J"], ".4g") + cell("Ms", d["Ms"], ".3g") + cell("DM", d["DM"], ".3g")
            + cell("GM", d["GM"], ".3g") + "</tr></table>"
            "<small>J: eq. 2.75 per sample (the thesis's scale); Ms, DM, GM of the sampled loop with Pn</small>")
        problems = "; ".join(msg for _, msg in run.problems)
        self.status.value = (f'<span style="color:#8a5300">{html.escape(problems)}</span>' if problems
                             else f"<span>{html.escape(run.label)}: ran in {run.seconds * 1e3:.0f} ms</span>")
        rows = "".join(
            f"<tr><td>{html.escape(r['label'])}</td>"
            + "".join(f"<td>{'–' if r[k] is None else format(r[k], '.4g')}</td>" for k in ("J", "Ms", "DM", "GM"))
            + "</tr>" for r in self.session.table())
        self.table.value = ("<table class='csps-table'><tr><th>run</th><th>J</th><th>Ms</th><th>DM</th><th>GM</th>"
                            f"</tr>{rows}</table>")
        self.downloads.value = ""                       # stale: the export button makes new links

    def export(self) -> str:
        """Fill the download links: the runs as CSV, the figure as PNG and SVG, the Python script.

        Returns
        -------
        str
            The links' HTML (also shown in the app).
        """
        if self.session.last is None:
            return ""
        fig = self._fig = app_figure(self.session, fig=getattr(self, "_fig", None))
        self.downloads.value = " · ".join([
            _download("runs.csv", self.session.to_csv().encode(), "text/csv"),
            _download("figure.png", _render(fig, "png"), "image/png"),
            _download("figure.svg", _render(fig, "svg"), "image/svg+xml"),
            _download("csps_run.py", self.session.to_python().encode(), "text/x-python"),
        ])
        return self.downloads.value

    def pin(self) -> None:
        """Pin the last run (it stays on the axes and in the table)."""
        if self.session.last is not None:
            self.session.pin()
            self._draw(self.session.last, computing=False)

    def clear_pins(self) -> None:
        """Forget the pinned runs."""
        self.session.pinned.clear()
        if self.session.last is not None:
            self._draw(self.session.last, computing=False)

    def _ipython_display_(self):
        from IPython.display import display

        display(self.widget)
