"""The one scheme for what users type (agplan.model.fields): kinds, bounds, unknown keys,
and the places that go through it naming the key as the user wrote it."""
import math

import numpy as np
import pytest

import agplan
from agplan.model.fields import checked, unknown_keys


@pytest.mark.parametrize("value, kind, want", [
    (3, "number", 3.0), (np.float32(0.5), "number", 0.5), (7, "integer", 7),
    (np.int64(7), "integer", 7), (True, "bool", True), (np.bool_(False), "bool", False),
    ("aiwpso", "text", "aiwpso"), ({"a": 1}, "mapping", {"a": 1})])
def test_values_of_their_kind_pass(value, kind, want):
    got = checked("key", value, kind)
    assert got == want and type(got) is type(want)


@pytest.mark.parametrize("value, kind, kw, message", [
    ("3", "number", {}, "key must be a number, got '3'"),
    (True, "number", {}, "key must be a number, got True"),
    (2.5, "integer", {}, "key must be an integer, got 2.5"),
    (1, "bool", {}, "key must be true or false, got 1"),
    (1, "integer", {"minimum": 2}, "key must be an integer >= 2, got 1"),
    (math.nan, "number", {"minimum": 0}, "key must be a number >= 0, got nan"),
    (math.inf, "number", {"finite": True}, "key must be finite, got inf"),
    (2**64, "integer", {"minimum": 0, "below": 2**64}, r"key must be an integer in \[0, 2\^64\)"),
    (-1, "integer", {"minimum": 0, "note": "(0 = all cores)"}, r"\(0 = all cores\), got -1"),
    (None, "number", {}, "key must be a number, got None")])
def test_values_outside_their_kind_or_bounds_are_named(value, kind, kw, message):
    with pytest.raises(ValueError, match=message):
        checked("key", value, kind, **kw)


def test_optional_lets_none_through_and_an_unknown_kind_is_refused():
    assert checked("key", None, "number", optional=True) is None
    with pytest.raises(ValueError, match="kind must be one of"):
        checked("key", 1, "colour")


def test_unknown_keys_are_named_with_their_place():
    unknown_keys({"b1": 1}, ("b1", "b2"), "weights.")
    with pytest.raises(ValueError, match=r"^weights.b9: unknown key \(allowed: b1, b2\)$"):
        unknown_keys({"b1": 1, "b9": 2}, ("b1", "b2"), "weights.")


@pytest.mark.parametrize("kw, message", [
    (dict(particles=1), "particles must be an integer >= 2, got 1"),
    (dict(iterations=True), "iterations must be an integer >= 1, got True"),
    (dict(seed=-1), r"seed must be an integer in \[0, 2\^64\), got -1"),
    (dict(time_limit_s="soon"), "time_limit_s must be a number >= 0, got 'soon'")])
def test_plan_settings_go_through_the_scheme(world, kw, message):
    with pytest.raises(ValueError, match=message):
        agplan.plan(agplan.experiment(1), world, progress=False, **kw)


@pytest.mark.parametrize("kw, message", [
    (dict(seeds=[1, -2]), "--seeds must be an integer >= 0, got -2"),
    (dict(seeds=[]), "--seeds must name at least one seed"),
    (dict(workers=0), "--workers must be an integer >= 1, got 0")])
def test_reproduce_arguments_go_through_the_scheme(tmp_path, kw, message):
    from agplan.reproduce import reproduce
    with pytest.raises(ValueError, match=message):
        reproduce(tmp_path / "out", quick=True, **kw)
