import doctest

import pytest

from mcgd_agent.diffusion import edge_diffusion, graph, heat_kernel, node_diffusion, schedule


@pytest.mark.parametrize("module", [schedule, graph, heat_kernel, edge_diffusion, node_diffusion])
def test_docstring_examples_hold(module):
    result = doctest.testmod(module, raise_on_error=False)
    assert result.attempted > 0
    assert result.failed == 0
