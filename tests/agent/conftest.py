"""Random coordination graphs shared by the agent tests."""

from collections.abc import Callable

import pytest
import torch

from mcgd_agent.diffusion.graph import generator_matrix, similarity_matrix

GeneratorFactory = Callable[..., torch.Tensor]


@pytest.fixture
def random_generator() -> GeneratorFactory:
    """A factory of generators ``L = C - D`` (B, n, n) from random observations."""

    def make(
        batch_size: int, num_agents: int, seed: int, dtype: torch.dtype = torch.float64
    ) -> torch.Tensor:
        stream = torch.Generator().manual_seed(seed)
        observations = torch.randn(batch_size, num_agents, 5, generator=stream, dtype=dtype)
        return generator_matrix(similarity_matrix(observations))

    return make
