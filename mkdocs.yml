# The docs site: `mkdocs build --strict` (scripts/test.sh runs it; warnings are errors), `mkdocs serve` to read
# it locally. Needs the `docs` extra. The front page is README.md; the CLI page is generated from the parser.
site_name: odor-marl
site_description: Robotic odour-source search in a filament plume, learned fuzzy controllers, PettingZoo env
docs_dir: docs
strict: true
theme:
  name: material
  features: [navigation.sections, navigation.top, content.code.copy, search.highlight]
hooks:
  - scripts/docs_hooks.py
markdown_extensions:
  - tables
  - toc:
      permalink: true
  - admonition
  - pymdownx.superfences
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: null
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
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
  - Results at a glance: results.md
  - The plume world: plume.md
  - The env:
      - env/index.md
      - Presets and tasks: env/presets/index.md
      - paper: env/presets/paper.md
      - paper_calibrated: env/presets/paper_calibrated.md
      - multi_4x2: env/presets/multi_4x2.md
      - multi_8x3: env/presets/multi_8x3.md
      - search_lateral_v0: env/presets/search_lateral_v0.md
      - search_meander_v0: env/presets/search_meander_v0.md
      - search_sparse_v0: env/presets/search_sparse_v0.md
      - search_far_v0: env/presets/search_far_v0.md
      - search_team_v0: env/presets/search_team_v0.md
      - search_two_sources_v0: env/presets/search_two_sources_v0.md
      - search_far_v1: env/presets/search_far_v1.md
      - search_meander_v1: env/presets/search_meander_v1.md
      - search_team_v1: env/presets/search_team_v1.md
  - Controllers and evaluation: controllers.md
  - The paper:
      - Where its claim can hold: paper/index.md
      - MCOTSK, BC and DDPG: paper/learning.md
      - Reproduction: paper/reproduction.md
      - Ablations: paper/ablations.md
      - Reference report: reference/report.md
  - Benchmark: benchmark.md
  - Leaderboard: leaderboard.md
  - Memory actors: memory.md
  - The reinforced stage: learning.md
  - Many robots and sources: multi.md
  - Integrations:
      - integrations/index.md
      - Gymnasium: integrations/gymnasium.md
      - TorchRL: integrations/torchrl.md
      - SB3 and SuperSuit: integrations/sb3.md
      - skrl: integrations/skrl.md
      - RLlib: integrations/rllib.md
      - BenchMARL: integrations/benchmarl.md
      - AgileRL: integrations/agilerl.md
      - Ray sweeps: integrations/ray.md
  - Command line: cli.md
  - Robustness: robustness.md
  - Same numbers on any machine: numerics.md
  - Development: development.md
  - API reference:
      - The env and its config: api/env.md
      - The plume: api/plume.md
      - Evaluation: api/evaluation.md
      - Controllers: api/baselines.md
      - Learning (mcofis): api/mcofis.md
      - Integrations: api/integrations.md
