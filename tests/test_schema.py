"""One definition of the problem: the Python dataclasses and the core's structs carry the
same fields and defaults, the core checks the bounds and names fields as Python spells
them, and the term names come from the core."""
import math
from dataclasses import fields

import numpy as np
import pytest

import agplan
from agplan import _core
from agplan.model import reference
from agplan.model.bridge import PYTHON_ONLY, to_core
from agplan.scenario import Limits, Margins, Scenario, Weights, experiment


def _core_fields(obj):
    return {k for k in dir(obj) if not k.startswith("_") and not callable(getattr(obj, k))}


@pytest.mark.parametrize("cls", [Limits, Weights, Margins, Scenario])
def test_dataclass_and_core_struct_have_the_same_fields(cls):
    ours = {f.name for f in fields(cls)} - set(PYTHON_ONLY.get(cls.__name__, ()))
    assert ours == _core_fields(getattr(_core, cls.__name__)())


@pytest.mark.parametrize("cls", [Limits, Weights, Margins])
def test_defaults_are_the_cores(cls):
    core = getattr(_core, cls.__name__)()
    for f in fields(cls):
        assert getattr(cls(), f.name) == getattr(core, f.name), f.name


def test_conversion_copies_every_field():
    sc = experiment(2).with_(heading_uav=0.3, heading_ugv=-0.2, speed_ugv=3.0, N=77,
                             limits=Limits(link_max_m=65.0, wheelbase_m=2.1),
                             weights=Weights(0.2, 0.2, 0.2, 0.2, 0.2))
    c = to_core(sc)
    for f in fields(Scenario):
        if f.name in PYTHON_ONLY["Scenario"] or f.name in ("limits", "weights"):
            continue
        np.testing.assert_array_equal(np.asarray(getattr(c, f.name)), np.asarray(getattr(sc, f.name)))
    for f in fields(Limits):
        assert getattr(c.limits, f.name) == getattr(sc.limits, f.name)
    assert (c.weights.b1, c.weights.b5) == (0.2, 0.2)
    assert to_core(experiment(1)).heading_uav == 0.0   # unset heading: the core's default


@pytest.mark.parametrize("change,message", [
    (dict(limits=Limits(h_min_m=40.0)), "limits.h_min_m must be below limits.h_max_m"),
    (dict(limits=Limits(ugv_steer_max=1.6)), "limits.ugv_steer_max must be below pi/2"),
    (dict(limits=Limits(uav_clearance_m="2")), "limits.uav_clearance_m must be a number"),
    (dict(limits=Limits(link_max_m=True)), "limits.link_max_m must be a number"),
    (dict(start_uav=(1.0, 2.0)), "start_uav must have 3 coordinates"),
    (dict(goal_ugv=(1.0, float("inf"))), r"goal_ugv must be finite, got \(1, inf\)"),
    (dict(N=2.5), "N must be an integer"),
    (dict(heading_ugv="north"), "heading_ugv must be a number"),
    (dict(weights=Weights(0.5, 0.5, 0.5, 0.0, 0.0)), r"summing to 1.5"),
])
def test_messages_name_the_field_as_python_spells_it(change, message):
    with pytest.raises(ValueError, match=message):
        experiment(1).with_(**change).validate()


def test_core_names_the_python_fields_too():
    c = to_core(experiment(1))
    c.limits.wheelbase_m = -1.0
    with pytest.raises(ValueError, match="limits.wheelbase_m"):
        c.validate()
    m = to_core(Margins())
    m.link = math.nan
    with pytest.raises(ValueError, match="margins.link"):
        m.validate()


def test_term_keys_are_the_cores(world):
    assert reference.TERM_KEYS == agplan.api.OBJECTIVE_KEYS == tuple(_core.TERM_KEYS)
    sc = experiment(1).with_(heading_uav=1.2, heading_ugv=1.2, N=20)
    out = _core.simulate(agplan.model.core_world(world), to_core(sc), np.zeros((20, 5)))
    assert tuple(out["terms"]) == tuple(_core.TERM_KEYS)
