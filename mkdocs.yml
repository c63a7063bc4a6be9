site_name: armswing-mj
site_description: Arm swing in optimal planar biped walking, on MuJoCo (a reproduction and extension of Kaddar, Aoustin and Chevallereau 2015)
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - The model and the problem: spec.md
  - Limits and problem variants: limits.md
  - The optimiser: optimiser.md
  - The validator: validator.md
  - The gymnasium environment: env.md
  - RL on the env: rl/index.md
  - The command line: cli.md
  - Results: results.md
  - Push robustness: robustness.md
  - Reproducibility and benchmarks: reproducibility.md
  - The package: package.md
  - Design decisions: decisions.md
  - Data folders: data.md
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          options:
            docstring_style: null
            show_source: false
            show_root_heading: true
            heading_level: 3
            members_order: source
hooks:
  - scripts/docs_hooks.py
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
validation:
  nav:
    omitted_files: info
  links:
    not_found: warn
    absolute_links: info
    unrecognized_links: info
