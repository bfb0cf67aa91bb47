"""The bridge to the C++ core: the core's copies of a World, a Scenario and Margins, and
the core's exact rollout and judgement of finished states, the source of every reported F.

The model's dataclasses (Scenario, Limits, Weights, Margins) and the core's structs carry
the same field names, so one function copies any of them field by field. It checks only
that each value is of the kind the core stores (a number, an integer, a point of the right
size); the bounds are checked once, by the core's validate(), whose messages name the
fields as they are written here.
"""
from __future__ import annotations

import math
from dataclasses import fields, is_dataclass, replace

import numpy as np

from .. import _core
from .fields import checked

__all__ = ["core_world", "core_scenario", "core_limits", "core_margins", "to_core",
           "core_value", "PYTHON_ONLY", "exact_rollout", "evaluate_states", "without_lateral",
           "OBJECTIVE_KEYS"]

# The objective's terms, as result.json's "objective" lists them (the core's names).
OBJECTIVE_KEYS = tuple(_core.TERM_KEYS)

# Dataclass fields the core has no use for.
PYTHON_ONLY = {"Scenario": ("name",)}

_WORLD_CACHE: dict = {}


def core_world(world) -> "_core.World":
    """The core's copy of a Python World (built once per World object)."""
    key = id(world)
    hit = _WORLD_CACHE.get(key)
    if hit is not None and hit[0] is world:
        return hit[1]
    cw = _core.World(np.ascontiguousarray(world.elevation, dtype=float),
                     np.ascontiguousarray(world.drivable, dtype=bool), float(world.cell_size),
                     (float(world.origin[0]), float(world.origin[1])),
                     [np.asarray(p, dtype=float) for p in world.nofly])
    # A few worlds at a time (a replan's world with its events beside the base world);
    # the oldest goes first, which keeps memory bounded.
    while len(_WORLD_CACHE) >= 3:
        _WORLD_CACHE.pop(next(iter(_WORLD_CACHE)))
    _WORLD_CACHE[key] = (world, cw)
    return cw


def to_core(obj, prefix: str = ""):
    """The core struct of the same name as the dataclass `obj`, field by field.

    Raises ValueError naming the field (`prefix` + its name, e.g. "limits.h_min_m") when a
    value is not of the kind the core's field holds. A field whose default is None (the
    headings: "along the road", which plan() resolves first) takes the core's default
    when unset (0.0, as the reference reads it).
    """
    kind = type(obj).__name__
    out = getattr(_core, kind)()
    skip = PYTHON_ONLY.get(kind, ())
    for f in fields(obj):
        if f.name in skip:
            continue
        name, value = prefix + f.name, getattr(obj, f.name)
        proto = getattr(out, f.name)  # AttributeError here: the two schemas have drifted
        if is_dataclass(value):
            setattr(out, f.name, to_core(value, name + "."))
        elif not (value is None and f.default is None):
            setattr(out, f.name, core_value(name, value, proto))
    return out


def core_value(name: str, value, proto):
    """`value` as the kind of `proto` (the core field's current value): a point of its
    size, a bool, an integer or a number; ValueError naming `name` otherwise."""
    if isinstance(proto, np.ndarray):
        dim = proto.shape[0]
        try:
            arr = np.asarray(value, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be {dim} numbers, got {value!r}") from None
        if arr.size != dim:
            raise ValueError(f"{name} must have {dim} coordinates, got {arr.size}: {value!r}")
        return arr
    if isinstance(proto, bool):
        return checked(name, value, "bool")
    number = checked(name, value, "number")
    return checked(name, value, "integer") if isinstance(proto, int) else number


def core_scenario(sc) -> "_core.Scenario":
    return to_core(sc)


def core_margins(m) -> "_core.Margins":
    return to_core(m)


def core_limits(L) -> "_core.Limits":
    return to_core(L, "limits.")


def without_lateral(L):
    """The limits with the lateral-acceleration and bank limits switched off (the paper's
    exact setting, `lateral_limits=False`): infinity switches a limit off in the core."""
    return replace(L, ugv_lat_acc_max=math.inf, uav_bank_max=math.inf)


def _objective(terms) -> dict:
    return {k: float(terms[k]) for k in OBJECTIVE_KEYS}


def exact_rollout(world, sc, controls):
    """The core's double-precision rollout of commanded controls (N, 5): (uav, ugv,
    effective controls, objective dict keyed by OBJECTIVE_KEYS), the objective as
    reported (its penalty measured as the verifier checks)."""
    rollout = _core.simulate(core_world(world), core_scenario(sc),
                             np.ascontiguousarray(controls, dtype=float), _core.Margins.zero())
    return (rollout["uav"], rollout["ugv"], rollout["controls"],
            _objective(rollout["terms"]))


def evaluate_states(world, sc, uav, ugv, lateral_limits: bool = True):
    """(controls (N, 5) by finite differences, objective dict keyed by OBJECTIVE_KEYS) of
    finished states uav (N+1, 7), ugv (N+1, 5), judged by the core exactly as
    exact_rollout judges a rollout. Raises ValueError on a shape that does not fit."""
    if not lateral_limits:
        sc = sc.with_(limits=without_lateral(sc.limits))
    out = _core.evaluate_states(core_world(world), core_scenario(sc),
                                np.ascontiguousarray(uav, dtype=float),
                                np.ascontiguousarray(ugv, dtype=float), _core.Margins.zero())
    return np.asarray(out["controls"]), _objective(out["terms"])
