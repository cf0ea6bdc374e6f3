"""The events' one-shot JSON encoder (``smdl.runtime.events.one_shot``): the standard library's C
encoder built once writes exactly what ``JSONEncoder.encode`` writes, and refuses what it refuses."""

from __future__ import annotations

import json

import pytest
from conftest import examples
from hypothesis import given, settings
from hypothesis import strategies as st

from smdl.runtime.events import _fallback, one_shot

PLAIN = json.JSONEncoder(ensure_ascii=False, allow_nan=False)
WITH_DEFAULT = json.JSONEncoder(default=_fallback, ensure_ascii=False, allow_nan=False)

scalars = st.one_of(st.none(), st.booleans(), st.integers(), st.floats(allow_nan=False, allow_infinity=False),
                    st.text())
values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                       st.dictionaries(st.text(max_size=8), inner, max_size=4)),
                      max_leaves=20)


@settings(max_examples=examples(200))
@given(st.dictionaries(st.text(max_size=8), values, max_size=6))
def test_it_writes_what_encode_writes(value):
    assert one_shot(PLAIN)(value) == PLAIN.encode(value)
    assert one_shot(WITH_DEFAULT)(value) == WITH_DEFAULT.encode(value)


def test_it_is_the_fast_encoder_on_this_python():
    assert one_shot(PLAIN).__qualname__ == "one_shot.<locals>.encode"


def test_the_default_still_turns_tuples_sets_and_objects_into_json():
    encode = one_shot(WITH_DEFAULT)
    assert encode({"t": (1, 2), "s": frozenset({3}), "o": Ellipsis}) == '{"t": [1, 2], "s": [3], "o": "Ellipsis"}'


@pytest.mark.parametrize("bad", [{"x": float("nan")}, {"x": float("inf")}, {"x": object()}])
def test_it_refuses_what_encode_refuses(bad):
    with pytest.raises((ValueError, TypeError)):
        PLAIN.encode(bad)
    with pytest.raises((ValueError, TypeError)):
        one_shot(PLAIN)(bad)


def test_a_value_containing_itself_raises_instead_of_looping():
    looped: list = []
    looped.append(looped)
    with pytest.raises((ValueError, RecursionError)):
        one_shot(PLAIN)({"x": looped})


def test_an_encoder_it_cannot_copy_is_used_as_it_is():
    ascii_only = json.JSONEncoder(ensure_ascii=True)
    assert one_shot(ascii_only) == ascii_only.encode
