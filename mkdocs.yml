site_name: clutch-env
site_description: A fast, faithful RL environment for dry-clutch engagement
repo_url: https://github.com/clutch-env/clutch-env
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features: [navigation.sections, content.code.copy]
# The reading order of a new user; a page of docs/ left out here is still built (MkDocs notes it).
nav:
  - Home: index.md
  - Environments: envs/index.md
  - Tutorial: tutorial.md
  - Test your controller: controller.md
  - Results: results.md
  - Learning (oracle, history, fast path): learning.md
  - Ecosystem (RL Zoo, Minari, workers): ecosystem.md
  - User guide: guide.md
  - Model reference: MODEL.md
  - Fit your clutch: fit_your_clutch.md
  - Python API: api.md
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          options:
            show_source: false
            docstring_style: sphinx
            members_order: source
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
  - pymdownx.arithmatex:
      generic: true
not_in_nav: |
  check_model_doc.py
  envs/*.md
# The README's repository-relative links on the site's home page (docs/index.md includes it).
hooks:
  - docs/hooks/readme_links.py
exclude_docs: |
  hooks/
validation:
  links:
    not_found: info
    absolute_links: ignore
    unrecognized_links: ignore
