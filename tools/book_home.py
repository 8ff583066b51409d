"""Keep every lesson's first cell, the one that installs the package on Colab, in step with _config.yml.

    python tools/book_home.py            # write the install cells from _config.yml's repository.url
    python tools/book_home.py --check    # CI: fail if a lesson's install cell is missing or stale

A lesson opened on Colab (or on any machine without the course's package) installs ``deadtime``
from the course's repository before anything else; where the package is present the cell does
nothing. The repository's address is set in one place, ``repository.url`` in ``_config.yml`` (with
the launch buttons); until it is set the cell says how to install the package instead. The cell is
tagged ``remove-cell``, so the HTML book does not show it.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import nbformat
import yaml

ROOT = Path(__file__).resolve().parents[1]
TAG = "colab-install"


def repository_url(config: Path = ROOT / "_config.yml") -> str | None:
    """The course's repository address from _config.yml, or None while it is not set."""
    data = yaml.safe_load(config.read_text(encoding="utf-8")) or {}
    url = (data.get("repository") or {}).get("url")
    return str(url).strip() or None if url else None


def install_cell_source(url: str | None) -> str:
    """The first cell of every lesson for the repository ``url`` (None: not published yet)."""
    head = ("# On Colab (or any machine without the course's package) this installs it first; elsewhere it does "
            "nothing.\nimport importlib.util\n\nif importlib.util.find_spec(\"deadtime\") is None:\n")
    if url:
        return head + f'    %pip install -q "deadtime @ git+{url}"'
    return head + ('    raise ModuleNotFoundError("the deadtime package is missing: install it from the course\'s folder '
                   'with `pip install -r requirements.txt`")')


def lessons() -> list[Path]:
    """The lesson notebooks of the book."""
    return sorted((ROOT / "book").rglob("*.ipynb"))


def sync(check: bool = False) -> list[str]:
    """Write (or, with ``check``, compare) the install cell of every lesson; return the stale ones."""
    want = install_cell_source(repository_url())
    stale = []
    for path in lessons():
        nb = nbformat.read(path, as_version=4)
        first = nb.cells[0] if nb.cells else None
        has = first is not None and TAG in first.get("metadata", {}).get("tags", [])
        if has and first.source == want:
            continue
        stale.append(str(path.relative_to(ROOT)))
        if check:
            continue
        cell = nbformat.v4.new_code_cell(want)
        cell.metadata["tags"] = [TAG, "remove-cell"]
        cell["id"] = "colab-install"
        if has:
            nb.cells[0] = cell
        else:
            nb.cells.insert(0, cell)
        nbformat.write(nb, path)
    return stale


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="write nothing; fail if a cell is missing or stale")
    args = parser.parse_args(argv)
    stale = sync(check=args.check)
    for name in stale:
        print(("stale " if args.check else "updated ") + name, file=sys.stderr if args.check else sys.stdout)
    return 1 if (args.check and stale) else 0


if __name__ == "__main__":
    sys.exit(main())
