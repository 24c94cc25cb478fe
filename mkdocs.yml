# The docs site: `mkdocs build --strict` (tests/test_docs_site.py runs it; the `docs` extra installs
# MkDocs, Material and mkdocstrings). Generated pages: docs/reference/options.md
# (scripts/options_reference.py), docs/reference/cli.md (scripts/cli_reference.py) and
# docs/results/ (benchmarks/results_pages.py).
site_name: uvs
site_description: Uncalibrated visual servoing of robot arms
repo_name: uvs
docs_dir: docs
site_dir: site
strict: true
hooks:
  - scripts/docs_hooks.py

theme:
  name: material
  features:
    - navigation.sections
    - navigation.indexes
    - content.code.copy
    - search.suggest

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

nav:
  - Home: index.md
  - Get started: getting-started.md
  - Concepts:
      - How uvs is built: architecture.md
      - Pipelines and options: pipelines.md
      - Record format: record-format.md
  - Stages and plugins:
      - Writing a plugin: plugins.md
      - Features: features.md
      - Estimators: estimators.md
      - Projected world: projected.md
  - Tasks:
      - Moving targets: tracking.md
      - Eye-to-hand: eye-to-hand.md
      - Joint limits and large rotations: limits.md
  - Hardware:
      - Arms and cameras: hardware.md
      - Serial protocol: serial-protocol.md
      - Realtime schedule: realtime.md
  - Faults and safety:
      - Safety: safety.md
      - Fault injection: faults.md
  - Benchmarking:
      - Benchmarking and tuning: benchmarking.md
      - Tuning with uvs tune: tune.md
      - Results:
          - results/index.md
          - Suites: results/suites.md
          - Benchmarks: results/benchmarks.md
          - Eye-to-hand: results-eye-to-hand.md
          - Canonical tasks: results-canonical.md
          - Marker targets: results-markers.md
          - "Marker targets: camera faults": results-markers-faults.md
          - "Marker targets: eye-to-hand": results-markers-eye-to-hand.md
  - Watch, export, learn: view-export-gym.md
  - Testing: testing.md
  - Troubleshooting: troubleshooting.md
  - Reference:
      - Options: reference/options.md
      - Command line: reference/cli.md
      - Python API: reference/api.md
