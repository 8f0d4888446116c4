# The documentation site: `pip install -e ".[docs]"`, then `mkdocs build --strict` (CI) or
# `mkdocs serve`. The configuration and CLI references, the pages included from README.md and
# docs/model.md, and the example notebook are generated at build time (docs/gen/*.py).
site_name: tcpa
site_description: Finite-element simulation of twisted and coiled polymer actuators
docs_dir: docs
site_dir: site
strict: true

# the generator scripts are run by mkdocs-gen-files, not published
exclude_docs: |
  gen/

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - toc.follow
  palette:
    - media: "(prefers-color-scheme: light)"
      scheme: default
      toggle: { icon: material/brightness-7, name: Dark mode }
    - media: "(prefers-color-scheme: dark)"
      scheme: slate
      toggle: { icon: material/brightness-4, name: Light mode }

markdown_extensions:
  - admonition
  - attr_list
  - def_list
  - footnotes
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.highlight
  - pymdownx.inlinehilite
  - pymdownx.superfences

plugins:
  - search
  - gen-files:
      scripts:
        - docs/gen/pages.py
        - docs/gen/config_reference.py
        - docs/gen/cli_reference.py
  - mkdocs-jupyter:
      include: ["notebook.ipynb"]
      execute: true          # the outputs are computed at every build (a coarse coil, seconds)
      allow_errors: false
      cache: false           # its cache key is the notebook alone, not the tcpa code it runs
      include_source: true
      ignore_h1_titles: true # the nav's title, not the notebook's first heading
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            extensions:
              - docs/gen/griffe_examples.py:ExampleSections
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            filters: ["!^_"]
            heading_level: 2

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - The model:
      - The model as implemented: model.md
      - Load modes: load-modes.md
      - The helical-periodic cell: periodic-cell.md
  - Configuration reference: config.md
  - Command line: cli.md
  - Python API:
      - tcpa: api/tcpa.md
      - tcpa.results: api/results.md
      - tcpa.fem.model: api/fem-model.md
      - tcpa.studies: api/studies.md
      - tcpa.maps: api/maps.md
      - tcpa.heating: api/drive.md
      - tcpa.render: api/render.md
  - Studies: studies.md
  - Design maps and search: maps.md
  - Electrical drive: drive.md
  - Measured fiber data and calibration: calibration.md
  - Verification: verification.md
  - Status: status.md
  - Results in ParaView: paraview.md
  - Example notebook: notebook.ipynb
