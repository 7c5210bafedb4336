site_name: pkm-kinematics
site_description: Kinematic design of parallel kinematic machines on Pinocchio
docs_dir: docs
site_dir: site
# No site_url and no repository links: the site is built and read locally (open site/index.html).
use_directory_urls: false
strict: true
# broken links, and links to a heading that does not exist, fail the strict build
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
exclude_docs: |
  _hooks/
  _snippets/

theme:
  name: material
  font: false          # no web fonts: the site works offline
  features:
    - navigation.sections
    - navigation.indexes
    - content.code.copy
    - search.highlight
  palette:
    - scheme: default
      primary: indigo

# docs/_hooks/pkmdocs.py generates, so they never drift from the code: the CLI reference (from
# pkm.cli.main.build_parser()), one API page per public module of pkm/, and the tutorial pages
# (the notebooks of notebooks/); it also appends those pages to the nav below.
hooks:
  - docs/_hooks/pkmdocs.py

nav:
  - Home: index.md
  - The model: model.md
  - Closure sidecar format: sidecar.md
  - Community-format robots: community.md
  - Limits and exit statuses: limits.md
  - Generic analysis: analysis.md
  - Dimensional synthesis: synthesis.md
  - Command line: cli.md
  - Examples: examples.md
  - Changelog: changelog.md

plugins:
  - search
  - mkdocs-jupyter:
      execute: false
      include_source: true
      ignore_h1_titles: true
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            docstring_options:
              # Type hints are mypy's business, not the docstrings' (41 parameters lack them today).
              warn_missing_types: false
              # Docstring problems (a parameter not in the signature, grouped parameters "rho1, rho2:", a
              # Raises entry without "Error: description") fail the strict build.
              warnings: true
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_symbol_type_heading: true
            members_order: source
            filters: ["!^_"]
            show_if_no_docstring: false
            merge_init_into_class: true
            separate_signature: true
            show_signature_annotations: true
            heading_level: 1

markdown_extensions:
  - admonition
  - def_list
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
