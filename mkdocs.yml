site_name: cablekit
site_description: Modelling, analysis and control of cable-driven robots on Pinocchio
repo_url: https://github.com/cablekit/cablekit
edit_uri: blob/main/docs/
docs_dir: docs
site_dir: site
theme:
  name: readthedocs
nav:
  - Home: index.md
  - A guided tour: guide.md
  - Tutorials:
      - 1. Your robot: tutorials/01-your-robot.md
      - 2. Heavy cables: tutorials/02-heavy-cables.md
      - 3. From lengths to poses: tutorials/03-forward-models.md
      - 4. The arm: tutorials/04-the-arm.md
  - Reference:
      - Robots: reference/robots.md
      - Kinematics and cable models: reference/kinematics.md
      - Control and solvers: reference/control.md
      - Workspace studies and batch runs: reference/workspace-study.md
      - Hardware: reference/hardware.md
      - The monitor page: reference/monitor.md
      - Files: reference/io.md
  - Architecture: architecture.md
  - Benchmarks: benchmarks.md
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          # not ".": the checkout's cablekit/ folder is the bare source (see
          # cablekit/__init__.py); the installed package is imported instead
          paths: [docs]
          options:
            force_inspection: true
            show_source: false
            docstring_style: google
            members_order: source
            show_root_heading: true
            heading_level: 2
markdown_extensions:
  - admonition
  - toc:
      permalink: true
