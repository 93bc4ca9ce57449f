# The documentation site: `make docs` generates the figures and CLI texts (docs/generate.py),
# then builds with `mkdocs build --strict` into site/.
site_name: cablers
site_description: >-
  Stochastic dynamics of moving hoist cables with a tuned mass damper: a Rust core behind a typed
  Python API.
docs_dir: docs
site_dir: site
strict: true
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
exclude_docs: |
  /model.md
  *.py
  *.csv
  *.json

theme:
  name: material
  features:
    - navigation.sections
    - navigation.indexes
    - navigation.top
    - navigation.footer
    - toc.follow
    - search.highlight
    - content.code.copy
  palette:
    - media: "(prefers-color-scheme: light)"
      scheme: default
      primary: indigo
      toggle:
        icon: material/weather-night
        name: Dark mode
    - media: "(prefers-color-scheme: dark)"
      scheme: slate
      primary: indigo
      toggle:
        icon: material/weather-sunny
        name: Light mode

plugins:
  - search
  - autorefs
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [python]
          options:
            docstring_style: numpy
            extensions:
              - docs/griffe_roles.py:SphinxRoles
            docstring_section_style: table
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_symbol_type_heading: true
            show_symbol_type_toc: true
            show_signature_annotations: true
            separate_signature: true
            signature_crossrefs: true
            merge_init_into_class: true
            show_overloads: false
            members_order: source
            filters: ["!^_"]
            heading_level: 2

markdown_extensions:
  - abbr
  - admonition
  - attr_list
  - def_list
  - footnotes
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.details
  - pymdownx.highlight:
      anchor_linenums: true
  - pymdownx.inlinehilite
  - pymdownx.snippets:
      base_path: [".", "docs"]
      check_paths: true
  - pymdownx.superfences
  - pymdownx.tabbed:
      alternate_style: true

extra_javascript:
  - javascripts/mathjax.js
  - https://cdn.jsdelivr.net/npm/mathjax@3/es5/tex-mml-chtml.js

nav:
  - Home: index.md
  - User guide:
      - Install: guide/install.md
      - Quick start: guide/quickstart.md
      - The command line: guide/cli.md
      - Run and study files: guide/run-files.md
      - Your own lift: guide/your-lift.md
      - Will the ropes hit the shaft?: guide/exceedance.md
      - Sway models and spectra: guide/sway-models.md
      - Results and errors: guide/results.md
  - Model:
      - model/index.md
      - §1 Parameters: model/01-parameters.md
      - §2 Geometry: model/02-geometry.md
      - §3 Modes: model/03-modes.md
      - §4 Deterministic model: model/04-deterministic.md
      - §5 Misprints and formulations: model/05-formulations.md
      - §6 Stochastic sway: model/06-stochastic.md
      - §7 Equivalent linearization: model/07-linearization.md
      - §8 Monte Carlo: model/08-monte-carlo.md
      - §9 N modes: model/09-multimode.md
      - §10 The moving cable (planned): model/10-moving-cable.md
      - §11 Travel profiles (planned): model/11-travel.md
      - §12 Excitation models (planned): model/12-excitation.md
      - §13 Exceedance: model/13-exceedance.md
  - API reference:
      - api/index.md
      - Parameters: api/params.md
      - Modes and matrices: api/modes.md
      - Solvers: api/solvers.md
      - Travel, sway and parking: api/models.md
      - Model building blocks: api/building-blocks.md
      - Design studies: api/design.md
      - Results: api/results.md
      - Exceedance: api/exceedance.md
      - Figures: api/plot.md
      - Run files: api/config.md
      - Errors: api/errors.md
  - Gallery: gallery.md
  - Benchmarks: benchmarks.md
  - Changelog: changelog.md
  - Contributing: contributing.md
