"""The examples in the task modules' docstrings (their documentation pages) run as written."""

import doctest

import pytest

from mcgd_envs.mpe import spread_v0, tag_v0, world_v0


@pytest.mark.parametrize("module", [spread_v0, tag_v0, world_v0])
def test_docstring_examples_hold(module):
    result = doctest.testmod(module, raise_on_error=False)
    assert result.attempted > 0
    assert result.failed == 0
