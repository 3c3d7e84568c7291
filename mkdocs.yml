# The documentation site: `pip install '.[docs]'`, then `mkdocs serve -a 127.0.0.1:8000` (the
# local preview) or `mkdocs build --strict` (what .ci/run checks: no broken link, no missing
# reference, built offline). The results pages' tables are rendered from docs/results/ by
# tools/pages.py and checked by tests/results/test_results_pages.py.
site_name: odin-sim
site_description: A MuJoCo simulation of the spherical ODIN AUV and a check of the region-boundary super-twisting controller's claims
docs_dir: docs
site_dir: site
repo_url: null
edit_uri: ""
use_directory_urls: true

theme:
  name: material
  font: false  # no web fonts: the site is built and read offline
  features:
    - navigation.sections
    - navigation.top
    - navigation.footer
    - search.highlight
    - content.code.copy
    - toc.follow

extra_css:
  - stylesheets/extra.css

hooks:
  - tools/mkdocs_hooks.py

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [build/api-source]  # tools/mkdocs_hooks.py lays it out from pyproject.toml
          options:
            extensions:
              - tools/griffe_roles.py:SphinxRolesToMarkdown
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            heading_level: 3
            members_order: source
            filters: ["!^_"]
            show_signature_annotations: true
            separate_signature: true

markdown_extensions:
  - toc:
      permalink: true
  - tables
  - admonition
  - attr_list
  - pymdownx.superfences
  - pymdownx.details

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Concepts:
      - Frames: concepts/frames.md
      - The formulation: formulation.md
      - The closed loop and its stages: concepts/closed-loop.md
      - Metrics: concepts/metrics.md
      - Departures from the printed paper: concepts/departures.md
  - How-to guides:
      - Write a controller: how-to/controller.md
      - Add a stage to the loop: adding-a-stage.md
      - Scenarios, overrides and the CLI: how-to/scenarios.md
      - Campaigns: how-to/campaigns.md
      - Run on a cluster: how-to/cluster.md
      - Tune gains: how-to/tuning.md
      - Realistic sensing: how-to/sensing.md
      - Sensor models and the estimator: sensing.md
      - Thruster faults: how-to/faults.md
      - Long missions: how-to/long-missions.md
      - The Gymnasium environments: how-to/gymnasium.md
  - Results:
      - results/index.md
      - The paper's comparison: results/paper.md
      - 50-seed campaigns: results/monte-carlo.md
      - Envelope and sensitivity: results/envelope.md
      - Tuning: results/tuned-gains.md
      - Thruster faults: results/thruster-faults.md
      - Realistic sensing: results/sensed.md
      - The survey mission: results/survey.md
      - A learned policy: results/learned_policy/summary.md
      - Campaign tables:
          - paper-monte-carlo: results/campaigns/paper-monte-carlo/summary.md
          - current-envelope: results/campaigns/current-envelope/summary.md
          - paper-sensitivity: results/campaigns/paper-sensitivity/summary.md
          - thruster-faults: results/campaigns/thruster-faults/summary.md
          - thruster-faults, by thruster: results/campaigns/thruster-faults/faults.md
  - Verification: verification.md
  - Performance: performance.md
  - API reference:
      - Runs: api/runs.md
      - Controller interface: api/control-interface.md
      - Simulator: api/simulator.md
  - Known limits: limits.md
  - Changelog: changelog.md
