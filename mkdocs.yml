site_name: rmin_pin
site_description: The R-Min underactuated safe parallel robot and its five-bar, on Pinocchio
docs_dir: docs
site_dir: build/site
theme:
  name: readthedocs
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Designs: designs.md
  - Theory: theory.md
  - The paper (conventions, errata): paper.md
  - Dynamics: dynamics.md
  - Viewer: viewer.md
  - Impacts: impact.md
  - Impact model-form study: impact-model.md
  - Mechanical stop: stop.md
  - Safety maps: safety-map.md
  - Design studies: explore.md
  - Export (MuJoCo, YAML): export.md
  - Pinocchio at home: pinocchio.md
  - Any planar mechanism: mechanisms.md
  - Your own mechanism: own-mechanism.md
  - API reference: api.md
  - Reproduction report (gallery): report/index.md
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            heading_level: 2
            members_order: source
            filters: ["!^_"]
