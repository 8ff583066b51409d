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
  # every lesson and exercise is executed when the book is built; "cache" re-runs only changed notebooks
  execute_notebooks: cache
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

launch_buttons:
  notebook_interface: jupyterlab

sphinx:
  # MathJax served from the book itself, so formulas render offline too
  extra_extensions:
    - sphinx-mathjax-offline
  config:
    nb_execution_raise_on_error: true
    nb_execution_show_tb: true
    nb_merge_streams: true
    suppress_warnings: ["mystnb.unknown_mime_type"]
