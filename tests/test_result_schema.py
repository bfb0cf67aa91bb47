"""The published contract of the result files: python/agplan/report/result.schema.json
holds every key result.json may have, the README names each of them, and every planner's
result passes it (conftest validates every result the tests write, as it is written)."""
import json
import re
from pathlib import Path

import jsonschema
import pytest

import agplan
from agplan import planners
from agplan.report.results import TRAJECTORY_COLUMNS, result_schema
from conftest import validate_result_file

ROOT = Path(__file__).resolve().parents[1]


def _validator():
    return jsonschema.Draft202012Validator(result_schema())


def _objects(node, where="result.json"):
    """(where, properties) of every object the schema spells out, its $defs included."""
    if isinstance(node, dict):
        if isinstance(node.get("properties"), dict):
            yield where, node["properties"]
        for key, value in node.items():
            if key == "properties":
                for name, sub in value.items():
                    yield from _objects(sub, f"{where}.{name}")
            elif key != "x-trajectory-csv":
                yield from _objects(value, where if key in ("anyOf", "items") else f"{where}/{key}")
    elif isinstance(node, list):
        for sub in node:
            yield from _objects(sub, where)


def test_the_schema_is_a_valid_schema_and_describes_every_key():
    schema = result_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    for where, props in _objects(schema):
        for name, sub in props.items():
            described = sub.get("description") or ("$ref" in sub and len(sub) == 1)
            assert described, f"{where}.{name} has no description"


@pytest.mark.parametrize("planner", planners.names())
def test_every_planners_result_passes(planner, world, tmp_path):
    small = {} if planner in ("rrtstar", "ipopt") else {"particles": 10, "iterations": 3}
    res = agplan.plan(agplan.experiment(1), world, planner=planner, seed=1, progress=False,
                      time_limit_s=20.0 if planner in ("rrtstar", "ipopt") else None, **small)
    res.save(tmp_path / "run")
    validate_result_file(tmp_path / "run" / "result.json")


def test_a_polished_result_passes(world, tmp_path):
    if "ipopt" not in planners.names():
        pytest.skip("CasADi is not installed")
    res = agplan.plan(agplan.experiment(1), world, particles=10, iterations=3, seed=1,
                      progress=False, polish=True, polish_time_limit_s=3.0)
    assert "polish" in res.extra
    res.save(tmp_path / "run")
    validate_result_file(tmp_path / "run" / "result.json")


def _saved_and_refused(res, out, broken) -> dict:
    """Save `res` into `out`; its result.json passes the schema, and each of broken(doc)
    (changed copies of it) is refused. The document."""
    res.save(out)
    doc = json.loads((out / "result.json").read_text())
    v = _validator()
    assert not list(v.iter_errors(doc))
    for bad in broken(doc):
        assert list(v.iter_errors(bad)), sorted(set(bad) ^ set(doc)) or "changed value"
    return doc


def test_the_schema_refuses_what_the_contract_does_not_hold(world, tmp_path):
    res = agplan.plan(agplan.experiment(1), world, particles=10, iterations=2, seed=1,
                      progress=False)
    _saved_and_refused(res, tmp_path / "run", lambda doc: (
        dict(doc, undocumented=1), {k: doc[k] for k in doc if k != "metrics"},
        dict(doc, status="done"), dict(doc, objective=dict(doc["objective"], G=1.0)),
        dict(doc, scenario=dict(doc["scenario"], N="500")),
        {k: doc[k] for k in doc if k != "vehicles"}, dict(doc, vehicles=doc["vehicles"][:1]),
        dict(doc, coordination=[])))                                 # a fleet's key


def test_trajectory_columns_are_the_schemas_and_the_readmes():
    assert result_schema()["x-trajectory-csv"]["columns"] == TRAJECTORY_COLUMNS
    readme = (ROOT / "README.md").read_text()
    for col in TRAJECTORY_COLUMNS:
        assert f"`{col}`" in readme or re.search(rf"[ `]{col}[,`]", readme), col


def test_every_key_is_in_the_readme():
    """The README's section on result.json names each key the schema spells out (settings
    beyond the common ones are the planners' options, documented with each planner)."""
    section = (ROOT / "README.md").read_text().split("### result.json", 1)
    assert len(section) == 2, "the README has no '### result.json' section"
    text = section[1].split("\n## ", 1)[0]
    missing = sorted({f"{where}.{name}" for where, props in _objects(result_schema())
                      for name in props if f"`{name}`" not in text})
    assert not missing, f"README's result.json section lacks {missing}"


def test_a_fleets_result_passes_and_keeps_its_own_form(world, tmp_path):
    from agplan.fleet_plan import plan_fleet
    from agplan.model.fleet import Fleet
    res = plan_fleet(Fleet.from_scenario(agplan.experiment(1)), world, particles=10,
                     iterations=2, seed=1, progress=False)
    doc = _saved_and_refused(res, tmp_path / "fleet", lambda doc: (
        dict(doc, history=[1.0]),                                    # a pair's key
        {k: doc[k] for k in doc if k != "coordination"},
        dict(doc, metrics=dict(doc["metrics"], max_link_m=1.0)),
        dict(doc, runtime_s={"total": 1.0}),                         # no pairs, plans
        dict(doc, vehicles=[dict(doc["vehicles"][0], colour="red")])))
    assert [e["csv"] for e in doc["vehicles"]] == ["vehicles/uav.csv", "vehicles/ugv.csv"]


def test_vehicle_columns_are_the_schemas_and_the_readmes():
    from agplan.io.fleet_results import VEHICLE_COLUMNS
    assert result_schema()["x-vehicle-csv"]["columns"] == VEHICLE_COLUMNS
    readme = (ROOT / "README.md").read_text()
    for columns in VEHICLE_COLUMNS.values():
        assert f"`{','.join(columns)}`" in readme, columns
