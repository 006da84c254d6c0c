# The casice documentation site: MkDocs + Material + mkdocstrings (numpydoc) + mkdocs-jupyter.
#   pip install '.[docs]' && mkdocs build --strict && python -m http.server -d site
site_name: casice
site_description: Glaze-ice degradation of a twin-engine business jet as one CasADi model
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - navigation.indexes
    - search.highlight
    - content.code.copy
  palette:
    primary: indigo
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
  - pymdownx.superfences
  - pymdownx.arithmatex:
      generic: true
plugins:
  - search
  - mkdocs-jupyter:
      include: ["notebooks/*.py"]
      execute: !ENV [CASICE_DOCS_EXECUTE, true]
      # executed notebooks are cached by their source in .cache/ (tests/test_docs.py turns
      # the cache off, so that a change in casice that breaks a notebook fails the build)
      cache: !ENV [CASICE_DOCS_CACHE, true]
      allow_errors: false
      include_source: true
      kernel_name: python3
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: ["."]
          options:
            extensions:
              - docs/_ext/griffe_sphinx_roles.py:SphinxRoles
            docstring_style: numpy
            show_source: false
            show_root_heading: false
            show_submodules: false
            members_order: source
            filters: ["!^_"]
            merge_init_into_class: true
            show_signature_annotations: true
            separate_signature: true
            heading_level: 2
nav:
  - Home: index.md
  - Guide:
      - The model: model.md
      - Aircraft files: aircraft-format.md
      - Trim: trim.md
      - Linearization: linearization.md
      - Thesis method: thesis-method.md
      - Attribution: attribution.md
      - Simulation: simulation.md
      - Disturbances and failures: disturbances.md
      - Protection and escape: protection.md
      - Uncertainty: uq.md
      - Scaling: scaling.md
      - Command line: cli.md
      - Architecture: architecture.md
  - Generated C and FMU:
      - Generated C: codegen.md
      - FMU: fmu.md
      - Real time and FlightGear: realtime.md
  - Notebooks:
      - notebooks/index.md
      - Trim and the loss of level flight: notebooks/01_trim_and_loss_of_level_flight.py
      - Modes and levels vs ice time: notebooks/02_modes_and_levels_vs_ice.py
      - Which icing channel moves which mode: notebooks/03_which_icing_channel_moves_which_mode.py
      - Fly the iced jet: notebooks/04_fly_the_iced_jet.py
      - Uncertainty of the answer: notebooks/05_uncertainty_of_the_answer.py
      - The FMU in FMPy: notebooks/06_the_fmu_in_fmpy.py
  - API reference:
      - api/index.md
      - Model:
          - casice: api/casice.md
          - casice.model.symbolic_model: api/symbolic_model.md
          - casice.model.aircraft: api/aircraft.md
          - casice.model.icing: api/icing.md
          - casice.model.atmosphere: api/atmosphere.md
          - casice.io.tables: api/tables.md
          - casice.io.tomlio: api/tomlio.md
      - Trim and envelope:
          - casice.trimming.api: api/trim.md
          - casice.trimming.grid: api/trim_grid.md
          - casice.analysis.trim_study: api/trim_study.md
          - casice.trimming.envelope: api/envelope.md
          - casice.trimming.margins: api/margins.md
      - Linearization and handling qualities:
          - casice.linear.linearize: api/linearize.md
          - casice.linear.derivatives: api/derivatives.md
          - casice.hq.grading: api/hq.md
          - casice.hq.criteria: api/criteria.md
          - casice.analysis.modes_study: api/modes_study.md
          - casice.analysis.attribution: api/attribution.md
          - casice.linear.small_perturbation: api/small_perturbation.md
          - casice.analysis.textbook: api/textbook.md
      - Simulation:
          - casice.simulation.simulate: api/simulate.md
          - casice.simulation.scenarios: api/scenarios.md
          - casice.simulation.controllers: api/controllers.md
          - casice.simulation.disturbances: api/disturbances.md
          - casice.simulation.abnormal: api/abnormal.md
          - casice.simulation.simext: api/simext.md
          - casice.simulation.escape: api/escape.md
          - casice.analysis.encounter: api/encounter.md
          - casice.analysis.abnormal_study: api/abnormal_study.md
      - Generated C, FMU and real time:
          - casice.codegen: api/codegen.md
          - casice.codegen.build: api/codegen_build.md
          - casice.codegen.options: api/codegen_options.md
          - casice.codegen.functions: api/codegen_functions.md
          - casice.codegen.csource: api/codegen_csource.md
          - casice.codegen.kernels: api/codegen_kernels.md
          - casice.codegen.loader: api/codegen_loader.md
          - casice.codegen.batch: api/codegen_batch.md
          - casice.codegen.trimfile: api/codegen_trimfile.md
          - casice.codegen.fmu: api/codegen_fmu.md
          - casice.codegen.realtime: api/realtime.md
          - casice.codegen.fgnet: api/fgnet.md
      - Uncertainty and scaling:
          - casice.analysis.uq: api/uq.md
          - casice.analysis.distributed: api/distributed.md
      - Files and infrastructure:
          - casice.io.fileio: api/fileio.md
          - casice.util.interrupt: api/interrupt.md
          - casice.util.jit: api/jit.md
