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


def _J_window(t, e, Ts, a1, b1, a2):
    """Eq. 2.75 on the per-sample scale, |e| linear between samples, windows [a1, b1] and [a2, end]."""
    def part(a, b):
        tt = np.union1d(t[(t > a) & (t < b)], [a, b])
        ee = np.interp(tt, t, e)
        return np.sum(0.5 * (ee[1:] + ee[:-1]) * np.diff(tt)) / Ts
    return 0.5 * (part(a1, b1) + part(a2, t[-1]))


def test_fig_26_offset_is_the_same_for_the_three_runs_and_lies_before_they_part():
    """Printed J (32.65, 26.65, 24.42) minus the course's: the same 3.63 for all three, from the early window.

    The three runs apply the same saturated control (ramp of 0.01 per sample to 0.05) until 11 min; until
    16.5 min their output is the closed-form response of eq. 4.2 to it, so a first window of eq. 2.75 that
    starts earlier than t_r + L_n = 7.5 min adds the same amount to all three J. Starting it at 3.86 min
    reproduces the printed values to their rounding (0.005); t_r, t_r + L_n/2 and t_r + 5 do not.
    """
    printed = np.array([32.65, 26.65, 24.42])
    s = boiler()
    s.analysis.robustness = False
    runs = []
    for aw, mapping in ((None, None), ("ER", None), ("ER", 6)):
        s.constraints.antiwindup, s.constraints.mapping = aw, mapping
        runs.append(s.run())
    diff = printed - np.array([r.J for r in runs])
    assert np.ptp(diff) < 0.005 and np.mean(diff) == pytest.approx(3.631, abs=0.002)
    t = runs[0].result.t
    early = t < 16.5
    # the closed-form step response of 2/(s(s+1)(0.5s+1)(0.1s+1)) and the five rate-limited steps
    def h(x):
        x = np.maximum(x, 0.0)
        return 2 * x - 3.2 + 40 / 9 * np.exp(-x) - 1.25 * np.exp(-2 * x) + np.exp(-10 * x) / 180
    y_cf = sum(0.01 * h(t[early] - 5.0 - tj) for tj in (1.0, 1.5, 2.0, 2.5, 3.0))
    for r in runs:
        np.testing.assert_allclose(r.result.y[early], y_cf, atol=1e-12)
    e_cf = 1.0 - y_cf
    # what each earlier start adds, from the closed form (trapezoids at Ts = 0.5 min): error 1 before 6 min
    def added(a):
        tt = np.union1d(t[early][(t[early] > a) & (t[early] < 7.5)], [a, 7.5])
        ee = np.interp(tt, t[early], e_cf)
        return 0.5 * np.sum(0.5 * (ee[1:] + ee[:-1]) * np.diff(tt)) / 0.5
    assert added(1.0) == pytest.approx(6.496, abs=1e-3)            # from t_r
    assert added(4.25) == pytest.approx(3.246, abs=1e-3)           # from t_r + L_n/2
    assert added(6.0) == pytest.approx(1.496, abs=1e-3)            # from t_r + 5 (the plant's dead time)
    a_fit = 6.0 - (np.mean(diff) - added(6.0))
    assert a_fit == pytest.approx(3.865, abs=0.01)
    for r, p in zip(runs, printed):
        e = np.abs(r.result.r - r.result.y)
        assert _J_window(t, e, 0.5, 7.5, 100.0, 113.0) == pytest.approx(r.J, abs=1e-9)
        assert _J_window(t, e, 0.5, a_fit, 100.0, 113.0) == pytest.approx(p, abs=0.005)


def test_fig_27_ia_runs_with_a_warning_and_the_closest_reading_is_a_standard_deviation():
    """FSP T0 = 8 min on the boiler: IA on its pure-gain primary controller runs (reported as a problem).

    The reading kept on the chapter page: noise standard deviation 0.03 (variance 0.0009), mean over the
    seeds 1-3: FSP without AW 27.2 (printed 35.1), DTC-GPC 55.1 (printed 52.7), each to 0.1 (they are
    seeded, so the tolerance only absorbs floating-point differences between machines); with the printed
    variance taken literally the DTC-GPC's J is about three times the printed one.
    """
    def mean_J(settings, var):
        js = []
        for seed in (1, 2, 3):
            s = boiler().update(settings).update({"simulation": dict(noise_var=var, seed=seed),
                                                  "analysis": dict(robustness=False)})
            run = s.run()
            js.append(run.J)
        return float(np.mean(js)), run
    fsp = dict(controller=dict(family="FSP", tuning="T0", T0=8.0))
    gpc = dict(controller=dict(family="DTC-GPC", tuning="GPC", N=40, Nu=12, lam=15e3, Fr=BOILER_FR),
               constraints=dict(soft_y=1e3))
    j_noaw, _ = mean_J(fsp, 0.03 ** 2)
    j_gpc, _ = mean_J(gpc, 0.03 ** 2)
    assert j_noaw == pytest.approx(27.2, abs=0.1)
    assert j_gpc == pytest.approx(55.1, abs=0.1)
    j_ia, run = mean_J(dict(fsp, constraints=dict(antiwindup="IA")), 0.03 ** 2)
    assert j_ia > 5 * j_noaw
    assert [f for f, _ in run.problems] == ["constraints.antiwindup"] and "lost for good" in run.problems[0][1]
    assert "lost for good" in run.summary()
    j_gpc_var, _ = mean_J(gpc, 0.03)
    assert j_gpc_var == pytest.approx(156.4, abs=0.5)
    # the noise-free FSP + IA settles at r - y = (control clipped so far)/K: nothing makes the loss up
    s = boiler().update(dict(fsp, constraints=dict(antiwindup="IA"), analysis=dict(robustness=False)))
    run = s.run()
    res = run.result
    K = run.objects["controller"].C[0][0]
    lost = np.cumsum(res.u_unconstrained - res.u_applied)
    for k in (199, len(res.t) - 1):                               # before the load step, and at the end
        assert res.r[k] - res.y[k] == pytest.approx(lost[k] / K, abs=1e-3)
    assert res.y[199] == pytest.approx(0.165, abs=0.001)


def test_eqs_4_5_and_4_6_are_rounded_forms_of_the_T0_rules():
    """Eq. 4.5's F(0) = 1.125 and eq. 4.6's C = 0.06, F_r(0) = 0.937 come from rounding the T0 rules (T0 in min)."""
    model = dt.ipdt(2.0, 6.5)
    pid = dt.pid_from_fsp(model, 4.0)                      # what Session.example("boiler") builds
    assert "dt.pid_from_fsp(model, 4.0)" in boiler().to_python()
    assert (pid.Tr, pid.Ti) == (4.0, pytest.approx(14.5))  # F = (1 + 4 s)/(1 + 14.5 s), eq. 2.11 with T_r = T0
    assert abs(pid.reference_filter(1e-9j)) == pytest.approx(1.0)
    assert pid.Tr / pid.Ti == pytest.approx(0.276, abs=5e-4) and 1 / pid.Ti == pytest.approx(0.069, abs=5e-4)
    assert 0.27 * 0.25 / 0.06 == pytest.approx(1.125)      # eq. 4.5 read literally
    fsp = dt.fsp_tuning(model, 8.0)                         # T0 = 8 min
    assert fsp.K == pytest.approx(1 / 16) and (fsp.beta, fsp.Tf) == (pytest.approx(22.5, abs=1e-6), 8.0)
    assert fsp.beta / fsp.Tf == pytest.approx(2.81, abs=0.005)          # the printed 2.81
    assert dt.fsp_tuning(model, 8.0 / 60).K == pytest.approx(3.75)     # "8 s" would give this gain
    assert 2.81 * 0.04 / 0.12 == pytest.approx(0.937, abs=5e-4)        # eq. 4.6 read literally
    C = fsp.controller(0.5).C[0][0]
    assert C == pytest.approx((1 - np.exp(-0.5 / 8.0)) / (2.0 * 0.5), rel=1e-12)
    assert C == pytest.approx(0.0606, abs=5e-5)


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
