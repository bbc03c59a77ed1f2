# The docs site: `pip install -e '.[docs]'`, then `mkdocs serve` (or `mkdocs build --strict`).
# The reference pages are generated from the code by docs/hooks/reference.py.
site_name: bas_acc
site_description: >-
  Traffic co-simulation for adaptive cruise control with barrier-state (PIDB) controllers,
  logged to MCAP.
docs_dir: docs
strict: true

theme:
  name: material
  font: false  # no web fonts: nothing is fetched to build or to read the site
  features:
    - navigation.sections
    - navigation.indexes
    - content.code.copy

hooks:
  - docs/hooks/reference.py

exclude_docs: |
  *.py
  /hooks/

validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    unrecognized_links: warn

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.inlinehilite

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [., bas_acc]  # bas_acc: its namespace package cosim (see the hook)
          options:
            extensions:
              - docs/hooks/sphinx_roles.py:SphinxRoles
            docstring_style: numpy
            show_source: false
            show_root_heading: false
            show_root_toc_entry: false
            members_order: source
            filters: ["!^_"]
            heading_level: 2
            show_signature_annotations: true
            separate_signature: true

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - How-to:
      - how-to/index.md
      - Run a simulation: how-to/run.md
      - Add a controller: how-to/add-controller.md
      - Add a world: how-to/add-world.md
      - Add a lead profile or a disturbance: how-to/lead-and-disturbances.md
      - Run a batch on a Dask cluster: how-to/batch.md
      - Check logs in CI with JUnit: how-to/ci.md
      - Open a log or a live run in Foxglove: how-to/foxglove.md
      - Replay recorded data: how-to/replay.md
      - Run an OpenSCENARIO file: how-to/openscenario.md
      - Run bas_acc as a service for a team and its CI: how-to/serve.md
      - Inspect, plot and export a log: how-to/analyse.md
      - Add a log topic: how-to/add-topic.md
  - Reference:
      - reference/index.md
      - Command line: reference/cli.md
      - Run configuration: reference/configuration.md
      - Controllers: reference/controllers.md
      - Worlds: reference/worlds.md
      - Scenarios: reference/scenarios.md
      - Log topics: reference/log-topics.md
      - Log format: reference/log-format.md
      - Metrics and standards: reference/metrics.md
      - Python API:
          - reference/api/index.md
          - bas_acc.config: reference/api/bas_acc.config.md
          - bas_acc.plugins: reference/api/bas_acc.plugins.md
          - bas_acc.controllers: reference/api/bas_acc.controllers.md
          - bas_acc.cosim.world: reference/api/bas_acc.cosim.world.md
          - bas_acc.cosim.run: reference/api/bas_acc.cosim.run.md
          - bas_acc.log: reference/api/bas_acc.log.md
          - bas_acc.log.topics: reference/api/bas_acc.log.topics.md
          - bas_acc.analysis: reference/api/bas_acc.analysis.md
          - bas_acc.testing: reference/api/bas_acc.testing.md
          - bas_acc.batch: reference/api/bas_acc.batch.md
          - bas_acc.disturbances: reference/api/bas_acc.disturbances.md
          - bas_acc.interrupt: reference/api/bas_acc.interrupt.md
          - bas_acc.errors: reference/api/bas_acc.errors.md
  - Explanation:
      - explanation/index.md
      - The barrier state and the paper: explanation/barrier-state.md
      - What check certifies: explanation/check.md
      - String stability: explanation/string-stability.md
      - Traffic and the ring's wave: explanation/traffic.md
      - Robustness (IS³): explanation/robustness.md
      - The ISO 15622 envelope and pidb-iso: explanation/standards.md
      - How performance is measured: explanation/performance.md
