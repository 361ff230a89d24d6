"""MCGD itself: its config, diffusion processes, Q-guided sampler, learner and policy."""
