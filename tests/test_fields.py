"""The one scheme for what users type (agplan.model.fields): kinds, bounds, unknown keys,
and the places that go through it naming the key as the user wrote it."""
import math
import re

import numpy as np
import pytest

import agplan
from agplan.model.fields import Problems, checked, one_of, unknown_keys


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


def test_a_class_as_kind_takes_its_instances_and_names_the_class():
    m = agplan.Margins()
    assert checked("margins", m, agplan.Margins) is m
    with pytest.raises(ValueError, match=re.escape("margins must be an agplan.Margins, got 0.5")):
        checked("margins", 0.5, agplan.Margins)
    assert checked("margins", None, agplan.Margins, optional=True) is None


def test_optional_lets_none_through_and_an_unknown_kind_is_refused():
    assert checked("key", None, "number", optional=True) is None
    with pytest.raises(ValueError, match="kind must be one of"):
        checked("key", 1, "colour")


def test_unknown_keys_are_named_with_their_place():
    unknown_keys({"b1": 1}, ("b1", "b2"), "weights.")
    with pytest.raises(ValueError, match=r"^weights.b9: unknown key \(allowed: b1, b2\)$"):
        unknown_keys({"b1": 1, "b9": 2}, ("b1", "b2"), "weights.")
    with pytest.raises(ValueError, match=r"^weights.b9, weights.b0: unknown keys \(allowed: b1, b2\)$"):
        unknown_keys({"b9": 2, "b1": 1, "b0": 3}, ("b1", "b2"), "weights.")


def test_problems_are_reported_together():
    problems = Problems("file.yaml")
    problems.raise_any()          # nothing found: nothing raised
    with problems:
        checked("a", "x", "number")
    with pytest.raises(ValueError, match=r"^a must be a number, got 'x'$"):
        problems.raise_any()      # one problem: as it is
    with problems:
        unknown_keys({"c": 1}, ("b",))
    with pytest.raises(KeyError):
        with problems:
            raise KeyError("b")   # not a refusal: passed on
    with pytest.raises(ValueError, match=r"^file.yaml: 2 problems: a must be a number, got 'x'; "
                                         r"c: unknown key \(allowed: b\)$"):
        problems.raise_any()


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


@pytest.mark.parametrize("kw, text", [
    ({"above": 0}, " > 0"), ({"maximum": 1}, " <= 1"), ({"above": 0, "maximum": 1}, " in (0, 1]"),
    ({"minimum": 0, "maximum": 1}, " in [0, 1]"), ({"above": 0, "below": 1}, " in (0, 1)")])
def test_open_and_closed_bounds_are_said_as_they_are_checked(kw, text):
    lo = kw.get("minimum", kw.get("above"))
    hi = kw.get("maximum", kw.get("below"))
    for v in (lo, hi):
        if v is None:
            continue
        inside = ("minimum" in kw and v == lo) or ("maximum" in kw and v == hi)
        if inside:
            assert checked("key", v, "number", **kw) == v
        else:
            with pytest.raises(ValueError, match=f"^key must be a number{re.escape(text)}, got {v}$"):
                checked("key", v, "number", **kw)
    assert checked("key", 0.5, "number", **kw) == 0.5


def test_one_of_names_the_key_the_choices_and_the_value():
    assert one_of("init", "guided", ("guided", "random")) == "guided"
    for bad in ("Guided", None, ["guided"]):
        with pytest.raises(ValueError, match=r"^init must be one of guided, random, got "):
            one_of("init", bad, ("guided", "random"))


@pytest.mark.parametrize("kw, message", [
    (dict(init="uniform"), "init must be one of guided, random, got 'uniform'"),
    (dict(guided_fraction=0), r"guided_fraction must be a number in \(0, 1\], got 0"),
    (dict(guided_fraction="half"), r"guided_fraction must be a number in \(0, 1\], got 'half'"),
    (dict(polish=1), "polish must be true or false, got 1"),
    (dict(polish_time_limit_s=0), "polish_time_limit_s must be a number > 0, got 0"),
    (dict(polish_time_limit_s=math.inf), "polish_time_limit_s must be finite, got inf")])
def test_plan_settings_of_the_seeding_and_the_polish_go_through_the_scheme(world, kw, message):
    with pytest.raises(ValueError, match=message):
        agplan.plan(agplan.experiment(1), world, progress=False, **kw)


@pytest.mark.parametrize("argv, message", [
    (["--seeds", "two"], "--seeds must be an integer >= 1, got 'two'"),
    (["--workers", "0"], "--workers must be an integer >= 1, got 0"),
    (["--only", "exp1,bogus"], "--only must be one of exp1, .*, got 'bogus'"),
    (["--only", ","], "--only must name at least one part, got none")])
def test_reproduce_flags_go_through_the_scheme(tmp_path, capsys, argv, message):
    from agplan.cli import main
    assert main(["reproduce", "--out", str(tmp_path / "r"), *argv]) == 2
    assert re.search(message, capsys.readouterr().err)


def test_an_unknown_key_close_to_an_allowed_one_gets_a_guess():
    with pytest.raises(ValueError, match=r"^aiwpso option w_mx: unknown key \(allowed: w_max, "
                                         r"w_min\); did you mean w_max\?$"):
        unknown_keys({"w_mx": 1}, ("w_max", "w_min"), "aiwpso option ")
    with pytest.raises(ValueError, match=r"unknown keys \(allowed: knots, c1\); "
                                         r"did you mean knots for knot\?$"):
        unknown_keys({"knot": 1, "zzz": 2}, ("knots", "c1"))
