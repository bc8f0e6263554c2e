# Documentation site: `mkdocs build` (strict: every warning is an error; `pip install -e '.[docs]'`).
# Reference pages and figures are generated at build time by docs/hooks/generate.py.
site_name: tslip-opt
site_description: Periodic running gaits of the trunk-SLIP model by multiple-shooting trajectory optimisation
strict: true
docs_dir: docs
exclude_docs: |
  /hooks/
hooks:
  - docs/hooks/generate.py
extra_css:
  - stylesheets/extra.css
theme:
  name: material
  font: false            # no web fonts fetched: the site works offline
  features:
    - navigation.sections
    - navigation.indexes
    - content.code.copy
validation:
  nav:
    omitted_files: info   # pages outside the nav (added by other branches) still build
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.details
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: null
            show_source: false
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            filters: ["!^_"]
# pages of other branches: uncomment their line below (remove "# ") when they are merged
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Concepts:
      - The TSLIP model: concepts/model.md
      - Gaits and take-off: concepts/gait.md
      - The optimisation problem: concepts/nlp.md
      - The certificate and success: concepts/certificate.md
      - Stability, work and energy: concepts/analysis.md
      - The paper's typos: concepts/paper.md
  - How-to guides:
      - Use it from Python: guide/python.md
      - Sweeps and resuming: guide/sweeps.md
      - Comparing designs: guide/compare.md
      - Optimal designs: guide/optimal-designs.md
      - Continuation and bifurcation: guide/branches.md
      - Continuation in depth: guide/continuation.md
      - Closed-loop control and perturbations: guide/closed-loop.md
      - Exporting to CSV and MATLAB: guide/export.md
      - Running on a Dask cluster: guide/dask.md
      - Compiled libraries and the cache: guide/cache.md
  - Studies:
      - Benchmarks: studies/benchmarks.md
      - Reproduction of the paper: guide/reproduction.md
  - Reference:
      - Problem-file keys: reference/problem-files.md
      - Command line: reference/cli.md
      - Python API: reference/api.md
      - Result files: reference/results.md
