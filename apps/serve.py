"""Serve the CSPS tool (apps/csps.ipynb) as a standalone web app with Voilà, loading nothing from outside.

    python apps/serve.py                  # then open http://127.0.0.1:8866
    python apps/serve.py --port 9000

Voilà's "lab" template links two icon stylesheets from a CDN. This script writes a template "offline"
(apps/share/voila/templates/offline, generated from the installed "lab" template without those links,
and checked to hold no other external address) and serves the app with it, on 127.0.0.1 only.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
SHARE = HERE / "share"
EXTERNAL = re.compile(r"""(?:href|src)\s*=\s*["']https?://""")


def write_offline_template() -> Path:
    """Write the "offline" Voilà template next to this script; return its folder."""
    import voila

    lab = None
    for base in (Path(sys.prefix) / "share" / "jupyter", Path(voila.__file__).resolve().parents[3] / "share" / "jupyter"):
        if (base / "voila" / "templates" / "lab" / "index.html.j2").is_file():
            lab = base / "voila" / "templates" / "lab" / "index.html.j2"
            break
    if lab is None:
        raise SystemExit("cannot find Voilà's lab template (is voila installed?)")
    text = "".join(line for line in lab.read_text(encoding="utf-8").splitlines(True)
                   if not EXTERNAL.search(line))
    if EXTERNAL.search(text):
        raise SystemExit("the offline template still links an external address")
    folder = SHARE / "voila" / "templates" / "offline"
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "index.html.j2").write_text(text, encoding="utf-8")
    (folder / "conf.json").write_text(json.dumps({"base_template": "lab"}) + "\n", encoding="utf-8")
    return folder


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--port", type=int, default=8866)
    args = parser.parse_args(argv)
    write_offline_template()
    env = dict(os.environ)
    env["JUPYTER_PATH"] = os.pathsep.join([str(SHARE), *filter(None, [env.get("JUPYTER_PATH")])])
    env.setdefault("MPLBACKEND", "Agg")
    cmd = [sys.executable, "-m", "voila", str(HERE / "csps.ipynb"), "--no-browser", f"--port={args.port}",
           "--Voila.ip=127.0.0.1", "--template=offline",
           "--MappingKernelManager.cull_interval=10", "--MappingKernelManager.cull_idle_timeout=120"]
    os.execvpe(cmd[0], cmd, env)
    return 0


if __name__ == "__main__":
    sys.exit(main())
