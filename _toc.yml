# Table of contents: paths are from the repository root.
format: jb-book
root: book/intro
parts:
  - caption: Processes with dead time
    chapters:
      - file: book/dead_time/index
        sections:
          - file: book/dead_time/models
          - file: book/dead_time/judging
  - caption: Dead-time compensators
    chapters:
      - file: book/dtc/smith
      - file: book/dtc/pid_from_fsp
  - caption: Predictive control
    chapters:
      - file: book/mpc/gpc
  - caption: Constraints
    chapters:
      - file: book/constraints/antiwindup
      - file: book/constraints/mapping
  - caption: The control signal governor
    chapters:
      - file: book/csg/csg
        sections:
          - file: book/csg/beyond
  - caption: A tool for your own process
    chapters:
      - file: book/csps/csps
  - caption: Choosing a controller
    chapters:
      - file: book/choosing/choosing
        sections:
          - file: book/choosing/which_controller
          - file: book/choosing/constrained
  - caption: Exercises
    chapters:
      - file: exercises/01_dead_time
      - file: exercises/02_smith
      - file: exercises/03_pid_from_fsp
      - file: exercises/04_gpc
      - file: exercises/05_antiwindup
      - file: exercises/06_mapping
      - file: exercises/07_csg
  - caption: Appendix
    chapters:
      - file: book/errata
      - file: book/instructors
      - file: docs/architecture
      - file: docs/codegen
