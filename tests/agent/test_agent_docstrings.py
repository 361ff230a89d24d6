import doctest

import pytest

from mcgd_agent.mcgd import config, processes
from mcgd_agent.networks import critics, denoiser, normalization
from mcgd_agent.training import algorithms


@pytest.mark.parametrize(
    "module", [config, processes, denoiser, critics, normalization, algorithms]
)
def test_docstring_examples_hold(module):
    result = doctest.testmod(module, raise_on_error=False)
    assert result.attempted > 0
    assert result.failed == 0
