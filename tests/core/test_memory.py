"""small_pages: numpy's huge-page advice is off inside, nested or not, and as it was after."""

import pytest

from core import memory
from core.memory import small_pages


def test_the_advice_is_off_inside_and_restored_after_even_on_an_error():
    switch = memory._advice_switch()
    assert switch is not None  # numpy 1.16 and later have it
    before = switch(True)
    try:
        with pytest.raises(ValueError), small_pages():
            assert switch(False) is False  # off inside (this sets it off again)
            with small_pages():
                pass
            assert switch(False) is False  # and still off after a nested call
            raise ValueError
        assert switch(True) is True  # on again after
    finally:
        switch(before)


def test_as_a_decorator():
    switch = memory._advice_switch()
    before = switch(True)

    @small_pages()
    def advised():
        return switch(False)

    try:
        assert advised() is False and advised() is False and switch(True) is True
    finally:
        switch(before)
