site_name: fduvlm
site_description: Frequency-domain-inspired unsteady vortex lattice method with exact gradients
docs_dir: docs
exclude_docs: |
  hooks/
site_dir: site
strict: true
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
  palette:
    primary: indigo
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Tutorials:
      - Steady wings and lifting-line theory: tutorials/steady-wing.md
      - Plunging wings and Theodorsen: tutorials/plunging-wing.md
      - Rotors in climb and hover: tutorials/rotor.md
      - Free and force-free wakes: tutorials/wakes.md
      - OpenMDAO rotor design: tutorials/mdo.md
      - casadi and IPOPT: tutorials/casadi.md
  - How to choose N, mesh, dt and wake: choosing.md
  - Case files: case_files.md
  - OpenMDAO guide: openmdao.md
  - Parallel runs (MPI, devices): parallel.md
  - API reference:
      - fduvlm: api/fduvlm.md
      - fduvlm.cases: api/cases.md
      - Wakes (free, force-free): api/wakes.md
      - fduvlm.openmdao: api/openmdao.md
      - fduvlm.casadi: api/casadi.md
      - fduvlm.reference: api/reference.md
      - Parameters and analytic results: api/parameters.md
  - Verification and benchmarks: benchmarks.md
  - Theory: theory.md
hooks:
  - docs/hooks/mathjax.py
extra_javascript:
  - javascripts/mathjax.js
  - javascripts/tex-svg.js
markdown_extensions:
  - pymdownx.arithmatex:
      generic: true
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
            show_if_no_docstring: false
            heading_level: 2
