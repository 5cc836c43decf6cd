title: "wlppm: validating the Collop-Cebon whole-life pavement model at CAPTIF"
author: the wlppm developers
copyright: "2026"
only_build_toc_files: true
exclude_patterns: [".venv", ".pytest_cache", "*venv*", "_build", "data", "tests", "benchmarks", "wlppm", ".ci", "README.md", "**.ipynb_checkpoints"]

execute:
  execute_notebooks: force
  timeout: 600
  allow_errors: false

parse:
  myst_enable_extensions:
    - dollarmath
    - amsmath
    - colon_fence
    - deflist

bibtex_bibfiles:
  - book/bib/main.bib
  - book/bib/construction.bib
  - book/bib/vehicles.bib
  - book/bib/response.bib
  - book/bib/damage.bib
  - book/bib/validation.bib

html:
  use_repository_button: false
  home_page_in_navbar: true

sphinx:
  extra_extensions:
    - sphinx-mathjax-offline
    # numbers the captioned tables that cells show, as the figures are numbered
    - wlppm.study.sphinx_tables
    # writes the numbers of the text as the tables do (−0.80, 6.85 × 10⁻⁵, 41 %)
    - wlppm.study.sphinx_numbers
  config:
    nb_execution_raise_on_error: true
    nb_execution_show_tb: true
    # markdown outputs (report.say, the admonitions of skipped sections) are parsed as MyST, not CommonMark
    nb_render_markdown_format: myst
    numfig: true
    bibtex_reference_style: author_year
    html_show_copyright: false
    suppress_warnings: ["mystnb.unknown_mime_type"]
