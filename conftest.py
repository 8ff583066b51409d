"""Root pytest configuration: quiet kernels for nbval."""

import os

os.environ.setdefault("PYDEVD_DISABLE_FILE_VALIDATION", "1")
