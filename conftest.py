"""Root pytest configuration: quiet kernels for nbval, and a reproducible hypothesis profile for CI."""

import os

from hypothesis import settings

os.environ.setdefault("PYDEVD_DISABLE_FILE_VALIDATION", "1")

# Locally the property tests explore new examples on every run (that is how they find bugs); CI
# (HYPOTHESIS_PROFILE=ci, set by .ci/run) draws the same examples every time, so a red CI always
# reproduces and never comes from luck.
settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("HYPOTHESIS_PROFILE"):
    settings.load_profile(os.environ["HYPOTHESIS_PROFILE"])

# myst-nb's glue stores each value as a display output of its own MIME type, at full precision
# (the prose formats it). nbval would compare those digits to the last bit; the cell that glues a
# number also prints it with fixed precision, and that printed text is what nbval compares.
GLUE_MIMES = tuple(f"application/papermill.record/{kind}" for kind in
                   ("text/plain", "text/html", "text/markdown", "text/latex", "image/png", "image/svg+xml",
                    "application/json"))


def pytest_collection_modifyitems(items):
    for notebook in {id(item.parent): item.parent for item in items if hasattr(item.parent, "skip_compare")}.values():
        notebook.skip_compare = tuple(notebook.skip_compare) + GLUE_MIMES
