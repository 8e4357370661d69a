site_name: avoidctl
site_description: A myCobot 280 arm that endures, then avoids, a hand coming too close.
docs_dir: docs
exclude_docs: |
  gen/
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
hooks:
  - docs/gen/hook.py
markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - The model: model.md
  - Profiles:
      - Profiles: profiles.md
      - Profile reference: profile-reference.md
  - Motions: motions.md
  - Replays and sweeps: replay.md
  - Running the robot: robot.md
  - Studies: studies.md
  - Fitting: fitting.md
  - ROS 2 and Foxglove: ros2.md
  - Logs and file formats: formats.md
  - The code, for contributors: code.md
  - Benchmarks:
      - Benchmarks: benchmarks.md
      - Measurements: measurements.md
  - Command reference: cli.md
