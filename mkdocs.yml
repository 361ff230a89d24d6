site_name: mcgd-suite
site_description: Robust offline multi-agent RL environments, datasets and agents
docs_dir: docs
theme:
  name: material
nav:
  - Home: index.md
  - Environments:
      - MPE: mpe.md
      - MaMuJoCo: mamujoco.md
      - Shifts: shifts.md
      - Integrations: integrations.md
  - Data:
      - Dataset format: dataset-format.md
      - Behaviour policies: behavior-policies.md
  - Agents:
      - The method: method.md
      - The agent: agent.md
      - Results: results.md
  - Research record:
      - research/index.md
      - Measured numbers: research/measured-numbers.md
      - The baselines, measured: research/baselines-measured.md
      - MCGD's defaults: research/mcgd-defaults.md
      - A training step's cost: research/training-step-cost.md
      - Imperfect data: research/imperfect-data.md
  - Evaluation:
      - Evaluate your policy: evaluate-your-policy.md
      - Robustness curves: robustness.md
  - Errors: errors.md
  - Security: security.md
  - API reference:
      - mcgd_envs: reference/mcgd_envs.md
      - data_tools: reference/data_tools.md
      - mcgd_agent: reference/mcgd_agent.md
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            docstring_options:
              warn_unknown_params: false  # "a, b: ..." documents two parameters at once
              warn_missing_types: false  # the types are in the signatures
            show_submodules: true
            show_if_no_docstring: false
