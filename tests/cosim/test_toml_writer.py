"""The TOML writer: round trips through tomllib, layout, refusals."""

from __future__ import annotations

import tomllib

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cosim.toml_writer import dump_toml

_keys = st.text(st.characters(blacklist_categories=("Cs",)), max_size=6)
_plain = st.one_of(
    st.booleans(), st.integers(-2**63, 2**63 - 1), st.floats(allow_nan=False),
    st.text(st.characters(blacklist_categories=("Cs",)), max_size=10),
)
_documents = st.recursive(
    st.dictionaries(_keys, _plain, max_size=4),
    lambda inner: st.dictionaries(
        _keys, st.one_of(_plain, inner, st.lists(inner, max_size=3),
                         st.lists(_plain, max_size=3)), max_size=4),
    max_leaves=12,
)


@settings(max_examples=200, deadline=None, derandomize=True)
@given(_documents)
def test_property_dump_toml_round_trips(doc):
    assert tomllib.loads(dump_toml(doc, header="a comment\nand another")) == doc


def test_dump_toml_puts_top_level_keys_first():
    text = dump_toml({"simulation": {"step_size": 0.001}, "connections": [["a.b", "c.d"]]})
    assert text.index("connections") < text.index("[simulation]")
    long = {"variables": [f"plant.LF.hip.variable_{i}" for i in range(40)]}
    text = dump_toml(long)
    assert len(text.splitlines()) == 42 and max(len(x) for x in text.splitlines()) < 100
    assert tomllib.loads(text) == long
    with pytest.raises(TypeError, match="cannot write a set"):
        dump_toml({"x": {1, 2}})
