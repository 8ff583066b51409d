"""Instructor commands: ``deadtime-exercises`` (or ``python -m deadtime.grading``).

::

    deadtime-exercises generate [--solutions exercises/solutions] [--out exercises] [--force] [--check] [NAMES...]
    deadtime-exercises student-copy OUT [--root .]     # the course for students, without solutions
    deadtime-exercises grade SUBMISSIONS [--solutions exercises/solutions] [--out scores.csv]
                             [--timeout 120] [--jobs 1] [--report scores.json] [--executed DIR]
                             [--kernel python3] [--no-sandbox] [--seed N] [--memory GIB]

Exit codes: 0 success; 1 ``generate`` reported a problem (an error, or with
``--check`` a student version that is missing, out of date or modified) or
``grade`` could not start (no submissions/solutions folder, or no sandbox
without ``--no-sandbox``); 2 usage error;
3 ``grade`` finished, but some submissions could not be graded (unreadable,
not run, a second copy: their rows say why; they are listed on stderr).
Note that skipping a modified student version is only a warning (exit 0).
See :mod:`deadtime.grading.generate` and :mod:`deadtime.grading.grade` for
the conventions and the output formats.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

__all__ = ["main", "build_parser"]


def _number(option: str, kind: type, low: float, *, strict: bool, unit: str):
    """An argparse ``type=`` for ``option``: a finite ``kind`` (int or float) above ``low``, with a clear message."""
    bound = f"{'>' if strict else '>='} {low:g}"
    wanted = f"{'a whole number' if kind is int else 'a finite number'}{' of ' + unit if unit else ''} {bound}"

    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{option} must be {wanted}, got {text!r}") from None
        if not (value > low if strict else value >= low) or value != value or value == float("inf"):
            raise argparse.ArgumentTypeError(f"{option} must be {wanted}, got {text!r}")
        return value

    parse.__name__ = option.lstrip("-")
    return parse


# 0 or a negative --timeout would mean "no limit" by accident: refused
_timeout_arg = _number("--timeout", float, 0, strict=True, unit="seconds")
_jobs_arg = _number("--jobs", int, 1, strict=False, unit="")
_seed_arg = _number("--seed", int, 0, strict=False, unit="")
_memory_arg = _number("--memory", float, 0, strict=True, unit="GiB")


def build_parser() -> argparse.ArgumentParser:
    """The argparse parser of ``deadtime-exercises``.

    Two sub-commands, ``generate`` and ``grade``; the chosen one is
    ``args.command``.  The defaults are the course's layout, relative to the
    current directory (``exercises/solutions``, ``exercises``,
    ``scores.csv``).  ``deadtime-exercises COMMAND --help`` shows the options.

    Returns
    -------
    argparse.ArgumentParser

    Examples
    --------
    >>> from deadtime.grading.cli import build_parser
    >>> args = build_parser().parse_args(["grade", "submissions", "--timeout", "60"])
    >>> args.command, args.submissions, args.solutions, args.out, args.timeout
    ('grade', 'submissions', 'exercises/solutions', 'scores.csv', 60.0)
    >>> args = build_parser().parse_args(["generate", "--check", "01_phase"])
    >>> args.command, args.names, args.check, args.force
    ('generate', ['01_phase'], True, False)
    """
    parser = argparse.ArgumentParser(
        prog="deadtime-exercises",
        description="Generate the student versions of the deadtime exercises and grade submissions.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    gen = sub.add_parser(
        "generate",
        help="write exercises/<name>.ipynb (student version) from exercises/solutions/<name>.ipynb",
        description=(
            "Generate the student versions of the exercise notebooks: solution regions "
            "(### BEGIN SOLUTION ... ### END SOLUTION) become '# YOUR CODE HERE' plus their "
            "'### STUB:' lines, cells tagged 'hidden' or 'solution-only' are removed, outputs are "
            "cleared. Student versions that were modified since they were generated are skipped "
            "unless --force is given."
        ),
    )
    gen.add_argument("names", nargs="*", metavar="NAMES",
                     help="exercises to generate (e.g. 01_phase or 01_phase.ipynb); default: all sources")
    gen.add_argument("--solutions", default="exercises/solutions",
                     help="folder of the source notebooks, with solutions (default: %(default)s)")
    gen.add_argument("--out", default="exercises",
                     help="folder of the student versions (default: %(default)s)")
    gen.add_argument("--force", action="store_true",
                     help="overwrite student versions even if they were modified since they were generated")
    gen.add_argument("--check", action="store_true",
                     help="write nothing; exit with code 1 if a student version is missing, "
                          "out of date with its source, or modified (for CI)")

    cp = sub.add_parser(
        "student-copy",
        help="write the course for students (lessons, package, exercises) into a new folder, without solutions",
        description=(
            "Write what students need into the new folder OUT: the lessons, the deadtime package, the book's "
            "configuration and the exercises regenerated from the solutions; never the solutions, the hidden "
            "checks, the tests or the benchmarks. Give students OUT (or an archive of it), not the repository."
        ),
    )
    cp.add_argument("out", metavar="OUT", help="the folder to create (it must not exist or be empty)")
    cp.add_argument("--root", default=".", help="the course repository (default: %(default)s)")
    cp.add_argument("--solutions", default="exercises/solutions",
                    help="the source notebooks, relative to --root (default: %(default)s)")
    grd = sub.add_parser(
        "grade",
        help="execute submitted notebooks with the source's checks and write a CSV of scores",
        description=(
            "Grade submissions: SUBMISSIONS holds one folder per student (SUBMISSIONS/alice/01_x.ipynb); "
            "a notebook at the top level is graded with the student name taken from its file name. "
            "Check cells are replaced by the source's version and the hidden checks appended before "
            "the notebook is executed in a temporary copy of the student's folder."
        ),
    )
    grd.add_argument("submissions", metavar="SUBMISSIONS", help="folder of the submissions")
    grd.add_argument("--solutions", default="exercises/solutions",
                     help="folder of the source notebooks, with solutions and hidden checks (default: %(default)s)")
    grd.add_argument("--out", default="scores.csv", help="CSV file to write (default: %(default)s)")
    grd.add_argument("--timeout", type=_timeout_arg, default=120,
                     help="time limit per cell, in seconds (> 0; rounded up to whole seconds); a cell past it is "
                          "skipped and the checks that need it lose their points (default: %(default)s)")
    grd.add_argument("--no-sandbox", action="store_true",
                     help="run the notebooks without the bubblewrap sandbox (only for notebooks you trust: they "
                          "could then read the solutions and the other submissions, write files and use the network)")
    grd.add_argument("--jobs", type=_jobs_arg, default=1,
                     help="notebooks graded at the same time (default: %(default)s)")
    grd.add_argument("--report", default=None,
                     help="JSON report with every check's message (default: the CSV's name with .json)")
    grd.add_argument("--kernel", default="python3", help="Jupyter kernel to use (default: %(default)s)")
    grd.add_argument("--executed", metavar="DIR", default=None,
                     help="also save the executed notebooks as DIR/<student>/<notebook>")
    grd.add_argument("--seed", type=_seed_arg, default=None,
                     help="seed of the checks' varying inputs (default: a new one per run, written in the report)")
    grd.add_argument("--memory", type=_memory_arg, default=6.0, metavar="GIB",
                     help="memory (address space) each kernel may use, in GiB (default: %(default)s)")
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run ``deadtime-exercises`` with ``argv`` (default ``sys.argv[1:]``); return the exit code.

    ``generate`` calls
    :func:`~deadtime.grading.generate.generate_student_versions`, ``grade``
    calls :func:`~deadtime.grading.grade.grade_submissions`.  Exit codes: 0
    success; 1 ``generate`` reported a problem (or found no source) or
    ``grade`` could not start; a usage error makes argparse exit with code 2
    (``SystemExit``).

    Parameters
    ----------
    argv : list of str, optional
        The command-line arguments, without the program name; default None,
        ``sys.argv[1:]``.

    Returns
    -------
    int
        The exit code.

    Examples
    --------
    Generate the student version of a one-cell exercise, then check it is
    up to date, as CI does:

    >>> import os, tempfile
    >>> import nbformat
    >>> from nbformat.v4 import new_code_cell, new_notebook
    >>> from deadtime.grading.cli import main
    >>> tmp = tempfile.TemporaryDirectory()
    >>> solutions = os.path.join(tmp.name, "solutions")
    >>> os.mkdir(solutions)
    >>> nbformat.write(new_notebook(cells=[new_code_cell("x = 1")]), os.path.join(solutions, "01_x.ipynb"))
    >>> main(["generate", "--solutions", solutions, "--out", tmp.name])  # doctest: +ELLIPSIS
    created .../01_x.ipynb
    0
    >>> main(["generate", "--check", "--solutions", solutions, "--out", tmp.name])  # doctest: +ELLIPSIS
    ok .../01_x.ipynb
    0
    >>> tmp.cleanup()

    Grading starts a Jupyter kernel per notebook, so this one is not run as
    a test:

    >>> main(["grade", "submissions", "--out", "scores.csv"])  # doctest: +SKIP
    alice: 5/5 points
      01_phase.ipynb: 5/5 points
    wrote scores.csv (3 rows)
    0

    A missing folder is exit code 1 (the error goes to stderr):

    >>> main(["grade", "no-such-folder"])
    1
    """
    args = build_parser().parse_args(argv)
    if args.command == "generate":
        from .generate import generate_student_versions

        report = generate_student_versions(
            args.solutions, args.out, args.names or None, force=args.force, check=args.check
        )
        if not report:
            print(f"no source notebooks in {args.solutions}", file=sys.stderr)
            return 1
        return 1 if any(r.problem for r in report) else 0

    if args.command == "student-copy":
        from .generate import student_copy

        try:
            student_copy(args.root, args.out, solutions=args.solutions)
        except (FileExistsError, FileNotFoundError) as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 1
        return 0

    if args.command == "grade":
        from .grade import grade_submissions

        from .grade import NO_SANDBOX_WARNING, SandboxUnavailable, not_graded

        report = args.report or str(Path(args.out).with_suffix(".json"))
        if args.no_sandbox:
            print(f"warning: {NO_SANDBOX_WARNING}", file=sys.stderr)
        try:
            rows = grade_submissions(
                args.submissions, args.solutions, args.out,
                timeout=args.timeout, kernel_name=args.kernel, executed=args.executed, report=report,
                jobs=args.jobs, sandbox=not args.no_sandbox, seed=args.seed, memory=int(args.memory * 2**30),
            )
        except (FileNotFoundError, SandboxUnavailable) as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 1
        failed = not_graded(rows)
        if failed:
            print(f"{len(failed)} submission(s) could not be graded (see their messages):", file=sys.stderr)
            for r in failed:
                print(f"  {r.student}/{r.notebook}: {r.message}", file=sys.stderr)
            return 3
        return 0
    return 2  # pragma: no cover - argparse enforces the choices


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
