"""The compact, line-oriented JSON layout: the same value back, records on one line, long lists wrapped."""

from __future__ import annotations

import json

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from harvestplan.util.json_layout import dumps_layout

_plain = st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | st.text(max_size=30)
_json = st.recursive(_plain, lambda inner: st.lists(inner, max_size=40) | st.dictionaries(st.text(max_size=12), inner,
                                                                                            max_size=8), max_leaves=200)


@settings(max_examples=150, deadline=None)
@given(value=_json, width=st.integers(20, 160), indent=st.integers(0, 4))
def test_round_trip(value, width, indent) -> None:
    """json.loads gives back an equal value for any JSON value, width and indent."""
    assert json.loads(dumps_layout(value, width=width, indent=indent)) == value


def test_records_one_per_line_and_lists_wrapped() -> None:
    """A dict of plain values stays on one line; a long number list wraps within the width."""
    value = {"moves": [{"axis": "x", "start_s": 0.1 * i, "duration_s": 1 / 3, "from_m": 0.5, "to_m": 2 / 3}
                       for i in range(5)], "t_s": [i / 7 for i in range(200)]}
    lines = dumps_layout(value, width=80).splitlines()
    assert sum(line.strip().startswith('{"axis": "x"') for line in lines) == 5
    wrapped = [line for line in lines if line[:1] == " " and line.strip()[:1].isdigit()]
    assert len(wrapped) > 10 and all(len(line) <= 80 for line in wrapped)


def test_bad_width() -> None:
    """A width too small to lay anything out is refused."""
    with pytest.raises(ValueError, match="width"):
        dumps_layout([1], width=5)
