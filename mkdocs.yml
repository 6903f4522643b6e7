site_name: flexchain
site_description: Flexible robot links as chains of rigid segments with torsional springs.
repo_name: flexchain
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  *.py
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - toc.follow
  palette:
    - scheme: default
      primary: indigo
markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
extra_css:
  - css/extra.css
extra_javascript:
  - js/mathjax-config.js
  - https://cdn.jsdelivr.net/npm/mathjax@3/es5/tex-mml-chtml.js
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            extensions:
              - docs/sphinx_roles.py:SphinxRoles
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            show_submodules: true
            filters: ["!^_"]
            heading_level: 2
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Guides:
      - Beams and links: guides/beams-and-links.md
      - Arms and hubs: guides/arms-and-hubs.md
      - Statics: guides/statics.md
      - Vibration and linear models: guides/vibration.md
      - Simulation: guides/simulation.md
      - Real robots: guides/real-robots.md
      - Export: guides/export.md
      - The viewer: guides/viewer.md
      - Command line and TOML spec: guides/cli.md
      - Control and identification: guides/control-and-identification.md
  - Theory:
      - The discretization: theory/discretization.md
      - Spatial bending and torsion: theory/spatial.md
      - The integrators: theory/integrators.md
  - Validation:
      - validation/index.md
      - Dynamics error grid: validation/dynamics.md
  - The seed paper:
      - paper.md
      - Errata: paper_errata.md
  - API reference:
      - api/index.md
      - flexchain: api/flexchain.md
      - flexchain.flexmodel: api/flexmodel.md
      - flexchain.description: api/description.md
      - flexchain.chain: api/chain.md
      - flexchain.io: api/io.md
      - flexchain.export: api/export.md
      - flexchain.model: api/model.md
      - flexchain.analysis: api/analysis.md
      - flexchain.view: api/view.md
      - flexchain.robots: api/robots.md
      - flexchain.identify: api/identify.md
      - flexchain.control: api/control.md
      - flexchain.cli: api/cli.md
      - flexchain.analytic: api/analytic.md
      - flexchain.errors: api/errors.md
      - flexchain.limits: api/limits.md
      - flexchain.units: api/units.md
      - flexchain.paper: api/paper.md
  - Project:
      - Testing: testing.md
      - Architecture: architecture.md
