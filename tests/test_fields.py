"""The validation engine's field types: every type a section declares is one it checks."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import pytest

from colony_abm.errors import ScenarioError
from colony_abm.fields import build_section, spec


@dataclass(frozen=True)
class Typed:
    costs: list[float] = spec([], doc="per-robot costs")
    function: Callable[[float], float] | None = spec(None, doc="a function given from Python")


@dataclass(frozen=True)
class Unchecked:
    tags: frozenset[str] = spec(frozenset(), doc="a type the engine has no rule for")


def test_a_typed_list_converts_its_items_and_names_a_bad_one():
    assert build_section(Typed, {"costs": [1, 2.5]}, "robots.").costs == [1.0, 2.5]
    with pytest.raises(ScenarioError, match=r"^robots\.costs\[1\]: must be a number, got str 'x'$"):
        build_section(Typed, {"costs": [1, "x"]}, "robots.")


def test_a_function_field_takes_a_function_or_nothing():
    assert build_section(Typed, {"function": abs}, "").function is abs
    assert build_section(Typed, {"function": None}, "").function is None
    with pytest.raises(ScenarioError, match=r"^function: must be a function, got str 'x'$"):
        build_section(Typed, {"function": "x"}, "")


def test_a_field_of_a_type_the_engine_cannot_check_is_refused_even_unset():
    with pytest.raises(TypeError, match=r"Unchecked\.tags: the validation engine cannot check"):
        build_section(Unchecked, {}, "")
