site_name: xmorph
site_description: Cross-morphology imitation learning by state alignment (SAIL, ICLR 2020)
docs_dir: docs
strict: true
# generated tables (benchmarks/tables.py) that the pages embed; the files themselves are data
exclude_docs: |
  results/
theme:
  name: readthedocs
nav:
  - Getting started: index.md
  - User guide: guide.md
  - Concepts and SAIL: sail.md
  - Where xmorph departs, and why: why-defaults.md
  - Architecture: architecture.md
  - Reference:
      - Command line: reference/cli.md
      - Python API: reference/api.md
  - Experiments:
      - Point -> ant in the maze: experiments/antmaze.md
      - Dynamics mismatch: experiments/mismatch.md
      - Standard imitation benchmark: experiments/standard.md
      - Other measurements: experiments/measurements.md
  - Reproducing the results: reproducing.md
  - FAQ: faq.md
hooks:
  - docs/hooks.py
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            members_order: source
            merge_init_into_class: true
            show_signature_annotations: true
            separate_signature: true
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
  - pymdownx.superfences
validation:
  omitted_files: warn
  absolute_links: info
  unrecognized_links: warn
  anchors: warn
