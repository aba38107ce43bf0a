# The documentation site: `mkdocs build --strict` (the dev extra has MkDocs, Material and
# mkdocstrings); the test suite builds it, so a broken link or an undocumented public name fails.
site_name: mbd
site_description: Model-based diagnosis and repair for robot control software, hardware and circuits
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  hooks/
hooks:
  - docs/hooks/readme.py
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
  palette:
    primary: indigo
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            docstring_style: sphinx
            members_order: source
            filters: ["!^_"]
            show_if_no_docstring: false
            heading_level: 2
markdown_extensions:
  - admonition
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
nav:
  - Home: index.md
  - "Users' guide":
      - Contracts: contracts.md
      - Observers: observers.md
      - Supervisor: supervisor.md
      - Discover a model: discover.md
      - ROS 2 robots: ros2.md
      - Ordinary programs (nginx, redis): web_stack.md
      - Fleets: fleet.md
      - Ambiguity: ambiguity.md
      - Repair: repair.md
      - Run it at boot: systemd.md
      - Robot stack: robot.md
      - Live view: live_view.md
      - Security: security.md
      - Reliability: reliability.md
      - Circuits: circuits.md
      - Planning: planning.md
  - API reference:
      - The engine: reference/engine.md
      - Supervision: reference/supervision.md
      - Repair: reference/repair.md
      - Plugin interfaces: reference/plugins.md
      - systemd: reference/systemd.md
  - Changelog: changelog.md
