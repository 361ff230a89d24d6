import doctest

import pytest

from mcgd_agent.base import learning
from mcgd_agent.baselines import config, networks


@pytest.mark.parametrize("module", [config, networks, learning])
def test_docstring_examples_hold(module):
    result = doctest.testmod(module, raise_on_error=False)
    assert result.attempted > 0
    assert result.failed == 0
