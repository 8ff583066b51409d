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
