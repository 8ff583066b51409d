"""What grading costs: one observation in a sandboxed kernel against the same call in-process, and
the time to grade a full-marks submission of every exercise notebook.

    python bench/bench_grading.py            # about a minute per notebook on 2 cores

The observation protocol sends every answer the checks need through one grader-written cell; this
script measures that round trip (and a kernel restart, what a timed-out check costs) so that the
price of grading outside the kernel is known, not guessed.
"""

from __future__ import annotations

import shutil
import sys
import tempfile
import time
from pathlib import Path

import nbformat

from deadtime.grading import LocalStudent
from deadtime.grading.grade import KernelSession, close_solution_kernels, grade_submissions, sandbox_available

ROOT = Path(__file__).resolve().parents[1]
SOLUTIONS = ROOT / "exercises" / "solutions"


def observation_round_trip(n: int = 50) -> tuple[float, float, float]:
    """Seconds per observation in a kernel, per call in-process, and per kernel restart."""
    src = "import numpy as np\ndef double(x):\n    return 2 * x\n"
    local = LocalStudent({})
    exec(src, local.namespace)
    start = time.perf_counter()
    for i in range(n):
        local.call("double", float(i))
    t_local = (time.perf_counter() - start) / n
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.ipynb"
        nbformat.write(nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(src)]), path)
        session = KernelSession([nbformat.v4.new_code_cell(src)], path, None, 60, "python3", sandbox_available(),
                                [], 6 * 2**30)
        assert session.start() is None
        try:
            session.observe("call", "double", (1.0,), {}, (), 30)        # warm up
            start = time.perf_counter()
            for i in range(n):
                session.observe("call", "double", (float(i),), {}, ("deadtime.c2d",), 30)
            t_remote = (time.perf_counter() - start) / n
            start = time.perf_counter()
            session.restart()
            t_restart = time.perf_counter() - start
        finally:
            session.close()
    return t_remote, t_local, t_restart


def grade_solutions() -> dict[str, float]:
    """Seconds to grade the solution of each exercise notebook as a submission (hidden checks included)."""
    times = {}
    with tempfile.TemporaryDirectory() as tmp:
        for source in sorted(SOLUTIONS.glob("*.ipynb")):
            subs = Path(tmp) / source.stem
            (subs / "solver").mkdir(parents=True)
            shutil.copy(source, subs / "solver" / source.name)
            start = time.perf_counter()
            rows = grade_submissions(subs, SOLUTIONS, None, verbose=False, sandbox=sandbox_available(), seed=1)
            times[source.stem] = time.perf_counter() - start
            total = rows[-1]
            assert total.points == total.max_points, (source.name, total.message)
            close_solution_kernels()
    return times


def main() -> int:
    t_remote, t_local, t_restart = observation_round_trip()
    print(f"one observation in a sandboxed kernel: {t_remote * 1e3:.1f} ms; the same call in-process: "
          f"{t_local * 1e6:.0f} us (ratio {t_remote / t_local:.0f}); a kernel restart: {t_restart:.1f} s")
    print("grading a full-marks submission (with the solution's kernel for the hidden checks' references):")
    for name, seconds in grade_solutions().items():
        print(f"  {name}: {seconds:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
