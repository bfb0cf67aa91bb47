"""Events files (agplan simulate --events): read into Event objects, and every bad event
refused naming its index, its field and the value, all of them in one message."""
import pytest

from agplan.io.events_file import check_polygon, events_of, load_events
from agplan.model.events import Event

SQUARE = [[600, 300], [650, 300], [650, 350], [600, 350]]


def _write(tmp_path, text):
    p = tmp_path / "events.yaml"
    p.write_text(text)
    return p


def test_the_issues_example_is_read_in_order_of_time(world, tmp_path):
    p = _write(tmp_path, """
events:
  - {t: 15.0, nofly: [[600, 300], [650, 300], [650, 350], [600, 350]]}
  - {t: 20.0, block: [[600, 300], [650, 300], [650, 350], [600, 350], [600, 300]]}
  - {t: 10.0, delay: {vehicle: ugv, s: 5.0}}
""")
    evs = load_events(p, world, 100.0)
    assert [e.kind for e in evs] == ["delay", "nofly", "block"]
    assert evs[0] == Event.delay(10.0, "ugv", 5.0)
    assert evs[1].polygon == tuple(map(tuple, map(lambda q: map(float, q), SQUARE)))
    assert evs[2].polygon == evs[1].polygon          # an explicitly closed ring: the same
    assert Event.from_dict(evs[1].to_dict()) == evs[1]
    assert evs[0].to_dict() == {"t": 10.0, "kind": "delay", "vehicle": "ugv", "s": 5.0}


@pytest.mark.parametrize("item, words", [
    ({"t": 5, "nofly": [[600, 300], [650, 300]]}, ["events[0].nofly", "not a closed polygon"]),
    ({"t": 5, "nofly": [[600, 300], [650, 300], [700, 300]]}, ["events[0].nofly", "not a closed"]),
    ({"t": 5, "block": [[0, 0], [10, 10], [0, 10], [10, 0]]}, ["events[0].block", "not a simple",
                                                            "edges 0 and 2"]),
    ({"t": 5, "nofly": [[600, 300], [650, 300], [650, 3000]]},
     ["events[0].nofly[2]", "[650, 3000]", "outside the map"]),
    ({"t": 5, "delay": {"vehicle": "truck", "s": 3}}, ["events[0].delay.vehicle", "'truck'",
                                                        "uav, ugv"]),
    ({"t": 100.0, "delay": {"vehicle": "ugv", "s": 3}}, ["events[0].t", "[0, 100)", "100.0"]),
    ({"t": -1, "nofly": SQUARE}, ["events[0].t", "-1"]),
    ({"t": 5, "delay": {"vehicle": "ugv", "s": 0}}, ["events[0].delay.s", "> 0", "got 0"]),
    ({"t": 5, "delay": {"vehicle": "ugv", "s": -2.5}}, ["events[0].delay.s", "> 0", "-2.5"]),
    ({"t": 5, "delay": {"vehicle": "ugv", "s": float("nan")}}, ["events[0].delay.s", "finite",
                                                                 "nan"]),
    ({"t": 5, "delay": {"vehicle": "ugv", "s": "long"}}, ["events[0].delay.s", "a number",
                                                           "'long'"]),
    ({"t": float("inf"), "nofly": SQUARE}, ["events[0].t", "finite", "inf"]),
    ({"t": 5, "delay": {"vehicle": "ugv"}}, ["events[0].delay.s", "missing"]),
    ({"t": 5, "nofly": SQUARE, "block": SQUARE}, ["events[0]", "exactly one", "nofly, block"]),
    ({"t": 5, "zone": SQUARE}, ["events[0].zone", "unknown key"]),
    ({"nofly": SQUARE}, ["events[0].t", "missing"]),
    ({"t": "soon", "nofly": SQUARE}, ["events[0].t", "a number", "'soon'"]),
    ({"t": 5, "nofly": [[600, "x"], [650, 300], [650, 350]]}, ["events[0].nofly[0][1]", "'x'"]),
])
def test_a_bad_event_is_named_with_its_value(world, item, words):
    with pytest.raises(ValueError) as e:
        events_of([item], world, 100.0)
    for w in words:
        assert w in str(e.value), (w, str(e.value))


def test_every_bad_event_is_named_at_once_and_the_file_too(world, tmp_path):
    p = _write(tmp_path, """
events:
  - {t: 15.0, nofly: [[600, 300], [650, 300], [650, 350], [600, 350]]}
  - {t: 10.0, delay: {vehicle: ugvx, s: 5.0}}
  - {t: 200.0, block: [[600, 300], [650, 300], [650, 350]]}
""")
    with pytest.raises(ValueError) as e:
        load_events(p, world, 100.0)
    text = str(e.value)
    assert str(p) in text and "2 problems" in text
    assert "events[1].delay.vehicle" in text and "events[2].t" in text
    assert "events[0]" not in text


@pytest.mark.parametrize("text, words", [
    ("- {t: 1}\n", ["events file is a mapping"]),
    ("events: {t: 1}\n", ["events must be a list"]),
    ("events: []\nmore: 1\n", ["more", "unknown key"]),
    ("events: [\n", ["not YAML"]),
])
def test_a_file_that_is_not_an_events_file_is_refused(world, tmp_path, text, words):
    with pytest.raises(ValueError) as e:
        load_events(_write(tmp_path, text), world, 100.0)
    for w in words:
        assert w in str(e.value)


def test_a_missing_file_is_named(world, tmp_path):
    with pytest.raises(ValueError, match="events file .*does not exist"):
        load_events(tmp_path / "none.yaml", world, 100.0)


def test_event_objects_are_checked_as_file_entries(world):
    with pytest.raises(ValueError, match=r"events\[1\]\.delay\.vehicle"):
        events_of([Event.nofly(1.0, SQUARE), Event.delay(2.0, "g9", 1.0)], world, 100.0)
    assert events_of([Event.nofly(1.0, SQUARE)], world, 100.0) == [Event.nofly(1.0, SQUARE)]


def test_a_concave_polygon_is_simple_and_a_touching_one_is_not():
    bounds = (0, 1000, 0, 1000)
    assert len(check_polygon([[0, 0], [10, 0], [10, 10], [5, 3], [0, 10]], "p", bounds)) == 5
    with pytest.raises(ValueError, match="not a simple"):   # a vertex on another edge
        check_polygon([[0, 0], [10, 0], [10, 10], [5, 0], [0, 10]], "p", bounds)
