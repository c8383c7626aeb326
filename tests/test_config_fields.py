"""The shared field readers' optional keys, paths and bounds, and their subclass wording hooks."""

from __future__ import annotations

import pytest

from asv_agent.config_fields import FieldReader
from asv_agent.errors import InputError


def problem_of(call) -> InputError:
    with pytest.raises(InputError) as caught:
        call()
    return caught.value


def test_an_absent_or_null_key_gives_the_default():
    r = FieldReader("f.yaml")
    assert r.optional({"a": None}, "a", 3) == 3 and r.optional({}, "a") is None
    assert r.optional({"a": 0}, "a", 3) == 0


def test_a_key_that_needs_another_is_refused_without_it():
    r = FieldReader("f.yaml")
    r.only_with({"a": 1, "b": 2}, "a", "b")
    r.only_with({}, "a", "b")
    error = problem_of(lambda: r.only_with({"a": 1, "b": None}, "a", "b", "top"))
    assert (error.source, error.field) == ("f.yaml", "top.a") and "'b'" in error.problem


def test_a_path_is_resolved_against_the_base_folder(tmp_path):
    r = FieldReader("f.yaml")
    assert r.path("x/../y.csv", "grid", tmp_path) == (tmp_path / "y.csv").resolve()
    assert problem_of(lambda: r.path("", "grid", tmp_path)).field == "grid"


@pytest.mark.parametrize(
    ("call", "problem"),
    [
        (lambda r: r.number(0, "n", above=0.0), "must be > 0"),
        (lambda r: r.number(float("inf"), "n", low=0.0, finite=True), "finite"),
        (lambda r: r.integer(7, "n", low=1, high=6), "must be ≤ 6"),
        (lambda r: r.number(2, "n", 0.0, 1.0), "must be within [0.0, 1.0]"),
        (lambda r: r.mapping({"b": 1}, None, ("a",)), "unknown field (known: a)"),
    ],
)
def test_bounds_and_default_wording(call, problem):
    assert problem in problem_of(lambda: call(FieldReader("f.yaml"))).problem


def test_unbounded_infinity_is_still_a_number_unless_finite_is_asked():
    assert FieldReader("f.yaml").number(float("inf"), "n", low=0.0) == float("inf")


def test_a_subclass_words_unknown_keys_and_ranges_its_own_way():
    class Reader(FieldReader):
        def unknown(self, field_name, allowed):
            return self.fail(field_name, f"no such key ({' '.join(allowed)})")

        def out_of_range(self, field_name, value, low, high):
            return self.fail(field_name, f"out of range: {value}")

    r = Reader("f.yaml")
    error = problem_of(lambda: r.mapping({"z": 1}, "m", ("b", "a")))
    assert (error.field, error.problem) == ("m.z", "no such key (b a)")
    assert problem_of(lambda: r.number(5, "n", high=1.0)).problem == "out of range: 5"
