site_name: uavdqn
site_description: UAVs learn, with Deep Q-Networks, to fly through 3D cities of buildings and trees.
docs_dir: docs
site_dir: site
strict: true
theme: readthedocs
nav:
  - Home: index.md
  - Design: design.md
  - Flight model: flight-model.md
  - Configs: configs.md
  - Shipped pilots: pilots.md
  - Results: results.md
  - Benchmarks: benchmarks.md
  - API reference: api.md
  - Research log: research/README.md
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            members_order: source
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
not_in_nav: |
  research/*.md
