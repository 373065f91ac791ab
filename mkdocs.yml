site_name: blfquad
site_description: Finite-time adaptive quantized BLF control of a quadrotor, reference implementation and test bench
docs_dir: docs
site_dir: site
strict: true
hooks:
  - mkdocs_hooks.py

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.inlinehilite
  - pymdownx.superfences

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            allow_inspection: false  # static analysis only: building the docs imports and compiles nothing
            docstring_style: google
            members_order: source
            filters: ["!^_"]
            show_source: true
            show_signature_annotations: true
            separate_signature: true
            merge_init_into_class: true

validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    unrecognized_links: warn

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Your first controller: controller.md
  - Scenarios: scenarios.md
  - Command line: cli.md
  - result.json: result-schema.md
  - Batch studies: batch.md
  - Results: results.md
  - Ablation: ablation.md
  - Evidence: evidence.md
  - Reproducibility: reproducibility.md
  - Faults: faults.md
  - Sensing and estimation: sensing.md
  - Sensing figures: sensing-figures.md
  - RotorPy cross-check: rotorpy.md
  - Our controllers in RotorPy: rotorpy-adapter.md
  - Gymnasium environment: gym.md
  - Performance: performance.md
  - Flying it: flying-it.md
  - Architecture: architecture.md
  - The paper and the code:
      - Derivation: derivation.md
      - What Theorem 1 guarantees: theorem1.md
      - The barrier boundary: boundary.md
      - The quantizer: quantizer.md
      - FLS-PID: fls_pid.md
      - Rotor lag, sensing delay, ftaqc-lag: actuator-lag.md
      - ftaqc-lag results: ftaqc-lag-results.md
      - Actuation (a vehicle's view): actuation.md
      - Actuation targets: actuation-targets.md
      - Actuation on held-out draws: actuation-heldout.md
      - Actuation ablation: actuation-ablation.md
      - "Actuation: the theorem's constants": actuation-theorem-numbers.md
      - Predictions (2026-12-22): predictions/2026-12-22-actuation.md
      - Their results: predictions/2026-12-22-actuation-results.md
      - Predictions (item 11): predictions/2026-12-22-tilt.md
      - Their results (item 11): predictions/2026-12-22-tilt-results.md
  - API reference:
      - The package: api/index.md
      - Simulation: api/simulation.md
      - Scenarios: api/scenarios.md
