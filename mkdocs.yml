# The API reference, built from the docstrings: `.venv/bin/mkdocs build --strict` (run from here).
site_name: rh8d-sdk
site_description: Typed driver, virtual hand and force-feedback synergy controller for the RH8D
docs_dir: docs
site_dir: site
theme: mkdocs
exclude_docs: |
  *.py
  images/*.md
# The project's other pages (docs/*.md beside CONTRACTS.md) are built and link-checked, and
# reached from index.md or the nav once listed there.
not_in_nav: |
  /*.md
validation:
  nav:
    omitted_files: warn
  links:
    not_found: warn
    anchors: warn
    unrecognized_links: warn

nav:
  - Home: index.md
  - Guides:
      - rh8d (driver): guide/rh8d.md
      - seriallink (ports): guide/seriallink.md
      - fts3 (fingertip sensors): guide/fts3.md
      - synergy (postures): guide/synergy.md
      - controller: guide/controller.md
      - virtual hand (handsim): guide/virtual.md
      - hand models (URDF, MJCF): guide/models.md
      - live view and logs in Foxglove: guide/view.md
      - ROS 2 bridge: guide/ros2.md
      - experiments: guide/experiments.md
      - sweeps: guide/sweep.md
  - Hardware and tuning:
      - Hardware facts: HARDWARE.md
      - Physics settings: PHYSICS.md
      - Object catalog: OBJECTS.md
      - The control law: CONTROL_LAW.md
      - Measurements: TUNING.md
  - API reference:
      - rh8d: reference/rh8d.md
      - seriallink: reference/seriallink.md
      - fts3: reference/fts3.md
      - synergy: reference/synergy.md
      - controller: reference/controller.md
      - virtual hand (handsim): reference/virtual.md
      - viewer (live view): reference/viewer.md
      - ros2bridge: reference/ros2bridge.md
      - experiments: reference/experiments.md
  - Contracts: CONTRACTS.md

markdown_extensions:
  - toc:
      permalink: true

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            # Our docstrings are prose with Sphinx roles; the extension turns the roles into
            # checked cross-references (see its docstring). Path relative to this file's folder.
            extensions:
              - docs/reference/sphinx_roles.py:
                  # Targets no resolution rule finds, each a docstring to fix:
                  # experiments/person.py:5 names World, which that module does not import.
                  unlinked: [World.person_hold]
            docstring_style: sphinx
            scoped_crossrefs: true
            merge_init_into_class: true
            show_source: false
            # Private names and dunders (__all__, __enter__, ...) are not API; __init__ is
            # merged into its class above.
            filters: ["!^_"]
            show_submodules: true
            show_if_no_docstring: true
            show_root_heading: true
            show_root_full_path: true
            heading_level: 1
            members_order: source
            show_signature_annotations: true
            show_symbol_type_heading: true
            summary: true
