# The cpt manual: `make docs` builds it into build/site with `mkdocs build --strict`.
# Why mkdocs + material: Markdown stays Markdown (the pages read the same on GitHub), the existing
# docs/*.md already were Markdown, and --strict turns every warning into an error (tests/test_docs.py).
site_name: cpt manual
site_description: Chemical plume tracing by an AUV on ROS 2 Jazzy
docs_dir: docs
site_dir: build/site
use_directory_urls: false
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - tables
  - toc:
      permalink: true
  - admonition
  - pymdownx.superfences
# Every link, anchor and page is checked; with --strict a warning fails the build.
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
nav:
  - Home: index.md
  - Using cpt:
      - Missions and scenarios: missions.md
      - The ROS graph: graph.md
      - On a vehicle: vehicle.md
      - Bags: bags.md
      - Live view: live-view.md
      - Experiments and sweeps: experiments.md
      - Strategies and plugins: strategies.md
      - Writing a plugin: plugins.md
      - The Gymnasium environment: environment.md
      - Benchmarks: benchmarks.md
      - Troubleshooting: troubleshooting.md
  - Contributing:
      - How cpt is built: how-cpt-is-built.md
      - Architecture: architecture.md
      - Toolchain: toolchain.md
      - Performance notes: performance.md
