site_name: lerobot-embodisteer
site_description: Deploy one Cartesian diffusion policy on any robot arm, the whole arm avoiding obstacles (EmbodiSteer for LeRobot)
docs_dir: docs
strict: true
theme:
  name: material
  features: [navigation.sections, content.code.copy]
hooks:
  - docs/hooks.py
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          options:
            show_source: false
            docstring_style: google
            members_order: source
nav:
  - Home: index.md
  - Install and test: install.md
  - Train, evaluate, steer with LeRobot: lerobot.md
  - Bring your own diffusion policy: wrap.md
  - Deploy with lerobot-rollout: deploy.md
  - Arms and scenes: arms.md
  - Simulation benchmark and protocol: benchmark.md
  - The benchmark on a Ray cluster: ray.md
  - Beyond the paper: beyond.md
  - Reference:
      - Settings: settings.md
      - Commands: cli.md
      - Python API: api.md
  - Architecture: architecture.md
  - Speed: speed.md
  - Measurements: measurements.md
  - Results index: results/README.md
