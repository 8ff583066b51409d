"""Graded exercises of the deadtime course.

In a solution notebook (see :mod:`deadtime.grading.checks`)::

    from deadtime import grading

    @grading.check("ex1-phase", points=2, library=["deadtime.margins"])
    def _(student):
        grading.expect_close(student.value("phase_lag"), 57.2958, rtol=1e-3, name="phase_lag")

    grading.summary()

The student version's check cell is only ``grading.run("ex1-phase")``.

For instructors (see :mod:`deadtime.grading.generate`, :mod:`deadtime.grading.grade`
and :mod:`deadtime.grading.cli`)::

    deadtime-exercises generate          # exercises/solutions/*.ipynb -> exercises/*.ipynb + exercises/checks/*.py
    deadtime-exercises generate --check  # CI: are the student versions up to date?
    deadtime-exercises grade submissions/ --out scores.csv

Conventions, in short: exercises are written once, with solutions, in
``exercises/solutions/<name>.ipynb``; ``### BEGIN SOLUTION`` / ``### END
SOLUTION`` regions become ``# YOUR CODE HERE`` (plus the ``### STUB: <code>``
lines that follow them, or ``pass``); cells tagged ``hidden`` (hidden checks)
or ``solution-only`` are left out of the student version; the grader runs
every check of the source in its own process and only observes the
student's sandboxed kernel (:mod:`deadtime.grading.observe`).

The notebook-side API (``check``, ``run``, ``expect_*``, ``summary``,
``results``, ``reset``, ``Student``...) is imported eagerly and needs only
numpy; the instructor functions (``make_student_notebook``,
``generate_student_versions``, ``grade_submissions``, and also
``strip_solutions``, ``grade_notebook`` and ``SolutionMarkerError``) are
imported on first use (they need nbformat and nbclient).  Each function's
docstring has a runnable example.
"""

from __future__ import annotations

from . import checks as _checks
from .checks import (
    Check,
    CheckResult,
    ExpectationFailed,
    LocalStudent,
    ObservationTimeout,
    Student,
    StudentError,
    check,
    expect_array,
    expect_close,
    expect_coefficients,
    expect_shape,
    expect_tuple,
    expect_type,
    reset,
    results,
    run,
    summary,
)

__all__ = [
    *_checks.__all__,
    "make_student_notebook",
    "generate_student_versions",
    "strip_solutions",
    "grade_submissions",
    "grade_notebook",
    "SolutionMarkerError",
]

_LAZY = {
    "make_student_notebook": "generate",
    "generate_student_versions": "generate",
    "strip_solutions": "generate",
    "SolutionMarkerError": "generate",
    "grade_submissions": "grade",
    "grade_notebook": "grade",
}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        module = importlib.import_module(f".{_LAZY[name]}", __name__)
        value = getattr(module, name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
