# The documentation site: `make docs` builds it into site/ with --strict (no broken link, no page
# left out of the nav). Offline: no web fonts, no scripts from a CDN (tests/test_docs_site.py).
site_name: fxtsmc
site_description: The nonsingular fixed-time sliding-mode controller of Arteaga, Moulay and Defoort as ROS 2 Jazzy nodes
docs_dir: docs
site_dir: site
use_directory_urls: false
strict: true
theme:
  name: material
  font: false  # the system's fonts: nothing fetched from Google Fonts
  features:
    - navigation.sections
    - search.highlight
plugins:
  - search
markdown_extensions:
  - tables
  - toc:
      permalink: true
  - admonition
validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: info
    unrecognized_links: info
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - The ROS graph: graph.md
  - Tuning live: tuning-live.md
  - Bags and reports: bags.md
  - Watching a run:
      - The browser view: view.md
      - Foxglove and RViz: viewers.md
  - Robots:
      - Robots: robots.md
      - Gain design: design.md
  - The law:
      - The law and its samplings: law.md
      - Theory audit: theory.md
      - Continuous time: continuous.md
  - Results:
      - Results: results.md
      - Comparison: comparison.md
      - Delay: delay.md
      - Sensing: sensing.md
      - Integral action: integral.md
      - Monte-Carlo of initial errors: montecarlo/README.md
      - Monte-Carlo, integral action: montecarlo_integral/README.md
      - Portable numbers: portable_numbers.md
  - Benchmarks:
      - Benchmark: benchmark.md
      - Performance: performance.md
  - Reliability: reliability.md
  - Reference:
      - Parameters: parameters.md
      - The fxtsmc command: cli.md
  - Development:
      - Architecture: architecture.md
      - Testing: testing.md
      - Changelog: changelog.md
