# Jupyter Book 1.x configuration (Sphinx). Build with:  jupyter-book build .
title: "deadtime: controlling processes with dead time, constraints and modelling errors"
author: The deadtime course authors
copyright: "2026"
logo: ""
only_build_toc_files: true
exclude_patterns:
  - _build
  - .venv
  - venv
  - env
  - .env
  - "**/site-packages"
  - "**/.ipynb_checkpoints"
  - src
  - tests
  - bench
  - tools
  - apps
  - test-artifacts
  - .ci
  - .git
  - .hypothesis
  - .pytest_cache
  - "**/__pycache__"
  - "*.egg-info"
  - "exercises/solutions"
  - README.md

execute:
  # every lesson is executed when the book is built ("cache" re-runs only changed notebooks); the
  # exercises are shown as students get them (statement and code to fill in, no "0 points" output)
  execute_notebooks: cache
  exclude_patterns:
    - "exercises/*"
  timeout: 300
  allow_errors: false

parse:
  myst_enable_extensions:
    - dollarmath
    - amsmath
    - colon_fence

html:
  use_repository_button: false
  use_issues_button: false
  home_page_in_navbar: true

# Launch buttons appear once the course has a public home: set the repository's url (and, for
# Binder or a JupyterHub, their address) here, in this one place. Binder builds from the root's
# requirements.txt, which installs the package too (-e .); after setting the url, run
# `python tools/book_home.py` (each lesson's Colab install cell). See book/instructors.md.
# repository:
#   url: https://github.com/<you>/deadtime
#   branch: main
launch_buttons:
  notebook_interface: jupyterlab
  # binderhub_url: https://mybinder.org
  # jupyterhub_url: https://your-hub.example.org

sphinx:
  # MathJax served from the book itself, so formulas render offline too; offline_book (book/_ext):
  # each script once, a default colour mode, and book/_static/book.css
  extra_extensions:
    - sphinx-mathjax-offline
  local_extensions:
    offline_book: book/_ext
  config:
    html_static_path: ["book/_static"]
    # no widget manager or require.js from CDNs: the HTML book's explorers are CSS-switched grids
    nb_ipywidgets_js: {}
    nb_execution_raise_on_error: true
    nb_execution_show_tb: true
    nb_merge_streams: true
    suppress_warnings: ["mystnb.unknown_mime_type"]
