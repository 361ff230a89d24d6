"""The MCGD graph-diffusion agent and its baselines, and the ``mcgd`` command."""
