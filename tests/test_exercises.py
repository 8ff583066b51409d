"""The course's own exercises: student versions are current, score 0 with helpful messages,
and the grader gives the solutions full points (hidden checks included)."""

import csv
import os
import shutil
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

from deadtime.grading import generate_student_versions, grade_submissions
from deadtime.grading.grade import sandbox_available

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
