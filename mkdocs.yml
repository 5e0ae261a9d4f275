site_name: ltlrl
site_description: Learn control policies that maximise the probability of satisfying LTL tasks on uncertain MDPs, with exact verification.
docs_dir: docs
site_dir: site
strict: true
# The reward-density sweep's own records (ltlrl reproduce writes them; git-ignored).
exclude_docs: |
  reproduce/sweeps/

theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Models and formats: models.md
  - Tasks and automata: tasks.md
  - Checking a model exactly: checking.md
  - Learning and recipes: learning.md
  - Certificates: certificates.md
  - Your runs, kept: runs.md
  - Environments: environments.md
  - Sweeps: sweeps.md
  - Benchmarks: benchmarks.md
  - Reproducing the paper:
      - Gallery: gallery.md
      - Report: reproduce/report.md
  - API reference: api.md
  - Changelog: changelog.md

# Every "<!-- table: NAME -->" line becomes benchmarks/tables.py's render(NAME).
hooks:
  - benchmarks/docs_hook.py

markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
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
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            heading_level: 2
            members_order: source
            docstring_style: google
            show_if_no_docstring: false
            filters: ["!^_"]

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
