"""Hypothesis strategies over latcosim's config schema, shared by the fuzz tests.

Every leaf of the config dataclasses (``section.key``, and the keys of the arrays of tables)
gets hostile values of its own type and of the wrong one (nan, inf, huge, tiny, negative,
strings, lists, tables), written as ``--set`` overrides. The budget is
``LATCOSIM_FUZZ_EXAMPLES`` (a multiplier of the default number of examples, 1 in CI); see
tests/README.md.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import types
import typing

from hypothesis import HealthCheck, Phase, settings
from hypothesis import strategies as st

from latcosim.config.run_config import Config

SCALE = float(os.environ.get("LATCOSIM_FUZZ_EXAMPLES", "1"))


def budget(examples: int):
    """Hypothesis settings: ``examples`` times :data:`SCALE`, no deadline, derandomised
    (the same inputs every run), no example database, no shrinking (a failure is reported
    as found, so the budget stays bounded)."""
    return settings(max_examples=max(1, int(examples * SCALE)), deadline=None,
                    derandomize=SCALE == 1.0, database=None,
                    phases=[Phase.explicit, Phase.generate],  # no shrinking: bounded time
                    suppress_health_check=[HealthCheck.too_slow,
                                           HealthCheck.function_scoped_fixture])


def _leaf_hints(cls, prefix: str) -> list[tuple[str, object]]:
    hints = typing.get_type_hints(cls)
    out = []
    for f in dataclasses.fields(cls):
        hint = hints[f.name]
        if dataclasses.is_dataclass(hint):
            out += _leaf_hints(hint, f"{prefix}{f.name}.")
        else:
            out.append((f"{prefix}{f.name}", hint))
    return out


LEAVES = _leaf_hints(Config, "")
"""``(key, type hint)`` of every config key (arrays of tables as one key)."""


def toml(value) -> str:
    """A Python value written as a TOML value (nan, inf included)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(toml(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {toml(v)}" for k, v in value.items()) + "}"
    raise TypeError(value)


HOSTILE_FLOATS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, -1.0, 1e-300, 1e-9, 1e-3, 0.5, 1.0, 10.0, 1e6, 1e9, 1e300,
                     math.nan, math.inf, -math.inf]),
)
HOSTILE_INTS = st.one_of(st.integers(-3, 30), st.sampled_from([-2**63, -1, 0, 10**7, 2**31,
                                                                2**63 - 1]))
WRONG = st.one_of(st.text(max_size=6), st.booleans(), st.lists(HOSTILE_FLOATS, max_size=3))


def _value(hint, depth: int = 0):
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        options = [o for o in typing.get_args(hint) if o is not type(None)]
        return st.one_of(*[_value(o, depth) for o in options])
    if origin is tuple:
        item = typing.get_args(hint)[0]
        if dataclasses.is_dataclass(item):
            return st.lists(_table(item, depth + 1), max_size=2)
        return st.lists(_value(item, depth + 1), max_size=4)
    if dataclasses.is_dataclass(hint):
        return _table(hint, depth + 1)
    if hint is float:
        return st.one_of(HOSTILE_FLOATS, HOSTILE_INTS)
    if hint is int:
        return HOSTILE_INTS
    if hint is bool:
        return st.booleans()
    if hint is str:
        return st.one_of(st.sampled_from(["", "e", "lfp", "ff", "insert", "passenger",
                                          "../x", "/dev/null", "sumo:nope"]),
                         st.text(max_size=8))
    return WRONG


def _table(cls, depth: int):
    if depth > 2:
        return st.just({})
    hints = typing.get_type_hints(cls)
    optional = {f.name: _value(hints[f.name], depth) for f in dataclasses.fields(cls)}
    optional["bogus"] = st.integers(0, 3)
    return st.fixed_dictionaries({}, optional=optional)


@st.composite
def override(draw) -> str:
    """One ``--set KEY=VALUE``: a real key with a hostile value (mostly), an unknown key,
    or text that is not TOML at all."""
    kind = draw(st.sampled_from(["leaf"] * 8 + ["wrong", "unknown", "garbage"]))
    key, hint = draw(st.sampled_from(LEAVES))
    if kind == "leaf":
        return f"{key}={toml(draw(_value(hint)))}"
    if kind == "wrong":
        return f"{key}={toml(draw(WRONG))}"
    if kind == "unknown":
        return f"{key.split('.')[0]}.{draw(st.sampled_from(['speeed', 'x', '']))}=1"
    return draw(st.text(max_size=20))
