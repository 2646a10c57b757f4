site_name: rubdyn
site_description: Nonlinear rotor/stator rub dynamics of a windmilling aero-engine on a flexible wing
docs_dir: docs
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - toc.follow

nav:
  - Overview: index.md
  - Theory: theory.md
  - Command line: cli.md
  - Configuration: config.md
  - Examples: examples.md
  - API reference:
      - Top-level API: api/index.md
      - config: api/config.md
      - model: api/model.md
      - timeint: api/timeint.md
      - hb: api/hb.md
      - analysis: api/analysis.md
      - validation: api/validation.md
      - post: api/post.md
      - io and errors: api/io.md
      - plots: api/plots.md
  - Reproduction report: reproduction_report.md
  - Scaling: scaling.md
  - Changelog: changelog.md

hooks:
  - docs/hooks.py

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.highlight
  - pymdownx.inlinehilite
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true

# MathJax ships with the site (SVG output: no font files, nothing fetched), so the
# theory page renders behind a firewall; docs/javascripts/vendor/mathjax/LICENSE.
extra_javascript:
  - javascripts/mathjax.js
  - javascripts/vendor/mathjax/tex-svg-full.js

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            separate_signature: true
            show_signature_annotations: true
            members_order: source
            filters: ["!^_"]
            heading_level: 2

exclude_docs: |
  hooks.py

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
