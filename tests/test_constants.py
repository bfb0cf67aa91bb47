"""The plain data the judges share with the core (agplan.model.constants) holds the core's
values, field for field; and importing a judge loads neither the core nor the planners."""
import dataclasses
import subprocess
import sys

import pytest

from agplan import _core
from agplan.model import constants


def _fields(obj) -> dict:
    """The data fields of a core struct (pybind11 properties), by name."""
    return {k: getattr(obj, k) for k in dir(obj)
            if not k.startswith("_") and not callable(getattr(obj, k))}


def test_gravity_and_term_keys_are_the_cores():
    assert constants.GRAVITY == _core.GRAVITY
    assert constants.TERM_KEYS == tuple(_core.TERM_KEYS)


def test_tolerances_are_the_cores_field_for_field():
    assert dataclasses.asdict(constants.TOLERANCES) == _fields(_core.Tolerances())


@pytest.mark.parametrize("table, struct", [
    (constants.LIMITS, _core.Limits), (constants.WEIGHTS, _core.Weights),
    (constants.MARGINS, _core.Margins)])
def test_defaults_are_the_cores_field_for_field(table, struct):
    assert table == _fields(struct())


def test_scenario_defaults_are_the_cores():
    core = _fields(_core.Scenario())
    assert constants.SCENARIO == {k: core[k] for k in constants.SCENARIO}
    # every scalar default of the core's Scenario that is not zero is written here
    scalars = {k for k, v in core.items() if isinstance(v, (int, float)) and v != 0}
    assert scalars == set(constants.SCENARIO)


def test_the_dataclasses_take_these_defaults():
    from agplan.scenario import Limits, Margins, Scenario, Weights
    assert dataclasses.asdict(Limits()) == constants.LIMITS
    assert dataclasses.asdict(Weights()) == constants.WEIGHTS
    assert dataclasses.asdict(Margins()) == constants.MARGINS
    sc = Scenario.from_points((0, 0, 0), (1, 1, 1))
    assert {k: getattr(sc, k) for k in constants.SCENARIO} == constants.SCENARIO


@pytest.mark.parametrize("module", ["agplan.check", "agplan.check.fleet_verify",
                                    "agplan.model.reference", "agplan.scenario"])
def test_a_judge_loads_neither_the_core_nor_the_planners(module):
    code = (f"import sys, {module}\n"
            "print(' '.join(m for m in sys.modules if m.startswith('agplan')))")
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            check=True).stdout.split()
    assert module in loaded
    assert "agplan._core" not in loaded
    assert not [m for m in loaded if m.startswith(("agplan.planners", "agplan.api"))]
