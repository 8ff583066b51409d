"""The CSPS session (deadtime.csps): runs against direct library calls, scripts that repeat runs exactly,
errors that name their field."""

from __future__ import annotations

import csv
import io
import json
import subprocess
import sys

import numpy as np
import pytest

import deadtime as dt
from deadtime.csps import EXAMPLES, FieldError, Session

BOILER_FR = ((0.0, 1.13, -1.12), (1.0, -0.99))          # eq. 4.7


def boiler(**controller):
    s = Session.example("boiler")
    if controller:
        s.update({"controller": controller})
    return s


# --------------------------------------------------------------------------
# the runs are the library's
# --------------------------------------------------------------------------


def test_case_study_4_2_fig_26_against_direct_library_calls():
    """PID T0 = 4 on the boiler without AW, with ER, with ER + CM N = 6, built by hand and by the session."""
    plant = dt.parse_plant("2*exp(-5*s)/(s*(s+1)*(0.5*s+1)*(0.1*s+1))")
    model = dt.ipdt(2.0, 6.5)
    lim = dt.Limits(u=(-0.05, 0.05), du=(-0.01, 0.01), y=(0.0, 1.1))
    design = dt.pid_from_fsp(model, 4.0)
    s = boiler()
    for aw, mapping in ((None, None), ("ER", None), ("ER", 6)):
        s.constraints.antiwindup, s.constraints.mapping = aw, mapping
        run = s.run()
        kw = {} if aw is None else {"antiwindup": aw, "limits": lim}
        if mapping:
            kw["mapping"] = mapping
        res = dt.simulate(plant, design.controller(0.5, **kw), 250.0, r=dt.step(1.0, at=1.0),
                          q=dt.step(-0.04, at=100.0), limits=lim)
        np.testing.assert_array_equal(run.result.y, res.y)
        J = dt.performance_index(res, t_r=1.0, t_p=100.0, L=6.5, per_sample=True)
        assert run.J == J and run.J_time == pytest.approx(J * 0.5, rel=1e-12)
    # the ranking of Fig. 26 and the values of the constraint-mapping lesson
    js = []
    for aw, mapping in ((None, None), ("ER", None), ("ER", 6)):
        s.constraints.antiwindup, s.constraints.mapping = aw, mapping
        js.append(round(s.run().J, 2))
    assert js == [29.02, 23.02, 20.79]
    assert s.last.result.y.max() <= 1.1 + 1e-9                  # with mapping the output limit holds


def test_margins_and_robustness_index_are_those_of_the_sampled_loop():
    s = boiler()
    s.analysis.gain_error, s.analysis.delay_error = 10.0, 20.0
    run = s.run()
    ctrl = dt.pid_from_fsp(dt.ipdt(2.0, 6.5), 4.0).controller(0.5)
    m = dt.margins(ctrl, dt.ipdt(2.0, 6.5))
    assert (run.margins.Ms, run.margins.DM) == (m.Ms, m.DM)
    np.testing.assert_allclose(run.RI, dt.robustness_index(ctrl, dt.ipdt(2.0, 6.5), run.w))
    assert run.band is not None and run.band.shape == run.w.shape
    # the real boiler lies inside the PID's robustness bound (all three loops of Fig. 28 are stable)
    assert run.indices()["min RI/dP"] > 1


@pytest.mark.parametrize("settings", [
    dict(controller=dict(family="PID", tuning="T0", T0=4.0), constraints=dict(antiwindup="ER", mapping=6)),
    dict(controller=dict(family="PID", tuning="manual", kc=0.3, Ti=10.0, Td=1.0, alpha=0.2),
         constraints=dict(antiwindup="BC", Tt=3.0)),
    dict(controller=dict(family="FSP", tuning="T0", T0=8.0), constraints=dict(antiwindup="ER"),
         simulation=dict(noise_var=0.03, seed=4)),
    dict(controller=dict(family="FSP", tuning="GPC", N=40, Nu=12, lam=15e3)),
    dict(controller=dict(family="FSP", tuning="manual", C=((0.06,), (1.0,)), Fr=BOILER_FR, F=((1.0,), (1.0,)))),
    dict(controller=dict(family="GPC", tuning="GPC", N=30, Nu=3, lam=100.0)),
    dict(controller=dict(family="DTC-GPC", tuning="GPC", N=40, Nu=12, lam=15e3, Fr=BOILER_FR),
         constraints=dict(soft_y=1e3), simulation=dict(noise_var=0.03)),
])
def test_the_script_repeats_the_run_exactly_in_a_fresh_process(settings, tmp_path):
    s = boiler().update(settings)
    run = s.run()
    script = s.to_python()
    assert "import deadtime as dt" in script and "eval(" not in script
    path = tmp_path / "run.py"
    path.write_text(script + "import json\nprint(json.dumps([repr(J), repr(margins.Ms), repr(margins.DM), "
                                                   "repr(float(result.y[-1]))]))\n")
    out = subprocess.run([sys.executable, str(path)], capture_output=True, text=True, timeout=300, check=True)
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got == [repr(run.J), repr(run.margins.Ms), repr(run.margins.DM), repr(float(run.result.y[-1]))]


def test_pid_from_gpc_with_the_governor():
    s = Session().update({"process": dict(plant="2/(s^2+12*s+24)", model="2/(s^2+12*s+24)", Ts=0.02),
                          "simulation": dict(t_end=3.0, r_time=0.1, q_amplitude=0.0),
                          "constraints": dict(enabled=True, u_min=0.0, u_max=14.0, du_max=1.0),
                          "controller": dict(family="PID-GPC", tuning="GPC", N=10, Nu=2, lam=0.0)})
    run = s.run()
    u = run.result.u_applied
    assert u.min() >= -1e-12 and u.max() <= 14 + 1e-12 and np.abs(np.diff(u)).max() <= 1 + 1e-12
    gpc = dt.GPC(dt.c2d(dt.DelayedTF([2.0], [1, 12, 24]), 0.02), 10, 2, 0.0,
                 limits=dt.Limits(u=(0.0, 14.0), du=(-1.0, 1.0)))
    res = dt.simulate(dt.DelayedTF([2.0], [1, 12, 24]), gpc, 3.0, r=dt.step(1.0, at=0.1),
                      limits=dt.Limits(u=(0.0, 14.0), du=(-1.0, 1.0)))
    np.testing.assert_allclose(u, res.u_applied, atol=1e-7)      # the governor is the constrained GPC (ch. 5)


# --------------------------------------------------------------------------
# bad input names its field; the last good run stays
# --------------------------------------------------------------------------


@pytest.mark.parametrize("settings, field", [
    ({"process.plant": "1/(s+1"}, "process.plant"),
    ({"process.plant": "s^2/(s+1)"}, "process.plant"),
    ({"process.model": ""}, "process.model"),
    ({"process.Ts": 0}, "process.Ts"),
    ({"process.Ts": "fast"}, "process.Ts"),
    ({"simulation.t_end": -5}, "simulation.t_end"),
    ({"simulation.noise_var": -0.1}, "simulation.noise_var"),
    ({"simulation.r_time": 900.0}, "simulation.r_time"),
    ({"controller.T0": -1.0}, "controller.T0"),
    ({"controller.T0": float("nan")}, "controller.T0"),
    ({"controller.family": "LQG"}, "controller.family"),
    ({"controller.family": "GPC", "controller.tuning": "T0"}, "controller.tuning"),
    ({"controller.family": "GPC", "controller.tuning": "GPC", "controller.Nu": 50, "controller.N": 10},
     "controller.Nu"),
    ({"controller.family": "DTC-GPC", "controller.tuning": "GPC", "controller.Fr": "1/(z-1)"}, "controller.Fr"),
    ({"controller.family": "FSP", "constraints.antiwindup": "BC"}, "constraints.antiwindup"),
    ({"constraints.mapping": 6, "constraints.y_min": None, "constraints.y_max": None}, "constraints.mapping"),
    ({"constraints.u_min": 1.0, "constraints.u_max": 0.0}, "constraints.u_max"),
    ({"constraints.antiwindup": "XX"}, "constraints.antiwindup"),
    ({"controller.family": "PID-GPC", "controller.tuning": "GPC"}, "constraints.y_max"),  # the CSG: u, du only
    ({"controller.family": "PID-GPC", "controller.tuning": "GPC", "constraints.y_min": None,
      "constraints.y_max": None}, "process.model"),                                     # dead time: no PID-GPC
    ({"nothing.here": 1}, "nothing.here"),
])
def test_bad_input_names_its_field_and_keeps_the_last_run(settings, field):
    s = boiler()
    good = s.run()
    with pytest.raises(FieldError) as info:
        s.update(settings).run()
    assert info.value.field == field, info.value
    assert len(info.value.message) > 10 and "Traceback" not in info.value.message
    assert s.last is good


def test_an_unstable_loop_and_an_infeasible_qp_are_reported_not_raised():
    s = boiler(family="PID", tuning="manual", kc=5.0, Ti=2.0, Td=0.0, alpha=0.1)
    s.constraints.enabled = False
    run = s.run()
    assert any("unstable" in msg for _, msg in run.problems) and run.result.diverged_at is not None
    s = boiler(family="GPC", tuning="GPC", N=40, Nu=5, lam=100.0)
    s.update({"simulation.noise_var": 0.03, "constraints.y_max": 0.9})
    run = s.run()
    assert any("retune" in msg for _, msg in run.problems)
    assert "retune" in run.summary()


# --------------------------------------------------------------------------
# compare and export
# --------------------------------------------------------------------------


def test_pin_compare_and_export(tmp_path):
    s = boiler()
    s.pin("no AW")
    s.constraints.antiwindup = "ER"
    s.run()
    rows = s.table()
    assert [r["label"] for r in rows] == ["no AW", "PID T0 = 4, ER"]
    assert rows[0]["J"] > rows[1]["J"]
    text = s.to_csv(tmp_path / "runs.csv")
    table = list(csv.reader(io.StringIO(text)))
    assert table[0] == ["t", "r", "y [no AW]", "u [no AW]", "y [PID T0 = 4, ER]", "u [PID T0 = 4, ER]"]
    assert len(table) == 1 + len(s.last.result.t)
    assert float(table[-1][4]) == s.last.result.y[-1]
    fig = s.figure()
    assert len(fig.axes[0].lines) >= 2
    fig.savefig(tmp_path / "runs.svg")
    assert (tmp_path / "runs.svg").read_text().startswith("<?xml")


def test_every_example_runs():
    for name in EXAMPLES:
        run = Session.example(name).run()
        assert np.isfinite(run.J) and not run.problems, (name, run.problems)
    with pytest.raises(ValueError, match="boiler"):
        Session.example("steam engine")


# --------------------------------------------------------------------------
# the app (without a browser; tests/test_csps_browser.py drives it in Chromium)
# --------------------------------------------------------------------------


def test_the_app_edits_its_session_and_shows_errors_under_their_fields():
    import base64

    import matplotlib

    matplotlib.use("Agg")
    from deadtime.csps_app import CSPSApp, format_block, parse_block

    assert parse_block(format_block(BOILER_FR)) == BOILER_FR
    for bad in ("1, x / 1", "1 / 2 / 3", "/ 1", "nan / 1"):
        with pytest.raises(ValueError):
            parse_block(bad)
    app = CSPSApp.example("boiler")
    assert app.fields["controller.T0"].value == 4.0
    app.set("controller.T0", 6.0)
    assert app.session.last.J == Session.example("boiler").update({"controller.T0": 6.0}).run().J
    assert f">{app.session.last.J:.4g}<" in app.readouts.value
    good = app.session.last
    app.set("process.Ts", -1.0)
    assert "must be &gt; 0" in app.errors["process.Ts"].value and app.session.last is good
    assert "last good run" in app.status.value
    app.set("process.Ts", 0.5)
    assert app.errors["process.Ts"].value == "" and app.session.last is not good
    app.set("constraints.u_max", "lots")
    assert "needs a number" in app.errors["constraints.u_max"].value
    app.set("constraints.u_max", "0.05")
    app.set("controller.family", "GPC")                      # the tunings follow the family
    assert list(app.fields["controller.tuning"].options) == ["GPC"] and app.session.controller.tuning == "GPC"
    app.set("constraints.antiwindup", "ER")
    assert app.session.constraints.antiwindup == "ER"
    app.pin()
    app.set("controller.lam", 10.0)
    assert app.table.value.count("<tr>") == 3                  # header, the pinned run, the last one
    links = app.export()
    for name in ("runs.csv", "figure.png", "figure.svg", "csps_run.py"):
        assert f'download="{name}"' in links
    script = links.split('download="csps_run.py" href="data:text/x-python;base64,')[1].split('"')[0]
    assert base64.b64decode(script).decode() == app.session.to_python()
    app.example_box.value = "shower"                          # loading an example sets every field
    assert app.fields["process.plant"].value == "18.7*exp(-8*s)/(13.7*s+1)"
    assert app.session.last.settings["process"]["Ts"] == 1.0
    assert app.timing["first"] <= app.timing["complete"]


def test_the_app_never_shows_a_traceback(monkeypatch):
    import matplotlib

    matplotlib.use("Agg")
    from deadtime.csps_app import CSPSApp

    app = CSPSApp.example("first-order")
    good = app.session.last

    def broken(*args, **kwargs):
        raise RuntimeError("solver exploded")

    monkeypatch.setattr(app.session, "run", broken)
    app.set("controller.T0", 2.0)
    assert "the run failed: RuntimeError: solver exploded" in app.status.value
    assert app.session.last is good and "Traceback" not in app.status.value
