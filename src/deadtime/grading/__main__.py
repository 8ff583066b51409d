"""``python -m deadtime.grading ...`` -- same as the ``deadtime-exercises`` command."""

from .cli import main

raise SystemExit(main())
