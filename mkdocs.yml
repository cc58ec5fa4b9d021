site_name: ompl_terrain
site_description: Near time-optimal path planning for a 4WD ground vehicle over LiDAR terrain, as an OMPL plugin
repo_name: ompl_terrain
docs_dir: docs
strict: true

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
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.highlight
  - pymdownx.superfences

extra_javascript:
  - javascripts/mathjax.js
  - https://cdn.jsdelivr.net/npm/mathjax@3/es5/tex-mml-chtml.js

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            members_order: source
            heading_level: 2
            filters: ["!^_"]

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - User guide:
      - Scenario files: guide/scenarios.md
      - Planning on your own map: guide/own-map.md
      - The command line: guide/cli.md
      - Outputs: guide/outputs.md
      - Benchmark campaigns: guide/campaigns.md
      - The Python API: guide/python-api.md
      - Raw OMPL: guide/raw-ompl.md
  - Concepts:
      - The vehicle model: concepts/model.md
      - The envelope: concepts/envelope.md
      - The body: concepts/body.md
      - Surface layers: concepts/surfaces.md
      - The trajectory pipeline: concepts/trajectory.md
      - Heuristics and the anytime scheme: concepts/heuristics.md
  - API reference:
      - Public API: reference/api.md
      - Planner parameters: reference/planner-parameters.md
  - Benchmarks:
      - About the figures: benchmarks/index.md
      - The search kernel: benchmarks/kernel.md
      - Real maps at scale: benchmarks/scale.md
      - A first path first: benchmarks/first-path.md
      - Mosaics: benchmarks/mosaics.md
      - The envelope: benchmarks/envelope.md
      - The footprint: benchmarks/footprint.md
      - Surface layers: benchmarks/surfaces.md
      - The trajectory: benchmarks/trajectory.md
      - Overheads: benchmarks/overheads.md
      - Planners compared: benchmarks/planners.md
  - Reliability: reliability.md
  - Development:
      - Architecture: development/architecture.md
      - Kernel rules: development/kernels.md
      - Extending: development/extending.md
      - Measuring side by side: development/measuring.md
      - Documentation: development/docs.md
