site_name: flatpush
site_description: Time-optimal, collision-free pushing with differential flatness
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
  palette:
    - scheme: default
      toggle: {icon: material/brightness-7, name: Dark mode}
    - scheme: slate
      toggle: {icon: material/brightness-4, name: Light mode}

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Scenario format: scenario.md
  - How the planner works: planner.md
  - Polygon sliders and face switching: faces.md
  - Execution and physics checks: execution.md
  - Many scenarios (batch): batch.md
  - Push-T from the model: pusht.md
  - Friction at the contact: friction.md
  - Corrections to the paper: corrections.md
  - Benchmarks: benchmarks.md
  - API reference: api.md

markdown_extensions:
  - admonition
  - tables
  - toc: {permalink: true}
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true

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
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            merge_init_into_class: true

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
