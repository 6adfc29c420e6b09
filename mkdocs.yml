site_name: COIL Lab
site_description: A 2D driving lab for Contextual Online Imitation Learning (COIL)
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  *.py

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - toc.follow
    - content.code.copy
  palette:
    - scheme: default
      toggle: {icon: material/brightness-7, name: Dark mode}
    - scheme: slate
      toggle: {icon: material/brightness-4, name: Light mode}

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            extensions: [docs/griffe_roles.py:SphinxRoles]
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            filters: ["!^_"]
            heading_level: 3

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

nav:
  - Home: index.md
  - The environment: environment.md
  - Tracks: tracks.md
  - Drivers and training: training.md
  - Reproducing the paper:
      - reproduction.md
      - "Results: paper-scale": results/paper-scale/report.md
      - "Results: paper-quick": results/paper-quick/report.md
      - "Results: paper-preset-500k": results/paper-preset-500k/report.md
      - "Results: paper-preset-150k": results/paper-preset-150k/report.md
      - "Results: classic-quick": results/classic-quick/report.md
      - "Results: classic-quick-paper": results/classic-quick-paper/report.md
      - "Results: transfer-lagoon": results/transfer-lagoon/report.md
  - Studies:
      - studies.md
      - "Study: ablation": results/studies/ablation/report.md
      - "Study: listening": results/studies/listening/report.md
      - "Study: guide-quality": results/studies/guide-quality/report.md
      - "Study: trainable-guide": results/studies/trainable-guide/report.md
      - "Study: methods": results/studies/methods/report.md
      - "Study: algorithms": results/studies/algorithms/report.md
      - "Study: lunar": results/studies/lunar/report.md
  - The desktop app: app.md
  - The track editor: editor.md
  - Robot link: robot.md
  - Lessons: lessons.md
  - Model files and security: security.md
  - Guarantees: guarantees.md
  - Measured figures: figures.md
  - Development: development.md
  - API reference: api.md
