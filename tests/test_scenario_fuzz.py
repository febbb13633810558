"""Property test: random mutations of a valid scenario never raise anything but
ScenarioError (and a valid result is a Scenario)."""

import contextlib
import copy
import tomllib

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mmb_lite.errors import ScenarioError
from mmb_lite.scenario import Scenario, from_dict

from helpers import SCENARIOS, examples

BASE = tomllib.loads((SCENARIOS / "paper_exp1.toml").read_text())

scalars = st.one_of(
    st.none(), st.booleans(), st.integers(-10**6, 10**6),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=8),
)
values = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=6), inner, max_size=3)), max_leaves=8)


def _paths(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, prefix + (i,))


PATHS = [p for p in _paths(BASE) if p]


def _clean(v):
    # TOML has no null: the loader only ever sees what tomllib can produce
    if v is None:
        return "null"
    if isinstance(v, list):
        return [_clean(x) for x in v]
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items()}
    return v


@st.composite
def mutations(draw):
    data = copy.deepcopy(BASE)
    for _ in range(draw(st.integers(1, 3))):
        path = draw(st.sampled_from(PATHS))
        action = draw(st.sampled_from(["replace", "delete", "add"]))
        value = _clean(draw(values))
        key = draw(st.text(max_size=6))
        # an earlier mutation may have removed or retyped part of this path: skip it then
        with contextlib.suppress(KeyError, IndexError, TypeError):
            node = data
            for p in path[:-1]:
                node = node[p]
            if action == "replace":
                node[path[-1]] = value
            elif action == "delete":
                del node[path[-1]]
            elif isinstance(node, dict):
                node[key] = value
    return data


@examples(100, 1000)                # some 13 ms an example
def test_mutated_scenarios_raise_only_scenario_errors(examples):
    @settings(max_examples=examples, deadline=None, suppress_health_check=[HealthCheck.too_slow])
    @given(mutations())
    def case(data):
        try:
            sc = from_dict(data, source="fuzz.toml")
        except ScenarioError as exc:
            msg = str(exc)
            assert msg.startswith("fuzz.toml") and "\n" not in msg
        else:
            assert isinstance(sc, Scenario)

    case()
