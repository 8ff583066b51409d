"""A small Sphinx extension for the course's book: pages that load nothing from outside and read well.

* Every ``<script>`` is added to a page once: jupyter-book registers sphinx-thebe's configuration
  script twice, which makes the browser report "Identifier 'THEBE_JS_URL' has already been declared".
* The pydata theme is given a default colour mode, so that it does not log "Got invalid theme mode".
* ``book.css`` (wide tables scroll inside their own box instead of widening the page) is added.

The widget manager and require.js that myst-nb would load from CDNs are switched off in _config.yml
(``nb_ipywidgets_js: {}``): the HTML book shows the explorers as grids of figures switched by CSS
(``deadtime.widgets.grid_explorer``), and their live widgets belong to JupyterLab.
"""

from __future__ import annotations


def _dedupe_scripts(app, pagename, templatename, context, doctree):
    scripts = context.get("script_files")
    if not scripts:
        return
    seen, unique = set(), []
    for js in scripts:
        # the same file, or the same inline body (registered once with filename None and once with "")
        key = (getattr(js, "filename", js) or "", str(getattr(js, "attributes", {}).get("body", "")))
        if key in seen:
            continue
        seen.add(key)
        unique.append(js)
    scripts[:] = unique


def setup(app):
    app.connect("html-page-context", _dedupe_scripts, priority=900)
    app.add_css_file("book.css")
    app.config.html_context.setdefault("default_mode", "light")
    return {"parallel_read_safe": True, "parallel_write_safe": True}
