"""The shared process pool."""
import math

import pytest

from seiko_drake.parallel import map_unordered


@pytest.mark.parametrize("workers", [1, 2])
def test_every_item_once_in_any_order(workers):
    got = []
    map_unordered(math.sqrt, [4.0, 9.0, 16.0], workers=workers, on_result=got.append)
    assert sorted(got) == [2.0, 3.0, 4.0]


@pytest.mark.parametrize("workers", [1, 2])
def test_an_error_propagates(workers):
    with pytest.raises(ValueError):
        map_unordered(math.sqrt, [4.0, -1.0], workers=workers)
