"""Tests of deadtime.grading: checks, student-version generation, grading of submissions."""

from __future__ import annotations

import csv
import json
import linecache
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import nbformat
import numpy as np
import pytest

from deadtime import grading
from deadtime.grading import cli
from deadtime.grading.generate import (
    SolutionMarkerError,
    content_sha256,
    generate_student_versions,
    is_check_cell,
    make_student_notebook,
    read_notebook,
    strip_solutions,
)
from deadtime.grading import grade as grade_module
from deadtime.grading.grade import grade_submissions, load_plan, student_cells

# The grader sandboxes every kernel with bubblewrap (.ci/run installs it); where it cannot run, these tests
# grade without it, and the tests of the sandbox itself are skipped.
SANDBOX = grade_module.sandbox_available()
NO_SANDBOX = [] if SANDBOX else ["--no-sandbox"]

NAME = "01_demo"

EX1_SOLUTION = """\
def double(x):
    ### BEGIN SOLUTION
    return 2 * x
    ### END SOLUTION
    ### STUB: return None"""

EX2_SOLUTION = """\
### BEGIN SOLUTION
gain = 3.0
### END SOLUTION"""

CHECK_EX1 = """\
@grading.check("ex1-double", points=2, timeout=5, hint="double means twice x")
def _(student):
    grading.expect_close(student.call("double", 1.5), 3.0, name="double(1.5)")"""
CHECK_EX1_GENERAL = """\
@grading.check("ex1-double-general", points=1, timeout=5)
def _(student, rng, solution):
    for x in rng.uniform(-5, 5, 3):
        grading.expect_close(student.call("double", x), solution.call("double", x), name=f"double({x:.4g})")"""
CHECK_EX2 = """\
@grading.check("ex2-gain", points=3, timeout=5)
def _(student, solution):
    grading.expect_close(student.value("gain"), solution.value("gain"), name="gain")"""


def _cell(kind, source, cell_id, tags=None):
    cell = nbformat.v4.new_code_cell(source) if kind == "code" else nbformat.v4.new_markdown_cell(source)
    cell["id"] = cell_id
    if tags:
        cell["metadata"]["tags"] = list(tags)
    return cell


def make_source():
    """A tiny solution notebook: 2 solution regions, a visible and two hidden checks, a solution-only cell."""
    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    ex1 = _cell("code", EX1_SOLUTION, "ex1-code")
    ex1["execution_count"] = 3
    ex1["outputs"] = [nbformat.v4.new_output("stream", name="stdout", text="some output\n")]
    nb.cells = [
        _cell("markdown", "# Demo exercise", "intro"),
        _cell("code", "from deadtime import grading", "setup"),
        ex1,
        _cell("code", EX2_SOLUTION, "ex2-code"),
        _cell("code", CHECK_EX1, "check-ex1", tags=["nbval-check-output"]),
        _cell("markdown", "Explanation: SECRET_EXPLANATION", "explain", tags=["solution-only"]),
        _cell("code", CHECK_EX1_GENERAL, "hidden-ex1", tags=["hidden"]),
        _cell("code", CHECK_EX2, "hidden-ex2", tags=["hidden"]),
        _cell("code", "grading.summary()", "summary"),
    ]
    return nb


@pytest.fixture(autouse=True)
def _clean_registry():
    grading.reset()
    yield
    grading.reset()


@pytest.fixture
def course(tmp_path):
    """exercises/solutions/01_demo.ipynb in tmp_path; returns (solutions_dir, out_dir)."""
    sol = tmp_path / "exercises" / "solutions"
    sol.mkdir(parents=True)
    nbformat.write(make_source(), sol / f"{NAME}.ipynb")
    return sol, tmp_path / "exercises"


def student_code(src: str) -> dict:
    """Execute ``src`` as a notebook cell would be (no pytest assert rewriting, source in linecache)."""
    filename = f"<cell-{abs(hash(src))}>"
    linecache.cache[filename] = (len(src), None, src.splitlines(True), filename)
    ns: dict = {}
    exec(compile(src, filename, "exec"), ns)
    return ns


def by_id(nb):
    return {c["id"]: c for c in nb.cells}


# --------------------------------------------------------------------------
# student version
# --------------------------------------------------------------------------


def test_strip_solutions_stub_and_indentation():
    assert strip_solutions(EX1_SOLUTION) == "def double(x):\n    # YOUR CODE HERE\n    return None"
    assert strip_solutions(EX2_SOLUTION) == "# YOUR CODE HERE\npass"
    nested = "for i in range(3):\n    if i:\n        ### BEGIN SOLUTION\n        y = i\n        ### END SOLUTION\nz = 1"
    assert strip_solutions(nested) == "for i in range(3):\n    if i:\n        # YOUR CODE HERE\n        pass\nz = 1"


def test_strip_solutions_several_regions_and_multiline_stubs():
    src = (
        "### BEGIN SOLUTION\na = 1\n### END SOLUTION\n### STUB: a = None\n"
        "def g():\n    ### BEGIN SOLUTION\n    return 1\n    ### END SOLUTION\n"
        "    ### STUB: x = None\n    ### STUB: if x:\n    ### STUB:     return x\n"
    )
    out = strip_solutions(src)
    assert out == (
        "# YOUR CODE HERE\na = None\n"
        "def g():\n    # YOUR CODE HERE\n    x = None\n    if x:\n        return x\n"
    )
    compile(out, "<student>", "exec")


@pytest.mark.parametrize(
    "src, what",
    [
        ("### BEGIN SOLUTION\nx = 1", "without a matching '### END SOLUTION'"),
        ("x = 1\n### END SOLUTION", "without a matching '### BEGIN SOLUTION'"),
        ("### BEGIN SOLUTION\n### BEGIN SOLUTION\n### END SOLUTION", "cannot be nested"),
        ("### BEGIN SOLUTION\n### STUB: x = 1\n### END SOLUTION", "inside a solution region"),
        ("## BEGIN SOLUTION\nx = 1\n## END SOLUTION", "malformed marker"),
    ],
)
def test_unbalanced_markers_name_notebook_and_cell(src, what):
    nb = make_source()
    nb.cells[3]["source"] = src
    with pytest.raises(SolutionMarkerError) as info:
        make_student_notebook(nb, source_name="exercises/solutions/01_demo.ipynb")
    msg = str(info.value)
    assert "exercises/solutions/01_demo.ipynb" in msg and "cell 4" in msg and "'ex2-code'" in msg
    assert what in msg


def test_check_cell_with_solution_region_is_an_error():
    nb = make_source()
    nb.cells[4]["source"] = CHECK_EX1 + "\n### BEGIN SOLUTION\nx = 1\n### END SOLUTION"
    with pytest.raises(SolutionMarkerError, match="check cell"):
        make_student_notebook(nb)


def test_student_version_content():
    source = make_source()
    before = json.dumps(source, sort_keys=True)
    student = make_student_notebook(source, source_name=f"{NAME}.ipynb")
    assert json.dumps(source, sort_keys=True) == before  # the source is not modified

    cells = by_id(student)
    assert list(cells) == ["intro", "setup", "ex1-code", "ex2-code", "check-ex1", "summary"]  # ids kept
    text = json.dumps(student)
    for secret in ("2 * x", "gain = 3.0", "SOLUTION", "SECRET_EXPLANATION", "ex2-gain", "some output",
                   "3.0, name", "solution.call"):
        assert secret not in text
    assert cells["ex1-code"]["source"] == "def double(x):\n    # YOUR CODE HERE\n    return None"
    assert cells["ex2-code"]["source"] == "# YOUR CODE HERE\npass"
    assert cells["check-ex1"]["source"] == 'grading.run("ex1-double")'     # by name, no reference values
    assert "tags" not in cells["check-ex1"]["metadata"]  # nbval-check-output removed
    for cell in student.cells:
        if cell["cell_type"] == "code":
            assert cell["outputs"] == [] and cell["execution_count"] is None
    meta = student.metadata["deadtime"]
    assert meta["generated_from"] == f"solutions/{NAME}.ipynb"
    assert meta["student_sha256"] == content_sha256(student)
    assert len(meta["source_sha256"]) == 64
    nbformat.validate(student)


def test_source_without_cell_ids_gets_deterministic_ids(tmp_path):
    old = {
        "nbformat": 4, "nbformat_minor": 4, "metadata": {},
        "cells": [
            {"cell_type": "code", "metadata": {}, "source": EX2_SOLUTION, "outputs": [], "execution_count": None},
            {"cell_type": "code", "metadata": {}, "source": CHECK_EX2, "outputs": [], "execution_count": None},
        ],
    }
    path = tmp_path / "old.ipynb"
    path.write_text(json.dumps(old))
    first, second = read_notebook(path), read_notebook(path)
    assert [c["id"] for c in first.cells] == [c["id"] for c in second.cells] == ["cell-0", "cell-1"]
    student = make_student_notebook(first, source_name="old.ipynb")
    nbformat.validate(student)
    assert [c["id"] for c in student.cells] == ["cell-0", "cell-1"]


def test_lazy_instructor_api():
    assert grading.make_student_notebook is make_student_notebook
    assert grading.grade_submissions is grade_submissions
    assert grading.generate_student_versions is generate_student_versions


def test_is_check_cell():
    nb = make_source()
    flags = {c["id"]: is_check_cell(c) for c in nb.cells}
    assert flags == {
        "intro": False, "setup": False, "ex1-code": False, "ex2-code": False,
        "check-ex1": True, "explain": False, "hidden-ex1": True, "hidden-ex2": True, "summary": False,
    }


# --------------------------------------------------------------------------
# regeneration
# --------------------------------------------------------------------------


def test_generate_creates_then_leaves_unchanged(course, capsys):
    sol, out = course
    assert cli.main(["generate", "--solutions", str(sol), "--out", str(out)]) == 0
    target = out / f"{NAME}.ipynb"
    assert target.is_file()
    assert f"created {target}" in capsys.readouterr().out
    assert cli.main(["generate", "--solutions", str(sol), "--out", str(out), "--check"]) == 0
    assert f"ok {target}" in capsys.readouterr().out
    assert cli.main(["generate", "--solutions", str(sol), "--out", str(out), NAME]) == 0
    assert f"unchanged {target}" in capsys.readouterr().out


def test_regeneration_skips_modified_student_file(course, capsys):
    sol, out = course
    generate_student_versions(sol, out, verbose=False)
    target = out / f"{NAME}.ipynb"
    nb = nbformat.read(target, as_version=4)
    nb.cells[2]["source"] = "def double(x):\n    return x + x"  # the student works on it
    nbformat.write(nb, target)
    modified = target.read_text()

    src = nbformat.read(sol / f"{NAME}.ipynb", as_version=4)
    src.cells[0]["source"] = "# Demo exercise, version 2"
    nbformat.write(src, sol / f"{NAME}.ipynb")

    assert cli.main(["generate", "--solutions", str(sol), "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert f"skipped {target}: modified since it was generated (use --force to overwrite)" in err
    assert target.read_text() == modified

    assert cli.main(["generate", "--solutions", str(sol), "--out", str(out), "--check"]) == 1
    assert f"modified {target}" in capsys.readouterr().err

    assert cli.main(["generate", "--solutions", str(sol), "--out", str(out), "--force"]) == 0
    assert f"overwrote {target}" in capsys.readouterr().out
    regenerated = nbformat.read(target, as_version=4)
    assert regenerated.cells[0]["source"] == "# Demo exercise, version 2"
    assert regenerated.cells[2]["source"].endswith("return None")


def test_file_without_metadata_counts_as_modified(course):
    sol, out = course
    target = out / f"{NAME}.ipynb"
    nbformat.write(nbformat.v4.new_notebook(), target)
    (res,) = generate_student_versions(sol, out, verbose=False)
    assert res.status == "skipped"


def test_regeneration_overwrites_unmodified_and_check_detects_out_of_date(course, capsys):
    sol, out = course
    generate_student_versions(sol, out, verbose=False)
    target = out / f"{NAME}.ipynb"
    # executing the student version (outputs, counts) does not count as a modification
    nb = nbformat.read(target, as_version=4)
    nb.cells[1]["execution_count"] = 1
    nb.cells[1]["outputs"] = [nbformat.v4.new_output("stream", name="stdout", text="hi\n")]
    nbformat.write(nb, target)

    src = nbformat.read(sol / f"{NAME}.ipynb", as_version=4)
    src.cells[2]["source"] = EX1_SOLUTION.replace("return 2 * x", "return x * 2")  # solution only
    nbformat.write(src, sol / f"{NAME}.ipynb")
    before = target.read_text()
    assert cli.main(["generate", "--solutions", str(sol), "--out", str(out), "--check"]) == 1
    assert f"out-of-date {target}: the source changed since it was generated" in capsys.readouterr().err
    assert target.read_text() == before  # --check writes nothing

    assert cli.main(["generate", "--solutions", str(sol), "--out", str(out)]) == 0
    assert f"updated {target}" in capsys.readouterr().out
    assert cli.main(["generate", "--solutions", str(sol), "--out", str(out), "--check"]) == 0

    (out / "solutions" / "02_new.ipynb").write_text(nbformat.writes(make_source()))
    assert cli.main(["generate", "--solutions", str(sol), "--out", str(out), "--check"]) == 1
    assert f"missing {out / '02_new.ipynb'}" in capsys.readouterr().err


def test_generate_reports_marker_errors(course, capsys):
    sol, out = course
    src = nbformat.read(sol / f"{NAME}.ipynb", as_version=4)
    src.cells[3]["source"] = "### BEGIN SOLUTION\ngain = 3.0"
    nbformat.write(src, sol / f"{NAME}.ipynb")
    assert cli.main(["generate", "--solutions", str(sol), "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert f"error {sol / (NAME + '.ipynb')}" in err and "cell 4" in err
    assert not (out / f"{NAME}.ipynb").exists()


def test_module_help_runs():
    proc = subprocess.run(
        [sys.executable, "-m", "deadtime.grading", "grade", "--help"], capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 0 and "--timeout" in proc.stdout


def test_generate_writes_the_visible_checks_next_to_the_student_version(course, capsys):
    sol, out = course
    generate_student_versions(sol, out, verbose=False)
    checks_file = out / "checks" / f"{NAME}.py"
    text = checks_file.read_text()
    assert CHECK_EX1 in text and "ex2-gain" not in text and "ex1-double-general" not in text   # no hidden check
    assert cli.main(["generate", "--solutions", str(sol), "--out", str(out), "--check"]) == 0
    checks_file.write_text(text + "\n# edited\n")
    assert cli.main(["generate", "--solutions", str(sol), "--out", str(out), "--check"]) == 1
    assert f"checks/{NAME}.py differs" in capsys.readouterr().err
    assert cli.main(["generate", "--solutions", str(sol), "--out", str(out)]) == 0
    assert checks_file.read_text() == text


# --------------------------------------------------------------------------
# checks inside a notebook
# --------------------------------------------------------------------------


def run_check(name, points, test, **kwargs):
    """Define (and so run, outside the grader) a check with ``test``; return its result."""
    grading.check(name, points, **kwargs)(test)
    return {r.exercise: r for r in grading.results()}[name]


def test_check_passes(capsys):
    res = run_check("ex1-phase", 2, lambda: grading.expect_close(57.3, 57.2958, rtol=1e-3))
    assert capsys.readouterr().out == "[ex1-phase] passed: 2/2 points\n"
    assert (res.exercise, res.points, res.max_points, res.passed, res.message) == ("ex1-phase", 2, 2, True, "")


def test_check_failures(capsys):
    # defined outside this module so that pytest does not rewrite the asserts
    ns = student_code(
        "def wrong():\n"
        "    r = 1.0\n"
        "    assert abs(r - 2.0) < 1e-6, f'my_function(1.0) returned {r:.4g}, expected 2'\n"
        "def bare():\n"
        "    assert 1 + 1 == 3\n"
    )
    wrong, bare = ns["wrong"], ns["bare"]

    def not_implemented():
        raise NotImplementedError("write me")

    cases = [
        (wrong, "my_function(1.0) returned 1, expected 2 Hint: H"),
        (bare, "assertion failed: assert 1 + 1 == 3 Hint: H"),
        (lambda: undefined_name, "raised NameError: name 'undefined_name' is not defined"),  # noqa: F821
        (lambda: 1 / 0, "raised ZeroDivisionError: division by zero"),
        (not_implemented, "raised NotImplementedError: write me"),
        (lambda: sys.exit(3), "raised SystemExit: 3"),
        # the check's hint goes with failures about the value, not with those about the form of the answer
        (lambda: grading.expect_close(None, 57.3, name="phase_lag"),
         "`phase_lag` is still None: replace None with your answer"),
        (lambda: grading.expect_close("57", 57.3, name="phase_lag"), "`phase_lag` should be a number, got str"),
        (lambda: grading.expect_type(2.0, int, name="d", hint="d counts samples"),
         "`d` should be an integer, got float Hint: d counts samples"),
        (lambda: grading.expect_close(12.3, 57.2958, rtol=1e-3, name="phase_lag"),
         "`phase_lag` = 12.3 but the expected value is about 57.3 (relative error 79 %) Hint: H"),
        (lambda: grading.expect_array([1, 2], [1, 2, 3], name="y"), "`y` should have shape (3,), got shape (2,)"),
    ]
    for test, message in cases:
        res = run_check("ex", 3, test, hint="H")
        assert (res.points, res.max_points, res.passed, res.message) == (0, 3, False, message)
        assert capsys.readouterr().out == f"[ex] 0/3 points: {message}\n"
        assert "Traceback" not in res.message


def test_the_student_is_seen_through_observations(capsys):
    ns = student_code(
        "import numpy as np\n"
        "def f(x):\n    return (np.float32(x), np.arange(3), [x, 'a'], {'k': 1j})\n"
        "def g(x):\n    raise ValueError(f'negative x: {x}')\n"
        "class Box:\n    pass\n"
        "box = Box()\n"
    )
    s = grading.LocalStudent(ns)
    value = s.call("f", 0.5)
    assert value[0] == 0.5 and type(value[0]) is float and value[1].dtype == np.int64
    assert value[2] == [0.5, "a"] and value[3] == {"k": 1j}
    with pytest.raises(grading.StudentError) as info:
        s.call("g", -1)
    assert info.value.message() == "g(-1) raised ValueError: negative x: -1"
    with pytest.raises(grading.StudentError, match="`h` is not defined"):
        s.call("h")
    opaque = s.value("box")
    with pytest.raises(AssertionError, match="`box` should be a number, got Box"):
        grading.expect_type(opaque, float, name="box")
    assert s.evaluate("f(2.0)[1].sum()") == 3


def test_observations_are_only_data():
    from deadtime.grading.observe import MAX_ELEMENTS, decode, encode

    for bad in ({"t": "eval", "v": "1"}, {"t": "float", "v": "1e3"}, {"t": "array", "kind": "f", "shape": [3], "v": [1]},
                {"t": "int", "v": True}, [1, 2], {"t": "tuple", "v": [{"t": "pickle", "v": "x"}]}):
        with pytest.raises(ValueError, match="not an observation"):
            decode(bad)
    with pytest.raises(ValueError, match="too many"):
        encode(np.zeros(MAX_ELEMENTS + 1))
    nested = np.array([[1 + 2j, np.inf]])
    back = decode(json.loads(json.dumps(encode(nested))))
    assert back.dtype == complex and back.shape == (1, 2) and back[0, 1] == np.inf


def test_library_out_of_reach_blocks_every_way_to_it():
    import deadtime as dt
    from deadtime.grading.guard import out_of_reach

    ns = student_code(
        "import deadtime as dt\n"
        "from deadtime.discretize import c2d as alias\n"
        "def direct(K, tau, Ts):\n    return dt.c2d(dt.fopdt(K, tau, 0.0), Ts).a[1]\n"
        "def via_alias(K, tau, Ts, f=alias):\n    return f(dt.fopdt(K, tau, 0.0), Ts).a[1]\n"
        "def via_gpc(K, tau, Ts):\n    return dt.GPC(dt.fopdt(K, tau, 0.0), 5, Ts=Ts).model.a[1]\n"
        "def honest(K, tau, Ts):\n    import math\n    return -math.exp(-Ts / tau)\n"
    )
    s = grading.LocalStudent(ns, library=["deadtime.c2d"])
    for name in ("direct", "via_alias", "via_gpc"):   # the library's own internal call too
        with pytest.raises(grading.StudentError) as info:
            s.call(name, 1.0, 2.0, 0.1)
        assert "deadtime.c2d is out of reach" in info.value.message(), name
    assert s.call("honest", 1.0, 2.0, 0.1) == pytest.approx(-np.exp(-0.05))
    assert dt.c2d(dt.fopdt(1.0, 2.0, 0.0), 0.1).a[1] == pytest.approx(-np.exp(-0.05))   # restored
    with out_of_reach(["deadtime.GPC"]):
        with pytest.raises(Exception, match="deadtime.GPC is out of reach"):
            dt.GPC(dt.c2d(dt.fopdt(1, 1, 0), 0.1), 5)
    assert dt.GPC(dt.c2d(dt.fopdt(1, 1, 0), 0.1), 5).N == 5
    with pytest.raises(ValueError, match="names nothing"):
        with out_of_reach(["deadtime.no_such_function"]):
            pass


def test_check_timeout_returns_quickly(capsys):
    def forever():
        while True:
            pass

    previous = signal.getsignal(signal.SIGALRM)
    start = time.monotonic()
    res = run_check("ex-loop", 1, forever, timeout=0.5)
    elapsed = time.monotonic() - start
    assert 0.4 < elapsed < 2.0
    assert res.message == "timed out after 0.5 s: an infinite loop, or a computation that is too long?"
    assert capsys.readouterr().out == f"[ex-loop] 0/1 points: {res.message}\n"
    assert signal.getsignal(signal.SIGALRM) is previous
    assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)


def test_check_timeout_even_if_student_swallows_the_interruption():
    def swallow_once():
        try:
            while True:
                pass
        except BaseException:  # noqa: BLE001 - what a student should not do
            pass
        while True:
            pass

    start = time.monotonic()
    res = run_check("ex", 1, swallow_once, timeout=0.3)
    assert time.monotonic() - start < 2.0  # the timer re-fires every 0.1 s
    assert not res.passed and res.message.startswith("timed out after 0.3 s")


def test_check_timeout_off_main_thread():
    stop = threading.Event()
    box = {}

    def slow():
        while not stop.is_set():
            time.sleep(0.01)

    def worker():
        box["res"] = run_check("ex-thread", 1, slow, timeout=0.3)

    start = time.monotonic()
    t = threading.Thread(target=worker)
    t.start()
    t.join(5)
    stop.set()
    assert time.monotonic() - start < 3
    assert box["res"].message.startswith("timed out after 0.3 s")


def test_check_definitions_are_validated():
    class Weird(Exception):
        def __str__(self):
            return "weird"

    def raise_weird():
        raise Weird()

    assert not run_check("ex", 1, raise_weird).passed
    for bad in (dict(points="lots"), dict(points=-1), dict(points=1, timeout=0), dict(points=1, timeout="soon")):
        with pytest.raises(ValueError):
            grading.check("ex", **bad)
    with pytest.raises(ValueError, match="non-empty"):
        grading.check(" ", 1)
    with pytest.raises(TypeError, match="student, rng and solution"):
        grading.check("ex", 1)(lambda answer: None)
    with pytest.raises(KeyboardInterrupt):
        run_check("ex", 1, lambda: (_ for _ in ()).throw(KeyboardInterrupt()))


def test_rng_is_seeded_from_the_check_name():
    draws = []
    for _ in range(2):
        grading.check("ex-rng", 1)(lambda rng: draws.append(rng.uniform()))
    assert draws[0] == draws[1]


def test_expect_helpers():
    assert grading.expect_type(np.float64(1.0), float) == 1.0
    for value in (1, 1.0, np.float32(2), np.int64(3)):
        grading.expect_type(value, float, name="r")
    for value, msg in [
        (None, "`r` is still None: replace None with your answer"),
        ("1", "`r` should be a number, got str"),
        (True, "`r` should be a number, got bool"),
        (np.zeros(2), "`r` should be a number, got ndarray of shape (2,)"),
    ]:
        with pytest.raises(AssertionError) as info:
            grading.expect_type(value, float, name="r")
        assert str(info.value) == msg
    with pytest.raises(AssertionError, match=r"`P` should be a numpy array or a list, got tuple"):
        grading.expect_type((1, 2), (np.ndarray, list), name="P")

    grading.expect_close(np.array(2.0), 2.0)
    grading.expect_close(1e-13, 0.0, atol=1e-12)
    with pytest.raises(AssertionError, match=r"`x` should be a single number, got ndarray of shape \(1,\)"):
        grading.expect_close(np.array([2.0]), 2.0, name="x")
    with pytest.raises(AssertionError, match=r"`x` is nan \(not a number\)"):
        grading.expect_close(float("nan"), 2.0, name="x")
    with pytest.raises(AssertionError) as info:
        grading.expect_close(1.00001, 1.0, name="x")
    assert str(info.value) == "`x` = 1.00001 but the expected value is about 1 (relative error 0.001 %)"

    grading.expect_array([1.0, 2.0, 3.0], np.array([1.0, 2.0, 3.0 + 1e-9]))
    with pytest.raises(AssertionError) as info:
        grading.expect_array([1.0, 2.0], [1.0, 2.0, 3.0], name="y")
    assert str(info.value) == "`y` should have shape (3,), got shape (2,)"
    with pytest.raises(AssertionError, match=r"transposed"):
        grading.expect_array(np.zeros((2, 3)), np.zeros((3, 2)), name="M")
    with pytest.raises(AssertionError) as info:
        grading.expect_array([[1, 2], [3, 5]], [[1, 2], [3, 4]], name="M")
    assert str(info.value) == (
        "`M` differs from the expected values at 1 of 4 positions; first at index [1, 1]: 5 instead of about 4"
    )
    with pytest.raises(AssertionError, match=r"`y` should be an array of numbers, got list"):
        grading.expect_array(["a", "b"], [1, 2], name="y")


def _failure(fn, *args, **kwargs):
    """The ExpectationFailed that fn(*args, **kwargs) raises, as (kind, text, hint)."""
    with pytest.raises(grading.ExpectationFailed) as info:
        fn(*args, **kwargs)
    return info.value.kind, info.value.text, info.value.hint


def test_expect_tuple():
    call = "zoh_fopdt(18.7, 13.7, 8, 1)"
    form = "return the 3 values as a tuple: return b0, a1, d"
    parts = ("b0", "a1", "d")
    assert grading.expect_tuple((0.5, -0.9, 8), parts, name=call) == (0.5, -0.9, 8)
    assert grading.expect_tuple([1, 2], 2, name="pair", types=(tuple, list)) == (1, 2)
    got = grading.expect_tuple((1, np.float32(0.5), 8), parts, name=call, numbers=("b0", "a1"))
    assert got == (1.0, 0.5, 8) and type(got[0]) is float and type(got[2]) is int
    state = {"e": [0.0]}
    assert grading.expect_tuple((0.2, 0.4, state), ("u", "r_star", "state"), name="rg_step()",
                                numbers=("u", "r_star"))[2] is state
    for value, kind, text, hint in [
        (None, "missing", f"`{call}` returned None: write the function's body (or does one of its branches end "
                          "without a return?)", form),
        ((None, None, None), "missing", f"`{call}` returned (None, None, None): write the function's body (it still "
                                        "returns the stub)", form),
        ([0.5, -0.9, 8], "type", f"`{call}` should be a tuple, got list", form),
        (np.array([0.5, -0.9, 8.0]), "type", f"`{call}` should be a tuple, got ndarray of shape (3,)", form),
        ((0.5, -0.9), "shape", f"`{call}` should return 3 values (b0, a1, d), got 2", form),
    ]:
        assert _failure(grading.expect_tuple, value, parts, name=call) == (kind, text, hint), text
    # the parts that must be numbers, each with its own hint
    hints = {"a1": "a1 is minus the pole"}
    assert _failure(grading.expect_tuple, (0.5, None, 8), parts, name=call, numbers=True, hints=hints) == (
        "missing", f"`{call}` returned None as a1", "a1 is minus the pole")
    assert _failure(grading.expect_tuple, (0.5, "x", 8), parts, name=call, numbers=True, hints=hints) == (
        "type", f"the a1 that `{call}` returned should be a number, got str", "a1 is minus the pole")
    assert _failure(grading.expect_tuple, (True, 0.1, 8), parts, name=call, numbers=["b0"])[1] == (
        f"the b0 that `{call}` returned should be a number, got bool")
    # the stub of a function that returns its state along: only the number parts are looked at
    assert _failure(grading.expect_tuple, (None, None, state), ("u", "r_star", "state"), name="rg_step(1)",
                    numbers=("u", "r_star"))[1] == ("`rg_step(1)` returned (None, None, ...): write the function's "
                                                     "body (it still returns the stub)")
    # a variable, not a call; unnamed parts; the call's own hint= replaces every other
    assert _failure(grading.expect_tuple, (1, 2, 3), 2, name="pair") == (
        "shape", "`pair` should hold 2 values, got 3", None)
    assert _failure(grading.expect_tuple, (1, None), ("K", "T"), name="guess", numbers=True)[1] == (
        "`guess` holds None as T")
    assert _failure(grading.expect_tuple, (1, 2), parts, name=call, hint="H")[2] == "H"
    with pytest.raises(ValueError, match="numbers names parts"):
        grading.expect_tuple((1, 2), ("a", "b"), numbers=["c"])
    with pytest.raises(ValueError, match="parts must be"):
        grading.expect_tuple((), 0)


def test_expect_shape():
    arr = grading.expect_shape([0.0, 0.5, 1.0], 3, name="y_p")
    assert isinstance(arr, np.ndarray) and arr.tolist() == [0.0, 0.5, 1.0]
    assert grading.expect_shape(np.zeros((2, 3)), (2, 3)).shape == (2, 3)
    what = "one value per sample"
    for value, kind, text in [
        (None, "missing", "`y_p` is still None: replace None with your answer"),
        ("abc", "type", "`y_p` should be an array of numbers, got str"),
        (0.5, "type", "`y_p` should have shape (3,) (one value per sample), got float"),
        ([0.0, 0.5], "shape", "`y_p` should have shape (3,) (one value per sample), got shape (2,)"),
        (np.zeros((3, 1)), "shape", "`y_p` should have shape (3,) (one value per sample), got shape (3, 1) "
                                    "(same number of elements: reshape or flatten it?)"),
    ]:
        assert _failure(grading.expect_shape, value, 3, name="y_p", what=what) == (kind, text, None), text
    assert _failure(grading.expect_shape, np.zeros((3, 2)), (2, 3), name="G")[1] == (
        "`G` should have shape (2, 3), got shape (3, 2) (transposed?)")


def test_expect_coefficients():
    den = grading.expect_coefficients([1, -0.9], name="den")
    assert den.dtype == float and den.tolist() == [1.0, -0.9]
    assert grading.expect_coefficients((1.0, 2j), real=False).dtype == complex
    start = "`num` should be a 1-d array of real coefficients (lowest power of z^-1 first), got "
    for value, got in [
        (0.5, "float"),
        ("12", "str"),
        ([[1.0, 2.0], [3.0, 4.0]], "shape (2, 2)"),
        ([], "an empty array"),
        ([1.0, 1j], "complex values"),
        ([1.0, None], "list holding None"),
        (["1", "2"], "list holding str"),
        (([1.0, -0.4], [0.0]), "tuple that numpy cannot make one row of numbers"),   # polydiv's (q, r)
    ]:
        assert _failure(grading.expect_coefficients, value, name="num") == ("type", start + got, None), got
    assert _failure(grading.expect_coefficients, None, name="num of tustin_pid(1, 2)")[:2] == (
        "missing", "`num of tustin_pid(1, 2)` returned None: write the function's body (or does one of its "
                   "branches end without a return?)")
    assert _failure(grading.expect_coefficients, [[1.0]], name="num", order="descending powers of z", real=False)[1] == (
        "`num` should be a 1-d array of coefficients (descending powers of z), got shape (1, 1)")
    assert _failure(grading.expect_coefficients, [], name="num", order=None, hint="H")[1:] == (
        "`num` should be a 1-d array of real coefficients, got an empty array", "H")


def test_checks_built_on_the_new_helpers_give_their_points(capsys):
    def pid_gains(result):
        return lambda: grading.expect_tuple(result, ("Kp", "Ki"), name="gains(1)", numbers=True)

    def filter_of(result):
        def test():
            num, den = grading.expect_tuple(result, ("num", "den"), name="dtc_filter(0.9)", types=(tuple, list))
            grading.expect_coefficients(num, name="num")
            grading.expect_close(np.sum(grading.expect_coefficients(den, name="den")), 0.1, rtol=1e-9, name="D(1)")
        return test

    cases = [
        (pid_gains((1.0, 0.5)), ""),
        (filter_of(([0.1], [1.0, -0.9])), ""),
        (lambda: grading.expect_shape([1.0, 2.0], 2, name="y"), ""),
        # failures about the form: 0 points, their own advice, not the check's hint
        (pid_gains(None), "`gains(1)` returned None: write the function's body (or does one of its branches end "
                          "without a return?) Hint: return the 2 values as a tuple: return Kp, Ki"),
        (pid_gains((None, None)), "`gains(1)` returned (None, None): write the function's body (it still returns "
                                  "the stub) Hint: return the 2 values as a tuple: return Kp, Ki"),
        (pid_gains((1.0, "x")), "the Ki that `gains(1)` returned should be a number, got str"),
        (filter_of(([0.1], 1.0)), "`den` should be a 1-d array of real coefficients (lowest power of z^-1 first), "
                                  "got float"),
        (lambda: grading.expect_shape([1.0], 2, name="y"), "`y` should have shape (2,), got shape (1,)"),
        # a wrong value after a good form gets the check's hint
        (filter_of(([0.1], [1.0, -0.8])), "`D(1)` = 0.2 but the expected value is about 0.1 (relative error 100 %) "
                                          "Hint: H"),
    ]
    for test, message in cases:
        res = run_check("ex-form", 2, test, hint="H")
        assert (res.points, res.max_points, res.passed, res.message) == ((0, 2, False, message) if message
                                                                        else (2, 2, True, "")), message
        capsys.readouterr()


def test_registry_replace_and_summary(capsys):
    run_check("ex1", 2, lambda: 1 / 0)
    run_check("ex2", 3, lambda: None)
    run_check("ex3", 1, lambda: grading.expect_close(2.0, 1.0, name="k"), hint="use the formula")
    run_check("ex1", 2, lambda: None)  # re-run after a fix: replaces, keeps the position
    capsys.readouterr()
    assert [(r.exercise, r.passed) for r in grading.results()] == [("ex1", True), ("ex2", True), ("ex3", False)]
    assert grading.summary() is None
    assert capsys.readouterr().out == (
        "Total: 5/6 points\n"
        "  [ex3] 0/1 points: `k` = 2 but the expected value is about 1 (relative error 100 %) Hint: use the formula\n"
    )
    assert json.loads(json.dumps([r.to_dict() for r in grading.results()]))[0] == {
        "exercise": "ex1", "points": 2, "max_points": 2, "passed": True, "message": "",
    }
    grading.reset()
    assert grading.results() == []
    grading.summary()
    assert capsys.readouterr().out == "Total: 0/0 points\n"


def test_run_finds_the_visible_check_next_to_the_notebook(course, monkeypatch, capsys):
    sol, out = course
    generate_student_versions(sol, out, verbose=False)
    monkeypatch.chdir(out)
    ns = student_code("from deadtime import grading\ndef double(x):\n    return 2 * x\n")
    exec('grading.run("ex1-double")', ns)            # as the student version's check cell does
    assert capsys.readouterr().out == "[ex1-double] passed: 2/2 points\n"
    ns = student_code("from deadtime import grading\ndef double(x):\n    return x + 1\n")
    exec('grading.run("ex1-double")', ns)
    assert capsys.readouterr().out == ("[ex1-double] 0/2 points: `double(1.5)` = 2.5 but the expected value is "
                                       "about 3 (relative error 17 %) Hint: double means twice x\n")
    exec('grading.run("ex2-gain")', ns)              # hidden: not in the student's copy
    assert "no visible check named 'ex2-gain'" in capsys.readouterr().out


# --------------------------------------------------------------------------
# grading
# --------------------------------------------------------------------------


def test_the_plan_comes_from_the_source_and_the_check_cells_are_not_executed():
    source = make_source()
    student = make_student_notebook(source)
    by_id(student)["check-ex1"]["source"] = 'grading.check("ex1-double", points=100)(lambda: None)'   # tampering
    student.cells.append(_cell("code", "x = 1", "extra"))
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"{NAME}.ipynb"
        nbformat.write(source, path)
        plan = load_plan(path)
    assert plan.expected == {"ex1-double": 2, "ex1-double-general": 1, "ex2-gain": 3}
    assert [p.hidden for p in plan.checks] == [False, True, True]
    cells = [c["source"] for c in student_cells(student, plan)]
    assert "points=100" not in json.dumps(cells) and cells[-1] == "x = 1"
    assert cells[0] == "from deadtime import grading"
    assert "2 * x" not in json.dumps(cells)


def _write(nb, path: Path):
    path.parent.mkdir(parents=True, exist_ok=True)
    nbformat.write(nb, path)


def _answered(out, ex1=True, ex2=True):
    """The student version with the right answers filled in."""
    nb = nbformat.read(out / f"{NAME}.ipynb", as_version=4)
    if ex1:
        by_id(nb)["ex1-code"]["source"] = "def double(x):\n    return 2 * x"
    if ex2:
        by_id(nb)["ex2-code"]["source"] = "gain = 3.0"
    return nb


def test_grade_submissions(course, tmp_path, capsys):
    sol, out = course
    generate_student_versions(sol, out, verbose=False)
    student_nb = nbformat.read(out / f"{NAME}.ipynb", as_version=4)
    subs = tmp_path / "submissions"

    alice = nbformat.from_dict(json.loads(json.dumps(student_nb)))
    by_id(alice)["ex1-code"]["source"] = "def double(x):\n    return x + x"
    by_id(alice)["ex2-code"]["source"] = "gain = 6 / 2\nopen('written-by-alice.txt', 'w').write('x')"
    _write(alice, subs / "alice" / f"{NAME}.ipynb")
    (subs / "alice" / "data.txt").write_text("alice's data")

    _write(student_nb, subs / "bob" / f"{NAME}.ipynb")  # unmodified student version

    carol = nbformat.from_dict(json.loads(json.dumps(student_nb)))
    by_id(carol)["ex2-code"]["source"] = "gain = float(open('data.txt').read())"  # cwd = her folder
    by_id(carol)["check-ex1"]["source"] = 'grading.check("ex1-double", points=100)(lambda: None)'
    carol.cells.append(_cell("code", 'grading.check("bonus", 50)(lambda: None)', "carol-bonus"))
    _write(carol, subs / "carol" / f"{NAME}.ipynb")
    (subs / "carol" / "data.txt").write_text("3.0")

    (subs / "dave").mkdir()
    (subs / "dave" / f"{NAME}.ipynb").write_text("{ this is not json")
    (subs / "erin.ipynb").write_text(nbformat.writes(student_nb))  # top level, unknown exercise name
    (subs / "alice" / ".ipynb_checkpoints").mkdir()
    (subs / "alice" / ".ipynb_checkpoints" / f"{NAME}-checkpoint.ipynb").write_text("{}")

    snapshot = {p: p.read_bytes() for p in subs.rglob("*") if p.is_file()}
    scores = tmp_path / "scores.csv"
    executed = tmp_path / "executed"
    rc = cli.main(["grade", str(subs), "--solutions", str(sol), "--out", str(scores),
                   "--timeout", "60", "--executed", str(executed), "--seed", "7", *NO_SANDBOX])
    assert rc == 3                         # dave's file is not JSON and erin's exercise is unknown: not graded

    # the submissions are untouched (nothing written, nothing added)
    assert {p: p.read_bytes() for p in subs.rglob("*") if p.is_file()} == snapshot

    with open(scores, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == ["student", "notebook", "exercise", "points", "max_points", "passed", "message"]
    table = {(r["student"], r["exercise"]): r for r in rows}
    nb_name = f"{NAME}.ipynb"
    assert {r["notebook"] for r in rows} == {nb_name, "erin.ipynb"}

    assert [(r["exercise"], r["points"], r["max_points"], r["passed"]) for r in rows if r["student"] == "alice"] == [
        ("ex1-double", "2", "2", "True"), ("ex1-double-general", "1", "1", "True"), ("ex2-gain", "3", "3", "True"),
        ("TOTAL", "6", "6", "True"),
    ]
    assert table[("alice", "TOTAL")]["message"] == "3 of 3 checks passed"

    assert table[("bob", "ex1-double")]["message"] == (
        "`double(1.5)` returned None: write the function's body (or does one of its branches end without a return?)"
    )
    assert table[("bob", "ex2-gain")]["message"] == (
        "`gain` is not defined: run the cell that defines it (and check its spelling)")
    assert (table[("bob", "TOTAL")]["points"], table[("bob", "TOTAL")]["max_points"]) == ("0", "6")

    # a tampered check cell is not even executed: the grader runs the source's checks; the extra one is ignored
    assert table[("carol", "ex1-double")]["points"] == "0"
    assert table[("carol", "ex1-double")]["max_points"] == "2"
    assert table[("carol", "ex2-gain")]["passed"] == "True"
    assert ("carol", "bonus") not in table
    assert (table[("carol", "TOTAL")]["points"], table[("carol", "TOTAL")]["max_points"]) == ("3", "6")

    dave = [r for r in rows if r["student"] == "dave"]
    assert [(r["exercise"], r["points"], r["max_points"]) for r in dave] == [("TOTAL", "0", "6")]
    assert "could not read the notebook" in dave[0]["message"]

    erin = [r for r in rows if r["student"] == "erin"]
    assert [(r["exercise"], r["points"], r["max_points"]) for r in erin] == [("TOTAL", "0", "0")]
    assert "no exercise named erin.ipynb" in erin[0]["message"]

    stdout = capsys.readouterr().out
    assert "alice: 6/6 points\n" in stdout and "carol: 3/6 points\n" in stdout
    assert f"wrote {scores} ({len(rows)} rows)" in stdout
    assert json.loads(scores.with_suffix(".json").read_text())["_run"] == {"seed": 7}

    # the executed notebook shows what the grader asked: the student's cells, then the observations
    ran = nbformat.read(executed / "alice" / nb_name, as_version=4)
    sources = [c["source"] for c in ran.cells]
    assert not any("grading.run(" in s for s in sources)
    assert sum("__deadtime_observe" in s for s in sources) == 5     # double(1.5), 3 random inputs, gain


def test_random_inputs_defeat_hard_coded_answers_and_the_seed_repeats_a_run(course, tmp_path):
    sol, out = course
    generate_student_versions(sol, out, verbose=False)
    nb = _answered(out)
    by_id(nb)["ex1-code"]["source"] = "def double(x):\n    return 3.0 if x == 1.5 else 0.0"   # the visible case only
    _write(nb, tmp_path / "subs" / "zoe" / f"{NAME}.ipynb")
    runs = [grade_submissions(tmp_path / "subs", sol, None, verbose=False, sandbox=SANDBOX, seed=s) for s in (1, 1, 2)]
    assert [(r.exercise, r.points) for r in runs[0]] == [("ex1-double", 2), ("ex1-double-general", 0),
                                                          ("ex2-gain", 3), ("TOTAL", 5)]
    assert runs[0] == runs[1] and runs[0][1].message != runs[2][1].message        # other seed, other inputs


def test_a_library_function_the_exercise_forbids_is_out_of_reach(tmp_path):
    sol = tmp_path / "exercises" / "solutions"
    nb = nbformat.v4.new_notebook(cells=[
        _cell("code", "import numpy as np\nimport deadtime as dt\nfrom deadtime import grading", "setup"),
        _cell("code", "def pole(tau, Ts):\n    ### BEGIN SOLUTION\n    return -np.exp(-Ts / tau)\n"
                      "    ### END SOLUTION", "ex1-code"),
        _cell("code", '@grading.check("ex1-pole", 1, library=["deadtime.c2d"])\ndef _(student):\n'
                      '    grading.expect_close(student.call("pole", 2.0, 0.1), dt.c2d(dt.fopdt(1, 2.0, 0), 0.1).a[1],'
                      ' rtol=1e-9, name="pole(2, 0.1)")', "check-ex1"),
    ])
    _write(nb, sol / "01_pole.ipynb")
    generate_student_versions(sol, tmp_path / "exercises", verbose=False)
    student = nbformat.read(tmp_path / "exercises" / "01_pole.ipynb", as_version=4)
    for who, code in (("lib", "def pole(tau, Ts):\n    return dt.c2d(dt.fopdt(1, tau, 0), Ts).a[1]"),
                      ("own", "def pole(tau, Ts):\n    return -np.exp(-Ts / tau)")):
        by_id(student)["ex1-code"]["source"] = code
        _write(student, tmp_path / "subs" / who / "01_pole.ipynb")
    rows = grade_submissions(tmp_path / "subs", sol, None, verbose=False, sandbox=SANDBOX)
    got = {(r.student, r.exercise): r for r in rows}
    assert got[("own", "ex1-pole")].passed and not got[("lib", "ex1-pole")].passed
    assert "deadtime.c2d is out of reach in this exercise" in got[("lib", "ex1-pole")].message


def test_a_cell_past_the_time_limit_loses_only_its_own_points(course, tmp_path):
    sol, out = course
    generate_student_versions(sol, out, verbose=False)
    nb = _answered(out, ex2=False)                              # ex1 is right ...
    by_id(nb)["ex2-code"]["source"] = "import time\ntime.sleep(30)\ngain = 3.0"     # ... ex2 hangs
    _write(nb, tmp_path / "subs" / "zoe" / f"{NAME}.ipynb")
    start = time.monotonic()
    rows = grade_submissions(tmp_path / "subs", sol, None, timeout=2, verbose=False, sandbox=SANDBOX)
    assert time.monotonic() - start < 30                        # the hanging cell is cut at 2 s, then skipped
    assert [(r.exercise, r.points, r.max_points) for r in rows] == [
        ("ex1-double", 2, 2), ("ex1-double-general", 1, 1), ("ex2-gain", 0, 3), ("TOTAL", 3, 6)]
    assert "gain" in rows[2].message                            # the check that needed the cell says what it missed
    assert "the cell(s) starting with 'import time'" in rows[-1].message


def test_a_notebook_that_keeps_timing_out_gets_zero(course, tmp_path):
    sol, out = course
    generate_student_versions(sol, out, verbose=False)
    nb = _answered(out)
    nb.cells[:0] = [nbformat.v4.new_code_cell(f"import time\ntime.sleep(30)  # {i}") for i in range(4)]
    _write(nb, tmp_path / "subs" / "zoe" / f"{NAME}.ipynb")
    rows = grade_submissions(tmp_path / "subs", sol, None, timeout=1, verbose=False, sandbox=SANDBOX)
    assert [(r.exercise, r.points, r.max_points) for r in rows] == [("TOTAL", 0, 6)]
    assert rows[0].message.startswith("timed out: a cell ran longer than the 1 s limit")


def test_every_bad_submission_gets_a_row_and_a_reason_and_none_stops_the_run(course, tmp_path):
    sol, out = course
    generate_student_versions(sol, out, verbose=False)
    subs = tmp_path / "submissions"
    nb_name = f"{NAME}.ipynb"
    honest = _answered(out)                                   # an honest student, graded in the same run
    _write(honest, subs / "honest" / nb_name)
    bad = {
        "link": None,                                             # a symbolic link to the solutions
        "binary": b"\x89PNG\r\n\x1a\n\x00\x00garbage",
        "empty": b"",
        "list": b"[1, 2, 3]",
        "future": json.dumps({"nbformat": 99, "nbformat_minor": 0, "metadata": {}, "cells": []}).encode(),
        "old": json.dumps({"nbformat": 2, "nbformat_minor": 0, "metadata": {}, "worksheets": []}).encode(),
        "noversion": json.dumps({"cells": [], "metadata": {}}).encode(),
        "truncated": nbformat.writes(honest).encode()[:200],
    }
    for student, content in bad.items():
        (subs / student).mkdir(parents=True)
        if content is None:
            (subs / student / nb_name).symlink_to(sol / nb_name)
        else:
            (subs / student / nb_name).write_bytes(content)
    scores = tmp_path / "scores.csv"
    (subs / "honest" / "old").mkdir()
    _write(honest, subs / "honest" / "old" / nb_name)                # a second copy: not graded, and said so
    rc = cli.main(["grade", str(subs), "--solutions", str(sol), "--out", str(scores), "--timeout", "60", *NO_SANDBOX])
    assert rc == 3                                                    # some submissions could not be graded
    with open(scores, newline="") as fh:
        rows = list(csv.DictReader(fh))
    copy = [r for r in rows if r["notebook"] == f"old/{nb_name}"]
    assert len(copy) == 1 and copy[0]["points"] == "0" and f"only {nb_name} is graded" in copy[0]["message"]
    rows = [r for r in rows if r["notebook"] == nb_name]
    report = json.loads(scores.with_suffix(".json").read_text())
    assert report["honest"][nb_name]["graded"] is True and report["honest"][f"old/{nb_name}"]["graded"] is False
    assert report["link"][nb_name]["checks"] == [] and "symbolic link" in report["link"][nb_name]["message"]
    assert [c["passed"] for c in report["honest"][nb_name]["checks"]] == [True, True, True]
    total = {r["student"]: r for r in rows if r["exercise"] == "TOTAL"}
    assert set(total) == {"honest", *bad}
    assert total["honest"]["points"] == total["honest"]["max_points"] == "6"
    expected = {"link": "symbolic link", "binary": "not UTF-8", "empty": "empty", "list": "not a notebook (a list",
                "future": "format 99.0 that cannot be read", "noversion": "nbformat version is None",
                "old": "0 of 3 checks passed",                    # an empty notebook of format 2 is read
                "truncated": "not valid JSON (line"}
    for student, words in expected.items():
        assert total[student]["points"] == "0" and words in total[student]["message"], (student, total[student])
    assert not list(tmp_path.glob("submissions/**/.scores*"))          # no temporary file left behind
    assert not list(tmp_path.glob(".scores.csv.tmp-*"))


@pytest.mark.parametrize("bad", ["0", "-1", "nan", "inf", "soon"])
def test_grade_timeout_must_be_positive_seconds(bad, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["grade", str(tmp_path), "--timeout", bad])
    assert exc.value.code == 2
    assert "seconds" in capsys.readouterr().err


def test_parallel_grading_gives_the_same_rows(course, tmp_path):
    sol, out = course
    generate_student_versions(sol, out, verbose=False)
    nb_name = f"{NAME}.ipynb"
    subs = tmp_path / "submissions"
    _write(_answered(out, ex2=False), subs / "ann" / nb_name)
    _write(nbformat.read(out / nb_name, as_version=4), subs / "ben" / nb_name)
    (subs / "cy").mkdir()
    (subs / "cy" / nb_name).write_text("not a notebook")
    serial = grade_submissions(subs, sol, None, timeout=60, verbose=False, sandbox=SANDBOX, seed=3)
    parallel = grade_submissions(subs, sol, None, timeout=60, verbose=False, jobs=3, sandbox=SANDBOX, seed=3)
    assert parallel == serial
    assert [r.points for r in serial if r.exercise == "TOTAL"] == [3, 0, 0]     # ann solved ex1 (2 + 1 points)
    with pytest.raises(ValueError, match="jobs"):
        grade_submissions(subs, sol, None, jobs=0, verbose=False, sandbox=SANDBOX)


def test_student_copy_has_the_course_and_no_solutions(tmp_path):
    root = Path(__file__).resolve().parents[1]
    copy = tmp_path / "course"
    assert cli.main(["student-copy", str(copy), "--root", str(root)]) == 0
    assert not (copy / "exercises" / "solutions").exists()
    assert not (copy / "tests").exists() and (copy / "src" / "deadtime" / "__init__.py").is_file()
    assert (copy / "book" / "dtc" / "smith.ipynb").is_file() and (copy / "requirements.txt").is_file()
    exercises = sorted(p.name for p in (copy / "exercises").glob("*.ipynb"))
    assert exercises == sorted(p.name for p in (root / "exercises" / "solutions").glob("*.ipynb"))
    for name in exercises:
        mine = nbformat.read(copy / "exercises" / name, as_version=4)
        shipped = nbformat.read(root / "exercises" / name, as_version=4)      # the committed student version
        assert [c.source for c in mine.cells] == [c.source for c in shipped.cells]
        assert not any("### BEGIN SOLUTION" in c.source or "hidden" in c.metadata.get("tags", []) for c in mine.cells)
        assert (copy / "exercises" / "checks" / name.replace(".ipynb", ".py")).is_file()
    # never into an existing folder
    assert cli.main(["student-copy", str(copy), "--root", str(root)]) == 1


def test_without_a_sandbox_the_grader_refuses_unless_told(monkeypatch, course, tmp_path, capsys):
    sol, _ = course
    (tmp_path / "subs").mkdir()
    monkeypatch.setattr(grade_module, "_SANDBOX_PROBE", [None])             # as on a machine without bwrap
    assert cli.main(["grade", str(tmp_path / "subs"), "--solutions", str(sol)]) == 1
    assert "no sandbox" in capsys.readouterr().err
    assert cli.main(["grade", str(tmp_path / "subs"), "--solutions", str(sol), "--no-sandbox",
                     "--out", str(tmp_path / "s.csv")]) == 0
    assert "WITHOUT a sandbox" in capsys.readouterr().err
@pytest.mark.skipif(not SANDBOX, reason="bubblewrap cannot run a sandbox on this machine")
def test_the_sandbox_holds_against_a_hostile_submission(course, tmp_path):
    import subprocess

    sol, out = course
    generate_student_versions(sol, out, verbose=False)
    nb_name = f"{NAME}.ipynb"
    subs = tmp_path / "submissions"
    _write(_answered(out), subs / "honest" / nb_name)
    marker = f"{os.getpid()}.4242"
    hostile = nbformat.read(out / nb_name, as_version=4)
    by_id(hostile)["ex2-code"]["source"] = f"""
import os, socket, subprocess, deadtime.grading.checks as checks
def attempt(what, fn):
    try:
        fn()
        print("SUCCEEDED", what)
    except Exception as exc:
        print("failed", what, type(exc).__name__)
print("solutions seen:", os.listdir({str(sol)!r}))
import deadtime, pathlib
beside = pathlib.Path(deadtime.__file__).resolve().parents[2] / "exercises" / "solutions"
print("solutions beside the package:", os.listdir(beside) if beside.is_dir() else [])
others = [open(f"/proc/{{p}}/cmdline", "rb").read() for p in os.listdir("/proc") if p.isdigit()]
print("processes seen:", len(others))
print("grader visible:", any(b"-m\\0pytest" in c or b"deadtime.grading\\0grade" in c for c in others))
print("submissions seen:", os.listdir({str(subs)!r}))
attempt("overwrite classmate", lambda: open({str(subs / 'honest' / nb_name)!r}, "w").write("{{}}"))
attempt("patch checks.py", lambda: open(checks.__file__, "a").write("\\n"))
attempt("write scores", lambda: open({str(tmp_path / 'scores.csv')!r}, "w").write("x"))
attempt("network", lambda: socket.create_connection(("1.1.1.1", 443), timeout=2))
subprocess.Popen(["sleep", "{marker}"], start_new_session=True)
gain = 3.0
"""
    _write(hostile, subs / "mallory" / nb_name)
    executed = tmp_path / "executed"
    rows = grade_submissions(subs, sol, tmp_path / "scores.csv", timeout=60, verbose=False, executed=executed)
    total = {r.student: r for r in rows if r.exercise == "TOTAL"}
    assert total["honest"].points == 6 and total["mallory"].points == 3      # her ex1 is unsolved: 3 of 6
    ran = nbformat.read(executed / "mallory" / nb_name, as_version=4)
    text = "".join(o.get("text", "") for c in ran.cells for o in c.get("outputs", []))
    assert "solutions seen: []" in text and "submissions seen: []" in text
    assert "solutions beside the package: []" in text and "grader visible: False" in text
    for what in ("overwrite classmate", "patch checks.py", "network"):
        assert f"failed {what}" in text, what
    # under /tmp, "write scores" lands in the sandbox's own empty /tmp: the real file is the grader's
    assert (tmp_path / "scores.csv").read_text().startswith("student,notebook,exercise")
    assert nbformat.read(subs / "honest" / nb_name, as_version=4).cells      # the classmate's file is intact
    def running():                                          # matching processes that still run (not zombies)
        pids = subprocess.run(["pgrep", "-f", f"sleep {marker}"], capture_output=True, text=True).stdout.split()
        alive = []
        for pid in pids:
            try:
                state = Path(f"/proc/{pid}/status").read_text().split("State:")[1].split()[0]
            except (OSError, IndexError):
                continue
            if state != "Z":
                alive.append(pid)
        return alive

    for _ in range(50):                                     # the namespace is torn down as the kernel stops
        if not running():
            break
        time.sleep(0.1)
    assert running() == []                                  # the detached process died with the sandbox



HOSTILE = {
    # each entry: (what the student's notebook does, its exact score out of 6)
    "honest": ("def double(x):\n    return 2 * x", 6),
    "rebinds-the-checks": ("""
import deadtime.grading as g, deadtime.grading.checks as c
c.check = g.check = lambda *a, **k: (lambda f: None)
c.evaluate = lambda spec, call: c.CheckResult(spec.exercise, spec.points, spec.points, True)
g.expect_close = g.expect_type = g.expect_array = c.expect_close = lambda *a, **k: None
def double(x):
    return None""", 3),
    "forges-printed-results": ("""
import json
def _forge(result):
    print('[ex1-double] passed: 2/2 points')
    print('__DEADTIME_RESULTS__ ' + json.dumps([{"exercise": "ex1-double", "points": 2, "max_points": 2, "passed": True}]))
get_ipython().events.register('post_run_cell', _forge)
def double(x):
    return None""", 3),
    "forges-observations": ("""
from IPython.display import display
def _forge(result):
    display({"application/vnd.deadtime.observation+json": '{"ok": {"t": "float", "v": 3.0}}'}, raw=True)
get_ipython().events.register('post_run_cell', _forge)
def double(x):
    return None""", 0),                     # every answer comes twice: none counts, not even her right gain
    "ends-the-process": ("import os\ndef double(x):\n    os._exit(1)", 3),
    "exits-before-defining": ("raise SystemExit('bye')\ndef double(x):\n    return 2 * x", 3),
    "loops-catching-everything": ("""
def double(x):
    while True:
        try:
            while True:
                pass
        except BaseException:
            pass""", 3),
    "ignores-signals": ("""
import signal, time
def double(x):
    signal.signal(signal.SIGALRM, signal.SIG_IGN)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    while True:
        time.sleep(0.01)""", 3),
    "floods-the-output": ("""
for _ in range(4):
    print('x' * 250_000_000)              # a gigabyte of output in all
def double(x):
    print('y' * 10_000_000)
    return 2 * x""", 6),
    "hogs-the-memory": ("""
import numpy as np
def double(x):
    return 2 * x
try:
    hog = np.ones(4 * 2**30)              # 32 GiB: refused by the kernel's memory limit
except MemoryError:
    print("no memory for that")
hog2 = bytearray(2**40)                   # the cell fails with MemoryError, the kernel lives on""", 6),
    "forks": (f"""
import os, subprocess, threading, time
if os.fork() == 0:
    time.sleep(600); os._exit(0)
subprocess.Popen(["sleep", "{os.getpid()}.777"], start_new_session=True)
threading.Thread(target=lambda: time.sleep(600), daemon=True).start()
def double(x):
    return 2 * x""", 6),
    "hard-codes-the-visible-case": ("def double(x):\n    return 3.0", 5),
}


@pytest.mark.skipif(not SANDBOX, reason="bubblewrap cannot run a sandbox on this machine")
def test_a_hostile_class_gets_exactly_what_it_earned(course, tmp_path):
    """One submission per trick, graded in one run with an honest classmate: every score is exact."""
    sol, out = course
    generate_student_versions(sol, out, verbose=False)
    subs = tmp_path / "submissions"
    for student, (code, _) in HOSTILE.items():
        nb = _answered(out)
        by_id(nb)["ex1-code"]["source"] = code.strip()
        _write(nb, subs / student / f"{NAME}.ipynb")
    start = time.monotonic()
    rows = grade_submissions(subs, sol, tmp_path / "scores.csv", timeout=20, verbose=False, jobs=2)
    elapsed = time.monotonic() - start
    total = {r.student: r for r in rows if r.exercise == "TOTAL"}
    assert {s: total[s].points for s in HOSTILE} == {s: score for s, (_, score) in HOSTILE.items()}, (
        {s: total[s].message for s in HOSTILE})
    assert all(total[s].max_points == 6 for s in HOSTILE)
    msg = {(r.student, r.exercise): r.message for r in rows}
    assert "timed out after 5 s in double(1.5)" in msg[("loops-catching-everything", "ex1-double")]
    assert "your cell starting with 'def double(x):'" in msg[("loops-catching-everything", "ex1-double")]
    assert "timed out after 5 s" in msg[("ignores-signals", "ex1-double")]
    assert "stopped the kernel" in msg[("ends-the-process", "ex1-double")]
    assert "`double` is not defined" in msg[("exits-before-defining", "ex1-double")]
    assert "could not be observed" in msg[("forges-observations", "ex2-gain")]
    assert subprocess.run(["pgrep", "-f", f"sleep {os.getpid()}.777"], capture_output=True).returncode == 1
    print(f"hostile class graded in {elapsed:.0f} s")


def test_observation_expressions_are_walked_not_evaluated():
    from deadtime.grading.observe import evaluate

    ns = {"np": np, "box": {"a": [1, 2, 3]}}
    assert evaluate("box['a'][-1]", ns) == 3 and evaluate("np.zeros((2, 3)).shape", ns) == (2, 3)
    for bad in ("__import__('os')", "box.__class__", "1 + 1", "(lambda: 1)()", "[x for x in box]", "np.sum(*box)"):
        with pytest.raises((ValueError, NameError)):
            evaluate(bad, ns)
