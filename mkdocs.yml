site_name: uav_mujoco
site_description: MuJoCo quadrotor navigation with a ray-cast 15³ voxel map, for PPO, DQN and DDPG
docs_dir: docs
exclude_docs: |
  hooks.py
not_in_nav: |
  results/**
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
hooks:
  - docs/hooks.py
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            members_order: source
            heading_level: 2
markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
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
  - The environment: environment.md
  - Several UAVs: multi.md
  - Training:
      - Presets, curriculum and run folders: training.md
      - Recipes: recipes.md
      - Command-line reference: cli.md
  - Evaluation and seeds: evaluation.md
  - Pretrained policies: policies.md
  - Results: results.md
  - Videos: videos.md
  - Reusing scenes and the UAV: reuse.md
  - Sweeps on Ray Tune: sweeps.md
  - Benchmarks: benchmarks.md
  - Experiments:
      - experiments/index.md
      - What makes DDPG learn perm 6: experiments/ddpg.md
      - What the update schedule costs: experiments/update-schedule.md
      - What a rehearsal stage adds: experiments/rehearsal.md
      - What a length cost does to DQN's paths: experiments/path-length.md
      - What the curriculum and the map channels buy: experiments/curriculum.md
      - How much a second seed changes: experiments/seeds.md
      - How the candidates compared on the validation seeds: experiments/validation.md
      - Why the policies fail, and the shield: experiments/failures.md
  - API reference: api.md
  - Development: development.md
