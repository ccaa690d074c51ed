site_name: mvfactor
site_description: 3-D motion of a moving, deforming body from several uncalibrated cameras
docs_dir: docs
strict: true
theme:
  name: material
markdown_extensions:
  - tables
  - toc:
      permalink: true
nav:
  - Home: index.md
  - Input formats: formats.md
  - Command-line reference: cli.md
  - Perspective calibration and quality: perspective.md
  - Several people: people.md
  - Synchronisation: sync.md
  - World frame and units: world.md
  - Outputs: outputs.md
  - The paper and the algorithms: algorithms.md
  - Recordings larger than memory: dask.md
  - From Python: python.md
  - Development and layout: development.md
