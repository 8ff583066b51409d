"""The course's own exercises: student versions are current, score 0 with helpful messages,
and the grader gives the solutions full points (hidden checks included)."""

import csv
import os
import re
import shutil
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

from deadtime.grading import generate_student_versions, grade_submissions
from deadtime.grading.grade import load_plan, sandbox_available

ROOT = Path(__file__).resolve().parents[1]
SOLUTIONS = ROOT / "exercises" / "solutions"
SOURCES = sorted(SOLUTIONS.glob("*.ipynb"))


def test_there_are_graded_exercises():
    assert len(SOURCES) >= 1


def test_student_versions_are_up_to_date(capsys):
    results = generate_student_versions(SOLUTIONS, ROOT / "exercises", check=True)
    out = capsys.readouterr()
    assert len(results) == len(SOURCES)
    assert not [r for r in results if r.problem], out.out + out.err


def _check_lines(nb):
    lines = []
    for cell in nb.cells:
        if cell.cell_type != "code":
            continue
        for out in cell.get("outputs", []):
            assert out.get("output_type") != "error", f"the student version raised: {out.get('ename')}"
            if out.get("output_type") == "stream":
                lines += [ln for ln in out["text"].splitlines() if ln.startswith("[")]
    return lines


@pytest.mark.parametrize("source", SOURCES, ids=lambda p: p.stem)
def test_student_version_runs_and_scores_zero(source, tmp_path):
    student = ROOT / "exercises" / source.name
    nb = nbformat.read(student, as_version=4)
    os.environ.setdefault("PYDEVD_DISABLE_FILE_VALIDATION", "1")
    NotebookClient(nb, timeout=120, kernel_name="python3",
                   resources={"metadata": {"path": str(student.parent)}}).execute()
    lines = [ln for ln in _check_lines(nb) if not ln.startswith("  ")]
    assert lines, "the student version printed no check results"
    for ln in lines:
        assert " 0/" in ln and "points:" in ln, f"a stub earned points: {ln}"
        message = ln.split("points:", 1)[1].strip()
        assert len(message) > 20, f"unhelpful message: {ln}"
        assert "Traceback" not in message


def test_grader_gives_solutions_full_marks_and_stubs_zero(tmp_path):
    subs = tmp_path / "submissions"
    for who, folder in (("solver", SOLUTIONS), ("blank", ROOT / "exercises")):
        (subs / who).mkdir(parents=True)
        for src in SOURCES:
            shutil.copy(folder / src.name, subs / who / src.name)
    out = tmp_path / "scores.csv"
    grade_submissions(subs, SOLUTIONS, out, timeout=120, verbose=False, sandbox=sandbox_available())
    rows = list(csv.DictReader(out.open()))
    totals = {(r["student"], r["notebook"]): r for r in rows if r["exercise"] == "TOTAL"}
    for src in SOURCES:
        full = totals[("solver", src.name)]
        assert float(full["points"]) == float(full["max_points"]) > 0, full
        blank = totals[("blank", src.name)]
        assert float(blank["points"]) == 0 and float(blank["max_points"]) == float(full["max_points"])
    # hidden checks were graded too
    assert any(r["exercise"].endswith("-general") for r in rows)


HEADING = re.compile(r"^## Exercise (\d+)\b.*\((\d+(?:\.\d+)?) points(?:: (\d+(?:\.\d+)?) in the checks? below, "
                     r"(\d+(?:\.\d+)?) in hidden checks at grading|, all in the checks? below)\)\s*$", re.M)


@pytest.mark.parametrize("source", SOURCES, ids=lambda p: p.stem)
def test_headings_state_how_the_points_split(source):
    plan = load_plan(source)
    nb = nbformat.read(source, as_version=4)
    text = "\n".join(c.source for c in nb.cells if c.cell_type == "markdown")
    headings = HEADING.findall(text)
    numbers = sorted({int(m) for m in re.findall(r"^## Exercise (\d+)", text, re.M)})
    assert [int(h[0]) for h in headings] == numbers, "every exercise heading states its point split"
    for number, total, visible, hidden in headings:
        checks = [p for p in plan.checks if p.check.exercise.startswith(f"ex{number}-")]
        seen = sum(p.check.points for p in checks if not p.hidden)
        unseen = sum(p.check.points for p in checks if p.hidden)
        assert float(total) == seen + unseen, f"exercise {number}: the heading says {total} points"
        if visible:
            assert (float(visible), float(hidden)) == (seen, unseen), f"exercise {number}"
        else:
            assert unseen == 0, f"exercise {number} has hidden checks"


@pytest.mark.parametrize("source", SOURCES, ids=lambda p: p.stem)
def test_student_check_cells_call_checks_by_name_and_show_no_reference(source):
    plan = load_plan(source)
    student = nbformat.read(ROOT / "exercises" / source.name, as_version=4)
    names = set()
    for cell in student.cells:
        if cell.get("id") in plan.check_cells:
            for line in cell.source.splitlines():
                m = re.fullmatch(r'grading\.run\("([\w.-]+)"\)', line.strip())
                assert m, f"a student check cell holds more than a call by name: {line!r}"
                names.add(m.group(1))
    assert names == {p.check.exercise for p in plan.checks if not p.hidden}
    assert (ROOT / "exercises" / "checks" / f"{source.stem}.py").is_file()


def _visible_check(notebook, name, namespace):
    """The visible check `name` of exercises/checks/<notebook>.py, defined in `namespace` (the student's globals)."""
    from deadtime.grading.checks import collecting

    source = (ROOT / "exercises" / "checks" / f"{notebook}.py").read_text()
    with collecting() as found:
        exec(compile(source, f"{notebook}.py", "exec"), namespace)  # noqa: S102 - the course's own checks
    return next(spec for spec in found if spec.exercise == name)


SMITH_EX5_CHEATS = {
    # a predictor of the library built for the model and filter of the check
    "built": "def predictor_S(model, Fr):\n"
             "    return dt.FilteredSmithPredictor(model, 1.0, Fr).S\n",
    # the same, through the T0 design of the check's first case, built before the check runs
    "prebuilt": "_fsp = dt.fsp_tuning(dt.ipdt(1.0, 1.0), 1.0).controller(0.1)\n"
                "def predictor_S(model, Fr):\n"
                "    return _fsp.S\n",
}


@pytest.mark.parametrize("cheat", sorted(SMITH_EX5_CHEATS))
def test_smith_ex5_keeps_the_library_predictor_out_of_reach(cheat, capsys):
    # exercise 5 of 02_smith asks for S(z) of eq. 2.7: the library's predictor, which computes it, is blocked
    # by public names only (its constructor and its S property)
    from deadtime.grading.checks import run_local
    import numpy as np
    from numpy.polynomial import polynomial as npoly
    import deadtime as dt
    from deadtime import grading

    namespace = {"np": np, "npoly": npoly, "dt": dt, "grading": grading}
    exec(SMITH_EX5_CHEATS[cheat], namespace)  # noqa: S102
    spec = _visible_check("02_smith", "ex5-S", namespace)
    assert not [p for p in spec.library if p.rsplit(".", 1)[-1].startswith("_")], "a private name in library="
    result = run_local(spec, namespace)
    capsys.readouterr()
    assert (result.points, result.passed) == (0, False)
    assert "is out of reach in this exercise" in result.message, result.message
    assert dt.fsp_tuning(dt.ipdt(1.0, 1.0), 1.0).controller(0.1).S[1][0] == 1.0      # restored after the check
