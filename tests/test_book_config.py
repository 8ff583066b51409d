"""The book's configuration: every page in the table of contents exists, every lesson and exercise
is in it, and the build cannot sweep in virtual environments, build output or caches."""

from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]


def _toc_files(node):
    if isinstance(node, dict):
        for key, value in node.items():
            if key in ("root", "file"):
                yield value
            else:
                yield from _toc_files(value)
    elif isinstance(node, list):
        for item in node:
            yield from _toc_files(item)


def _resolve(stem):
    for ext in (".md", ".ipynb"):
        if (ROOT / f"{stem}{ext}").exists():
            return ROOT / f"{stem}{ext}"
    return None


def test_every_toc_entry_exists():
    toc = yaml.safe_load((ROOT / "_toc.yml").read_text())
    missing = [f for f in _toc_files(toc) if _resolve(f) is None]
    assert not missing


def test_every_lesson_and_exercise_is_in_the_toc():
    toc = set(_toc_files(yaml.safe_load((ROOT / "_toc.yml").read_text())))
    pages = [p for p in (ROOT / "book").rglob("*") if p.suffix in (".md", ".ipynb") and ".ipynb_checkpoints" not in p.parts]
    pages += list((ROOT / "exercises").glob("*.ipynb"))
    absent = [str(p.relative_to(ROOT)) for p in pages if str(p.relative_to(ROOT).with_suffix("")) not in toc]
    assert not absent


def test_build_excludes_environments_and_caches():
    cfg = yaml.safe_load((ROOT / "_config.yml").read_text())
    assert cfg["only_build_toc_files"] is True
    excluded = set(cfg["exclude_patterns"])
    for pattern in ("_build", ".venv", "venv", "**/.ipynb_checkpoints", "exercises/solutions", "src", "tests"):
        assert pattern in excluded, pattern
    assert cfg["sphinx"]["config"]["nb_execution_raise_on_error"] is True


def test_every_lesson_starts_with_the_install_cell_of_config_yml():
    """The Colab install cell: in step with _config.yml, hidden from the book, skipped where the package is."""
    import importlib.util
    import sys

    from IPython.core.inputtransformer2 import TransformerManager

    sys.path.insert(0, str(ROOT / "tools"))
    try:
        import book_home
    finally:
        sys.path.pop(0)
    assert book_home.sync(check=True) == [], "run python tools/book_home.py"
    import nbformat

    for path in book_home.lessons():
        first = nbformat.read(path, as_version=4).cells[0]
        assert {"colab-install", "remove-cell"} <= set(first.metadata["tags"]), path
    with_url = book_home.install_cell_source("https://github.com/someone/deadtime")
    assert '%pip install -q "deadtime @ git+https://github.com/someone/deadtime"' in with_url
    # here the package is present: the cell, as IPython runs it, installs nothing and raises nothing
    assert importlib.util.find_spec("deadtime") is not None
    for source in (with_url, book_home.install_cell_source(None)):
        code = TransformerManager().transform_cell(source)
        calls = []
        exec(compile(code, "<install cell>", "exec"),
             {"get_ipython": lambda: type("IP", (), {"run_line_magic": lambda self, *a: calls.append(a)})()})
        assert calls == []


def test_launch_links_once_the_book_has_a_home(tmp_path):
    """With repository.url and the launch URLs set in _config.yml, the lesson pages link to Binder and Colab."""
    import re
    import subprocess
    import sys

    cfg = yaml.safe_load((ROOT / "_config.yml").read_text(encoding="utf-8"))
    cfg["repository"] = {"url": "https://github.com/someone/deadtime", "branch": "main"}
    cfg["launch_buttons"].update({"binderhub_url": "https://mybinder.org",
                                  "colab_url": "https://colab.research.google.com"})
    cfg["execute"]["execute_notebooks"] = "off"                  # the links do not need the outputs
    cfg["sphinx"]["local_extensions"] = {"offline_book": str(ROOT / "book" / "_ext")}
    cfg["sphinx"]["config"]["html_static_path"] = [str(ROOT / "book" / "_static")]
    config = tmp_path / "_config.yml"
    config.write_text(yaml.safe_dump(cfg), encoding="utf-8")
    subprocess.run([sys.executable, "-c", "from jupyter_book.cli.main import main; main()", "build", str(ROOT),
                    "--config", str(config),
                    "--path-output", str(tmp_path / "out")], check=True, capture_output=True, timeout=600)
    page = (tmp_path / "out" / "_build" / "html" / "book" / "dead_time" / "judging.html").read_text(encoding="utf-8")
    links = set(re.findall(r'href="(https://(?:mybinder|colab)[^"]+)"', page))
    assert links == {
        "https://mybinder.org/v2/gh/someone/deadtime/main?urlpath=lab/tree/book/dead_time/judging.ipynb",
        "https://colab.research.google.com/github/someone/deadtime/blob/main/book/dead_time/judging.ipynb",
    }
