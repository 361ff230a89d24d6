"""The MCGD graph-diffusion agent and its baselines, and the ``mcgd`` command.

>>> from mcgd_agent import MCGDPolicy
>>> policy = MCGDPolicy.load("runs/spread", seed=0)  # doctest: +SKIP
>>> actions = policy.act(observations)  # (B, N, obs_dim) -> (B, N, act_dim)  # doctest: +SKIP
"""

from mcgd_envs.package_version import package_version as _package_version

__version__ = _package_version()
"""The installed mcgd-suite version (the three packages share it)."""


def __getattr__(name: str):
    # The policy imports torch; `import mcgd_agent` (the `mcgd` command) does not need it.
    if name == "MCGDPolicy":
        from mcgd_agent.mcgd.policy import MCGDPolicy

        return MCGDPolicy
    raise AttributeError(f"module 'mcgd_agent' has no attribute {name!r}")


__all__ = ["MCGDPolicy"]
