site_name: pvtol
site_description: The PVTOL aircraft, the Fantoni-Lozano-Castillo stabilizing law, and a compiled batch simulator
docs_dir: docs
# the figures of the paper, gallery and controller pages are made by the build (markdown-exec and
# docs/_scripts/); the PNGs in docs/ are the README's and are not part of the site (/*.png: those at
# the top of docs/ only, so that the theme's own images, its favicon among them, stay in the site)
exclude_docs: |
  _scripts/
  /*.png
strict: true
# pages are files (getting-started.html, not getting-started/): with the offline plugin below, the built
# site works opened from disk (file://), every internal link naming a file
use_directory_urls: false
validation:
  nav:
    omitted_files: warn
    not_found: warn
    absolute_links: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn

theme:
  name: material
  font: false            # no web fonts: the build and the site work offline
  features:
    - navigation.sections
    - navigation.indexes
    - content.code.copy
  palette:
    scheme: default

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.superfences
  - pymdownx.tabbed:
      alternate_style: true
  # $...$ and $$...$$ as math, rendered in the browser by KaTeX, served from the site itself (docs/javascripts/)
  - pymdownx.arithmatex:
      generic: true

extra_javascript:
  - javascripts/katex/katex.min.js
  - javascripts/katex/contrib/auto-render.min.js
  - javascripts/katex-render.js
extra_css:
  - javascripts/katex/katex.min.css

plugins:
  - search
  # mkdocs-material's built-in plugin: search and navigation without a web server
  - offline
  - gen-files:
      scripts:
        - docs/_scripts/gen_controllers.py
        - docs/_scripts/gen_cli.py
        - docs/_scripts/gen_api.py
  - literate-nav:
      nav_file: SUMMARY.md
  - markdown-exec
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            # numpydoc sections (Parameters, Returns, Raises) rendered as tables; tests/test_docstrings.py
            # parses every public docstring with the same parser
            docstring_style: numpy
            docstring_section_style: table
            docstring_options:
              warn_missing_types: false
            merge_init_into_class: true
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_signature_annotations: false
            separate_signature: true
            members_order: source
            filters: ["!^_"]
            show_if_no_docstring: true
            heading_level: 2

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - The paper:
      - paper/model-and-law.md
      - paper/simulation.md
      - paper/claims-at-scale.md
  - Controllers: controllers/
  - Guides:
      - guides/library.md
      - guides/own-controller.md
      - guides/sampling-limits-noise-delay.md
      - guides/dask.md
      - guides/results-folders.md
      - guides/si-units.md
      - guides/python-control.md
      - guides/gymnasium.md
      - guides/notebooks.md
  - Gallery:
      - gallery/index.md
      - gallery/animations.md
  - Reference:
      - reference/command-line.md
      - CLI reference: reference/cli.md
      - API reference: reference/api/
  - About:
      - about/promises.md
      - about/speed.md
      - about/design.md
      - about/decisions.md
