site_name: auv-hunt-env
site_description: Multi-AUV cooperative target hunting as a PettingZoo environment, with the paper's IPF/PF/PSO controllers
docs_dir: docs
# `mkdocs build --strict` (CI) fails on any warning: a broken link, a missing page, a broken anchor.
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
# the benchmark's own table.md files under results/ are pages linked from the results pages, not nav entries
not_in_nav: |
  results/**/*.md
nav:
  - Home: index.md
  - Results: results.md
  - Ablation and calibration: ablation_calibration.md
  - Limits and currents: limits_currents.md
  - Learned agents: learned_agents.md
  - Other RL libraries: rl_libraries.md
  - The benchmark in depth: benchmark.md
  - Speed: speed.md
  - Recipes: recipes.md
  - Design: design.md
  - Specification: spec.md
