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
  - caption: Exercises
    chapters:
      - file: exercises/01_dead_time
  - caption: Appendix
    chapters:
      - file: book/errata
      - file: book/instructors
      - file: docs/architecture
