import doctest

import pytest

from data_tools.file_format import checks, errors, schema


@pytest.mark.parametrize("module", [errors, schema, checks])
def test_docstring_examples_hold(module):
    result = doctest.testmod(module, raise_on_error=False)
    assert result.attempted > 0
    assert result.failed == 0
