import doctest

import pytest

from mcgd_agent import algorithms, config, critics, denoiser, normalization, processes, task


@pytest.mark.parametrize(
    "module", [config, processes, denoiser, critics, normalization, task, algorithms]
)
def test_docstring_examples_hold(module):
    result = doctest.testmod(module, raise_on_error=False)
    assert result.attempted > 0
    assert result.failed == 0
