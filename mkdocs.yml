# The documentation site: `pip install -e ".[docs]" && mkdocs build --strict`
# (CI runs it; the site goes to site/, which git ignores). `mkdocs serve` previews it.
site_name: hdplan
site_description: >-
  Sensor-based path planning (HD-I, Class1, BF, A*, D* Lite) for robot arms in MuJoCo
  scenes, after Noborio, Maeda and Urakawa (IROS 1999).
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - toc.follow
    - content.code.copy
  palette:
    - scheme: default
      primary: deep orange
      accent: deep orange
      toggle:
        icon: material/brightness-7
        name: dark mode
    - scheme: slate
      primary: deep orange
      accent: deep orange
      toggle:
        icon: material/brightness-4
        name: light mode

extra_css:
  - stylesheets/extra.css

# Pictures and videos come from renders/ and models/ where they are; result tables
# are included from renders/tables/ (scripts/mkdocs_hooks.py says how).
hooks:
  - scripts/mkdocs_hooks.py

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.betterem
  - pymdownx.highlight
  - pymdownx.superfences

nav:
  - Home: index.md
  - User guide: guide.md
  - CLI reference: cli.md
  - Bring your own scene: own-scene.md
  - Joints and ranges: joints.md
  - Certified cells: certified.md
  - Simulation: simulation.md
  - Sweeps: sweeps.md
  - Results: results.md
  - Design: design.md
  - Development: development.md
